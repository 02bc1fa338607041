"""The analysis' bounded-memory paths give the values of the one-piece computations (issue 15, item 12)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import polywheel.detect.speed as speed
from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.orders import angle_resample
from polywheel.detect.transforms import partial_dft
from polywheel.io import Recording

FS = 10_000.0


def _reference_band_peak(xs: np.ndarray, fs: float, f_lo: float, f_hi: float) -> tuple[float, float]:
    """The definition: one Hann-windowed rfft zero-padded to the power of two >= 4 N."""
    nfft = 1 << int(math.ceil(math.log2(4 * xs.size)))
    w = np.hanning(xs.size)
    a = 2.0 * np.abs(np.fft.rfft((xs - xs.mean()) * w, nfft)) / w.sum()
    f = np.fft.rfftfreq(nfft, 1.0 / fs)
    sel = (f >= f_lo) & (f <= f_hi)
    return float(a[sel].max()), float(np.median(a[sel]))


@pytest.mark.parametrize("n", [3_001, 40_000, 65_536])
def test_band_peak_in_pieces_matches_one_fft(monkeypatch, n):
    rng = np.random.default_rng(n)
    t = np.arange(n) / FS
    x = 2.0 * np.sin(2 * np.pi * (300.0 + 40.0 * t) * t) + rng.standard_normal(n)  # a moving line in noise
    want = _reference_band_peak(x, FS, 20.0, 0.4 * FS)
    monkeypatch.setattr(speed, "_DIRECT_FFT_MAX", 1 << 12)  # force many pieces
    got = speed.band_peak(x, FS, 20.0, 0.4 * FS)
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert speed.band_peak(x, FS, 20.0, 0.4 * FS, median=False)[0] == got[0]
    # a band without a bin
    assert speed.band_peak(x, FS, 301.0, 301.0 + 1e-6) == (0.0, math.inf)


@pytest.mark.parametrize("n", [3_001, 40_000, 65_536])
def test_band_peak_in_place_matches_one_fft(monkeypatch, n):
    """The windowed record built in the input (a short last row, or none at 65536) gives the same bins."""
    rng = np.random.default_rng(n + 1)
    t = np.arange(n) / FS
    x = 2.0 * np.sin(2 * np.pi * (300.0 + 40.0 * t) * t) + rng.standard_normal(n)
    want = _reference_band_peak(x, FS, 20.0, 0.4 * FS)
    monkeypatch.setattr(speed, "_DIRECT_FFT_MAX", 1 << 12)
    kept = x.copy()
    assert speed.band_peak(x, FS, 20.0, 0.4 * FS) == speed.band_peak(x, FS, 20.0, 0.4 * FS)
    np.testing.assert_array_equal(x, kept)  # without overwrite the input is left alone
    got = speed.band_peak(x, FS, 20.0, 0.4 * FS, overwrite=True)
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert not np.array_equal(x, kept)  # the work space was the input
    # a view that cannot be reshaped in place is copied, not destroyed
    y = kept.copy()[::2]
    y_kept = y.copy()
    np.testing.assert_allclose(speed.band_peak(y, FS, 20.0, 0.4 * FS, overwrite=True),
                               _reference_band_peak(y_kept, FS, 20.0, 0.4 * FS), rtol=1e-12)
    np.testing.assert_array_equal(y, y_kept)


def test_smeared_lines_in_place_gives_the_same_loss(monkeypatch):
    """The smear check's loss with the record as work space equals the one on a copy (to rounding)."""
    n = 60_000
    t = np.arange(n) / FS
    x = 2.0 * np.sin(2 * np.pi * (300.0 + 40.0 * t) * t) + 0.1 * np.random.default_rng(2).standard_normal(n)
    monkeypatch.setattr(speed, "_DIRECT_FFT_MAX", 1 << 12)
    want = speed.smeared_lines(x, FS)
    assert want is not None and want > 50.0  # a 40 Hz/s chirp is smeared over the whole record
    assert speed.smeared_lines(x.copy(), FS, overwrite=True) == pytest.approx(want, rel=1e-10)


