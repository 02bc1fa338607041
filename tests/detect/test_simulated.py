"""The detector on our simulator's recordings (truth: the scenario's polygons).

Every recording has Chinese track irregularity and sensor noise. The full
coupled car is simulated (8 axle boxes); to save time, two wheels on
different bogies carry polygons in one run (bogies do not talk to each
other; within a bogie the cross-talk separation is tested separately).
"""

from __future__ import annotations

import functools
import math

import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.dynamics import Scenario, simulate
from polywheel.excitation.track import Corrugation
from polywheel.params import Harmonic

CFG = AnalysisConfig(tf_picture=False)
DURATION = 3.0


@functools.lru_cache(maxsize=64)
def _sim(polys: tuple, speed: float, seed: int = 1, duration: float = DURATION, **kw):
    polygons = {w: tuple(Harmonic(n, a * 1e-3, phase=0.3 * n) for n, a in hs) for w, hs in polys}
    kw = dict(kw)
    if "wheel_radii" in kw:
        kw["wheel_radii"] = dict(kw["wheel_radii"])
    sc = Scenario(speed_kmh=speed, duration=duration, polygons=polygons,
                  track_irregularity="chinese", noise_rms=0.5, seed=seed, **kw)
    return simulate(sc)


def _check(findings, truth: dict[str, dict[int, float]]):
    for c in findings.channels:
        wheel = c.channel.removeprefix("axlebox_")
        want = truth.get(wheel, {})
        got = {o.order: o.amplitude_mm for o in c.orders}
        assert sorted(got) == sorted(want), f"{c.channel}: orders {sorted(got)} != {sorted(want)}"
        for n, a in want.items():
            assert got[n] == pytest.approx(a, rel=0.10), f"{c.channel} order {n}: {got[n]} vs {a} mm"


# (order, amplitude_mm, speed) pairs; each run carries two: one on 1L, one on 3R
SUBSET = [
    ((24, 0.02), (6, 0.10), 300.0),
    ((20, 0.05), (3, 0.10), 350.0),
    ((12, 0.01), (25, 0.10), 200.0),
    ((17, 0.10), (9, 0.05), 250.0),
    ((2, 0.05), (14, 0.01), 300.0),
    # order 1: 2.9 m of track, under the irregularity until the rail's axles cancel it
    ((1, 0.01), (16, 0.05), 250.0),
    ((1, 0.05), (19, 0.01), 350.0),
]


@pytest.mark.parametrize(("a", "b", "speed"), SUBSET)
def test_single_orders_subset(a, b, speed):
    rec = _sim((("1L", (a,)), ("3R", (b,))), speed, seed=int(speed) + a[0])
    _check(analyze(rec, config=CFG), {"1L": {a[0]: a[1]}, "3R": {b[0]: b[1]}})


def test_seed_number_24th_order_at_300():
    f = analyze(_sim((("1L", ((24, 0.02),)),), 300.0), config=CFG).channel("axlebox_1L")
    assert [o.order for o in f.orders] == [24]
    assert f.orders[0].frequency_hz == pytest.approx(691.9, abs=0.2)
    assert f.orders[0].roughness_db == pytest.approx(23.0, abs=1.0)


def test_fig11_case_orders_1_23_24_at_321():
    # the seed's Fig. 11 (real wheel, ref. 27): lines at 31, 710, 740 Hz = orders 1, 23, 24
    truth = {1: 0.10, 23: 0.03, 24: 0.05}
    rec = _sim((("1L", tuple(truth.items())),), 321.0, seed=11)
    f = analyze(rec, config=CFG)
    _check(f, {"1L": truth})
    freqs = {o.order: o.frequency_hz for o in f.channel("axlebox_1L").orders}
    assert freqs[1] == pytest.approx(31, abs=0.5)
    assert freqs[23] == pytest.approx(710, abs=2)
    assert freqs[24] == pytest.approx(740, abs=2)


@pytest.mark.parametrize("truth", [{8: 0.05, 21: 0.02}, {4: 0.10, 13: 0.03, 22: 0.02}])
def test_simultaneous_orders(truth):
    rec = _sim((("2R", tuple(truth.items())),), 280.0, seed=len(truth))
    _check(analyze(rec, config=CFG), {"2R": truth})


def test_round_wheels_report_nothing():
    # 20 round-wheel channels: 8 axle boxes x 2 runs + 4 from a third (different seeds, speeds)
    n = 0
    for seed, speed in ((21, 200.0), (22, 270.0), (23, 350.0)):
        f = analyze(_sim((), speed, seed=seed, duration=2.0), config=CFG)
        for c in f.channels:
            assert c.orders == (), f"round wheel {c.channel} at {speed} km/h: {c.orders}"
            n += 1
    assert n >= 20


