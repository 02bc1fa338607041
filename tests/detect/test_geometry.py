"""Geometry measured from the record: axle positions of any plausible car, the fastener spacing.

Analytic whole-car records (no simulator): per rail one random long-wave
profile and a fastener line (a sum of harmonics of ``X / l_s``), each axle box
seeing both at its own along-track position ``X = s(t) + p_axle``; the car's
wheelbase, bogie-centre distance, leading axle and fastener spacing are the
truth the measurement is checked against.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.geometry import track_lines, vehicle_geometry
from polywheel.detect.geometry.axles import axle_positions, measure_axle_positions
from polywheel.io import Recording, WheelPosition

from ._synth import flat_calibration

FS = 5000.0
R = 0.46
CFG = AnalysisConfig(tf_picture=False)


def car_recording(
    *,
    wheelbase: float = 2.5,
    bogies: float = 17.5,
    leading: int = 1,
    spacing: float = 0.65,
    speed_kmh: float = 300.0,
    duration: float = 3.0,
    polygons: dict[str, tuple[int, float]] | None = None,  # wheel -> (order, m/s²)
    wheels: tuple[str, ...] = tuple(f"{a}{s}" for a in (1, 2, 3, 4) for s in "LR"),
    seed: int = 0,
    metadata: dict | None = None,
) -> Recording:
    rng = np.random.default_rng(seed)
    n = int(duration * FS)
    v = speed_kmh / 3.6
    s = v * np.arange(n) / FS
    truth = axle_positions(wheelbase, bogies)
    if leading == 4:  # the car running the other way round
        truth = {a: -p for a, p in truth.items()}
    rails = {}
    for side in "LR":
        k = rng.uniform(2 * math.pi / 40.0, 2 * math.pi / 1.2, 600)
        rails[side] = (k, 0.8 * (k / k.min()) ** -0.5, rng.uniform(0, 2 * math.pi, 600))
    channels, positions = {}, {}
    for wheel in wheels:
        a, side = int(wheel[0]), wheel[1]
        k, amp, ph = rails[side]
        x = s + truth[a]
        track = (amp[None, :] * np.sin(np.outer(x, k) + ph[None, :])).sum(axis=1)
        support = sum(1.5 / h * np.cos(2 * math.pi * h * x / spacing) for h in (1, 2, 3))
        order, a_line = (polygons or {}).get(wheel, (0, 0.0))
        own = a_line * np.sin(order * s / R + 0.3 * a) if order else 0.0
        channels[f"axlebox_{wheel}"] = track + support + own + 0.3 * rng.standard_normal(n)
        positions[f"axlebox_{wheel}"] = WheelPosition(a, side)
    return Recording(channels=channels, fs=FS, speed=v, wheel_radius=R, positions=positions, metadata=metadata or {})


def _axles(rec: Recording) -> dict[str, tuple[int, str]]:
    return {n: (p.axle, p.side) for n, p in rec.positions.items() if p is not None}


@pytest.mark.parametrize(
    ("bogies", "wheelbase", "leading"),
    [(9.0, 2.0, 1), (12.0, 2.8, 4), (19.0, 2.0, 4), (6.0, 1.8, 1), (24.0, 3.2, 1), (10.0, 2.5, 4)],
)
def test_axle_positions_of_any_plausible_car(bogies, wheelbase, leading):
    rec = car_recording(wheelbase=wheelbase, bogies=bogies, leading=leading, seed=int(bogies))
    cfg, _ = CFG.with_geometry()
    got = measure_axle_positions(rec, rec.speed_series(), cfg, search_vehicles=True)
    assert len(got) == 8
    g = vehicle_geometry(got, _axles(rec))
    # tolerance: 2 cm (the delays come out within ~1 cm on these 250 m records)
    assert g["wheelbase_m"]["value"] == pytest.approx(wheelbase, abs=0.02)
    assert g["bogie_distance_m"]["value"] == pytest.approx(bogies, abs=0.02)
    assert g["leading_axle"]["value"] == leading


def test_without_the_vehicle_search_a_short_car_is_not_found():
    # the nominal 17.5 m +- 4 m window does not reach 9 m: this is what the search adds
    rec = car_recording(wheelbase=2.0, bogies=9.0, seed=3)
    cfg, _ = CFG.with_geometry()
    assert measure_axle_positions(rec, rec.speed_series(), cfg, search_vehicles=False) == {}


def test_three_axle_boxes_of_a_rail_are_enough():
    wheels = ("1L", "2L", "4L", "1R", "3R", "4R")
    rec = car_recording(wheelbase=2.2, bogies=11.0, leading=4, wheels=wheels, seed=4)
    cfg, _ = CFG.with_geometry()
    g = vehicle_geometry(measure_axle_positions(rec, rec.speed_series(), cfg, search_vehicles=True), _axles(rec))
    assert g["wheelbase_m"]["value"] == pytest.approx(2.2, abs=0.02)
    assert g["bogie_distance_m"]["value"] == pytest.approx(11.0, abs=0.02)
    assert g["leading_axle"]["value"] == 4


@pytest.mark.parametrize("spacing", [0.55, 0.60, 0.70])
def test_fastener_spacing_measured_and_no_radius_hint(spacing):
    rec = car_recording(wheelbase=2.0, bogies=12.0, spacing=spacing, polygons={"2L": (20, 1.0)}, seed=11)
    f = analyze(rec, config=CFG, calibration=flat_calibration(10.0))
    g = f.geometry
    assert g["fastener_spacing_m"]["source"] == "measured"
    # the line's bin is 1 / 250 m: the spacing is read to a few 0.1 %
    assert g["fastener_spacing_m"]["value"] == pytest.approx(spacing, rel=0.003)
    assert g["wheelbase_m"] == pytest.approx({"value": 2.0, "source": "measured", "uncertainty": 0.02}, abs=0.02)
    assert g["bogie_distance_m"]["value"] == pytest.approx(12.0, abs=0.02)
    o_fast = 2 * math.pi * R / spacing
    for c in f.channels:
        assert not any("wheel-radius" in w or "worn wheel" in w for w in c.warnings), c.warnings
        near = [e for e in c.excluded if abs((e.order_estimate or 0) - o_fast) < 0.05]
        assert near and near[0].rule == "fastener"
    assert [o.order for o in f.channel("axlebox_2L").orders] == [20]


def test_single_channel_fastener_line_is_measured():
    rec = car_recording(spacing=0.57, wheels=("1L",), seed=12)
    lines = track_lines([rec.channels["axlebox_1L"]], FS, rec.speed_series())
    assert lines and lines[0].spacing_m == pytest.approx(0.57, rel=0.003)
    f = analyze(rec, config=CFG, calibration=flat_calibration(10.0))
    assert f.geometry["fastener_spacing_m"]["source"] == "measured"
    assert not any("wheel-radius" in w for w in f.channels[0].warnings)


def test_default_spacing_kept_within_the_speed_window():
    # 0.65 m support and a speed 2 % low: a spacing and a speed error cannot be told apart within
    # the speed stage's 5 % window, so the default spacing stands; with no spacing given the speed is
    # not corrected from the line either (it moved every polygon in modal cars whose spacing was the
    # cause), and a warning names both readings: a speed 2 % off, or a spacing of 0.65 x 0.98 m
    rec = car_recording(spacing=0.65, speed_kmh=300.0, seed=13)
    slow = Recording(
        channels=rec.channels, fs=FS, speed=rec.speed * 0.98, wheel_radius=R, positions=rec.positions
    )
    f = analyze(slow, config=CFG, calibration=flat_calibration(10.0))
    fast = f.geometry["fastener_spacing_m"]
    assert fast["source"] == "default" and fast["value"] == 0.65
    assert fast["measured"] == pytest.approx(0.65 * 0.98, rel=0.003)
    assert f.channels[0].speed_kmh == pytest.approx(294.0, rel=0.002)
    said = [w for w in f.channels[0].warnings if w.startswith("speed not corrected")]
    assert said and f"{0.65 * 0.98:.3f} m" in said[0], f.channels[0].warnings


def test_given_geometry_is_used_and_a_disagreement_warned():
    rec = car_recording(wheelbase=2.0, bogies=12.0, seed=14, metadata={"wheelbase_m": 2.5, "bogie_distance_m": 12.0})
    f = analyze(rec, config=CFG, calibration=flat_calibration(10.0))
    wb = f.geometry["wheelbase_m"]
    assert wb["source"] == "metadata" and wb["value"] == 2.5
    assert wb["measured"] == pytest.approx(2.0, abs=0.02)
    assert any("wheelbase 2.5 m (metadata) disagrees" in w for w in f.warnings)
    assert f.geometry["bogie_distance_m"]["source"] == "metadata"
    assert not any("bogie distance" in w for w in f.warnings)


def test_geometry_round_trips_through_json():
    from polywheel.detect import Findings

    rec = car_recording(wheelbase=2.0, bogies=9.0, seed=15, duration=2.0)
    f = analyze(rec, config=CFG, calibration=flat_calibration(10.0))
    assert Findings.from_dict(f.to_dict()).geometry == f.geometry
    from polywheel.cli._analyze import geometry_line

    line = geometry_line(f)
    assert line is not None and line.startswith("geometry: wheelbase 2.00 m (measured), bogie centres 9.0 m (measured)")


def test_distance_run_kept_for_the_same_speed_only():
    """Within an analysis the distance run is kept for the next reader of the same speed and rate
    (read-only): the trapezoid of the speed, and another speed or rate its own."""
    from polywheel.detect.analysis_cache import analysis_cache
    from polywheel.detect.geometry.axles import distance_run

    fs = 1000.0
    v = 50.0 + np.sin(np.arange(5000) / 300.0)
    with analysis_cache():
        d = distance_run(v, fs)
        want = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / fs)))
        assert d is not None and d.tobytes() == want.tobytes() and not d.flags.writeable
        assert distance_run(v.copy(), fs) is d
        faster = distance_run(v * 1.01, fs)
        assert faster is not None and faster[-1] == pytest.approx(1.01 * d[-1])
        assert distance_run(v, 2 * fs)[-1] == pytest.approx(d[-1] / 2)
        assert distance_run(np.full(5000, -1.0), fs) is None


def test_band_lags_are_the_whole_inverse_transforms():
    """The wide axle search reads its lags from the kept bins alone (one chirp-z transform): the circular
    cross-correlation the whole ``irfft`` gives, to rounding, and its peak at the delay put in."""
    from polywheel.detect.geometry.axles import _band_correlation, _delay_band, _one_piece

    rng = np.random.default_rng(6)
    m, step = 20_000, 0.0035
    keep = _delay_band(m, step, 0.46, [0.46] * 4, 0.6)
    assert _one_piece(2 * m, keep) and keep.any()
    track = np.convolve(rng.standard_normal(m + 400), np.hanning(200), mode="same")
    a, b = track[:m], track[137 : m + 137] + 0.2 * rng.standard_normal(m)
    whole, norm = _band_correlation(a, b, keep, 2000)
    band, norm_b = _band_correlation(a, b, keep, 2000, band_lags=True)
    assert norm_b == norm
    np.testing.assert_allclose(band, whole, rtol=0, atol=1e-12 * np.abs(whole).max())
    assert abs(int(np.argmax(band)) - 2000 - 137) <= 1  # b(X) = a(X + 137 steps): the lag, to a step
