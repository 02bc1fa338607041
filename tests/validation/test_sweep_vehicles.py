"""Regressions from the robustness sweep over vehicles and speed profiles (benchmarks/validation_sweep_vehicles.py).

The truth is the independent whole-car generator's (``independent_car``): the
polygon put in. The cases' parameters are not the sweep's.
"""

from __future__ import annotations

import dataclasses

from polywheel.detect import AnalysisConfig, analyze

from .car_grid import reported, score
from .independent_car import INTERCITY, car_recording

CFG = AnalysisConfig(tf_picture=False)


def test_speed_profile_from_the_fastener_line_keeps_the_given_mean_when_the_spacing_is_unknown():
    # sleepers at 0.60 m (not polywheel's 0.65 m default), only the mean speed of a 140 -> 172 km/h
    # ramp given: read at f x 0.65 m the profile was 8 % fast and the polygon was missed
    veh = dataclasses.replace(INTERCITY, fastener_spacing=0.60)
    rec, truth = car_recording(veh, speed_kmh=((0.0, 140.0), (4.0, 172.0)), duration_s=4.0,
                               polygons={"2R": {16: 0.05}}, speed_channel=False, seed=4242)
    findings = analyze(rec, config=CFG)
    sc = score(reported(findings), truth)
    assert (sc.tp, sc.fn, sc.fp) == (1, 0, 0), (sc.missed, sc.extra)
    ch = next(c for c in findings.channels if c.channel == "axlebox_2R")
    assert any("speed not constant" in w and "given mean speed" in w for w in ch.warnings)
