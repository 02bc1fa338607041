"""The detector on analytic signals that do not come from our simulator.

Truth is the synthetic input: harmonics of the wheel rotation (with a flat
1000 m/s² per mm calibration, so amplitude_mm = A / 1000), plus coloured and
white noise, a fastener-passing line with its harmonic, a noise-driven
resonance and, where named, fixed-frequency lines and a corrugation stretch.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.analysis import analyze_channel
from polywheel.io import Recording

from ._synth import flat_calibration, synth

CFG = AnalysisConfig(tf_picture=False)
CAL = flat_calibration()


def _run(rec, cfg=CFG):
    return analyze(rec, config=cfg, calibration=CAL).channels[0]


@pytest.mark.parametrize(
    ("harmonics", "speed"),
    [
        ({24: 0.02}, 300.0),
        ({1: 0.01, 23: 0.03, 24: 0.05}, 321.0),  # the seed's Fig. 11 case
        ({5: 0.05, 12: 0.01}, 200.0),
        ({20: 0.1, 21: 0.01, 25: 0.02}, 350.0),
        ({9: 0.02}, 250.0),  # next to the fastener's 2nd harmonic (8.89)
        ({4: 0.03}, 300.0),  # next to fastener passing (4.45)
    ],
)
def test_orders_and_amplitudes(harmonics, speed):
    f = _run(synth(harmonics=harmonics, speed_kmh=speed, duration=3.0, seed=len(harmonics)))
    assert [o.order for o in f.orders] == sorted(harmonics)
    for o in f.orders:
        assert o.amplitude_mm == pytest.approx(harmonics[o.order], rel=0.1)
        assert o.frequency_hz == pytest.approx(o.order * speed / 3.6 / (2 * math.pi * 0.46), rel=1e-3)


def test_fig11_frequencies():
    f = _run(synth(harmonics={1: 0.02, 23: 0.03, 24: 0.05}, speed_kmh=321.0, duration=3.0))
    freqs = {o.order: o.frequency_hz for o in f.orders}
    assert freqs[1] == pytest.approx(31, abs=0.5)
    assert freqs[23] == pytest.approx(710, abs=2)
    assert freqs[24] == pytest.approx(740, abs=2)


def test_round_wheel_reports_nothing_but_fastener_is_excluded():
    for seed, speed in enumerate((200.0, 250.0, 300.0, 350.0, 275.0, 325.0)):
        f = _run(synth(harmonics={}, speed_kmh=speed, duration=2.0, seed=100 + seed, fastener=8.0))
        assert f.orders == ()
        assert any(e.rule == "fastener" for e in f.excluded)
        fast = [e for e in f.excluded if e.rule == "fastener" and "(harmonic 1 " in e.reason]
        assert fast[0].order_estimate == pytest.approx(2 * math.pi * 0.46 / 0.65, abs=0.02)
        assert fast[0].frequency_hz == pytest.approx(speed / 3.6 / 0.65, rel=2e-3)


def test_fastener_spacing_is_a_setting():
    # a track with 0.60 m fasteners: the line sits at order 4.82
    rec = synth(harmonics={}, fastener=8.0, fastener_spacing=0.60)
    f = _run(rec, CFG.replace(fastener_spacing_m=0.60))
    assert any(
        e.rule == "fastener" and e.order_estimate == pytest.approx(4.817, abs=0.02)
        for e in f.excluded
    )


@pytest.mark.parametrize(("fundamental_ms2", "harmonic_ms2", "stated"), [(2.0, 10.0, False), (0.0, 20.0, True)])
def test_worn_radius_fastener_harmonic_next_to_integer(fundamental_ms2, harmonic_ms2, stated):
    # worn wheel R = 0.43 m: fastener order 4.157, its 6th harmonic 24.94 sits next to 25. With the
    # comb's fundamental on the channel the line is the fastener's (5x it); with no other line of the
    # comb at all (a track that shows no fastener line, chain4's), a line standing alone far over the
    # comb's harmonics beside it is not, and reads as order 25
    rec = synth(harmonics={}, fastener=fundamental_ms2, radius=0.43, speed_kmh=300.0, duration=4.0)
    x_extra = _fastener_harmonic(rec, 6, harmonic_ms2)
    rec = Recording(channels={"axlebox_1L": rec.channels["axlebox_1L"] + x_extra}, fs=rec.fs,
                    speed=rec.speed, wheel_radius=0.43)
    f = _run(rec)
    assert (25 in [o.order for o in f.orders]) is stated
    assert any(e.rule == "fastener" and "(harmonic 6 " in e.reason for e in f.excluded) is not stated


@pytest.mark.parametrize(("polygon_mm", "harmonic_ms2", "stated"), [
    (0.05, 0.0, True),  # a 50 m/s^2 polygon line on the 6th harmonic, 25x the 2 m/s^2 fundamental
    (0.0, 10.0, False),  # the fastener's own 6th harmonic at 5x its fundamental
])
def test_a_line_standing_far_out_of_the_fastener_comb_is_not_the_fasteners(polygon_mm, harmonic_ms2, stated):
    # R = 0.43103 m puts the 6th harmonic of 0.65 m fasteners on order 25; the file states the radius
    # 0.2 % small, so the polygon's line and the harmonic both read 24.95: nearer the harmonic than 25
    radius = 25 * 0.65 / (12 * math.pi)
    rec = synth(harmonics={25: polygon_mm} if polygon_mm else {}, fastener=2.0, radius=radius, speed_kmh=300.0,
                duration=4.0)
    x = rec.channels["axlebox_1L"] + (_fastener_harmonic(rec, 6, harmonic_ms2) if harmonic_ms2 else 0.0)
    given = Recording(channels={"axlebox_1L": x}, fs=rec.fs, speed=rec.speed, wheel_radius=radius * 0.998)
    f = _run(given)
    assert (25 in [o.order for o in f.orders]) is stated
    assert any(e.rule == "fastener" and "(harmonic 6 " in e.reason for e in f.excluded) is not stated


def _fastener_harmonic(rec, k, amp):
    x = np.cumsum(np.asarray(rec.speed_series())) / rec.fs
    return amp * np.sin(2 * math.pi * k * x / 0.65)


def test_corrugation_stretch_at_integer_order_is_not_a_polygon():
    # wavelength 2 pi R / 20: exactly the 20th order, but present over 40 m of a ~330 m record
    lam = 2 * math.pi * 0.46 / 20
    rec = synth(harmonics={7: 0.02}, corrugation=(lam, 40.0, 100.0, 140.0), duration=4.0)
    f = _run(rec)
    assert [o.order for o in f.orders] == [7]
    corr = [e for e in f.excluded if e.rule == "corrugation_stretch"]
    assert corr and corr[0].order_estimate == pytest.approx(20.0, abs=0.1)


def test_fixed_frequency_line_with_speed_change_is_excluded():
    # 600 Hz is order 20.8 at 285 km/h ... 19.0 at 315 km/h: passes through order 20 in mid record
    rec = synth(harmonics={11: 0.02}, fixed_lines={577.0: 40.0}, speed_kmh=(285.0, 315.0), duration=4.0)
    f = _run(rec)
    assert [o.order for o in f.orders] == [11]


def test_fixed_line_concentration_test():
    # a strong fixed line at order 20's mean frequency under a small (±0.5 %) ramp: narrow enough
    # in order to be a candidate, but sharper in the time spectrum -> a fixed-frequency resonance
    f20 = 20 * 300 / 3.6 / (2 * math.pi * 0.46)
    rec = synth(harmonics={}, fixed_lines={f20: 100.0}, speed_kmh=(298.5, 301.5), duration=4.0)
    ch, _ = analyze_channel(rec.channels["axlebox_1L"], fs=rec.fs, speed_mps=rec.speed_series(),
                            radius_m=0.46, config=CFG, calibration=CAL, want_pictures=False)
    assert 20 not in [o.order for o in ch.orders]
    fixed = [e for e in ch.excluded if e.rule == "fixed_frequency"]
    assert fixed and fixed[0].frequency_hz == pytest.approx(f20, rel=0.01)
    # the same line at constant speed cannot be told from a polygon without the list of resonances
    rec_c = synth(harmonics={}, fixed_lines={f20: 100.0}, speed_kmh=300.0, duration=4.0)
    cfg = CFG.replace(resonances_hz=(round(f20, 1),))
    ch_c = analyze(rec_c, config=cfg, calibration=CAL).channels[0]
    assert any("known resonance" in w for w in ch_c.warnings)


def test_speed_ramp_with_speed_channel():
    rec = synth(harmonics={18: 0.03}, speed_kmh=(270.0, 330.0), duration=4.0)
    f = _run(rec)
    assert [o.order for o in f.orders] == [18]
    assert f.orders[0].amplitude_mm == pytest.approx(0.03, rel=0.1)
    # without the speed series (mean only): the speed profile comes from the fastener
    # line (v = f l_s, the synthetic record's fastener line at 0.65 m), with a warning
    mean_only = synth(harmonics={18: 0.03}, speed_kmh=(270.0, 330.0), duration=4.0, with_speed_series=False)
    f_profile = _run(mean_only)
    assert [o.order for o in f_profile.orders] == [18]
    assert f_profile.orders[0].amplitude_mm == pytest.approx(0.03, rel=0.1)
    assert any("used the speed profile estimated from that line" in w for w in f_profile.warnings)
    # with that switched off the line smears and is not found at order 18
    f_const = _run(mean_only, CFG.replace(speed_profile_from_fastener=False))
    found = [o for o in f_const.orders if o.order == 18]
    assert not found or found[0].amplitude_mm < 0.5 * 0.03


def test_seeds_do_not_change_the_answer_much():
    amps = [_run(synth(harmonics={15: 0.04}, seed=s, duration=2.0)).orders[0].amplitude_mm
            for s in range(5)]
    assert np.std(amps) < 0.02 * 0.04 * 5


def test_bad_input():
    rec = synth(harmonics={}, duration=1.0)
    with pytest.raises(ValueError, match="no channel 'nope'"):
        analyze(rec, channels=["nope"], config=CFG, calibration=CAL)
    rec0 = Recording(channels={"a": rec.channels["axlebox_1L"]}, fs=rec.fs)
    with pytest.raises(ValueError, match="no speed"):
        analyze(rec0, config=CFG, calibration=CAL)
    short = Recording(channels={"a": np.ones(200)}, fs=10_000.0, speed=80.0)
    with pytest.raises(ValueError, match="channel 'a'.*revolutions"):
        analyze(short, config=CFG, calibration=CAL)
    slow = Recording(channels={"a": np.ones(20_000)}, fs=10_000.0, speed=0.5)
    with pytest.raises(ValueError, match="channel 'a'.*speed"):
        analyze(slow, config=CFG, calibration=CAL)


def test_anc_with_reference_channel_removes_correlated_noise():
    # primary = weak 16th-order line + a filtered copy of a strong reference noise
    rng = np.random.default_rng(3)
    base = synth(harmonics={16: 0.002}, duration=3.0, fastener=0.0, resonance=None,
                 coloured_rms=0.0, white_rms=0.3, seed=3)
    ref = 60.0 * rng.normal(size=base.n_samples)
    x = base.channels["axlebox_1L"] + np.convolve(ref, [0.9, -0.5, 0.3, 0.1])[: ref.size]
    rec = Recording(channels={"axlebox_1L": x, "ref": ref}, fs=base.fs, speed=base.speed)
    cfg0 = CFG.replace(min_amplitude_mm=0.001)
    plain = analyze(rec, channels=["axlebox_1L"], config=cfg0, calibration=CAL).channels[0]
    assert 16 not in [o.order for o in plain.orders]  # buried under the correlated noise
    cfg = cfg0.replace(preprocess="anc", reference_channel="ref")
    f = analyze(rec, config=cfg, calibration=CAL)
    assert [c.channel for c in f.channels] == ["axlebox_1L"]  # the reference is not analysed
    (o,) = f.channels[0].orders
    assert o.order == 16 and o.amplitude_mm == pytest.approx(0.002, rel=0.1)


def test_wrong_radius_is_not_guessed_but_named():
    # a worn wheel (0.45 m) analysed with the nominal 0.46 m: its 22nd order reads 22.49
    # (with 0.44 m it would read 23.0 exactly: a wrong radius cannot always be noticed)
    rec = synth(harmonics={22: 0.05}, radius=0.45, duration=3.0)
    wrong = Recording(channels=rec.channels, fs=rec.fs, speed=rec.speed, wheel_radius=0.46)
    f = _run(wrong)
    assert f.orders == ()
    assert any("would be order 22 if the rolling radius were 0.450 m" in w for w in f.warnings)
    # with the right radius the polygon is found
    assert [o.order for o in _run(rec).orders] == [22]


def _two_axles(phase_rear, amp_rear=0.03, order=3, seed=9):
    front = synth(harmonics={}, duration=3.0, seed=seed)
    rear = synth(harmonics={}, duration=3.0, seed=seed + 1)
    theta = np.cumsum(np.asarray(front.speed_series())) / front.fs / 0.46
    a = 1000.0 * 0.03
    x_f = front.channels["axlebox_1L"] + a * np.sin(order * theta + 0.4)
    x_r = rear.channels["axlebox_1L"] + 1000.0 * amp_rear * np.sin(order * theta + 0.4 + phase_rear)
    return Recording(channels={"axlebox_1L": x_f, "axlebox_2L": x_r}, fs=front.fs, speed=front.speed)


def test_track_irregularity_line_on_both_axles_is_not_a_polygon():
    # the trailing axle sees the same profile 2.5 m later: phase lag n b / R, same amplitude
    n = 3
    rec = _two_axles(-n * 2.5 / 0.46, order=n)
    f = analyze(rec, config=CFG, calibration=CAL)
    for c in f.channels:
        assert c.orders == ()
        assert any(e.rule == "track_fixed" for e in c.excluded)
    # polygons of the same order on both wheels, with unrelated phase: both reported
    f2 = analyze(_two_axles(2.0, amp_rear=0.02, order=n), config=CFG, calibration=CAL)
    assert [[o.order for o in c.orders] for c in f2.channels] == [[3], [3]]
    assert f2.channel("axlebox_2L").orders[0].amplitude_mm == pytest.approx(0.02, rel=0.1)


def test_speed_reading_one_percent_off_still_gives_the_order():
    # a GPS/tacho speed 1 % low: order 24 reads 24.24, inside the documented tolerance
    rec = synth(harmonics={24: 0.03}, speed_kmh=300.0, duration=3.0)
    off = Recording(channels=rec.channels, fs=rec.fs, speed=rec.mean_speed * 0.99)
    f = _run(off)
    assert [o.order for o in f.orders] == [24]
    assert f.orders[0].amplitude_mm == pytest.approx(0.03, rel=0.1)


def test_stop_at_the_end_of_the_record_is_trimmed():
    rec = synth(harmonics={14: 0.03}, duration=3.0)
    v = np.asarray(rec.speed_series()).copy()
    n = v.size
    v[int(0.8 * n):] = 0.0  # the train "stops": the last 20 % at standstill
    x = rec.channels["axlebox_1L"].copy()
    x[int(0.8 * n):] = np.random.default_rng(0).normal(size=n - int(0.8 * n))
    f = _run(Recording(channels={"axlebox_1L": x}, fs=rec.fs, speed=v))
    assert [o.order for o in f.orders] == [14]
    assert any("below 2.0 m/s" in w for w in f.warnings)


def test_saturated_sensor_is_warned_and_a_free_one_is_not():
    rec = synth(harmonics={20: 0.03}, duration=2.0)
    x = rec.channels["axlebox_1L"]
    full_scale = 0.8 * float(np.max(np.abs(x)))
    clipped = Recording(channels={"axlebox_1L": np.clip(x, -full_scale, full_scale)}, fs=rec.fs, speed=rec.speed)
    warned = [w for w in _run(clipped).warnings if w.startswith("sensor saturated")]
    assert warned and "lower bounds" in warned[0]
    # a free record written with 3 decimals (ties at the extreme are then possible, but rare)
    rounded = Recording(channels={"axlebox_1L": np.round(x, 3)}, fs=rec.fs, speed=rec.speed)
    assert not any(w.startswith("sensor saturated") for w in _run(rounded).warnings)
