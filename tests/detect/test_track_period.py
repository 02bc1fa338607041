"""The track's long period (slab / rail joints): measured, reported, its comb excluded, polygons kept.

Truth: the joint spacing put into the simulator (``Scenario.track_joints``,
``wheelset`` model, 4 axle boxes of the left rail) and into the independent
generators (``tests/validation``: a whole car, and one axle box), both with
a dip of 0.2-0.3 mm over 1 m at every joint. A round wheel there must give
the period within 1 % and no polygon (a comb harmonic at order 4.03 for
6.45 m, 4.10 for 4.93 m, 3.01 for 12.5 m would otherwise read as one), and no
"check --wheel-radius" hint for a comb line; a 0.05 mm polygon on a comb
harmonic is still found; a track without joints gives no period.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tests.validation import independent as ind
from tests.validation import independent_car as ic

from polywheel.cli._analyze import geometry_line
from polywheel.detect import AnalysisConfig, analyze
from polywheel.dynamics import Scenario, simulate
from polywheel.excitation import TrackJoints, joint_profile
from polywheel.params import Harmonic

CFG = AnalysisConfig(tf_picture=False)
LEFT = ("1L", "2L", "3L", "4L")


def _sim(spacing: float | None, speed_kmh: float, *, polygon: tuple[str, int] | None = None, seed: int = 3):
    joints = None if spacing is None else TrackJoints(spacing=spacing, depth=0.2e-3, length=1.0)
    polys = {} if polygon is None else {polygon[0]: (Harmonic(polygon[1], 0.05e-3, phase=1.0),)}
    return simulate(Scenario(
        speed_kmh=speed_kmh, duration=3.0 if (spacing or 0) > 10 else 2.0, polygons=polys, wheels=LEFT,
        model="wheelset", track_irregularity="chinese", noise_rms=0.5, seed=seed, track_joints=joints,
    ))


def _no_polygon_no_hint(findings) -> None:
    for c in findings.channels:
        assert [o.order for o in c.orders] == [], (c.channel, c.orders)
        assert not any("wheel-radius" in w or "worn wheel" in w for w in c.warnings), (c.channel, c.warnings)


def _period_ok(findings, spacing: float) -> None:
    g = findings.geometry["track_period_m"]
    assert g["value"] == pytest.approx(spacing, rel=0.01), g
    assert g["source"] == "measured" and g["kind"] == "slab or joint" and g["harmonics"] >= 3, g


def test_joint_profile_comb_is_the_analytic_one():
    # Fourier series of a raised-cosine dip of depth d, length l, every L: harmonic k of amplitude
    # d l / L |sinc(k l / L)| / |1 - (k l / L)^2|
    j = TrackJoints(spacing=6.45, depth=0.2e-3, length=1.0)
    dx = 6.45 / 2000
    z = joint_profile(np.arange(64 * 2000) * dx, j)
    amp = 2.0 * np.abs(np.fft.rfft(z)) / z.size
    for k in (1, 5, 9, 12):
        x = k * j.length / j.spacing
        assert amp[64 * k] == pytest.approx(j.depth * x / k * abs(np.sinc(x)) / abs(1 - x * x), rel=1e-6)
    assert float(z.max()) == pytest.approx(0.2e-3) and float(np.median(z)) == 0.0
    with pytest.raises(ValueError, match="must not exceed"):
        TrackJoints(spacing=1.0, depth=1e-4, length=2.0)


@pytest.mark.parametrize(("spacing", "speed_kmh"), [(6.45, 150.0), (6.45, 250.0), (4.93, 200.0), (12.5, 160.0)])
def test_simulator_round_wheels_on_joints(spacing, speed_kmh):
    f = analyze(_sim(spacing, speed_kmh), config=CFG)
    _period_ok(f, spacing)
    _no_polygon_no_hint(f)
    assert any(e.rule == "track_period" for c in f.channels for e in c.excluded)


@pytest.mark.parametrize(("spacing", "order"), [(6.45, 4), (4.93, 7)])
def test_simulator_polygon_on_a_comb_harmonic_is_kept(spacing, order):
    # order 4 is harmonic 9 of 6.45 m (4.033), order 7 harmonic 12 of 4.93 m (7.04) on a 0.46 m wheel
    step = 2 * math.pi * 0.46 / spacing
    assert abs(order - step * round(order / step)) < 0.05
    f = analyze(_sim(spacing, 200.0, polygon=("2L", order)), config=CFG)
    _period_ok(f, spacing)
    for c in f.channels:
        expected = [order] if c.channel == "axlebox_2L" else []
        assert [o.order for o in c.orders] == expected, (c.channel, c.orders, c.excluded[:4])


def test_simulator_no_joints_no_period():
    f = analyze(_sim(None, 200.0, polygon=("2L", 9)), config=CFG)
    assert "track_period_m" not in f.geometry
    assert not any(e.rule == "track_period" for c in f.channels for e in c.excluded)
    assert [o.order for o in f.channel("axlebox_2L").orders] == [9]


@pytest.mark.parametrize(("spacing", "speed_kmh"), [(6.45, 100.0), (6.45, 220.0), (4.93, 150.0), (12.5, 180.0)])
def test_independent_car_round_wheels_on_joints(spacing, speed_kmh):
    rec, _ = ic.car_recording(ic.POLYWHEEL_DEFAULT, speed_kmh=speed_kmh, duration_s=3.0,
                              joints=(spacing, 0.3 if spacing > 10 else 0.2, 1.0), seed=2)
    f = analyze(rec, config=CFG)
    _period_ok(f, spacing)
    _no_polygon_no_hint(f)


@pytest.mark.parametrize(("spacing", "order"), [(6.45, 4), (6.45, 9), (12.5, 3)])
def test_independent_car_polygon_on_a_comb_harmonic_is_kept(spacing, order):
    rec, truth = ic.car_recording(ic.POLYWHEEL_DEFAULT, speed_kmh=150.0, duration_s=3.0, polygons={"2L": {order: 0.05}},
                                  joints=(spacing, 0.2, 1.0), seed=2)
    f = analyze(rec, config=CFG)
    _period_ok(f, spacing)
    assert [o.order for o in f.channel("axlebox_2L").orders] == [order]


@pytest.mark.parametrize(("spacing", "speed_kmh"), [(6.45, 150.0), (4.93, 100.0), (4.93, 250.0), (12.5, 100.0)])
def test_independent_one_channel_on_joints(spacing, speed_kmh):
    sig = ind.generate(speed_kmh=speed_kmh, duration=3.0, joints=(spacing, 0.3 if spacing > 10 else 0.2, 1.0), seed=2)
    f = analyze(ind.recording(sig), config=CFG)
    _period_ok(f, spacing)
    _no_polygon_no_hint(f)
    assert f"track period {spacing:.2f} m (measured)" in (geometry_line(f) or "")  # said on the terminal


def test_independent_one_channel_polygon_on_a_comb_harmonic():
    sig = ind.generate(speed_kmh=100.0, duration=3.0, polygon_mm={7: 0.05}, joints=(4.93, 0.2, 1.0), seed=2)
    f = analyze(ind.recording(sig), config=CFG)
    _period_ok(f, 4.93)
    assert [o.order for o in f.channels[0].orders] == [7]


@pytest.mark.parametrize("speed_kmh", [100.0, 250.0])
def test_independent_no_joints_no_period(speed_kmh):
    rec, _ = ic.car_recording(ic.POLYWHEEL_DEFAULT, speed_kmh=speed_kmh, duration_s=3.0, seed=5)
    assert "track_period_m" not in analyze(rec, config=CFG).geometry
    sig = ind.generate(speed_kmh=speed_kmh, duration=3.0, polygon_mm={4: 0.05, 9: 0.05}, seed=5)
    f = analyze(ind.recording(sig), config=CFG)
    assert "track_period_m" not in f.geometry
    assert [o.order for o in f.channels[0].orders] == [4, 9]


def test_given_period_is_used_and_a_wrong_one_warned():
    sig = ind.generate(speed_kmh=150.0, duration=3.0, joints=(6.45, 0.2, 1.0), seed=2)
    rec = ind.recording(sig)
    f = analyze(rec, config=AnalysisConfig(tf_picture=False, track_period_m=6.45))
    g = f.geometry["track_period_m"]
    assert g["source"] == "config" and g["value"] == 6.45 and g["measured"] == pytest.approx(6.45, rel=0.01)
    _no_polygon_no_hint(f)
    rec.metadata["track_period_m"] = 5.6
    f = analyze(rec, config=CFG)
    assert f.geometry["track_period_m"]["source"] == "metadata"
    assert any("track period 5.6 m (metadata) disagrees" in w for w in f.warnings)
    with pytest.raises(ValueError, match="track_period_m"):
        AnalysisConfig(track_period_m=-1.0)


def test_simulator_polygon_beside_an_unresolved_comb_is_kept():
    # blind three-family protocol, simulator car 51 (issue 22): no joints, yet a "period" of ~18.6 m is read
    # from a 38 m run (harmonics two bins of the spatial spectrum apart); the 0.03 mm order-9 polygon,
    # 1090 times its floor, was excluded as its harmonic 58 because the rule read "the neighbouring
    # harmonics" inside the line's own Hann main lobe (tests/detect/rules/test_track_period_lobe.py)
    rec = simulate(Scenario(
        speed_kmh=68.0, duration=2.0, track_irregularity="chinese", noise_rms=0.5, seed=447245229,
        polygons={"1R": (Harmonic(23, 0.0323e-3, phase=5.6907),), "3L": (Harmonic(9, 0.03e-3, phase=2.1017),)},
    ))
    f = analyze(rec, config=CFG)
    o = {c.channel.removeprefix("axlebox_"): {x.order: x for x in c.orders} for c in f.channels}
    assert set(o["3L"]) == {9} and o["3L"][9].amplitude_mm == pytest.approx(0.03, rel=0.10), f.channel("axlebox_3L")
    assert set(o["1R"]) == {23} and o["1R"][23].amplitude_mm == pytest.approx(0.0323, rel=0.10)
    # the round wheels: nothing confirmed; at most a tentative order 1, the track's long-wave irregularity
    # (2.9 m) near the detection threshold (issue 22's simulator round car: still open)
    others = [x for w, v in o.items() if w not in ("1R", "3L") for x in v.values()]
    assert all(x.state == "tentative" and x.order == 1 for x in others), o


@pytest.mark.parametrize("speed_kmh", [80.0, 123.0, 200.0])
def test_a_worn_wheels_adjacent_polygons_are_no_track_period(speed_kmh):
    # one-channel families (issue 22): three adjacent orders of one wheel fill a comb every wheel
    # circumference (2.89 m here), and the period search, with one channel's spectrum for the median,
    # took it for a slab and removed the polygons as its harmonics (none or one of the three was stated)
    sig = ind.generate(speed_kmh=speed_kmh, duration=3.0, polygon_mm={6: 0.04, 7: 0.05, 8: 0.04}, seed=2)
    f = analyze(ind.recording(sig), config=CFG)
    assert "track_period_m" not in f.geometry
    assert [o.order for o in f.channels[0].orders] == [6, 7, 8]


def test_wheel_circumference_within_the_radius_uncertainty():
    from polywheel.detect.geometry.period import wheel_circumference

    circumference = 2.0 * math.pi * 0.46
    for off, radius_uncertainty, expected in [(0.005, 0.006, 0.46), (0.007, 0.006, None), (0.001, 0.0, None),
                                              (0.0002, 0.0, 0.46), (-0.005, 0.006, 0.46)]:
        # a period off by ``off`` of the circumference, read to 1e-4 (3 sigma 3e-4)
        got = wheel_circumference(circumference * (1 + off), 1e-4, (0.42, 0.46), radius_uncertainty)
        assert got == expected, (off, radius_uncertainty)
