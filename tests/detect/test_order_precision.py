"""A line is at its integer order within the precision of its peak (issue 22: a hump read as order 1).

The reference is statistical (and the scenario's truth), not the code's own output: for a sinusoid at an integer order in
white noise, a peak read beyond three of its sigmas should be rare (0.3 % for a Gaussian spread);
for a resonance's broadband hump peaking 0.07 of an order off the integer in a short record, the
peak sits where the response peaks, many sigmas off a strong line's precision.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal as sps

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.lines import order_spectrum_lines
from polywheel.detect.order_precision import OFF_ORDER_SIGMAS, order_sigma

CFG = AnalysisConfig(tf_picture=False)
RADIUS, FS = 0.46, 4000.0


def _off_sigmas(x: np.ndarray, speed: float, n: int, revs: float, speed_uncertainty: float) -> float | None:
    """Sigmas off order ``n`` of the order-``n`` candidate of ``x`` (None: no candidate)."""
    table = order_spectrum_lines(x, FS, np.full(x.size, speed), RADIUS, CFG)
    (c, *_) = [c for c in table.candidates if c.nearest == n] or [None]
    if c is None:
        return None
    return abs(c.order - n) / order_sigma(n, c.amplitude / c.floor, revs, speed_uncertainty)


def test_a_polygons_line_is_rarely_read_off_its_order():
    rng = np.random.default_rng(2026)
    z = []
    for _ in range(120):
        n, revs, speed = int(rng.integers(1, 31)), float(rng.uniform(7, 40)), float(rng.uniform(10, 80))
        f = n * speed / (2 * math.pi * RADIUS)
        t = np.arange(int(revs * 2 * math.pi * RADIUS / speed * FS)) / FS
        amp = float(np.exp(rng.uniform(math.log(0.3), math.log(5.0))))  # 0.3-5x the noise's RMS
        x = amp * np.sin(2 * math.pi * f * t + rng.uniform(0, 2 * math.pi)) + rng.normal(0.0, 1.0, t.size)
        if (s := _off_sigmas(x, speed, n, revs, speed_uncertainty=0.0)) is not None:  # the speed is exact
            z.append(s)
    assert len(z) > 80
    assert np.mean(np.array(z) > OFF_ORDER_SIGMAS) <= 0.02


def test_a_resonance_hump_beside_order_one_in_a_short_record_is_off_its_order():
    # white noise through a 5 %-damped mode at 1.07x the revolution rate, 9 revolutions at 45 km/h
    speed, revs = 12.5, 9.0
    f_rev = speed / (2 * math.pi * RADIUS)
    b, a = sps.iirpeak(1.07 * f_rev, Q=10.0, fs=FS)
    n_samples = int(revs / f_rev * FS)
    off, seen = 0, 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        x = sps.lfilter(b, a, rng.normal(0.0, 30.0, n_samples + 4000))[4000:] + rng.normal(0.0, 0.1, n_samples)
        s = _off_sigmas(x, speed, 1, revs, speed_uncertainty=CFG.speed_uncertainty)
        if s is not None:
            seen += 1
            off += s > OFF_ORDER_SIGMAS
    assert seen >= 10, "the hump is expected to pass as an order-1 candidate (else the test proves nothing)"
    # a random hump's peak falls anywhere in its band (0.1 of an order wide): about half of them sit
    # beyond three sigmas of order 1 (the window of integer orders, 1.5 bins, takes every one of them)
    assert off / seen >= 0.4


def test_a_round_wheels_order_one_hump_in_a_short_record_is_not_stated_its_polygon():
    # the simulator at 60 km/h for 2 s (12 revolutions): the track's long waves put a hump at order
    # 1 on the round 2L; only 3L has a polygon (order 7)
    from tests.detect.test_both_rails import _car_with_both_rails_corrugated

    f = analyze(_car_with_both_rails_corrugated(), config=CFG)
    firm = {(c.channel, o.order) for c in f.channels for o in c.orders if o.attribution == "wheel"}
    assert firm == {("axlebox_3L", 7)}


def test_order_sigma_rejects_impossible_inputs():
    for snr, revs in ((0.0, 10.0), (5.0, 0.0), (-1.0, 10.0)):
        with pytest.raises(ValueError, match="order_sigma"):
            order_sigma(1, snr, revs, 0.01)
    # the scale term: a 1 % speed error moves order 30 by 0.3 of an order, whatever the line's SNR
    assert order_sigma(30, 1e6, 50.0, 0.01) == pytest.approx(0.3, rel=1e-3)
