"""Track cancellation across the axles of a rail, on analytic signals (no simulator).

The "track" is one random long-wave profile per rail, written as a sum of
sinusoids of the distance ``X`` with random wavenumbers and phases; each axle
box sees it at its own axle position ``X = s(t) + p``. A polygon is a sine of
the wheel's angle on one wheel. The truth is therefore known exactly: the
polygon's line amplitude, and that the other wheels carry none.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.geometry.axles import axle_positions, measure_axle_positions
from polywheel.detect.orders import angle_resample, order_spectrum
from polywheel.detect.track_cancel import cancel_track
from polywheel.io import Recording, WheelPosition

from ._synth import flat_calibration

FS = 5000.0
R = 0.46
TRUE_POSITIONS = axle_positions(2.5, 17.5)
CFG = AnalysisConfig(tf_picture=False, speed_from_fastener=False)


def _track(rng: np.random.Generator, n_waves: int = 600) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # wavelengths 1.2-40 m (orders ~0.07-2.4 of a 0.46 m wheel), amplitudes of a falling spectrum
    k = rng.uniform(2 * math.pi / 40.0, 2 * math.pi / 1.2, n_waves)
    amp = 0.8 * (k / k.min()) ** -0.5
    return k, amp, rng.uniform(0, 2 * math.pi, n_waves)


def _rail_recording(
    *,
    speed_kmh: float = 300.0,
    duration: float = 3.0,
    polygons: dict[str, tuple[int, float, float]] | None = None,  # wheel -> (order, m/s², phase)
    copies: dict[str, tuple[str, float]] | None = None,  # wheel -> (source wheel, ratio): cross-talk
    common_track: bool = True,
    axles: tuple[int, ...] = (1, 2, 3, 4),
    noise_rms: float = 0.3,
    seed: int = 0,
    along_track_m: dict[int, float] = TRUE_POSITIONS,
) -> Recording:
    rng = np.random.default_rng(seed)
    n = int(duration * FS)
    v = speed_kmh / 3.6
    s = v * np.arange(n) / FS
    rails = {side: _track(rng) for side in "LR"}
    channels, positions = {}, {}
    own: dict[str, np.ndarray] = {}
    for side in "LR":
        for a in axles:
            wheel = f"{a}{side}"
            k, amp, ph = rails[side] if common_track else _track(rng)
            x = s + along_track_m[a]
            signal = (amp[None, :] * np.sin(np.outer(x, k) + ph[None, :])).sum(axis=1)
            order, a_line, phase = (polygons or {}).get(wheel, (0, 0.0, 0.0))
            own[wheel] = a_line * np.sin(order * s / R + phase) if order else np.zeros(n)
            channels[f"axlebox_{wheel}"] = signal + noise_rms * rng.standard_normal(n)
            positions[f"axlebox_{wheel}"] = WheelPosition(a, side)
    for wheel, line in own.items():
        channels[f"axlebox_{wheel}"] += line
    for wheel, (src, ratio) in (copies or {}).items():
        channels[f"axlebox_{wheel}"] += ratio * own[src]
    return Recording(channels=channels, fs=FS, speed=v, wheel_radius=R, positions=positions)


def _line(values: np.ndarray, speed_mps: float, order: int) -> tuple[float, float]:
    """Amplitude of the integer-order line and the median level of the bins within half an order."""
    sp = order_spectrum(angle_resample(values, FS, speed_mps, R), max_order=order + 1.0)
    k = order * sp.n_revs
    near = sp.amplitude[k - sp.n_revs // 2 : k + sp.n_revs // 2]
    return float(sp.amplitude[k]), float(np.median(near))


def test_common_track_is_cancelled_and_the_polygon_kept():
    rec = _rail_recording(polygons={"1L": (1, 0.4, 0.7)})
    v = rec.speed_series()
    out = cancel_track(rec, v, CFG)
    assert set(out) == set(rec.channel_names)
    raw_line, raw_floor = _line(rec.channels["axlebox_1L"], float(v[0]), 1)
    line, floor = _line(out["axlebox_1L"].values, float(v[0]), 1)
    assert raw_floor > 10 * raw_line / 4  # without cancellation the track swamps the 0.4 m/s² line
    assert line == pytest.approx(0.4, rel=0.03)
    assert floor < raw_floor / 10  # > 20 dB less track under order 1
    for name in ("axlebox_2L", "axlebox_3L", "axlebox_4L"):
        assert _line(out[name].values, float(v[0]), 1)[0] < 0.05 * 0.4
    assert out["axlebox_1L"].max_order >= 1.5


def test_analyze_reads_order_1_from_the_cancelled_record():
    rec = _rail_recording(polygons={"1L": (1, 0.4, 0.7)}, seed=1)
    cal = flat_calibration(10.0)  # 0.4 m/s² -> 0.04 mm, above the reporting threshold
    with_tc = analyze(rec, config=CFG, calibration=cal)
    orders = {c.channel: [(o.order, o.acceleration_ms2) for o in c.orders] for c in with_tc.channels}
    assert [o for o, _ in orders["axlebox_1L"]] == [1]
    assert orders["axlebox_1L"][0][1] == pytest.approx(0.4, rel=0.05)
    assert all(not v for k, v in orders.items() if k != "axlebox_1L")
    # the spectrum handed to the report is the one the order was read from
    details = analyze(rec, config=CFG, calibration=cal, pictures=True).pictures
    d = details["axlebox_1L"]
    assert d.track_cancelled_order >= 1.5
    at_1 = int(np.argmin(np.abs(d.order_axis - 1.0)))
    assert d.order_spectrum[at_1] == pytest.approx(0.4, rel=0.05)
    raw = analyze(rec, config=CFG.replace(track_cancellation=False), calibration=cal)
    raw_1l = [(o.order, o.acceleration_ms2) for o in raw.channel("axlebox_1L").orders]
    assert not any(o == 1 and abs(a / 0.4 - 1) < 0.05 for o, a in raw_1l)


def test_a_stretch_of_twelve_revolutions_is_cancelled_past_order_1():
    # 2 s at 100 km/h over a 20 m car: the stretch every axle has seen is 35.6 m, 12 revolutions of
    # a 0.46 m wheel, i.e. 12 bins per order. A half-order band holds 6 bins, under the 8 a
    # transfer estimate needs; whole-order bands hold 12. Before, the cancellation ended at order
    # 0.75 and order 1 was read from the raw record (issue 22: simulator car 13, a round car
    # stated "order 1" from the track's 2-4 m irregularity).
    rec = _rail_recording(speed_kmh=100.0, duration=2.0, polygons={"1L": (1, 0.4, 0.7)}, seed=9)
    v = rec.speed_series()
    stretch = 100 / 3.6 * 2.0 - (TRUE_POSITIONS[1] - TRUE_POSITIONS[4])
    assert int(stretch / (2 * math.pi * R)) == 12
    out = cancel_track(rec, v, CFG)
    assert set(out) == set(rec.channel_names)
    assert all(t.max_order >= 1.5 for t in out.values())
    raw_line, raw_floor = _line(rec.channels["axlebox_1L"], float(v[0]), 1)
    line, floor = _line(out["axlebox_1L"].values, float(v[0]), 1)
    assert raw_floor > 10 * raw_line / 4  # the raw record buries the 0.4 m/s² line
    assert line == pytest.approx(0.4, rel=0.05)  # the polygon is kept
    assert floor < raw_floor / 10
    for name in ("axlebox_2L", "axlebox_3L", "axlebox_4L"):  # and put on no other wheel of its rail
        assert _line(out[name].values, float(v[0]), 1)[0] < 0.05 * 0.4


@pytest.mark.parametrize(("n_revs", "width"), [(40, 0.5), (16, 0.5), (15, 1.0), (12, 1.0), (8, 1.0)])
def test_bands_hold_at_least_eight_bins_and_stay_centred_on_integer_orders(n_revs, width):
    from polywheel.detect.track_cancel import band_orders

    got = band_orders(n_revs)
    assert got == width
    assert got * n_revs >= 8  # n_revs bins per order on a stretch of n_revs whole revolutions
    assert (1.0 / got) % 1 == 0  # band b spans ((b + 0.5) w, (b + 1.5) w]: centres (b + 1) w hit every integer


def test_wrong_nominal_axle_positions_are_refined():
    # the vehicle's bogies are 17.5 m apart, the config says 18.2 m
    rec = _rail_recording(polygons={"1L": (1, 0.4, 0.7)}, seed=2)
    v = rec.speed_series()
    out = cancel_track(rec, v, CFG.replace(bogie_distance_m=18.2))
    line, floor = _line(out["axlebox_1L"].values, float(v[0]), 1)
    raw_floor = _line(rec.channels["axlebox_1L"], float(v[0]), 1)[1]
    assert line == pytest.approx(0.4, rel=0.05)
    assert floor < raw_floor / 10
    # without the search the 0.35 m misalignment is not absorbed: the band is judged
    # incoherent (nothing cancelled) or far more track is left
    stiff = cancel_track(rec, v, CFG.replace(bogie_distance_m=18.2, track_delay_search_m=0.0))
    left = _line(stiff["axlebox_3L"].values, float(v[0]), 1)[1] if "axlebox_3L" in stiff else raw_floor
    assert left > 2 * floor


@pytest.mark.parametrize(("wheelbase", "bogies"), [(2.5, 17.5), (2.8, 19.0), (2.0, 14.5)])
def test_axle_positions_are_measured_from_the_track(wheelbase, bogies):
    # the settings keep the defaults (2.5 m, 17.5 m); the car has other ones
    truth = axle_positions(wheelbase, bogies)
    rec = _rail_recording(polygons={"1L": (1, 0.4, 0.7)}, seed=8, along_track_m=truth)
    got = measure_axle_positions(rec, rec.speed_series(), CFG)
    for side in "LR":
        first = got[f"axlebox_1{side}"]
        for a in (2, 3, 4):
            assert got[f"axlebox_{a}{side}"] - first == pytest.approx(truth[a] - truth[1], abs=0.01)


def test_car_running_backwards():
    # axle 4 leads: every axle's along-track position is mirrored
    mirrored = {a: -p for a, p in TRUE_POSITIONS.items()}
    rec = _rail_recording(polygons={"2R": (1, 0.4, 1.1)}, seed=7, along_track_m=mirrored)
    v = rec.speed_series()
    out = cancel_track(rec, v, CFG)
    line, floor = _line(out["axlebox_2R"].values, float(v[0]), 1)
    assert line == pytest.approx(0.4, rel=0.05)
    assert floor < _line(rec.channels["axlebox_2R"], float(v[0]), 1)[1] / 10


def test_same_order_on_two_wheels_of_a_rail():
    rec = _rail_recording(polygons={"1L": (1, 0.4, 0.7), "3L": (1, 0.25, 2.5)}, seed=3)
    v = rec.speed_series()
    out = cancel_track(rec, v, CFG)
    assert _line(out["axlebox_1L"].values, float(v[0]), 1)[0] == pytest.approx(0.4, rel=0.05)
    assert _line(out["axlebox_3L"].values, float(v[0]), 1)[0] == pytest.approx(0.25, rel=0.05)
    for name in ("axlebox_2L", "axlebox_4L"):
        assert _line(out[name].values, float(v[0]), 1)[0] < 0.05 * 0.25


def test_strong_line_with_crosstalk_is_not_taken_for_track():
    # a large order-1 line on 3R, copied at 7 % onto 4R (bogie cross-talk): rank one, but
    # one wheel dominates; what the analysis reads (residual, or the raw record where the
    # band is left alone) keeps both lines and puts none on the other wheels
    rec = _rail_recording(polygons={"3R": (1, 30.0, 0.2)}, copies={"4R": ("3R", 0.07)}, seed=4)
    v = rec.speed_series()
    out = cancel_track(rec, v, CFG)

    def read(name: str) -> float:
        values = out[name].values if name in out and out[name].max_order >= 1.3 else rec.channels[name]
        return _line(values, float(v[0]), 1)[0]

    assert read("axlebox_3R") == pytest.approx(30.0, rel=0.01)
    assert read("axlebox_4R") == pytest.approx(2.1, rel=0.05)
    assert read("axlebox_1R") < 0.1 * 2.1 or "axlebox_1R" not in out


def test_needs_three_axles_on_a_rail_and_a_common_track():
    two = _rail_recording(axles=(1, 2), seed=5)
    assert cancel_track(two, two.speed_series(), CFG) == {}
    independent = _rail_recording(common_track=False, seed=6)
    assert cancel_track(independent, independent.speed_series(), CFG) == {}
    unnamed = Recording(channels={"a": two.channels["axlebox_1L"]}, fs=FS, speed=two.speed)
    assert cancel_track(unnamed, unnamed.speed_series(), CFG) == {}


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"track_coherence": 1.0}, "track_coherence"),
        ({"track_coherence": 0.0}, "track_coherence"),
        ({"bogie_distance_m": 2.0}, "bogie_distance_m"),
        ({"track_delay_search_m": -1.0}, "track_delay_search_m"),
        ({"track_cancel_max_order": 0.0}, "track_cancel_max_order"),
    ],
)
def test_bad_settings_are_named(changes, message):
    with pytest.raises(ValueError, match=message):
        AnalysisConfig(**changes)


def test_low_bins_and_synthesis_are_the_whole_transforms():
    """The track cancellation reads only its bands' bins and synthesises the track from them: the same as
    scipy's whole rfft / irfft (to rounding) on a grid length with a large prime factor (9 x 17 x 457)."""
    import scipy.fft

    from polywheel.detect.track_cancel import _low_bins, _synthesis

    rng = np.random.default_rng(28)
    m = 69_921
    rows = rng.standard_normal((3, m))
    want = scipy.fft.rfft(rows, axis=1)[:, :400]
    np.testing.assert_allclose(_low_bins(rows, 400), want, rtol=0, atol=1e-12 * float(np.abs(want).max()))
    spectra = np.zeros((3, m // 2 + 1), dtype=np.complex128)
    spectra[:, 1:400] = rng.standard_normal((3, 399)) + 1j * rng.standard_normal((3, 399))
    track = scipy.fft.irfft(spectra, n=m, axis=1)
    np.testing.assert_allclose(_synthesis(spectra[:, :400], m), track, rtol=0,
                               atol=1e-12 * float(np.abs(track).max()))