def test_crosstalk_within_bogie_is_attributed():
    # a strong polygon on 1L shows on 1R (wheelset) and 2L (rail); only 1L is reported,
    # and a genuine weaker one of another order on 2L is kept
    rec = _sim((("1L", ((22, 0.10),)), ("2L", ((10, 0.03),))), 300.0, seed=5)
    f = analyze(rec, config=CFG)
    _check(f, {"1L": {22: 0.10}, "2L": {10: 0.03}})
    assert any(e.rule == "crosstalk" and "wheel 1L" in e.reason for e in f.channel("axlebox_2L").excluded)


def test_same_order_on_two_wheels_of_a_bogie():
    rec = _sim((("1L", ((24, 0.04),)), ("2L", ((24, 0.02),))), 300.0, seed=6)
    _check(analyze(rec, config=CFG), {"1L": {24: 0.04}, "2L": {24: 0.02}})


def test_corrugation_near_integer_order_not_reported():
    # wavelength 2 pi R / 19.97: within 0.03 of order 20, over 25 m of a 250 m run
    lam = 2 * math.pi * 0.46 / 19.97
    corr = Corrugation(wavelength=lam, amplitude=0.02e-3, start=100.0, length=25.0)
    rec = _sim((("1L", ((11, 0.03),)),), 300.0, seed=7, corrugation=corr)
    f = analyze(rec, config=CFG)
    _check(f, {"1L": {11: 0.03}})
    codes = [e.rule for e in f.channel("axlebox_1L").excluded if abs((e.order_estimate or 0) - 20) < 0.3]
    assert codes and codes[0] == "corrugation_stretch"


def test_corrugation_over_the_whole_record_on_another_vehicle():
    # corrugation at order 19.97 along the whole run (both rails), on a car whose axles are
    # 2.7 m and bogies 19 m apart (the settings say 2.5 / 17.5 m): every wheel sees the line,
    # in phase once the axle delays measured from the track are removed
    from polywheel.params import ParameterSet, VehicleParams

    params = ParameterSet(vehicle=VehicleParams(half_wheelbase=1.35, half_bogie_distance=9.5))
    corr = Corrugation(wavelength=2 * math.pi * 0.46 / 19.97, amplitude=0.005e-3, start=-60.0, length=600.0)
    rec = _sim((("1L", ((11, 0.03),)),), 300.0, seed=7, corrugation=corr, params=params)
    f = analyze(rec, config=CFG)
    _check(f, {"1L": {11: 0.03}})
    assert any(e.rule == "track_fixed" for e in f.channel("axlebox_3R").excluded)


@pytest.mark.parametrize(
    "kw",
    [{"track_irregularity": "german-high", "rail_roughness": True},
     {"speed_profile_kmh": ((0.0, 136.0), (2.0, 184.0))}],
    ids=["german-high + rail roughness", "ramp"],
)
def test_polygon_with_its_crosstalk_is_not_taken_for_a_track_line(kw):
    # regressions of the track-fixed rule: a polygon and its cross-talk on the rail's other
    # axle boxes happened to line up in phase; the amplitudes (one wheel far above) say polygon
    polygons = {"1L": (Harmonic(2, 0.03e-3, phase=1.4),), "3R": (Harmonic(14, 0.03e-3, phase=9.8),)}
    kw = {"track_irregularity": "chinese", **kw}
    rec = simulate(Scenario(speed_kmh=160.0, duration=2.0, polygons=polygons, noise_rms=0.5, seed=101, **kw))
    _check(analyze(rec, config=CFG), {"1L": {2: 0.03}, "3R": {14: 0.03}})


def test_tone_on_every_channel_at_an_order_frequency_is_not_a_polygon():
    # mains-type pickup: one 3 m/s² tone, in phase on all 8 channels (gains within 20 %), put
    # exactly on order 2 at 300 km/h where a constant speed cannot tell it from a polygon
    import numpy as np

    from polywheel.io import Recording

    rec = _sim((("1L", ((11, 0.03),)),), 300.0, seed=9)
    f0 = 2 * 300 / 3.6 / (2 * math.pi * 0.46)
    t = np.arange(rec.channels["axlebox_1L"].size) / rec.fs
    gains = np.random.default_rng(0).uniform(0.8, 1.2, len(rec.channels))
    channels = {n: x + 3.0 * g * np.sin(2 * math.pi * f0 * t + 0.4)
                for (n, x), g in zip(rec.channels.items(), gains, strict=True)}
    hum = Recording(channels=channels, fs=rec.fs, speed=rec.speed, wheel_radius=rec.wheel_radius,
                    positions=rec.positions)
    f = analyze(hum, config=CFG)
    _check(f, {"1L": {11: 0.03}})
    assert all(any(e.rule == "common_mode" and "all 8 channels" in e.reason for e in c.excluded) for c in f.channels)