def test_band_peak_band_edges_follow_rfftfreq(monkeypatch):
    x = np.random.default_rng(0).standard_normal(5_000)
    nfft = 1 << 15
    f = np.fft.rfftfreq(nfft, 1.0 / FS)
    # edges exactly on bins, between bins and beyond Nyquist
    for lo, hi in [(f[100], f[200]), (f[100] + 1e-9, f[200] - 1e-9), (f[3], 2 * FS)]:
        want = _reference_band_peak(x, FS, lo, hi)
        monkeypatch.setattr(speed, "_DIRECT_FFT_MAX", 1 << 10)
        got = speed.band_peak(x, FS, lo, hi)
        monkeypatch.setattr(speed, "_DIRECT_FFT_MAX", 1 << 20)
        np.testing.assert_allclose(got, want, rtol=1e-12)


def _ring(n: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    t = np.arange(n) / FS
    f_rev = (250 / 3.6) / (2 * np.pi * 0.46)
    names = ["axlebox_1L", "axlebox_1R", "axlebox_2L", "axlebox_2R"]
    return {m: 1.5 * np.sin(2 * np.pi * 12 * f_rev * t + i) + 0.3 * rng.standard_normal(n) for i, m in enumerate(names)}


def test_evidence_rebuilds_the_analysed_records(monkeypatch):
    """The cross-channel rules read records rebuilt on demand: the same values as the analysed ones."""
    from polywheel.detect import analysis

    monkeypatch.setattr(analysis, "_KEEP_SIGNAL_MAX", 1 << 10)  # these channels count as long ones
    rec = Recording(channels=_ring(40_000), fs=FS, speed=250 / 3.6)
    kept: dict[str, object] = {}
    real = analysis._evidence

    def spy(table, samples, *args, **kwargs):
        ev = real(table, samples, *args, **kwargs)
        kept[len(kept)] = (table.signal, ev)
        return ev

    monkeypatch.setattr(analysis, "_evidence", spy)
    findings = analyze(rec)
    assert len(findings.channels) == 4 and len(kept) == 4
    for (signal, ev), name in zip(kept.values(), rec.channel_names, strict=True):
        assert callable(ev.samples) and callable(ev.signal)  # nothing whole-record kept
        x = np.asarray(rec.channels[name], dtype=np.float64)
        np.testing.assert_array_equal(ev.time_samples(), x - x.mean())
        assert ev.sample_count == x.size
        rebuilt = ev.angle_signal()
        np.testing.assert_array_equal(rebuilt.values, signal.values)
        np.testing.assert_array_equal(rebuilt.revs, signal.revs)
        assert rebuilt.samples_per_rev == signal.samples_per_rev


def test_evidence_of_a_short_record_keeps_its_angle_signal(monkeypatch):
    """Up to ``_KEEP_SIGNAL_MAX`` samples the record rules read the channel's own angle signal (no second
    resampling); the time record is still rebuilt on demand."""
    from polywheel.detect import analysis

    rec = Recording(channels=_ring(40_000), fs=FS, speed=250 / 3.6)
    assert 40_000 <= analysis._KEEP_SIGNAL_MAX
    kept: list[tuple[object, object]] = []
    real = analysis._evidence

    def spy(table, samples, *args, **kwargs):
        ev = real(table, samples, *args, **kwargs)
        kept.append((table.signal, ev))
        return ev

    monkeypatch.setattr(analysis, "_evidence", spy)
    analyze(rec)
    assert len(kept) == 4
    for signal, ev in kept:
        assert ev.signal is signal and ev.angle_signal() is signal
        assert callable(ev.samples)


def test_constant_speed_as_one_number_resamples_alike():
    x = _ring(20_000)["axlebox_1L"]
    v = 250 / 3.6
    a = angle_resample(x, FS, np.full(x.size, v), 0.46)
    b = angle_resample(x, FS, v, 0.46)
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.times, b.times)


@pytest.mark.parametrize("m", [5_003, 40_000])  # 2 m with a large prime factor, and a smooth one
def test_delay_correlation_in_band_matches_irfft(monkeypatch, m):
    from polywheel.detect.geometry import axles

    rng = np.random.default_rng(m)
    a = rng.standard_normal(m)
    b = np.roll(a, 37) + 0.5 * rng.standard_normal(m)
    f = np.fft.rfftfreq(2 * m)
    keep = (f > 0.01) & (f < 0.05) & (np.abs(f - 0.03) > 0.001)
    fa, fb = np.fft.rfft(a, 2 * m) * keep, np.fft.rfft(b, 2 * m) * keep
    corr = np.fft.irfft(fa * fb.conj(), 2 * m)
    want = np.concatenate((corr[-60:], corr[:61]))
    want_norm = math.sqrt(float(np.sum(np.abs(fa) ** 2) * np.sum(np.abs(fb) ** 2))) / (2 * m)
    monkeypatch.setattr(axles, "_DIRECT_CORRELATION_MAX", 1)
    got, norm = axles._band_correlation(a, b, keep, 60)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * float(np.abs(want).max()))
    assert norm == pytest.approx(want_norm, rel=1e-12)
    assert int(np.argmax(got)) == 60 - 37  # b lags a by 37 samples
    np.testing.assert_allclose(partial_dft(a, 2 * m, 100, 200), np.fft.fft(a, 2 * m)[100:300],
                               rtol=0, atol=1e-12 * float(np.abs(fa).max()))


