"""Order maths, angle-domain resampling and the order spectrum against analytic truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.detect.orders import (
    angle_resample,
    characteristic_frequency,
    fastener_order,
    harmonic_amplitude,
    harmonic_frequencies,
    order_spectrum,
    order_tolerance,
    segment_amplitudes,
)


class TestCharacteristicFrequency:
    def test_seed_number(self):
        # seed Sec. 4.2: 24th order, 300 km/h, R = 0.46 m -> 691.9 Hz
        assert characteristic_frequency(24, 300 / 3.6, 0.46) == pytest.approx(691.9, abs=0.1)

    def test_physics_md_numbers(self):
        assert characteristic_frequency(20, 350 / 3.6, 0.46) == pytest.approx(673, abs=0.5)
        assert characteristic_frequency(25, 350 / 3.6, 0.46) == pytest.approx(841, abs=0.5)
        assert characteristic_frequency(20, 200 / 3.6, 0.46) == pytest.approx(384, abs=0.5)

    def test_fig11_lines(self):
        # orders 1, 23, 24 at ~321 km/h -> ~31, 710, 740 Hz
        f = harmonic_frequencies(321 / 3.6, 0.46, 25)
        assert f[0] == pytest.approx(31, abs=0.5)
        assert f[22] == pytest.approx(710, abs=2)
        assert f[23] == pytest.approx(740, abs=2)

    def test_raises(self):
        with pytest.raises(ValueError, match="radius_m"):
            characteristic_frequency(1, 80.0, 0.0)
        with pytest.raises(ValueError, match="speed_mps"):
            characteristic_frequency(1, -1.0, 0.46)


def test_fastener_order():
    assert fastener_order(0.46, 0.65) == pytest.approx(4.447, abs=1e-3)
    assert fastener_order(0.43, 0.60) == pytest.approx(2 * math.pi * 0.43 / 0.60)


class TestOrderTolerance:
    def test_grows_with_order_and_uncertainty(self):
        t1 = order_tolerance(1, order_resolution=0.01, speed_uncertainty=0.005)
        t25 = order_tolerance(25, order_resolution=0.01, speed_uncertainty=0.005)
        assert t25 > t1
        assert t25 == pytest.approx(math.hypot(0.015, 25 * 0.005))

    def test_capped_below_half_order(self):
        assert order_tolerance(25, order_resolution=0.01, speed_uncertainty=0.1) == 0.3

    def test_keeps_fastener_apart_from_integer(self):
        # order 4 vs fastener 4.45 at a 2 s record (57 revs) and 0.2 % speed error
        assert order_tolerance(4, order_resolution=1 / 57, speed_uncertainty=0.002) < 0.2


class TestAngleResample:
    def test_variable_speed_makes_order_fixed(self):
        fs, n = 10_000.0, 40_000
        v = np.linspace(270, 330, n) / 3.6  # ±10 % ramp
        R = 0.46
        theta = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / fs))) / R
        x = 7.0 * np.sin(17 * theta + 0.4)
        sig = angle_resample(x, fs, v, R)
        spec = order_spectrum(sig, max_order=30)
        k = int(np.argmax(spec.amplitude))
        assert spec.orders[k] == pytest.approx(17.0, abs=spec.resolution / 2)
        assert spec.amplitude[k] == pytest.approx(7.0, rel=0.01)
        # and in the time domain the line is smeared over ~ 17 * ±10 % of the rotation rate
        amp_t = 2 * np.abs(np.fft.rfft(x * np.hanning(n))) / np.hanning(n).sum()
        assert amp_t.max() < 0.3 * 7.0

    def test_whole_revolutions(self):
        sig = angle_resample(np.random.default_rng(0).normal(size=5000), 10_000.0, 83.3, 0.46)
        assert sig.n_revs == int(5000 / 10_000 * 83.3 / (2 * math.pi * 0.46))
        assert sig.values.size == sig.n_revs * sig.samples_per_rev

    def test_raises(self):
        with pytest.raises(ValueError, match="revolutions"):
            angle_resample(np.zeros(100), 10_000.0, 80.0, 0.46)
        with pytest.raises(ValueError, match="speed"):
            angle_resample(np.zeros(10_000), 10_000.0, 0.0, 0.46)
        with pytest.raises(ValueError, match="radius"):
            angle_resample(np.zeros(10_000), 10_000.0, 80.0, -1.0)


def test_order_spectrum_amplitude_is_peak_of_harmonic():
    fs, n = 10_000.0, 20_000
    t = np.arange(n) / fs
    v, R = 300 / 3.6, 0.46
    frev = v / (2 * math.pi * R)
    x = 3.0 * np.sin(2 * math.pi * 24 * frev * t) + 1.5 * np.cos(2 * math.pi * 5 * frev * t)
    spec = order_spectrum(angle_resample(x, fs, v, R), max_order=30)
    at = lambda o: spec.amplitude[int(round(o / spec.resolution))]  # noqa: E731
    assert at(24) == pytest.approx(3.0, rel=2e-3)
    assert at(5) == pytest.approx(1.5, rel=2e-3)


def test_harmonic_amplitude_least_squares():
    revs = np.arange(4000) / 100
    x = 2.5 * np.sin(2 * math.pi * 3 * revs + 1.0) + 0.7
    assert harmonic_amplitude(x, revs, 3) == pytest.approx(2.5, rel=1e-9)


def test_segment_amplitudes_follow_a_stretch():
    fs, n = 10_000.0, 40_000
    t = np.arange(n) / fs
    v, R = 300 / 3.6, 0.46
    frev = v / (2 * math.pi * R)
    env = (t > 1.0) & (t < 2.0)
    x = 4.0 * env * np.sin(2 * math.pi * 20 * frev * t)
    sig = angle_resample(x, fs, v, R)
    amp, floor, times, speed = segment_amplitudes(sig, 20.0, segment_revs=8)
    inside = (times > 1.2) & (times < 1.8)
    outside = (times < 0.8) | (times > 2.2)
    assert np.all(amp[inside] == pytest.approx(4.0, rel=0.02))
    assert np.all(amp[outside] < 0.1)
    assert np.allclose(speed, v)


# -- issue 28: the work taken once per record ------------------------------------------------
def test_cubic_spline_is_scipys_not_a_knot_spline():
    """The resampling's spline (built without CubicSpline's overhead) against scipy's CubicSpline itself."""
    from scipy.interpolate import CubicSpline

    from polywheel.detect.transforms import cubic_spline

    rng = np.random.default_rng(28)
    for n in (4, 9, 5_000):
        for x in (np.arange(n) / 20_000.0, np.cumsum(rng.uniform(0.1, 1.0, n))):
            y = rng.standard_normal(n)
            at = np.sort(rng.uniform(x[0] - 0.1 * (x[-1] - x[0]), x[-1] * 1.1, 3 * n))  # and extrapolated
            want = CubicSpline(x, y)(at)
            np.testing.assert_allclose(cubic_spline(x, y)(at), want, rtol=0, atol=1e-12 * float(np.abs(want).max()))
    with pytest.raises(ValueError, match="finite"):
        cubic_spline(np.arange(5.0), np.array([0.0, 1.0, np.nan, 0.0, 1.0]))
    with pytest.raises(ValueError, match="increasing"):
        cubic_spline(np.array([0.0, 1.0, 1.0, 2.0, 3.0]), np.arange(5.0))