def test_same_order_on_every_wheel_of_a_rail_is_kept():
    # fleet-wide polygonisation: order 20 on all four wheels of the left rail (the phases,
    # fixed to each wheel, do not line up with the axle delays as a track line's would)
    truth = {"1L": 0.04, "2L": 0.02, "3L": 0.03, "4L": 0.025}
    rec = _sim(tuple((w, ((20, a),)) for w, a in truth.items()), 300.0, seed=12)
    _check(analyze(rec, config=CFG), {w: {20: a} for w, a in truth.items()})


def test_speed_ramp_with_speed_channel():
    # ±10 % ramp around 300 km/h within the record
    rec = _sim((("1L", ((18, 0.05),)),), 300.0, seed=8, speed_profile_kmh=((0.0, 270.0), (DURATION, 330.0)))
    assert rec.speed is not None and not isinstance(rec.speed, float)
    _check(analyze(rec, config=CFG), {"1L": {18: 0.05}})


def test_speed_ramp_past_loss_of_contact():
    # 0.10 mm at order 24 on a 300 -> 350 km/h ramp: past loss of contact in every segment,
    # each segment inverted through the large-amplitude table at its own speed
    rec = _sim((("1L", ((24, 0.10),)),), 325.0, seed=55, speed_profile_kmh=((0.0, 300.0), (DURATION, 350.0)))
    f = analyze(rec, config=CFG)
    _check(f, {"1L": {24: 0.10}})
    assert f.channel("axlebox_1L").orders[0].severity == "critical"


def _grid_pairs():
    # orders 1..25 in 13 runs: n on 1L with n + 13 on 3R (n = 1..12), and 13 alone
    return [((n,), (n + 13,)) for n in range(1, 13)] + [((13,), ())]


@pytest.mark.slow
@pytest.mark.parametrize("speed", [200.0, 250.0, 300.0, 350.0])
@pytest.mark.parametrize("amp", [0.01, 0.05, 0.10])
def test_full_grid(speed, amp):
    """Orders 1-25 x 4 speeds x 3 amplitudes: the issue's envelope, everywhere.

    The right order every time, amplitude within 10 % of truth, no extra order
    on any of the 8 channels. Order 1 relies on the track cancellation across
    the rail's axles, 0.10 mm at orders 21-25 and 300-350 km/h (past loss of
    contact) on the calibration's large-amplitude table; both are asserted
    here, with severity "critical" past loss of contact.
    """
    from polywheel.detect import default_calibration

    cal = default_calibration()
    failures = []
    for a_orders, b_orders in _grid_pairs():
        polys = [("1L", tuple((n, amp) for n in a_orders))]
        if b_orders:
            polys.append(("3R", tuple((n, amp) for n in b_orders)))
        rec = _sim(tuple(polys), speed, seed=int(speed) + a_orders[0], duration=DURATION)
        truth = {w: {n: amp for n, _ in hs} for w, hs in polys}
        f = analyze(rec, config=CFG)
        for c in f.channels:
            want = truth.get(c.channel.removeprefix("axlebox_"), {})
            got = {o.order: o for o in c.orders}
            extra = set(got) - set(want)
            if extra:
                failures.append(f"{c.channel}: extra orders {sorted(extra)}")
            for n, a in want.items():
                if n not in got:
                    failures.append(f"{c.channel}: order {n} missed")
                    continue
                o = got[n]
                if abs(o.amplitude_mm / a - 1) > 0.10:
                    failures.append(f"{c.channel} order {n}: {o.amplitude_mm} mm vs {a}")
                if cal.sensitivity_at(n, speed) * a >= cal.contact_loss_at(n, speed) and o.severity != "critical":
                    failures.append(f"{c.channel} order {n} past loss of contact reported {o.severity}")
    assert not failures, "; ".join(failures)


def test_worn_wheel_radius():
    # 1L worn to 0.43 m (the recording carries its radius): the right order, the amplitude
    # from the calibration read at the same frequency, and no fastener sidebands (20 ± 4.16)
    # reported as orders 16 and 24
    rec = _sim((("1L", ((20, 0.05),)),), 300.0, seed=4, wheel_radii=(("1L", 0.43),))
    assert rec.wheel_radius["axlebox_1L"] == pytest.approx(0.43)
    f = analyze(rec, config=CFG)
    _check(f, {"1L": {20: 0.05}})
    c = f.channel("axlebox_1L")
    assert c.orders[0].frequency_hz == pytest.approx(20 * 300 / 3.6 / (2 * math.pi * 0.43), rel=1e-3)
    assert any(e.rule == "sideband" for e in c.excluded)