def _long_angle_signal(n: int, seed: int):
    from polywheel.detect.orders import AngleSignal

    rng = np.random.default_rng(seed)
    spr = 64
    revs = np.arange(n) / spr
    values = 1.5 * np.sin(2 * np.pi * 7.0 * revs + 0.3) + rng.standard_normal(n) + 0.2
    return AngleSignal(values=values, revs=revs, times=revs / 50.0, speed=np.full(n, 80.0),
                       samples_per_rev=spr, n_revs=n // spr)


def test_dft_complex_in_chunks_matches_one_piece(monkeypatch):
    import polywheel.detect.orders as orders

    sig = _long_angle_signal(300_001, 1)
    for order in (7.0, 7.013, 0.51):
        want = orders.dft_complex(sig, order)  # below the threshold: the one-piece sums
        monkeypatch.setattr(orders, "_DFT_DIRECT_MAX", 1 << 12)
        monkeypatch.setattr(orders, "_DFT_CHUNK", 1 << 13)
        got = orders.dft_complex(sig, order)
        monkeypatch.undo()
        assert abs(got - want) <= 1e-12 * abs(want)
    assert abs(abs(orders.dft_complex(sig, 7.0)) - 1.5) < 0.05  # the line's peak amplitude


def test_segment_amplitudes_in_blocks_match_one_piece(monkeypatch):
    import polywheel.detect.orders as orders

    sig = _long_angle_signal(300_000, 2)
    want = orders.segment_amplitudes(sig, 7.0, segment_revs=40)
    for limit in (1 << 16, 1 << 12):  # blocks of rows with and without precomputed kernels
        monkeypatch.setattr(orders, "_SEGMENT_DIRECT_MAX", limit)
        got = orders.segment_amplitudes(sig, 7.0, segment_revs=40)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-13, atol=0)
    assert want[0].size == 300_000 // (40 * 64)
    np.testing.assert_allclose(want[0], 1.5, rtol=0.2)


