"""Track lines told from polygons with one channel or one wheelset's two axle boxes.

Recordings from the independent generator (``tests/validation/independent.py``,
no ``polywheel.dynamics``); the truth is the corrugation's wavelength and the
polygons put in.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.orders import angle_resample
from polywheel.detect.rules.track_wavelength import precise_order
from polywheel.io import Recording, WheelPosition
from validation.independent import generate, recording

CFG = AnalysisConfig(tf_picture=False)
R = 0.46


def _whole(lam: float, v_kmh: float, duration: float) -> tuple[float, float, float, float]:
    return (lam, 0.004, -60.0, v_kmh / 3.6 * duration + 60.0)


def test_precise_order_of_a_pure_line():
    # a line at order 12.37 over 40 revolutions (bins of 0.025): found to a small part of a bin
    fs, v = 5000.0, 30.0
    t = np.arange(int(40 * 2 * math.pi * R / v * fs)) / fs
    x = np.sin(2 * math.pi * 12.37 * v * t / (2 * math.pi * R) + 0.3)
    sig = angle_resample(x, fs, v, R)
    assert precise_order(sig, 12.35) == pytest.approx(12.37, abs=0.002)


def test_whole_record_corrugation_off_an_integer_order_is_the_tracks():
    # order 2 pi R / lambda = 19.80 along the whole record, round wheel, one channel
    lam = 2 * math.pi * R / 19.80
    sig = generate(speed_kmh=300.0, duration=3.0, fs=5000.0, corrugation=_whole(lam, 300.0, 3.0), seed=3)
    f = analyze(recording(sig), config=CFG).channels[0]
    assert [o.order for o in f.orders] == []
    hit = [e for e in f.excluded if e.rule == "track_wavelength"]
    assert hit and hit[0].order_estimate == pytest.approx(19.80, abs=0.02)
    mm = float(re.search(r"wavelength of ([0-9.]+) mm", hit[0].reason).group(1))
    assert mm == pytest.approx(lam * 1e3, rel=0.003)


def test_polygon_at_its_integer_order_is_kept():
    for order, speed in ((20, 300.0), (12, 200.0), (7, 120.0)):
        sig = generate(speed_kmh=speed, duration=3.0, fs=5000.0, polygon_mm={order: 0.03}, seed=order)
        f = analyze(recording(sig), config=CFG).channels[0]
        assert [o.order for o in f.orders] == [order], (order, speed, f.excluded)


def test_radius_uncertainty_widens_what_a_polygon_may_be():
    # with a radius known to 2 %, order 20 may sit 0.4 off: the 19.80 line cannot be told from a polygon
    lam = 2 * math.pi * R / 19.80
    sig = generate(speed_kmh=300.0, duration=3.0, fs=5000.0, corrugation=_whole(lam, 300.0, 3.0), seed=3)
    f = analyze(recording(sig), config=CFG.replace(radius_uncertainty=0.02)).channels[0]
    assert not any(e.rule == "track_wavelength" for e in f.excluded)


def test_left_right_pair_over_corrugated_rails():
    # both rails corrugated at order 13.90, a 12th-order polygon on 1L only
    lam = 2 * math.pi * R / 13.90
    chans = {}
    for k, (wheel, poly) in enumerate((("1L", {12: 0.03}), ("1R", {}))):
        sig = generate(speed_kmh=200.0, duration=3.0, fs=5000.0, polygon_mm=poly,
                       corrugation=_whole(lam, 200.0, 3.0), seed=40 + k)
        chans[f"axlebox_{wheel}"] = sig.acc
    rec = Recording(channels=chans, fs=5000.0, speed=200.0 / 3.6, wheel_radius=R,
                    positions={"axlebox_1L": WheelPosition(1, "L"), "axlebox_1R": WheelPosition(1, "R")})
    # radii measured (radius_uncertainty 0): 13.90 is no place for order 14 on either box
    f = analyze(rec, config=CFG.replace(radius_uncertainty=0.0))
    assert [o.order for o in f.channel("axlebox_1L").orders] == [12]
    assert [o.order for o in f.channel("axlebox_1R").orders] == []
    for c in f.channels:
        assert any(e.rule == "track_wavelength" and abs(e.order_estimate - 13.90) < 0.03 for e in c.excluded)
    # radii known to 0.6 % (the default): order 14 on a wheel 0.7 % smaller may sit there; the line may
    # stay, but as nobody's polygon (unresolved, improbable), and the polygon is 1L's
    f = analyze(rec, config=CFG)
    assert [o.order for o in f.channel("axlebox_1L").orders if o.attribution == "wheel" or o.confidence > 0.5] == [12]
    assert all(o.attribution == "unresolved" and o.confidence < 0.1 for c in f.channels for o in c.orders if o.order != 12)


def test_corrugation_stretch_says_where():
    # corrugation from 50 to 120 m of a 250 m run at order 16.0 (integer: only its stretch betrays it)
    lam = 2 * math.pi * R / 16.0
    sig = generate(speed_kmh=300.0, duration=3.0, fs=5000.0, corrugation=(lam, 0.006, 50.0, 120.0), seed=8)
    f = analyze(recording(sig), config=CFG).channels[0]
    assert [o.order for o in f.orders] == []
    hit = [e for e in f.excluded if e.rule == "corrugation_stretch"]
    assert hit
    x0, x1 = (float(v) for v in re.search(r"from about (\d+) to (\d+) m", hit[0].reason).groups())
    seg = CFG.segment_revolutions * 2 * math.pi * R  # the envelope's resolution along the track
    assert x0 == pytest.approx(50.0, abs=seg + 1.0)
    assert x1 == pytest.approx(120.0, abs=seg + 1.0)


def _two_wheel_pair() -> Recording:
    """Both rails corrugated at order 13.90; polygons of orders 9 and 12 on 1L, 7 on 1R: several judged lines."""
    lam = 2 * math.pi * R / 13.90
    chans = {}
    for k, (wheel, poly) in enumerate((("1L", {9: 0.03, 12: 0.03}), ("1R", {7: 0.03}))):
        sig = generate(speed_kmh=200.0, duration=3.0, fs=5000.0, polygon_mm=poly,
                       corrugation=_whole(lam, 200.0, 3.0), seed=40 + k)
        chans[f"axlebox_{wheel}"] = sig.acc
    return Recording(channels=chans, fs=5000.0, speed=200.0 / 3.6, wheel_radius=R,
                     positions={"axlebox_1L": WheelPosition(1, "L"), "axlebox_1R": WheelPosition(1, "R")})


def test_fastener_reference_is_read_once_per_channel(monkeypatch):
    """The distance scale's fine peak search runs once per channel, however many lines are judged; same findings."""
    import polywheel.detect.rules.track_wavelength as tw
    from polywheel.detect.evidence import ChannelContext

    rec = _two_wheel_pair()
    exact = CFG.replace(radius_uncertainty=0.0)  # radii measured: the 13.90 line is judged against order 14
    fastener_order = 2 * math.pi * R / CFG.geometry.fastener_spacing_m
    real = tw._precise_orders  # every fine peak search goes through it (precise_order too)
    calls: dict[int, list[float]] = {}
    alive = []  # the signals kept, so that no id is reused for another channel's

    def counted(sig, orders):
        if not any(s is sig for s in alive):
            alive.append(sig)
        calls.setdefault(id(sig), []).extend(orders)
        return real(sig, orders)

    monkeypatch.setattr(tw, "_precise_orders", counted)
    findings = analyze(rec, config=exact)
    assert len(calls) == 2  # one angle signal per channel
    for orders in calls.values():
        reference = [o for o in orders if abs(o / fastener_order - 1.0) <= tw.FASTENER_WINDOW]
        judged = [o for o in orders if abs(o / fastener_order - 1.0) > tw.FASTENER_WINDOW]
        assert len(reference) == 1 and len(judged) >= 2, orders
    assert [o.order for o in findings.channel("axlebox_1L").orders] == [9, 12]
    assert [o.order for o in findings.channel("axlebox_1R").orders] == [7]
    for c in findings.channels:
        assert any(e.rule == "track_wavelength" and abs(e.order_estimate - 13.90) < 0.03 for e in c.excluded)

    # the reference read again for every judged line (no memo) gives the same findings
    monkeypatch.setattr(ChannelContext, "memo", lambda self, key, compute: compute())
    calls.clear()
    assert analyze(rec, config=exact).to_dict() == findings.to_dict()
    assert all(sum(abs(o / fastener_order - 1.0) <= tw.FASTENER_WINDOW for o in orders) >= 2
               for orders in calls.values())


def test_fine_search_stays_within_its_reach():
    """``precise_order`` moves at most a bin and half a grid step from the order it searches around (its grid
    spans a bin either side; the parabola is clipped to half a step): what lets the rule keep a line that close
    to its polygon's order without the search. Lines anywhere between bins, noise or none."""
    import polywheel.detect.rules.track_wavelength as tw

    rng = np.random.default_rng(5)
    fs, v = 5000.0, 30.0
    for _ in range(40):
        n_rev = int(rng.integers(8, 60))
        t = np.arange(int(n_rev * 2 * math.pi * R / v * fs)) / fs
        line = rng.uniform(3.0, 30.0)
        x = np.sin(2 * math.pi * line * v * t / (2 * math.pi * R) + rng.uniform(0, 6)) + rng.uniform(0, 3) * (
            rng.standard_normal(t.size))
        sig = angle_resample(x, fs, v, R)
        centre = line + rng.uniform(-2.0, 2.0) / sig.n_revs
        assert abs(precise_order(sig, centre) - centre) <= tw._search_reach(sig.n_revs)
