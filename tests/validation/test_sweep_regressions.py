"""Regressions from the robustness sweep (``benchmarks/validation_sweep.py``), on cases outside its parameters."""

from __future__ import annotations

from polywheel.detect import AnalysisConfig, analyze

from .car_grid import reported
from .independent_car import INTERCITY, car_recording


def test_same_order_on_both_wheels_of_a_rail_in_phase_with_the_wheelbase_is_not_track():
    # Equal polygons of one order on axles 1 and 2 of the L rail whose phases differ so that their
    # line ratio is within the pair tolerance of the wheelbase lag exp(-i n b / R) a track
    # irregularity gives on that pair (phases 4.9 and 5.25 rad did, in a 0.35 rad scan, before the
    # fix: both polygons were dropped as "track irregularity"); axles 3 and 4 of the rail do not
    # carry the line, so it is not the track's.
    polygons = {"1L": {5: (0.05, 1.0)}, "2L": {5: (0.05, 4.9)}}
    rec, truth = car_recording(INTERCITY, speed_kmh=140.0, duration_s=3.0, fs=10_000.0, polygons=polygons,
                               seed=4242)
    f = analyze(rec, config=AnalysisConfig(tf_picture=False))
    found = {w: sorted(d) for w, d in reported(f).items()}
    assert found == {"1L": [5], "2L": [5]}
    assert not any(e.rule == "track_fixed" and e.order_estimate == 5 for ch in f.channels for e in ch.excluded)