def test_order_spectrum_is_taken_once_per_signal(monkeypatch):
    """A second order spectrum of one angle signal (another max_order: the roughness reading) reads the
    bins of the first transform: the same values as a fresh transform, and no second FFT."""
    import polywheel.detect.orders as orders

    rng = np.random.default_rng(5)
    n_revs, spr = 40, 64
    revs = np.arange(n_revs * spr) / spr
    values = 2.0 * np.sin(2 * np.pi * 7 * revs) + 0.1 * rng.standard_normal(revs.size)
    sig = orders.AngleSignal(values=values, revs=revs, times=revs / 50.0, speed=np.full(revs.size, 80.0),
                             samples_per_rev=spr, n_revs=n_revs)
    low = orders.order_spectrum(sig, max_order=10.0)
    calls = []
    real = np.fft.rfft
    monkeypatch.setattr(np.fft, "rfft", lambda *a, **k: calls.append(1) or real(*a, **k))
    wide = orders.order_spectrum(sig, max_order=30.0)
    assert not calls
    w = np.hanning(values.size + 1)[:-1]
    fresh = 2.0 * real((values - values.mean()) * w) / w.sum()
    np.testing.assert_array_equal(wide.complex_amplitude, fresh[: wide.orders.size])
    np.testing.assert_array_equal(low.amplitude, np.abs(fresh[: low.orders.size]))
    assert wide.orders[-1] == 30.0 and low.orders[-1] == 10.0
    assert wide.amplitude[7 * n_revs] == pytest.approx(2.0, rel=0.05)


def test_resampling_grids_kept_for_the_next_channel_are_its_own():
    """Within an analysis the channels of a car at one speed share their angle grids (kept from the last
    call): the same bits as grids built afresh (outside one), and a signal's arrays are its own (writing
    into one leaves the next channel's alone)."""
    from polywheel.detect.analysis_cache import analysis_cache

    rng = np.random.default_rng(3)
    fs, n = 5_000.0, 20_000
    v = 60.0 + np.cumsum(rng.normal(0.0, 1e-3, n))
    records = [rng.standard_normal(n) for _ in range(3)]
    fresh = [angle_resample(x, fs, v, 0.46) for x in records]
    with analysis_cache() as cache:
        kept = [angle_resample(x, fs, v, 0.46) for x in records]
        assert cache.hits["orders.angle_times"] == 2
        for a, b in zip(kept, fresh, strict=True):
            for name in ("values", "revs", "times", "speed"):
                assert getattr(a, name).tobytes() == getattr(b, name).tobytes()
        kept[0].times[:] = 0.0
        kept[0].speed[:] = 0.0
        again = angle_resample(records[1], fs, v, 0.46)
        assert again.times.tobytes() == fresh[1].times.tobytes()
        assert again.speed.tobytes() == fresh[1].speed.tobytes()
        other = angle_resample(records[1], fs, v * 1.01, 0.46)  # another speed: its own grid
        assert other.times.tobytes() != fresh[1].times.tobytes()


