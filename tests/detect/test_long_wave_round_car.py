"""A round car on the simulator's track: the 2-4 m irregularity is the track's, not an eccentricity.

Simulator car 13 of the three-family draw (``benchmarks/attribution_families.py``, issue 22): every
wheel round, 102.1 km/h, 2 s, the ``chinese`` long-wave irregularity and a corrugation of order 12 on
rail R. The track's 2-4 m waves (order 1 of a 0.46 m wheel is 2.89 m) put a line at 4.2x its floor on
1L and 2L; with those waves left out of the profile nothing is stated (the line comes from them alone:
``benchmarks/history/2026-12-24-longwave.md``). Every wheel of a rail rolls over those waves, each
later by its distance from the leading axle, so the track cancellation (:mod:`polywheel.detect.track_cancel`)
takes them off; its stretch here is 12 revolutions (12 bins per order), and with half-order bands
(6 bins) it stopped at order 0.75, so order 1 was read from the raw record.
"""

from __future__ import annotations

import math

import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.dynamics import Scenario, simulate
from polywheel.excitation.track import Corrugation

CFG = AnalysisConfig(tf_picture=False)
R = 0.46


@pytest.fixture(scope="module")
def car13():
    corr = Corrugation(wavelength=2 * math.pi * R / 12, amplitude=0.01e-3, start=-100.0, length=1e4)
    return simulate(Scenario(speed_kmh=102.1, duration=2.0, track_irregularity="chinese", noise_rms=0.5,
                             seed=1477435775, corrugation=corr))


def test_round_car_states_no_order_1_from_the_tracks_long_waves(car13):
    f = analyze(car13, config=CFG, pictures=True)
    stated = {c.channel: [(o.order, o.attribution, o.state) for o in c.orders] for c in f.channels if c.orders}
    assert stated == {}, stated
    # order 1 was read from the cancelled record on every axle box (the rails' long waves taken off)
    assert all(p.track_cancelled_order >= 1.5 for p in f.pictures.values()), {
        k: p.track_cancelled_order for k, p in f.pictures.items()}
