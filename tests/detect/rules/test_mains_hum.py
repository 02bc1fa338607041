"""``mains_hum``: a supply harmonic on an integer order, told by the rest of its family.

Truth: tones put into the record at known frequencies (the independent one-wheel generator's
``tones``, or sines in noise). At a constant speed where 100 Hz is order 15 (and 50 and 150 Hz
orders 7.5 and 22.5), a round wheel with 50/100/150 Hz hum must state no order (issue 22, one
channel: hum on a whole order was 4 of 10 to 16 false lines of each family); a polygon's line at
100 Hz with no hum, or with its own second harmonic, is kept.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tests.validation import independent as ind

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.rules.fixed_frequency import time_spectrum
from polywheel.detect.rules.mains_hum import supply_harmonic

CFG = AnalysisConfig(tf_picture=False)
RADIUS = 0.46
#: 100 Hz on order 15 (the rotation at 6.667 Hz)
SPEED_KMH = 3.6 * (100.0 / 15) * 2 * math.pi * RADIUS
HUM = {50.0: 2.0, 100.0: 1.5, 150.0: 1.5}


def _spectrum(tones: dict[float, float], seed: int = 0, fs: float = 5000.0, duration: float = 2.0):
    rng = np.random.default_rng(seed)
    t = np.arange(int(fs * duration)) / fs
    x = rng.normal(0.0, 0.5, t.size)
    for f, a in tones.items():
        x += a * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    return time_spectrum(x, fs)


def test_supply_harmonic_needs_the_family_off_the_wheels_orders():
    spec = _spectrum(HUM)
    f0, k, family = supply_harmonic(100.0, 15, spec)  # 50 and 150 Hz on orders 7.5 and 22.5
    assert (k, family) == (2, [1, 3]) and f0 == pytest.approx(50.0, abs=0.01)
    # on order 14, 50 and 150 Hz are orders 7 and 21: a wheel's own lines could make the family
    assert supply_harmonic(100.0, 14, spec) is None
    assert supply_harmonic(100.0, 15, _spectrum({100.0: 1.5})) is None  # the line alone
    assert supply_harmonic(100.0, 15, _spectrum({100.0: 1.5, 200.0: 1.0})) is None  # with its own harmonic
    assert supply_harmonic(103.0, 15, _spectrum({51.5: 2.0, 103.0: 1.5, 154.5: 1.5})) is None  # 3 % off 50 Hz
    # the supply frequency itself: its harmonics are its own harmonics, on the wheel's orders too
    assert supply_harmonic(16.7, 4, _spectrum({16.7: 2.0, 33.4: 1.0, 50.1: 2.0})) is None


def test_railway_hum_and_its_shared_harmonics():
    railway = {50.0 / 3: 2.0, 100.0 / 3: 1.0, 50.0: 2.0}
    f0, k, family = supply_harmonic(100.0 / 3, 3, _spectrum(railway))  # 16.7 Hz on order 1.5
    assert (k, family) == (2, [1]) and f0 == pytest.approx(50.0 / 3, abs=0.01)  # 50 Hz is no evidence of 16.7
    # 50 Hz hum's line is harmonic 2 of 25 Hz: a line at 7 x 25 Hz beside it is no 25 Hz hum
    assert supply_harmonic(175.0, 18, _spectrum({50.0: 2.0, 175.0: 3.0})) is None
    assert supply_harmonic(175.0, 18, _spectrum({25.0: 2.0, 175.0: 3.0}))[1] == 7


def _analysed(polygon_mm: dict[int, float], tones: dict[float, float]) -> list[int]:
    sig = ind.generate(speed_kmh=SPEED_KMH, duration=3.0, fs=5000.0, radius=RADIUS, polygon_mm=polygon_mm,
                       tones=tones, noise_rms=0.5, seed=4)
    f = analyze(ind.recording(sig, radius=RADIUS), config=CFG)
    return [o.order for o in f.channels[0].orders]


def test_round_wheel_with_hum_on_an_order_states_nothing():
    assert _analysed({}, HUM) == []


def test_polygon_beside_the_hum_is_kept():
    assert _analysed({7: 0.04}, HUM) == [7]


def test_polygon_on_100_hz_without_hum_is_kept():
    assert _analysed({15: 0.04}, {}) == [15]
    # with a line at its second harmonic's frequency (order 30, 200 Hz): no family of a supply
    assert _analysed({15: 0.04}, {200.0: 1.0}) == [15, 30]
