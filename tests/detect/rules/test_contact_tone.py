"""``contact_tone``: the Hertz contact's sum, difference and third-order tones (issue 22, single channel).

Expected values: the Fourier coefficients of ``(1 + e_n cos n + e_m cos m)^1.5`` by quadrature
(the force the contact makes when it takes the whole of both polygons), against the sizes
``a_n a_m / (4 delta0)`` and ``a_n^2 a_m / (8 delta0^2)`` (an upper bound) of the rule; on
chain4 (nonlinear Hertz contact integrated in time, not this package's model), a record whose sum
tone was stated as a polygon, and on the independent model three adjacent polygons kept.
"""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from tests.validation import independent as ind

from polywheel.calibration.model import default_calibration
from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.findings import OrderFinding
from polywheel.detect.rules import contact_tone as ct
from polywheel.detect.rules.contact_harmonic import static_compression
from polywheel.io import Recording

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "validation"))
chain4 = importlib.import_module("chain4")  # by its file's name, as the benchmarks: one numba cache

DELTA0_MM = static_compression(default_calibration()) * 1e3


def _line(order: int, mm: float) -> OrderFinding:
    return OrderFinding(order=order, frequency_hz=10.0 * order, amplitude_mm=mm, roughness_db=20.0,
                        acceleration_ms2=1.0, severity="low")


def _hertz_coefficient(k: int, n: int, m: int, e_n: float, e_m: float) -> float:
    """|k-th Fourier coefficient| of ``(1 + e_n cos(n t) + e_m cos(m t))^1.5`` (F / F0)."""
    t = (np.arange(4096) + 0.5) * (2 * math.pi / 4096)
    f = (1 + e_n * np.cos(n * t) + e_m * np.cos(m * t)) ** 1.5
    return float(abs(2 * np.mean(f * np.exp(-1j * k * t))))


@pytest.mark.parametrize("k", [7 + 12, 12 - 7])
def test_the_sum_and_difference_tone_is_the_quadratic_term_of_the_hertz_law(k):
    a7, a12 = 0.004, 0.003  # mm: small against delta0, so the quadratic term is all
    force = _hertz_coefficient(k, 7, 12, a7 / DELTA0_MM, a12 / DELTA0_MM)
    # a force F_k over F0 is the roughness F_k delta0 / (1.5 F0) on the contact's linear stiffness
    assert ct.tone_size_mm(k, _line(7, a7), _line(12, a12), DELTA0_MM) == pytest.approx(
        force * DELTA0_MM / 1.5, rel=0.02)


@pytest.mark.parametrize(("k", "n", "m"), [(2 * 12 - 7, 12, 7), (2 * 7 + 12, 7, 12), (abs(2 * 7 - 12), 7, 12)])
def test_the_third_order_size_bounds_the_hertz_laws_cubic_term(k, n, m):
    a_n, a_m = 0.004, 0.003
    direct = _hertz_coefficient(k, n, m, a_n / DELTA0_MM, a_m / DELTA0_MM) * DELTA0_MM / 1.5
    # the cubic term alone (a contact that takes the whole polygons) is 1/4 of the bound, which adds
    # the tones' own compressions at most
    size = ct.tone_size_mm(k, _line(n, a_n), _line(m, a_m), DELTA0_MM)
    assert size == pytest.approx(4 * direct, rel=0.03)


def test_no_tone_exceeds_the_static_loads_force():
    largest = ct.MAX_TONE_FORCE * DELTA0_MM / 1.5
    assert ct.tone_size_mm(15, _line(7, 0.5), _line(8, 0.5), DELTA0_MM) == pytest.approx(largest)


def test_tones_of_excludes_the_weakest_of_a_triple_and_no_tone_is_a_parent():
    lines = [_line(8, 0.5), _line(7, 0.15), _line(15, 0.03), _line(38, 0.004)]
    got = ct.tones_of(lines, DELTA0_MM)
    assert sorted(got) == [15]
    assert "orders 8 (0.5 mm) and 7 (0.15 mm)" in got[15]
    # 38 = 2 x 15 + 8 is a tone only of the excluded 15: kept


