"""A track whose fastener spacing is not the default moves no polygon (issue 22; modal generator family).

The fastener passing line sits at ``v / l_s``. With ``l_s`` only the default (0.65 m), a line a few
per cent off its nominal order is the track's spacing as much as a speed error: the two cannot be
told apart in one record. The modal generator (tests/validation/modal_car.py) draws the sleeper
spacing from 0.55-0.70 m and gives the exact speed, so its truth is known on both counts: the
polygons are at their integer orders at the given speed. Cars 43 and 38 of the seeded draw of
``benchmarks/attribution_families.py``; before the fix the speed was "corrected" from the line
(-2.4 %, +0.9 %) and the polygons lost to ``non_integer`` (car 43) and ``track_wavelength`` (car 38).
Cars 54 and 34: spacings 12-13 % under the default, so the geometry stage measured them from the
record's line at the given speed; that measure says nothing of the speed, yet 2-3 of the 8 channels
had theirs "corrected" by 0.2-0.9 % (the residual between two reads of one line), which split the car.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from tests.validation.modal_car import modal_car_recording, random_car

from polywheel.detect import AnalysisConfig, analyze
from polywheel.params import default_parameters

CFG = AnalysisConfig(tf_picture=False)


@functools.lru_cache(maxsize=2)
def _car(seed: int, speed_kmh: float, polygons: tuple, corrugation: tuple = (), hum: bool = False):
    car = random_car(np.random.default_rng(seed))
    corr = None
    if corrugation:
        rail, order = corrugation
        corr = {rail: (2 * math.pi * car.wheel_radius / order, 0.01)}
    rec, _ = modal_car_recording(car, speed_kmh=speed_kmh, duration_s=2.0, corrugation=corr,
                                 polygons={w: {n: mm} for w, n, mm in polygons}, hum=hum, seed=seed)
    return car, rec


def _stated(findings):
    return {(c.channel.removeprefix("axlebox_"), int(o.order)): o for c in findings.channels for o in c.orders}


def _default_spacing() -> float:
    return float(default_parameters().track.fastener_spacing)


def test_a_spacing_off_the_default_leaves_the_given_speed_and_the_polygons_at_their_orders():
    polygons = (("1L", 13, 0.0121), ("4L", 5, 0.023))
    car, rec = _car(1792062845, 277.2, polygons)
    off = car.sleeper_spacing / _default_spacing() - 1.0
    assert 0.02 < abs(off) < 0.05  # inside the 5 % window where the default spacing stands
    f = analyze(rec, config=CFG)
    for c in f.channels:
        assert c.speed_kmh == pytest.approx(277.2)
        assert not any(w.startswith("speed corrected") for w in c.warnings)
    said = [w for w in f.channels[0].warnings if w.startswith("speed not corrected")]
    assert said and f"{car.sleeper_spacing:.3f} m" in said[0]  # the spacing the line would mean: the true one
    stated = _stated(f)
    assert set(stated) == {(w, n) for w, n, _ in polygons}
    assert all(o.attribution == "wheel" for o in stated.values())


def test_given_the_tracks_spacing_the_line_corrects_nothing_and_the_same_polygons_stand():
    polygons = (("1L", 13, 0.0121), ("4L", 5, 0.023))
    car, rec = _car(1792062845, 277.2, polygons)
    f = analyze(rec, config=CFG.replace(fastener_spacing_m=round(car.sleeper_spacing, 4)))
    assert not any(w.startswith(("speed corrected", "speed not corrected")) for c in f.channels for w in c.warnings)
    assert set(_stated(f)) == {(w, n) for w, n, _ in polygons}


def test_a_polygon_at_the_given_speeds_scale_is_not_taken_for_a_track_wavelength():
    # 0.8 % between the two scales: order 6 at 6.000 at the given speed, 6.05 on the fastener line's
    car, rec = _car(1042387163, 142.3, (("3L", 6, 0.0574),))
    assert 0.005 < abs(car.sleeper_spacing / _default_spacing() - 1.0) < 0.02
    f = analyze(rec, config=CFG)
    stated = _stated(f)
    assert set(stated) == {("3L", 6)} and stated[("3L", 6)].attribution == "wheel"
    assert not any(e.rule == "track_wavelength" for c in f.channels for e in c.excluded)


def _speeds_given(f, kmh: float) -> bool:
    return all(c.speed_kmh == pytest.approx(kmh) for c in f.channels)


def test_a_spacing_measured_at_the_given_speed_corrects_no_channels_speed():
    # round wheels, corrugation on one rail at order 8: before, 2L and 4R ran 0.2 % fast and the R rail's
    # line was left on 1R and 2R
    car, rec = _car(1050177177, 67.1, (), ("R", 8))
    f = analyze(rec, config=CFG)
    assert f.geometry["fastener_spacing_m"]["source"] == "measured"
    assert f.geometry["fastener_spacing_m"]["value"] == pytest.approx(car.sleeper_spacing, rel=0.01)
    assert _speeds_given(f, 67.1)
    assert _stated(f) == {}


def test_a_polygon_beside_a_measured_spacing_is_stated():
    car, rec = _car(807155757, 100.4, (("3L", 22, 0.012),), hum=True)
    f = analyze(rec, config=CFG)
    assert f.geometry["fastener_spacing_m"]["source"] == "measured" and _speeds_given(f, 100.4)
    stated = _stated(f)
    assert set(stated) == {("3L", 22)} and stated[("3L", 22)].attribution == "wheel"
