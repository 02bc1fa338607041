"""The seed's EEMD-WVD detector as a line extractor (polywheel.detect.eemd_wvd_lines)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from polywheel.detect.eemd_wvd_lines import (
    EemdWvdLineConfig,
    eemd_wvd_candidates,
    eemd_wvd_lines,
)
from polywheel.detect.eemd_wvd_rows import summed_pwvd as _summed_pwvd
from polywheel.detect.eemd_wvd_rows import summed_pwvd_rows as _summed_pwvd_rows

FS = 10_000.0
R = 0.46
V300 = 300.0 / 3.6
F_REV = V300 / (2 * math.pi * R)


def _tones(orders_amps, *, duration=1.0, noise=0.5, seed=0, speed=V300):
    """Sum of A cos(2 pi n theta) at constant or varying speed (theta in revolutions) + white noise."""
    n = int(duration * FS)
    v = np.broadcast_to(np.asarray(speed, dtype=float), (n,))
    revs = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / (2 * math.pi * R) / FS)))
    x = sum(a * np.cos(2 * math.pi * o * revs + 0.7 * o) for o, a in orders_amps)
    return x + noise * np.random.default_rng(seed).standard_normal(n)


@pytest.mark.parametrize("order", [3.0, 11.0, 24.0])
def test_tone_amplitude_reads_its_peak_amplitude(order):
    # the normalisation: A cos(2 pi f t) -> A within 5 %, also for order 3 whose Eq. 14 reading
    # is low because EEMD splits it over two IMFs (the amplitude comes from the kept IMFs' sum)
    res = eemd_wvd_lines(_tones([(order, 30.0)], noise=0.05), fs=FS, speed_mps=V300, radius_m=R)
    lines = [ln for ln in res.harmonic() if ln.nearest == int(order)]
    assert len(lines) == 1
    assert lines[0].amplitude == pytest.approx(30.0, rel=0.05)
    assert lines[0].frequency_hz == pytest.approx(order * F_REV, abs=res.frequency_resolution_hz / 2)
    assert lines[0].presence > 0.95


def test_tones_at_known_orders_with_noise():
    # orders within 0.05, amplitudes within 5 %, nothing else at an integer order
    truth = {4: 10.0, 13: 3.0, 22: 2.0}
    res = eemd_wvd_lines(_tones(truth.items(), noise=0.5, seed=3), fs=FS, speed_mps=V300, radius_m=R)
    got = {ln.nearest: ln for ln in res.harmonic(25)}
    assert set(got) == set(truth)
    for n, a in truth.items():
        assert got[n].order == pytest.approx(n, abs=0.05)
        assert got[n].amplitude == pytest.approx(a, rel=0.05)
        assert got[n].floor < a / 4


def test_noise_only_gives_no_line():
    res = eemd_wvd_lines(_tones([], noise=1.0, seed=5), fs=FS, speed_mps=V300, radius_m=R)
    assert res.harmonic() == ()


def test_speed_ramp_constant_order_line_is_found_at_its_order():
    # 270 -> 330 km/h in 1 s: order 18 sweeps 463 -> 566 Hz; read frame by frame in orders it
    # stays one line at 18 with its amplitude
    v = np.linspace(270.0, 330.0, int(FS)) / 3.6
    x = _tones([(18, 8.0)], noise=0.3, seed=7, speed=v)
    res = eemd_wvd_lines(x, fs=FS, speed_mps=v, radius_m=R)
    lines = res.harmonic()
    assert [ln.nearest for ln in lines] == [18]
    assert lines[0].order == pytest.approx(18.0, abs=0.05)
    assert lines[0].amplitude == pytest.approx(8.0, rel=0.05)
    assert lines[0].presence > 0.9
    # read with the mean speed the same record smears over ~3 orders and loses its amplitude
    smeared = eemd_wvd_lines(x, fs=FS, speed_mps=float(v.mean()), radius_m=R).harmonic()
    assert all(ln.amplitude < 0.7 * 8.0 for ln in smeared if ln.nearest == 18)


def test_anc_removes_what_the_reference_predicts():
    # interference = filtered reference tone at order 10.5; the polygon (order 24) stays
    n = int(FS)
    t = np.arange(n) / FS
    ref = np.cos(2 * math.pi * 10.5 * F_REV * t) + 0.1 * np.random.default_rng(1).standard_normal(n)
    x = _tones([(24, 5.0)], noise=0.1) + 6.0 * scipy.signal.lfilter([0.6, 0.3, -0.2], [1.0], ref)
    plain = eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R)
    anc = eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, reference=ref)
    assert any(abs(ln.order - 10.5) < 0.1 and ln.amplitude > 2.0 for ln in plain.lines)
    assert all(abs(ln.order - 10.5) > 0.1 or ln.amplitude < 0.5 for ln in anc.lines)
    assert [ln.nearest for ln in anc.harmonic()] == [24]


def test_same_seed_same_result():
    x = _tones([(13, 3.0)], noise=1.0, seed=2)
    a = eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, rng=4)
    b = eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, rng=4)
    np.testing.assert_array_equal(a.profile, b.profile)
    assert a.lines == b.lines


def test_candidates_have_the_line_candidate_fields():
    x = _tones([(4, 10.0), (13, 3.0)], noise=0.5)
    cands = eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, max_order=25).candidates()
    assert [c.nearest for c in cands] == [4, 13]
    for c in cands:
        assert abs(c.order - c.nearest) <= c.tolerance <= 0.3
        assert c.floor > 0 and c.snr > 4
        assert c.frequency_hz == pytest.approx(c.order * F_REV, rel=1e-3)
    # max_order is the result's: a line above it is analysed by no candidate
    low = eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, max_order=10)
    assert low.max_order == 10 and [c.nearest for c in low.candidates()] == [4]


def test_eemd_wvd_candidates_is_the_deprecated_spelling_of_candidates():
    x = _tones([(4, 10.0), (13, 3.0)], noise=0.5, duration=0.5)
    with pytest.warns(DeprecationWarning, match=r"use eemd_wvd_lines\(\.\.\.\)\.candidates\(\)") as caught:
        old = eemd_wvd_candidates(x, fs=FS, speed_mps=V300, radius_m=R, max_order=20)
    assert caught[0].filename == __file__  # the warning points at the caller
    assert [c.nearest for c in old] == [4, 13]
    assert old == eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, max_order=20).candidates()


def test_long_record_is_cut_into_segments_with_their_own_seeds():
    cfg = EemdWvdLineConfig(segment_seconds=0.5)
    res = eemd_wvd_lines(_tones([(24, 3.0)], duration=1.5), fs=FS, speed_mps=V300, radius_m=R, config=cfg)
    assert len(res.kept_imfs) == 3
    assert [ln.nearest for ln in res.harmonic()] == [24]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed_mps": 1.0}, "running train"),
        ({"fs": 1000.0}, "above 0.2 fs"),
        ({"x": np.zeros(500)}, "record too short"),
        ({"reference": np.zeros(10)}, "reference has shape"),
        ({"x": np.full(10_000, np.nan)}, "NaN"),
        ({"speed_mps": np.ones(3)}, "one value per sample"),
    ],
)
def test_bad_input_is_named(kwargs, message):
    args = {"x": np.ones(10_000), "fs": FS, "speed_mps": V300, "radius_m": R, **kwargs}
    x = args.pop("x")
    with pytest.raises(ValueError, match=message):
        eemd_wvd_lines(x, **args)


def test_bad_config_is_named():
    with pytest.raises(ValueError, match="ensemble_size must be even"):
        EemdWvdLineConfig(ensemble_size=9)
    with pytest.raises(ValueError, match="max_frequency_fraction"):
        EemdWvdLineConfig(max_frequency_fraction=0.7)
    with pytest.raises(ValueError, match="n_sifts must be >= 1, was 0"):
        EemdWvdLineConfig(n_sifts=0)


def test_summed_distribution_equals_tftb():
    # Eq. 14 with the Hann lag window: the sum of tftb's pseudo-WVDs of the rows (tftb has no 1/nfft)
    import matplotlib

    matplotlib.use("Agg")
    tftb = pytest.importorskip("tftb.processing")
    fs_d, n, nfft = 5000.0, 1024, 256
    t = np.arange(n) / fs_d
    rows = np.vstack([np.cos(2 * math.pi * 692 * t), 0.5 * np.cos(2 * math.pi * 87 * t + 1)])
    z = scipy.signal.hilbert(rows, axis=1)
    frames = np.arange(nfft // 2, n - nfft // 2, 8)
    w14, wc = _summed_pwvd(z, fs_d, nfft, frames)
    win = scipy.signal.get_window("hann", nfft - 1, fftbins=False)
    # tftb computes its columns at samples 0, 1, ... whatever `timestamps` says: take ours from all
    ref = sum(tftb.PseudoWignerVilleDistribution(zi, n_fbins=nfft, fwindow=win).run()[0] for zi in z)[:, frames]
    assert np.max(np.abs(w14 * nfft - ref)) <= 1e-9 * np.max(np.abs(ref))
    # the sum's distribution has the cross-term at (692 + 87) / 2 Hz, Eq. 14 has not
    k_cross = int(round(((692 + 87) / 2) / (fs_d / (2 * nfft))))
    assert np.max(np.abs(wc[k_cross])) > 0.1
    assert np.max(np.abs(w14[k_cross])) < 1e-3


@pytest.fixture(scope="module")
def fig7_8():
    """The seed's Fig. 7-8 case: 24th order, 0.02 mm, 300 km/h, on wheel 1L (1 s)."""
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import Harmonic

    return simulate(Scenario(speed_kmh=300, duration=1.0, polygons={"1L": (Harmonic(order=24, amplitude=0.02e-3),)}))