def test_every_pair_that_makes_the_tone_adds_to_it():
    # three adjacent polygons make order 1 twice (29 - 28 and 30 - 29): with the polygons in phase
    # (the largest tone) the contact's force there is the sum of the two products
    a = {28: 0.004, 29: 0.006, 30: 0.003}
    t = (np.arange(8192) + 0.5) * (2 * math.pi / 8192)
    force = (1 + sum(mm / DELTA0_MM * np.cos(n * t) for n, mm in a.items())) ** 1.5
    tone = float(abs(2 * np.mean(force * np.exp(-1j * t)))) * DELTA0_MM / 1.5
    parents = [_line(n, mm) for n, mm in a.items()]
    largest_pair = ct.tone_size_mm(1, parents[1], parents[0], DELTA0_MM)
    assert largest_pair < 0.75 * tone  # one pair alone would not explain a line of 0.9 x the tone
    assert sorted(ct.tones_of([*parents, _line(1, 0.97 * tone)], DELTA0_MM)) == [1]
    assert "1 more pair" in ct.tones_of([*parents, _line(1, 0.97 * tone)], DELTA0_MM)[1]
    assert ct.tones_of([*parents, _line(1, 1.03 * tone)], DELTA0_MM) == {}


@pytest.mark.parametrize("lines", [
    [_line(8, 0.05), _line(7, 0.05), _line(15, 0.03)],  # the tone would be 0.0095 mm
    [_line(8, 0.5), _line(7, 0.03), _line(15, 0.03)],  # as strong as the weaker of the two
    [_line(7, 0.5), _line(14, 0.01)],  # a harmonic: contact_harmonic's
    [_line(20, 0.3), _line(19, 0.17), _line(18, 0.06)],  # over the largest tone the contact makes
])
def test_tones_of_keeps(lines):
    assert ct.tones_of(lines, DELTA0_MM) == {}
    assert ct.tones_of(lines, DELTA0_MM, margin=0.0) == {}


def test_a_sum_tone_of_the_nonlinear_contact_is_not_stated():
    # chain4 record 84 of benchmarks/single_channel_families.py: orders 5 (0.049 mm) and 8 (0.068 mm)
    # at 337 km/h. Order 13 (0.030 mm) was stated: the Hertz contact's sum tone
    sig = chain4.generate(speed_kmh=336.778, duration=2.0, fs=5000.0, radius=0.43579, polygon_mm={8: 0.0677, 5: 0.0485},
                          noise_rms=1.39, seed=886535240)
    rec = Recording(channels={"axlebox_1L": sig.acc}, fs=sig.fs, speed=sig.speed_mps, wheel_radius=0.43608)
    (c,) = analyze(rec, config=AnalysisConfig(tf_picture=False)).channels
    assert [o.order for o in c.orders] == [5, 8]
    assert [x.rule for x in c.excluded if x.order_estimate == 13.0] == [ct.CODE]


def test_three_adjacent_polygons_are_all_stated():
    # independent record 1042 (linear: no tones): orders 8, 9, 10 at 0.036, 0.073, 0.021 mm; 10 is
    # 2 x 9 - 8, and the contact would make 0.005 mm there
    sig = ind.generate(speed_kmh=107.610, duration=2.0, fs=5000.0, radius=0.46185,
                       polygon_mm={8: 0.0357, 9: 0.0725, 10: 0.0207}, noise_rms=1.77, seed=1212485714)
    rec = Recording(channels={"axlebox_1L": sig.acc}, fs=sig.fs, speed=sig.speed_mps, wheel_radius=0.46270)
    (c,) = analyze(rec, config=AnalysisConfig(tf_picture=False)).channels
    assert [o.order for o in c.orders] == [8, 9, 10]
