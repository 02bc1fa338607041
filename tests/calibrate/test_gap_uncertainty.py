"""A measured calibration's uncertainty widens between measured lines far apart.

Synthetic pairs from the frequency-domain model times a known 4 dB ripple over log frequency (as in
``test_correction_size.py``), with every pair between 120 and 260 Hz removed: the table there is
only the trend of its neighbours, off the truth by several dB, while the cross-validated error is
read at the measured lines only. The stated uncertainty must grow with the distance from the nearest
measured line (at the calibration's extrapolation rate, 7.3 dB per octave, measured on the shipped
table), so that the errors in the gap stay within the multiple of it that the ripple's slope allows;
the report must name the gap.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tests.calibrate.test_correction_size import RADIUS, _pairs, _ripple_db

from polywheel.calibration.fit import fit_calibration, frequency_gaps
from polywheel.calibration.model import EXTRAPOLATION_DB_PER_OCTAVE, Calibration
from polywheel.calibration.receptance import PhysicalParameters, transfer_matrix
from polywheel.params import default_parameters

GAP_HZ = (120.0, 260.0)


def _frequency(pair: tuple) -> float:
    return pair[2] * pair[3] / 3.6 / (2 * math.pi * RADIUS)


@pytest.fixture(scope="module")
def gapped() -> tuple[Calibration, object]:
    kept = [p for p in _pairs(4.0, seed=1) if not GAP_HZ[0] < _frequency(p) < GAP_HZ[1]]
    return fit_calibration(kept, default_parameters(), fit_parameters=("unsprung_mass", "pad_stiffness"))


def _errors_in_gap(cal: Calibration) -> tuple[np.ndarray, np.ndarray]:
    """|table - truth| (dB) and the stated uncertainty at orders 4-28, 100-300 km/h, inside the gap."""
    p = default_parameters()
    orders = np.arange(4, 29, dtype=float)
    errs, stated = [], []
    for speed in (100.0, 150.0, 200.0, 250.0, 300.0):
        acc, _ = transfer_matrix(orders, np.full(orders.size, speed), p, PhysicalParameters.from_parameters(p),
                                 du=0.024, kmax=60.0)
        f = orders * speed / 3.6 / (2 * math.pi * RADIUS)
        want = np.abs(acc[:, 0, 0]) * 10 ** (_ripple_db(f, 4.0) / 20)
        got = np.asarray([cal.sensitivity_at(int(o), speed) for o in orders])
        inside = (f > GAP_HZ[0]) & (f < GAP_HZ[1])
        errs += list(np.abs(20 * np.log10(got / want))[inside])
        stated += list(np.asarray(cal.uncertainty_db_at_orders(orders, speed))[inside])
    return np.asarray(errs), np.asarray(stated)


def test_the_uncertainty_in_a_gap_between_measured_lines_covers_the_tables_error(gapped):
    cal, report = gapped
    errs, stated = _errors_in_gap(cal)
    assert errs.max() > 3.0  # the gap matters: the trend misses the ripple there
    # the ripple changes by up to depth * 2 pi ln 2 / ln 2.4 = 19.9 dB per octave, 2.7 times the rate the
    # uncertainty grows at: the error a distance d from a measured line is within about that multiple
    steepest = 4.0 * 2 * math.pi * math.log(2) / math.log(2.4)
    assert np.max(errs / stated) < steepest / EXTRAPOLATION_DB_PER_OCTAVE + 0.3
    # the same table with its cross-validated error alone (what it stated before) misses by far more
    unc = cal.metadata["uncertainty_db"]
    assert np.max(errs / unc) > 5.0
    # next to a measured line the stated uncertainty is the cross-validated one
    measured = cal.metadata["measured_frequencies_hz"]
    f0 = measured[len(measured) // 2]
    order = f0 * 2 * math.pi * RADIUS * 3.6 / 200.0
    assert cal.uncertainty_db(order, 200.0) == pytest.approx(unc, abs=1e-9)


def test_the_report_names_the_gap(gapped):
    _, report = gapped
    named = [w for w in report.warnings if "without a line" in w]
    assert len(named) == 1
    low, high = (float(x) for x in named[0].split("leave ")[1].split(" Hz")[0].split("-"))
    assert low <= GAP_HZ[0] and high >= GAP_HZ[1] and high / low < 2.6


def test_frequency_gaps_middle_term_and_order():
    gaps = frequency_gaps([100.0, 110.0, 400.0, 420.0, 1600.0], min_extra_db=1.5)
    assert [(a, b) for a, b, _ in gaps] == [(420.0, 1600.0), (110.0, 400.0)]
    assert gaps[1][2] == pytest.approx(EXTRAPOLATION_DB_PER_OCTAVE * math.log2(400 / 110) / 2)
    assert frequency_gaps([100.0, 120.0, 140.0]) == []


def test_bad_measured_frequencies_are_named():
    cal, _ = fit_calibration(_pairs(0.0, seed=2), default_parameters(), fit_parameters=("unsprung_mass",))
    meta = {**cal.metadata, "measured_frequencies_hz": [100.0, float("nan")]}
    bad = Calibration(cal.orders, cal.speeds_kmh, cal.sensitivity, wheel_radius_m=RADIUS, metadata=meta)
    with pytest.raises(ValueError, match="measured_frequencies_hz"):
        bad.uncertainty_db(10, 200.0)