def test_fine_search_reads_each_signal_as_its_own():
    """The fine search keeps the last signal's windowed matrix: each of two signals read in turn gives the
    Hann DFT of its own samples (the definition, summed per sample), whichever was read before."""
    from polywheel.detect.orders import AngleSignal, dft_complex, dft_complex_grid

    rng = np.random.default_rng(11)
    n_revs, spr = 30, 50
    revs = np.arange(n_revs * spr) / spr
    sigs = []
    for amp, order in ((1.0, 4.0), (3.0, 9.0)):
        values = amp * np.cos(2 * np.pi * order * revs + 0.3) + 0.05 * rng.standard_normal(revs.size)
        sigs.append(AngleSignal(values=values, revs=None, times=revs / 40.0, speed=np.full(revs.size, 60.0),
                                samples_per_rev=spr, n_revs=n_revs))
    grid = np.array([3.97, 4.0, 8.99, 9.0, 9.02])
    for sig in (sigs[0], sigs[1], sigs[0], sigs[1], sigs[1]):
        w = np.hanning(revs.size + 1)[:-1]
        x = (sig.values - sig.values.mean()) * w
        want = np.array([2.0 * np.sum(x * np.exp(-2j * np.pi * o * revs)) / w.sum() for o in grid])
        np.testing.assert_allclose(dft_complex_grid(sig, grid), want, rtol=1e-10, atol=1e-12)
        assert dft_complex(sig, 9.0) == pytest.approx(want[3], rel=1e-10)
    assert abs(dft_complex(sigs[0], 4.0)) == pytest.approx(1.0, rel=0.02)
    assert abs(dft_complex(sigs[1], 9.0)) == pytest.approx(3.0, rel=0.02)


def test_order_spectrum_keeps_every_bin_at_or_below_max_order():
    """The kept bins are exactly those whose order ``k / n_revs`` is at most ``max_order``: on a bin, between
    bins, below the first and past the last, and all of them without a limit."""
    from polywheel.detect.orders import AngleSignal

    n_revs, spr = 7, 30
    revs = np.arange(n_revs * spr) / spr
    values = np.sin(2 * np.pi * 3 * revs) + 0.01 * np.cos(2 * np.pi * 11.5 * revs)
    sig = AngleSignal(values=values, revs=revs, times=revs / 20.0, speed=np.full(revs.size, 60.0),
                      samples_per_rev=spr, n_revs=n_revs)
    every = np.arange(revs.size // 2 + 1) / n_revs
    full = order_spectrum(sig)
    np.testing.assert_array_equal(full.orders, every)
    for max_order in (3.0, 3 + 1 / 7, 3 + 1 / 7 - 1e-12, 3.05, 0.0, -1.0, 1e6, math.inf, math.nan, 4):
        got = order_spectrum(sig, max_order=max_order)
        want = every <= max_order
        np.testing.assert_array_equal(got.orders, every[want])
        np.testing.assert_array_equal(got.complex_amplitude, full.complex_amplitude[want])
        np.testing.assert_array_equal(got.amplitude, np.abs(full.complex_amplitude[want]))


def test_fine_search_off_the_revolution_grid_reads_each_sample_at_its_angle():
    """A signal whose angles are not ``arange(n) / samples_per_rev`` is read at its own angles (the Hann DFT
    summed per sample), and angle_resample's signals are on their grid (the same value either way)."""
    from polywheel.detect.orders import AngleSignal, dft_complex

    rng = np.random.default_rng(4)
    n_revs, spr = 20, 40
    revs = np.arange(n_revs * spr) / spr
    revs = revs + 0.2 * np.sin(2 * np.pi * revs / n_revs) / spr  # not the grid
    values = np.cos(2 * np.pi * 6 * revs) + 0.05 * rng.standard_normal(revs.size)
    sig = AngleSignal(values=values, revs=revs, times=revs / 30.0, speed=np.full(revs.size, 60.0),
                      samples_per_rev=spr, n_revs=n_revs)
    w = np.hanning(revs.size + 1)[:-1]
    want = 2.0 * np.sum((values - values.mean()) * w * np.exp(-2j * np.pi * 6.0 * revs)) / w.sum()
    assert dft_complex(sig, 6.0) == pytest.approx(want, rel=1e-12)
    fs, v = 4000.0, np.full(8000, 55.0)
    x = np.cos(2 * np.pi * 7 * np.cumsum(v / (2 * np.pi * 0.46)) / fs)
    resampled = angle_resample(x, fs, v, 0.46)
    np.testing.assert_array_equal(resampled.revs, np.arange(resampled.values.size) / resampled.samples_per_rev)
    grid_revs = resampled.revs
    w = np.hanning(grid_revs.size + 1)[:-1]
    y = resampled.values - resampled.values.mean()
    want = 2.0 * np.sum(y * w * np.exp(-2j * np.pi * 7.0 * grid_revs)) / w.sum()
    assert dft_complex(resampled, 7.0) == pytest.approx(want, rel=1e-10)
