"""The smooth correction over frequency: its form (coefficients, stiffness) is chosen by cross-validation.

Synthetic pairs from the frequency-domain model itself (default vehicle) times a known ripple in
dB over log frequency, the kind a mode the physical model lacks leaves (on the modal car model:
-5 dB at 400 Hz, +6 dB at 600 Hz). The stiff five-coefficient spline cannot follow a ripple of a
period of a factor 1.6 in frequency; the cross-validation must take a finer form, and the table must
then hold the ripple at frequencies no pair was measured at. Pairs with no ripple get no correction
worth the name.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.calibration import fit
from polywheel.calibration.fit import CORRECTION_FORMS, fit_calibration
from polywheel.calibration.receptance import WHEEL_NAMES, PhysicalParameters, transfer_matrix
from polywheel.params import default_parameters

RADIUS = 0.46


def _ripple_db(f: np.ndarray | float, depth_db: float) -> np.ndarray | float:
    return depth_db * np.sin(2 * math.pi * np.log(f) / math.log(2.4))


def _pairs(depth_db: float, seed: int) -> list[tuple]:
    rng = np.random.default_rng(seed)
    cells = []
    for r in range(12):
        speed = float(rng.uniform(80.0, 320.0))
        for order in rng.choice(np.arange(3, 31), size=6, replace=False):
            cells.append((f"run{r}", int(order), speed, WHEEL_NAMES[int(rng.integers(0, 8))]))
    p = default_parameters()
    acc, _ = transfer_matrix(np.asarray([c[1] for c in cells], float), np.asarray([c[2] for c in cells], float), p,
                             PhysicalParameters.from_parameters(p), du=0.024, kmax=60.0)
    out = []
    for i, (rec, order, speed, wheel) in enumerate(cells):
        j = WHEEL_NAMES.index(wheel)
        f = order * speed / 3.6 / (2 * math.pi * RADIUS)
        db = float(_ripple_db(f, depth_db)) + rng.normal(0.0, 0.2)  # 0.2 dB of measurement scatter
        out.append((rec, wheel, order, speed, RADIUS, abs(acc[i, j, j]) * 0.02 * 10 ** (db / 20), 0.02))
    return out


def _table_error_db(cal, depth_db: float) -> float:
    """RMS (dB) of the table against the rippled truth, over orders 4-28 at 100-300 km/h."""
    p = default_parameters()
    truth = cal.metadata["params"]  # the starting vehicle: the default one
    assert truth["vehicle"]["wheel_radius"] == pytest.approx(RADIUS)
    orders = np.arange(4, 29, dtype=float)
    errs = []
    for speed in (100.0, 140.0, 200.0, 250.0, 300.0):
        acc, _ = transfer_matrix(orders, np.full(orders.size, speed), p, PhysicalParameters.from_parameters(p),
                                 du=0.024, kmax=60.0)
        f = orders * speed / 3.6 / (2 * math.pi * RADIUS)
        want = np.abs(acc[:, 0, 0]) * 10 ** (_ripple_db(f, depth_db) / 20)
        got = np.asarray([cal.sensitivity_at(int(o), speed) for o in orders])
        errs.append(20 * np.log10(got / want))
    return float(np.sqrt(np.mean(np.square(errs))))


def test_a_ripple_takes_a_finer_form_than_the_stiff_one_and_the_table_follows_it(monkeypatch):
    pairs = _pairs(4.0, seed=1)
    cal, report = fit_calibration(pairs, default_parameters(), fit_parameters=("unsprung_mass", "pad_stiffness"))
    by_form = report.correction["cv_error_by_form_db"]
    stiff = "{}/{:g}/{:g}".format(*CORRECTION_FORMS[0])
    assert report.correction["applied"] and len(report.correction["coefficients_db"]) > CORRECTION_FORMS[0][0]
    assert min(by_form.values()) < by_form[stiff]
    assert report.cv_error_db < 0.5 * report.cv_error_physical_db
    # the 4 dB ripple is 2.8 dB RMS: mostly followed, where the stiff form alone leaves most of it
    assert _table_error_db(cal, 4.0) < 1.5
    monkeypatch.setattr(fit, "CORRECTION_FORMS", CORRECTION_FORMS[:1])
    stiff_cal, _ = fit_calibration(pairs, default_parameters(), fit_parameters=("unsprung_mass", "pad_stiffness"))
    assert _table_error_db(stiff_cal, 4.0) > 2.2


def test_no_ripple_no_correction_worth_the_name():
    cal, report = fit_calibration(_pairs(0.0, seed=2), default_parameters(), fit_parameters=("unsprung_mass",))
    values = report.correction["values_db"]
    assert not report.correction["applied"] or max(abs(v) for v in values) < 0.5
    assert _table_error_db(cal, 0.0) < 0.5