def test_seed_fig7_8_order_24_at_691_9_hz(fig7_8):
    # a line at 691.9 Hz on the polygonised wheel, whose amplitude the calibration turns back
    # into about 0.02 mm
    from polywheel.calibration.model import default_calibration

    rec = fig7_8
    res = eemd_wvd_lines(rec.channels["axlebox_1L"], fs=rec.fs, speed_mps=rec.speed_series(), radius_m=R)
    line = max(res.harmonic(25), key=lambda ln: ln.amplitude)
    assert line.nearest == 24
    assert line.frequency_hz == pytest.approx(691.9, abs=res.frequency_resolution_hz / 2)
    mm = default_calibration().amplitude_mm(line.amplitude, 24, 300.0)
    assert mm == pytest.approx(0.02, rel=0.1)


def test_rows_at_their_own_rate_give_the_full_rate_distribution():
    # a row holding only low frequencies is decimated before its pseudo-WVD (cost 1 / q^2); the
    # distribution is the full-rate one (checked against tftb above) where the band is, and the
    # band energy round each tone is its A^2 (the frequency marginal of A cos is A^2)
    fs_d, n, nfft, hop = 5000.0, 8000, 1024, 101
    t = np.arange(n) / fs_d
    rng = np.random.default_rng(1)
    rows = np.vstack([np.cos(2 * math.pi * 700 * t) + 0.1 * rng.standard_normal(n),
                      0.5 * np.cos(2 * math.pi * 87 * t + 1), 0.3 * np.cos(2 * math.pi * 20 * t + 2)])
    frames = np.arange(nfft // 2 + hop // 2, n - nfft // 2 - hop // 2, hop)
    ref14, refc = _summed_pwvd(scipy.signal.hilbert(rows, axis=1), fs_d, nfft, frames, hop)
    w14, wc = _summed_pwvd_rows(rows, fs_d, nfft, frames, hop, f_band=800.0)
    top = int(800.0 / (fs_d / (2 * nfft)))
    assert np.max(np.abs(w14[:top] - ref14[:top]).mean(axis=1)) <= 0.01 * np.max(ref14.mean(axis=1))
    np.testing.assert_allclose(wc, refc, atol=1e-12)  # the sum keeps the full rate (its band is 0.16 fs_d)
    df = fs_d / (2 * nfft)
    for f, a in ((700, 1.0), (87, 0.5), (20, 0.3)):
        k = int(round(f / df))
        assert w14[k - 4 : k + 5].sum(axis=0).mean() == pytest.approx(a**2, rel=0.03)


def test_frame_is_the_mean_over_its_block():
    # every sample counts once: frame n with block 5 = mean of the single-sample frames n-2 .. n+2
    fs_d, n, nfft = 5000.0, 600, 64
    t = np.arange(n) / fs_d
    z = scipy.signal.hilbert(np.vstack([np.cos(2 * math.pi * 700 * t), np.cos(2 * math.pi * 90 * t)]), axis=1)
    frames = np.array([100, 300])
    w14, wc = _summed_pwvd(z, fs_d, nfft, frames, block=5)
    each14, eachc = _summed_pwvd(z, fs_d, nfft, np.concatenate([np.arange(f - 2, f + 3) for f in frames]))
    np.testing.assert_allclose(w14, each14.reshape(nfft, 2, 5).mean(axis=2), atol=1e-12)
    np.testing.assert_allclose(wc, eachc.reshape(nfft, 2, 5).mean(axis=2), atol=1e-12)


def test_analyze_method_eemd_wvd_fig7_8(fig7_8):
    # through the registry: the same rules and severity; only wheel 1L has a polygon (the
    # cross-talk and threshold rules take the other channels' order-24 lines)
    from polywheel.detect import analyze

    f = analyze(fig7_8, method="eemd-wvd")
    assert f.settings["lines"]["method"] == "eemd-wvd"
    polygons = {c.channel: [o.order for o in c.orders] for c in f.channels if c.orders}
    assert polygons == {"axlebox_1L": [24]}
    (o,) = next(c for c in f.channels if c.channel == "axlebox_1L").orders
    assert o.frequency_hz == pytest.approx(691.9, abs=0.5)
    assert o.amplitude_mm == pytest.approx(0.02, rel=0.1)


def test_cli_analyze_method(fig7_8, tmp_path):
    import json

    from typer.testing import CliRunner

    from polywheel.cli import app
    from polywheel.io import write_recording

    path = tmp_path / "fig8.csv"
    write_recording(fig7_8, path)
    out = tmp_path / "f.json"
    runner = CliRunner()
    res = runner.invoke(app, ["analyze", str(path), "--method", "eemd-wvd", "--channel", "axlebox_1L", "--json", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["settings"]["lines"]["method"] == "eemd-wvd"
    assert [o["order"] for o in doc["channels"][0]["orders"]] == [24]
    bad = runner.invoke(app, ["analyze", str(path), "--method", "wavelet"])
    assert bad.exit_code == 2
    assert "--method must be one of order-spectrum, eemd-wvd" in bad.output
    assert "Traceback" not in bad.output


def test_default_order_range_is_cut_to_the_band_and_an_explicit_one_refused():
    # issue 29: at 5 kHz and 330 km/h (31.7 Hz per revolution) the 0.2 fs = 1000 Hz band holds
    # floor(1000 / 31.7) - 1 = 30 orders (the ridge search needs order max_order + 1); the default
    # range (from the shortest wavelength searched) is cut there with one warning, an explicit
    # max_order above it is refused with a message that names the reachable 30
    from polywheel.detect import AnalysisConfig, analyze
    from polywheel.detect.method_band import method_max_order
    from polywheel.io import Recording

    fs, v = 5000.0, 330.0 / 3.6
    f_rev = v / (2 * math.pi * R)
    assert method_max_order("eemd-wvd", fs, f_rev) == 30
    t = np.arange(int(2.0 * fs)) / fs
    x = 20.0 * np.cos(2 * math.pi * 12 * f_rev * t) + np.random.default_rng(2).normal(0.0, 1.0, t.size)
    rec = Recording(channels={"axlebox_1L": x}, fs=fs, speed=v, wheel_radius=R)
    (ch,) = analyze(rec, config=AnalysisConfig(tf_picture=False), method="eemd-wvd").channels
    assert [o.order for o in ch.orders] == [12]
    cut = [w for w in ch.warnings if "eemd-wvd searches orders" in w]
    assert len(cut) == 1 and f"orders 1-30, not 1-{AnalysisConfig().max_order_for(R)}" in cut[0] and "1000 Hz (fs = 5000 Hz)" in cut[0]
    with pytest.raises(ValueError, match="max_order 36 is out of reach of method eemd-wvd.*up to 30"):
        analyze(rec, config=AnalysisConfig(tf_picture=False, max_order=36), method="eemd-wvd")
    # the order spectrum keeps its band (0.4 fs): no cut, the same order
    (os_ch,) = analyze(rec, config=AnalysisConfig(tf_picture=False)).channels
    assert [o.order for o in os_ch.orders] == [12]
    assert not any("searches orders" in w for w in os_ch.warnings)


def test_seed_is_rngs_deprecated_old_name():
    x = _tones([(13, 3.0)], noise=1.0, seed=2, duration=0.5)
    new = eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, rng=4)
    with pytest.warns(DeprecationWarning, match=r"eemd_wvd_lines\(seed=\.\.\.\) is deprecated: use rng="):
        old = eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, seed=4)
    np.testing.assert_array_equal(old.profile, new.profile)  # the same draw under either name
    with pytest.raises(TypeError, match="both `rng` and its old name `seed`"):
        eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, rng=4, seed=4)
    with (
        pytest.warns(DeprecationWarning, match=r"eemd_wvd_candidates\(\.\.\.\) is deprecated"),
        pytest.warns(DeprecationWarning, match=r"eemd_wvd_candidates\(seed=\.\.\.\) is deprecated: use rng="),
    ):
        old_cands = eemd_wvd_candidates(x, fs=FS, speed_mps=V300, radius_m=R, seed=4)
    assert old_cands == new.candidates()
    # a SeedSequence of the same seed is the same source as the int (scipy's rng accepts both)
    same = eemd_wvd_lines(x, fs=FS, speed_mps=V300, radius_m=R, rng=np.random.SeedSequence(4))
    np.testing.assert_array_equal(same.profile, new.profile)
