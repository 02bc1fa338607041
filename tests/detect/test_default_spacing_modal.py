"""A track whose fastener spacing is not the default moves no polygon (issue 22; modal generator family).

The fastener passing line sits at ``v / l_s``. With ``l_s`` only the default (0.65 m), a line a few
per cent off its nominal order is the track's spacing as much as a speed error: the two cannot be
told apart in one record. The modal generator (tests/validation/modal_car.py) draws the sleeper
spacing from 0.55-0.70 m and gives the exact speed, so its truth is known on both counts: the
polygons are at their integer orders at the given speed. Cars 43 and 38 of the seeded draw of
``benchmarks/attribution_families.py``; before the fix the speed was "corrected" from the line
(-2.4 %, +0.9 %) and the polygons lost to ``non_integer`` (car 43) and ``track_wavelength`` (car 38).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from tests.validation.modal_car import modal_car_recording, random_car

from polywheel.detect import AnalysisConfig, analyze
from polywheel.params import default_parameters

CFG = AnalysisConfig(tf_picture=False)


@functools.lru_cache(maxsize=2)
def _car(seed: int, speed_kmh: float, polygons: tuple):
    car = random_car(np.random.default_rng(seed))
    rec, _ = modal_car_recording(car, speed_kmh=speed_kmh, duration_s=2.0,
                                 polygons={w: {n: mm} for w, n, mm in polygons}, hum=False, seed=seed)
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