def test_angle_resample_constant_speed_long_path_is_the_one_piece(monkeypatch):
    import polywheel.detect.orders as orders

    rng = np.random.default_rng(3)
    x = rng.standard_normal(200_000)
    want = angle_resample(x, FS, 31.0, 0.46)  # below the threshold: speed broadcast to an array
    monkeypatch.setattr(orders, "_RESAMPLE_DIRECT_MAX", 1 << 12)
    got = angle_resample(x, FS, 31.0, 0.46)
    for name in ("values", "revs", "times", "speed"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
    assert (got.samples_per_rev, got.n_revs) == (want.samples_per_rev, want.n_revs)
    # and the per-sample speed at the same constant value gives the same signal
    per_sample = angle_resample(x, FS, np.full(x.size, 31.0), 0.46)
    np.testing.assert_array_equal(per_sample.values, got.values)


@pytest.mark.parametrize("speed_kind", ["scalar", "view", "varying"])
def test_angle_resample_in_blocks_is_the_one_piece(monkeypatch, speed_kind):
    import polywheel.detect.orders as orders

    rng = np.random.default_rng(5)
    n = 150_001
    x = rng.standard_normal(n)
    t = np.arange(n) / FS
    speed = {"scalar": 31.0, "view": np.broadcast_to(31.0, (n,)), "varying": 31.0 + 4.0 * np.sin(0.7 * t)}[speed_kind]
    for spline_whole in (1 << 19, 1 << 12):  # the spline in one piece, and in its own blocks
        monkeypatch.setattr(orders, "_SPLINE_WHOLE_MAX", spline_whole)
        monkeypatch.setattr(orders, "_SPLINE_BLOCK", 1 << 11)
        want = angle_resample(x, FS, np.array(speed, copy=True) if speed_kind == "view" else speed, 0.46)
        monkeypatch.setattr(orders, "_RESAMPLE_DIRECT_MAX", 1 << 12)
        monkeypatch.setattr(orders, "_RESAMPLE_BLOCK", 1 << 13)  # 19 blocks, the last one short
        got = angle_resample(x, FS, speed, 0.46)
        monkeypatch.undo()
        for name in ("values", "revs", "times", "speed"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
        assert (got.samples_per_rev, got.n_revs) == (want.samples_per_rev, want.n_revs)
    if speed_kind != "varying":  # a constant speed is one number, not a whole-record array
        assert got.speed.strides == (0,)
    # and a record too short for two revolutions is refused alike
    monkeypatch.setattr(orders, "_RESAMPLE_DIRECT_MAX", 1 << 4)
    with pytest.raises(ValueError, match="wheel revolutions"):
        angle_resample(x[:1500], FS, 31.0, 0.46)  # 1.6 revolutions


@pytest.mark.parametrize(("n_revs", "spr"), [(173, 64), (211, 62), (256, 48)])  # pieces 16, 2, 16
@pytest.mark.parametrize("max_order", [27.0, 27.3])
def test_order_spectrum_band_matches_one_fft(monkeypatch, n_revs, spr, max_order):
    import polywheel.detect.orders as orders

    rng = np.random.default_rng(n_revs)
    n = n_revs * spr
    revs = np.arange(n) / spr
    values = 2.0 * np.sin(2 * np.pi * 7.0 * revs + 0.4) + 0.5 * np.sin(2 * np.pi * 26.0 * revs) + rng.standard_normal(n)
    sig = orders.AngleSignal(values=values, revs=revs, times=revs / 50.0, speed=np.full(n, 80.0),
                             samples_per_rev=spr, n_revs=n_revs)
    want = orders.order_spectrum(sig, max_order=max_order)
    monkeypatch.setattr(orders, "_ORDER_DIRECT_MAX", 1 << 10)
    monkeypatch.setattr("polywheel.detect.decimated_dft.BIN_BLOCK", 1 << 10)  # several blocks of bins
    got = orders.order_spectrum(sig, max_order=max_order)
    np.testing.assert_array_equal(got.orders, want.orders)
    assert (got.resolution, got.n_revs) == (want.resolution, want.n_revs)
    scale = float(want.amplitude.max())
    assert got.complex_amplitude is not None and want.complex_amplitude is not None
    np.testing.assert_allclose(got.complex_amplitude, want.complex_amplitude, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(got.amplitude, want.amplitude, rtol=0, atol=1e-13 * scale)
    assert got.amplitude[7 * n_revs] == pytest.approx(2.0, rel=0.1)  # the line, on its bin


def test_decimated_dft_gives_the_padded_rfft_bins():
    from polywheel.detect.orders import decimated_dft

    y = np.random.default_rng(8).standard_normal(1_000)
    nfft, pieces = 4096, 8
    ks = np.concatenate((np.arange(0, 40), np.arange(200, 400), np.arange(2000, 2049)))  # mirrored bins beyond q / 2
    got, weight = decimated_dft(lambda n1: (y[n1::pieces], 1.0), nfft, pieces, ks)
    want = np.fft.rfft(y, nfft)[ks]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * float(np.abs(want).max()))
    assert weight == pieces


@pytest.mark.parametrize("acceleration", [0.1, 0.2])
def test_fastener_profile_band_matches_one_fft(monkeypatch, acceleration):
    n = 300_000
    t = np.arange(n) / FS
    v = 30.0 + acceleration * t  # the given speed (30 m/s) is not the train's
    phase = 2 * np.pi * np.cumsum(v / 0.65) / FS
    x = np.sin(phase) + 0.5 * np.sin(2 * phase) + 0.3 * np.random.default_rng(1).standard_normal(n)
    want = speed.fastener_speed_profile(x, FS, 30.0, 0.65)
    monkeypatch.setattr(speed, "_DIRECT_FFT_MAX", 1 << 14)  # 2**22-point segment spectra in 16 pieces
    got = speed.fastener_speed_profile(x, FS, 30.0, 0.65)
    assert want is not None and got is not None
    np.testing.assert_allclose(got[0], want[0], rtol=1e-12)
    np.testing.assert_allclose(got[1:], want[1:], rtol=1e-12)
    assert want[1] / 3.6 == pytest.approx(30.0 + acceleration * 25.0 / 12, rel=0.01)  # first segment's speed
    # a record without the line gives no profile either way
    noise = np.random.default_rng(2).standard_normal(n)
    assert speed.fastener_speed_profile(noise, FS, 30.0, 0.65) is None


def _line_recording(speed_mps: float | np.ndarray) -> Recording:
    n = 60_000
    t = np.arange(n) / FS
    v = 250 / 3.6
    f_rev = v / (2 * np.pi * 0.46)
    x = (1.5 * np.sin(2 * np.pi * 12 * f_rev * t) + 0.8 * np.sin(2 * np.pi * (v / 0.65) * t)
         + 0.3 * np.random.default_rng(4).standard_normal(n))
    return Recording(channels={"axlebox_1L": x}, fs=FS, speed=speed_mps)


def test_analysis_bounded_paths_give_the_same_findings(monkeypatch):
    """Constant speed kept as one number, blocked resampling, banded spectra: the same findings."""
    import polywheel.detect.analysis as analysis
    import polywheel.detect.orders as orders

    v = 250 / 3.6
    want = analyze(_line_recording(np.full(60_000, v))).to_dict()  # the speed as a whole-record array
    assert want["channels"][0]["orders"][0]["order"] == 12
    assert analyze(_line_recording(v)).to_dict() == want
    monkeypatch.setattr(orders, "_RESAMPLE_DIRECT_MAX", 1 << 12)
    monkeypatch.setattr(orders, "_RESAMPLE_BLOCK", 1 << 13)
    monkeypatch.setattr(orders, "_ORDER_DIRECT_MAX", 1 << 12)
    monkeypatch.setattr(speed, "_DIRECT_FFT_MAX", 1 << 12)
    monkeypatch.setattr(analysis, "_MEAN_SQUARE_BLOCK", 1 << 12)
    assert analyze(_line_recording(v)).to_dict() == want
    # and the samples rebuilt on demand, resampled from the recording less its mean a block at a time
    monkeypatch.setattr(analysis, "_SAMPLES_ON_DEMAND_MIN", 1 << 12)
    assert analyze(_line_recording(v)).to_dict() == want


def test_mean_square_in_blocks(monkeypatch):
    from polywheel.detect import analysis

    x = np.random.default_rng(6).standard_normal(100_001)
    want = analysis._mean_square(x)
    monkeypatch.setattr(analysis, "_MEAN_SQUARE_BLOCK", 1 << 12)
    assert analysis._mean_square(x) == pytest.approx(want, rel=1e-13)
    assert want == pytest.approx(1.0, rel=0.02)


def _moving_fastener_record(n: int, acceleration: float, seed: int) -> np.ndarray:
    t = np.arange(n) / FS
    phase = 2 * np.pi * np.cumsum((30.0 + acceleration * t) / 0.65) / FS
    return np.sin(phase) + 0.5 * np.sin(2 * phase) + 0.3 * np.random.default_rng(seed).standard_normal(n)


def test_fastener_segment_test_on_a_band_is_the_whole_spectrum_one():
    """The per-segment test read on a band of the spectrum (the bounded path) gives the whole-spectrum bits."""
    n_seg = 20_000
    xs = _moving_fastener_record(n_seg, 0.0, 7)
    nfft = 1 << int(math.ceil(math.log2(8 * n_seg)))
    a = np.abs(np.fft.rfft((xs - xs.mean()) * np.hanning(n_seg), nfft))
    freqs = np.fft.rfftfreq(nfft, 1.0 / FS)
    f0, band = 30.0 / 0.65, 0.25

    def bands(f):
        return (np.flatnonzero((f >= f0 * (1 - band)) & (f <= f0 * (1 + band))),
                np.flatnonzero((f >= 2 * f0 * (1 - band)) & (f <= 2 * f0 * (1 + band))))

    whole = speed._segment_fastener_frequency(a, freqs, *bands(freqs), 0, float(freqs[1]), a.size, 8.0, 4.0)
    assert whole is not None and whole == pytest.approx(f0, rel=1e-3)  # the line at v / l_s
    val = float(freqs[1])  # the band the bounded path computes: the fastener band to the harmonic's reach
    k_a = int(f0 * (1 - band) / val) - 2
    k_b = int(2.0 * (1 + speed._NEAR_HARMONIC) * f0 * (1 + band) / val) + 3
    part = speed._segment_fastener_frequency(a[k_a : k_b + 1], freqs[k_a : k_b + 1], *bands(freqs[k_a : k_b + 1]),
                                             k_a, float(freqs[1]), a.size, 8.0, 4.0)
    assert part == whole  # bit for bit
    # without the second harmonic (a polygon's sideband in the band) the segment gives no speed
    a_no2 = a.copy()
    a_no2[bands(freqs)[1]] = a[bands(freqs)[1]].min()
    assert speed._segment_fastener_frequency(a_no2, freqs, *bands(freqs), 0, float(freqs[1]), a.size, 8.0, 4.0) is None


def test_fastener_profile_paths_share_each_segment_decision(monkeypatch):
    """Direct FFT and bounded-memory paths: the same segments kept, at the same speeds, the same profile."""
    x = _moving_fastener_record(300_000, 0.15, 3)
    x[:50_000] = 0.3 * np.random.default_rng(9).standard_normal(50_000)  # the first segment has no line
    real = speed._segment_fastener_frequency
    seen: list[float | None] = []

    def spy(*args, **kwargs):
        f = real(*args, **kwargs)
        seen.append(f)
        return f

    monkeypatch.setattr(speed, "_segment_fastener_frequency", spy)
    want = speed.fastener_speed_profile(x, FS, 30.0, 0.65)
    direct, seen[:] = list(seen), []
    monkeypatch.setattr(speed, "_DIRECT_FFT_MAX", 1 << 14)  # the banded path
    got = speed.fastener_speed_profile(x, FS, 30.0, 0.65)
    assert len(direct) == len(seen) == 6
    assert [f is None for f in direct] == [f is None for f in seen] == [True] + [False] * 5
    np.testing.assert_allclose([f for f in seen if f], [f for f in direct if f], rtol=1e-12)
    assert want is not None and got is not None
    np.testing.assert_allclose(got[0], want[0], rtol=1e-12)
    np.testing.assert_allclose(got[1:], want[1:], rtol=1e-12)
def _forced_long_resample(monkeypatch, x: np.ndarray, speed: float | np.ndarray):
    """``angle_resample`` of ``x`` by the long path (small blocks), and by the one-piece path."""
    import polywheel.detect.orders as orders

    want = angle_resample(x, FS, speed, 0.46)
    monkeypatch.setattr(orders, "_RESAMPLE_DIRECT_MAX", 1 << 12)
    monkeypatch.setattr(orders, "_RESAMPLE_BLOCK", 1 << 13)
    monkeypatch.setattr(orders, "_SPLINE_WHOLE_MAX", 1 << 12)
    monkeypatch.setattr(orders, "_SPLINE_BLOCK", 1 << 11)
    got = angle_resample(x, FS, speed, 0.46)
    monkeypatch.undo()
    return got, want


@pytest.mark.parametrize("speed_kind", ["scalar", "varying"])
def test_long_angle_signal_gives_its_grid_on_demand(monkeypatch, speed_kind):
    """A long record's revolutions and times are computed per range: the one-piece arrays' values, exactly."""
    rng = np.random.default_rng(11)
    n = 120_001
    x = rng.standard_normal(n)
    speed = 31.0 if speed_kind == "scalar" else 31.0 + 4.0 * np.sin(0.7 * np.arange(n) / FS)
    got, want = _forced_long_resample(monkeypatch, x, speed)
    m = want.values.size
    assert got.values.size == m
    block = 1 << 13
    for a, b in [(0, m), (0, 1), (block - 3, block + 5), (5 * block, 7 * block + 1), (m - 10, m), (17, 17), (m - 1, m + 50)]:
        np.testing.assert_array_equal(got.revs_range(a, b), want.revs[a:b])
        np.testing.assert_array_equal(got.times_range(a, b), want.times[a:b])
        np.testing.assert_array_equal(want.times_range(a, b), want.times[a:b])  # a kept array: its slice
    np.testing.assert_array_equal(got.times, want.times)
    np.testing.assert_array_equal(got.values, want.values)
    # the grid is the wheel angle's: revolutions k / samples_per_rev, times increasing across blocks
    assert got.revs_range(m - 1, m)[0] == (m - 1) / got.samples_per_rev
    assert np.all(np.diff(got.times) > 0)
    with pytest.raises(AttributeError, match="read-only"):
        got.values = x  # type: ignore[misc]


def test_long_angle_signal_holds_one_grid_array(monkeypatch):
    """Only ``values`` is kept at a constant speed (before: ``values``, ``revs`` and ``times``)."""
    import tracemalloc

    import polywheel.detect.orders as orders

    x = np.random.default_rng(12).standard_normal(300_000)
    monkeypatch.setattr(orders, "_RESAMPLE_DIRECT_MAX", 1 << 12)
    tracemalloc.start()
    try:
        sig = angle_resample(x, FS, 31.0, 0.46)
        held = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    assert sig.values.nbytes <= held < 1.25 * sig.values.nbytes


def test_line_measures_on_a_grid_on_demand_are_the_kept_grids(monkeypatch):
    """``dft_complex`` (chunked) and ``segment_amplitudes`` read the same values from the on-demand grid."""
    import polywheel.detect.orders as orders
    from polywheel.detect.orders import AngleSignal

    n = 150_000
    t = np.arange(n) / FS
    x = 1.5 * np.sin(2 * np.pi * 7 * (31.0 / (2 * np.pi * 0.46)) * t) + np.random.default_rng(13).standard_normal(n)
    speed = 31.0 + 2.0 * np.sin(0.5 * t)
    got, want = _forced_long_resample(monkeypatch, x, speed)
    kept = AngleSignal(values=got.values, revs=want.revs, times=want.times, speed=got.speed,
                       samples_per_rev=got.samples_per_rev, n_revs=got.n_revs)
    monkeypatch.setattr(orders, "_DFT_DIRECT_MAX", 1 << 12)
    monkeypatch.setattr(orders, "_DFT_CHUNK", 1 << 13)
    for order in (7.0, 7.02):
        assert orders.dft_complex(got, order) == orders.dft_complex(kept, order)
    for limit in (1 << 22, 1 << 14):  # the segments in one piece, and in blocks of rows
        monkeypatch.setattr(orders, "_SEGMENT_DIRECT_MAX", limit)
        a = orders.segment_amplitudes(got, 7.0, segment_revs=20)
        b = orders.segment_amplitudes(kept, 7.0, segment_revs=20)
        for g, w in zip(a, b, strict=True):
            np.testing.assert_array_equal(g, w)
    # the segments' mean times lie within them, in order
    seg_s = 20 * got.samples_per_rev
    assert np.all(np.diff(a[2]) > 0) and a[2][0] < want.times[seg_s] < a[2][1]


def _force_long_paths(monkeypatch) -> None:
    import polywheel.detect.analysis as analysis
    import polywheel.detect.orders as orders

    monkeypatch.setattr(orders, "_RESAMPLE_DIRECT_MAX", 1 << 12)
    monkeypatch.setattr(orders, "_RESAMPLE_BLOCK", 1 << 13)
    monkeypatch.setattr(orders, "_ORDER_DIRECT_MAX", 1 << 12)
    monkeypatch.setattr(orders, "_SEGMENT_DIRECT_MAX", 1 << 14)
    monkeypatch.setattr(orders, "_DFT_DIRECT_MAX", 1 << 12)
    monkeypatch.setattr(speed, "_DIRECT_FFT_MAX", 1 << 12)
    monkeypatch.setattr(analysis, "_MEAN_SQUARE_BLOCK", 1 << 12)
    monkeypatch.setattr(analysis, "_SAMPLES_ON_DEMAND_MIN", 1 << 12)


@pytest.mark.parametrize("case", ["constant", "ramp", "corrected"])
def test_rules_read_the_samples_rebuilt_on_demand(monkeypatch, case):
    """A long record is rebuilt for its angle spectrum and its rules: the same values, the same findings.

    ``ramp``: the lines move, so the fixed-frequency rule reads the time record; ``corrected``: the
    given speed is 1 % high, the fastener line (its spacing given) corrects it and the lines are read from a second
    resampling (of the record rebuilt again).
    """
    import polywheel.detect.analysis as analysis

    n = 60_000
    t = np.arange(n) / FS
    ramp = case == "ramp"
    v = np.full(n, 250 / 3.6) + (4.0 * t if ramp else 0.0)
    phase = 2 * np.pi * np.cumsum(v / (2 * np.pi * 0.46)) / FS
    x = (1.5 * np.sin(12 * phase) + 0.6 * np.sin(2 * np.pi * 700.0 * t)
         + 0.3 * np.random.default_rng(9).standard_normal(n))
    if case == "corrected":
        x = x + 0.8 * np.sin(2 * np.pi * np.cumsum(v / 0.65) / FS) + 0.4 * np.sin(4 * np.pi * np.cumsum(v / 0.65) / FS)
    speed_mps = 1.01 * v if case == "corrected" else v

    def rec() -> Recording:
        return Recording(channels={"axlebox_1L": x}, fs=FS, speed=speed_mps)

    # the record's fastener spacing given: only then is the speed corrected from the line
    cfg = AnalysisConfig(fastener_spacing_m=0.65) if case == "corrected" else None
    want = analyze(rec(), config=cfg).to_dict()
    assert 12 in [o["order"] for o in want["channels"][0]["orders"]]
    assert any("speed corrected" in w for w in want["channels"][0]["warnings"]) == (case == "corrected")
    seen = []
    real = analysis._first_exclusion

    def spy(c, rules, ctx, cfg):
        seen.append(ctx)
        return real(c, rules, ctx, cfg)

    _force_long_paths(monkeypatch)
    monkeypatch.setattr(analysis, "_first_exclusion", spy)
    assert analyze(rec(), config=cfg).to_dict() == want
    ctx = seen[0]
    assert callable(ctx.samples) and ctx.sample_count == n
    np.testing.assert_array_equal(ctx.time_samples(), x - x.mean())
    if ramp:  # the rule did read them: its time spectrum is kept
        assert False in ctx.time_spectra


@pytest.mark.parametrize("speed_kind", ["scalar", "varying"])
def test_centred_record_resamples_as_its_mean_removed_copy(monkeypatch, speed_kind):
    """A CentredRecord read a block at a time gives the bits of ``x - x.mean()`` resampled whole."""
    import polywheel.detect.orders as orders

    rng = np.random.default_rng(12)
    n = 70_001
    x = 3.0 + rng.standard_normal(n)  # a mean to remove
    speed = 31.0 if speed_kind == "scalar" else 31.0 + 4.0 * np.sin(0.7 * np.arange(n) / FS)
    lazy = orders.CentredRecord(x)
    assert np.array_equal(lazy[100:200], (x - x.mean())[100:200]) and np.array_equal(np.asarray(lazy), x - x.mean())
    got, want = _forced_long_resample(monkeypatch, lazy, speed)  # the one-piece one converts it whole
    monkeypatch.setattr(orders, "_RESAMPLE_DIRECT_MAX", 1 << 12)
    monkeypatch.setattr(orders, "_RESAMPLE_BLOCK", 1 << 13)
    monkeypatch.setattr(orders, "_SPLINE_WHOLE_MAX", 1 << 12)
    monkeypatch.setattr(orders, "_SPLINE_BLOCK", 1 << 11)
    copy = angle_resample(x - x.mean(), FS, speed, 0.46)
    np.testing.assert_array_equal(got.values, copy.values)
    np.testing.assert_array_equal(got.values, want.values)
    np.testing.assert_array_equal(got.times, want.times)


def test_partial_dft_is_exact_where_a_float_chirp_is_not():
    # the reason the axle search keeps its own chirp-z transform instead of scipy.signal.czt:
    # integer-reduced chirp phases stay exact on long records (numpy.fft.fft is the reference)
    import scipy.signal


    n = 1 << 20
    x = np.random.default_rng(3).standard_normal(n // 2)
    k0, count = n // 3, 64
    want = np.fft.fft(x, n)[k0 : k0 + count]
    scale = float(np.abs(want).max())
    ours = np.abs(partial_dft(x, n, k0, count) - want).max() / scale
    peer = scipy.signal.czt(np.concatenate([x, np.zeros(n - x.size)]), m=count,
                            w=np.exp(-2j * math.pi / n), a=np.exp(2j * math.pi * k0 / n))
    theirs = np.abs(peer - want).max() / scale
    assert ours < 1e-13
    assert theirs > 100 * ours  # scipy's chirp w ** (k**2 / 2) loses digits as n k^2 grows


def test_two_records_band_spectra_from_one_transform():
    """The axle delays read two real records' band from one chirp-z transform of ``a + i b``: numpy's
    rfft of each, bin for bin (to rounding)."""
    from polywheel.detect.geometry import axles

    rng = np.random.default_rng(28)
    m = 30_011  # 2 m = 2 x 30011 (prime): the chirp-z path
    a, b = rng.standard_normal(m), 5.0 * rng.standard_normal(m)
    keep = np.zeros(m + 1, dtype=bool)
    keep[40:260] = True
    keep[90:97] = False
    fa, fb = axles._pair_band_spectra(a, b, keep)
    for got, x in ((fa, a), (fb, b)):
        want = np.fft.rfft(x, 2 * m)[40:260] * keep[40:260]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * float(np.abs(want).max()))
