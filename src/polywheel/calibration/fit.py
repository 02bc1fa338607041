"""Fit the vehicle-track transfer to measured pairs and build a Calibration from it.

The physical fit: the few quantities of :class:`~polywheel.calibration.receptance.PhysicalParameters`
named in ``fit_parameters`` are fitted, as log-ratios to their values in the starting
:class:`~polywheel.params.ParameterSet` (bounded to a factor :data:`BOUND_FACTOR` either way,
with a weak prior of a factor :data:`PRIOR_FACTOR` at one standard deviation), by least squares
of the dB error ``20 log10(s_model(n, v) · a_measured / A_line)`` of every measured pair
(:func:`scipy.optimize.least_squares`). The standard uncertainty of each fitted value is from
the Jacobian at the solution, ``(JᵀJ / s² + I / σ_p²)⁻¹`` with ``s²`` the residual variance (not
below :data:`MODEL_ERROR_DB` squared) and ``σ_p = ln PRIOR_FACTOR``: a quantity the measurements
do not fix keeps about the prior's width and is reported as not identified
(:data:`IDENTIFIED_FRACTION`).

The correction: where the physical model leaves structured residuals over frequency, a
quadratic B-spline in log frequency over the measured range (each coefficient bounded to
±:data:`CORRECTION_BOUND_DB`, a Gaussian prior towards 0 dB and a second-difference smoothness
penalty), held constant outside the measured range. Its form (the
number of coefficients, the penalty's width and the prior's) is the one of :data:`CORRECTION_FORMS`
with the lowest leave-one-recording-out cross-validation error: a mode the physical model lacks (-5 dB at
400 Hz and +6 dB at 600 Hz on the modal car model of ``tests/validation/modal_car.py``) needs a
finer, less stiff curve than a vehicle whose model fits. It is kept only when it lowers the
cross-validation error.

The cross-validation: each recording is left out in turn, the fit (physical and correction)
done on the rest, and the left-out pairs predicted; ``cv_error_db`` is the RMS of those
prediction errors. It is the calibration's ``uncertainty_db``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from polywheel._checks import choice
from polywheel._parallel import ordered_map
from polywheel.calibration.model import EXTRAPOLATION_DB_PER_OCTAVE, Calibration
from polywheel.calibration.pairs import MeasuredPair
from polywheel.calibration.receptance import (
    FIT_PARAMETER_UNITS,
    TABLE_GRID,
    TRACK_BASES,
    WHEEL_NAMES,
    PhysicalParameters,
    sensitivity_table,
    transfer_matrix,
)
from polywheel.calibration.speed_grid import ratio_speeds
from polywheel.params import ParameterSet, default_parameters

__all__ = [
    "fit_calibration",
    "FitReport",
    "DEFAULT_FIT_PARAMETERS",
    "TABLE_ORDERS",
    "TABLE_SPEEDS_KMH",
    "min_pairs",
    "correction_db",
    "check_lines",
    "frequency_gaps",
]

#: The quantities fitted by default.
DEFAULT_FIT_PARAMETERS: tuple[str, ...] = (
    "unsprung_mass", "contact_stiffness", "pad_stiffness", "pad_damping", "rail_mass", "slab_mass",
)
#: Orders of the calibration table built from the fit.
TABLE_ORDERS: tuple[int, ...] = tuple(range(1, 41))
#: Speeds (km/h) of the calibration table built from the fit: metro to high speed, 30-400 km/h,
#: adjacent ones :data:`~polywheel.calibration.speed_grid.TABLE_SPEED_RATIO` apart (3 %: a track's
#: antiresonance a tenth of its frequency wide is read between them within 1 dB).
TABLE_SPEEDS_KMH: tuple[float, ...] = ratio_speeds(30.0, 400.0)
#: A fitted quantity stays within this factor of its starting value.
BOUND_FACTOR = 5.0
#: Weak prior: one standard deviation is this factor from the starting value (against 1 dB of misfit).
PRIOR_FACTOR = 3.0
#: RMS difference (dB) of the frequency-domain model from the full simulator over the shipped table
#: (orders 1-30, 150-400 km/h; ``tests/calibrate/test_receptance.py``): the residual variance of a fit
#: is not taken below it (the fitted parameters absorb that model error, their uncertainty must not
#: hide it), and the calibration's ``uncertainty_db`` is not below it either.
MODEL_ERROR_DB = 0.25
#: A gap between measured line frequencies is named in the report when the uncertainty it adds at its
#: middle reaches this (dB; a gap of 0.41 octave at :data:`~polywheel.calibration.model.EXTRAPOLATION_DB_PER_OCTAVE`).
GAP_WARNING_DB = 1.5
#: At most this many gaps are named, the widest.
GAPS_LISTED = 3
#: A fitted quantity counts as identified by the measurements when its standard uncertainty (of the
#: log) is below this fraction of the prior's (a factor 1.32 for the prior's factor 3); otherwise the
#: report says it is not: the measurements leave it within a factor of about 1.3 or wider.
IDENTIFIED_FRACTION = 0.25
#: The forms of the smooth correction tried, (coefficients, width in dB of the penalty on each second
#: difference of them, width in dB of each coefficient's prior towards 0); the cross-validation
#: chooses. The first was the only one before: five coefficients, stiff (no wiggle shorter than a
#: factor of about e in frequency), a 3 dB prior. The others: 32 coefficients (a knot every 10 % of
#: the measured range's log) from stiff to loose, with the 3 dB prior, and two with a 30 dB one (a
#: sparsely measured end of the band then follows its neighbours' trend instead of falling back to 0).
CORRECTION_FORMS: tuple[tuple[int, float, float], ...] = (
    (5, 1.5, 3.0), (32, 0.25, 3.0), (32, 1.0, 3.0), (32, 4.0, 3.0), (32, 1.0, 30.0), (32, 4.0, 30.0),
)
CORRECTION_BOUND_DB = 10.0


def min_pairs(n_parameters: int) -> int:
    """Measured pairs needed to fit ``n_parameters`` quantities: two per quantity, at least 4."""
    return max(4, 2 * n_parameters)


@dataclass
class FitReport:
    """What the fit found (all dB values are 20 log10 of amplitude ratios)."""

    parameters: dict[str, dict[str, Any]]
    residuals: list[dict[str, Any]]
    rms_db: float
    cv_error_db: float
    cv_error_physical_db: float
    cv_error_corrected_db: float | None
    correction: dict[str, Any]
    coverage: dict[str, list[float]]
    n_pairs: int
    n_recordings: int
    warnings: list[str] = field(default_factory=list)
    #: The second pass with the fitted vehicle's cross-talk ratios (:mod:`polywheel.calibration.workflow`).
    crosstalk_pass: dict[str, Any] = field(default_factory=dict)
    #: The full simulator's check (:func:`polywheel.calibration.check.check_calibration`), when run.
    check: dict[str, Any] | None = None
    #: What carries the slab in the model fitted (:data:`~polywheel.calibration.receptance.TRACK_BASES`).
    track_base: str = "rigid-foundation"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return dataclasses.asdict(self)

    def physical(self) -> PhysicalParameters:
        """The fitted physical parameters (the unfitted ones at their start)."""
        return PhysicalParameters(**{name: float(p["value"]) for name, p in self.parameters.items()})

    def lines(self) -> list[str]:
        """Terminal summary."""
        out = [f"fit: {self.n_pairs} measured pairs from {self.n_recordings} recordings, "
               f"residual RMS {self.rms_db:.2f} dB, leave-one-recording-out error {self.cv_error_db:.2f} dB"]
        if self.track_base != TRACK_BASES[0]:
            out.append(f"  track base: {self.track_base}")
        for name, p in self.parameters.items():
            if p["fitted"]:
                out.append(
                    f"  {name}: {p['value']:.4g} +- {p['uncertainty']:.2g} {p['unit'].split(' (')[0]} "
                    f"(start {p['start']:.4g}, x{p['value'] / p['start']:.3f})"
                    + ("" if p.get("identified", True) else
                       f"  NOT IDENTIFIED by these measurements (within a factor "
                       f"{math.exp(p['relative_uncertainty']):.1f} only)")
                )
        c = self.correction
        if c.get("applied"):
            out.append("  correction over frequency (dB): " + ", ".join(
                f"{f:.0f} Hz {v:+.2f}" for f, v in zip(c["at_hz"], c["values_db"], strict=True)))
        else:
            out.append(f"  no correction over frequency ({c.get('why', '')})")
        cov = self.coverage
        out.append(f"  covered: orders {cov['orders'][0]:g}-{cov['orders'][1]:g}, speeds "
                   f"{cov['speeds_kmh'][0]:.0f}-{cov['speeds_kmh'][1]:.0f} km/h, "
                   f"{cov['frequency_hz'][0]:.0f}-{cov['frequency_hz'][1]:.0f} Hz")
        worst = sorted(self.residuals, key=lambda r: -abs(r["residual_db"]))[:5]
        out.append("  largest residuals: " + "; ".join(
            f"{r['recording']} {r['wheel']} order {r['order']}: {r['residual_db']:+.1f} dB" for r in worst))
        if self.crosstalk_pass.get("summary"):
            out.append(f"  cross-talk: {self.crosstalk_pass['summary']}")
        if self.check is not None:
            out += check_lines(self.check)
        return out


@dataclass(frozen=True)
class _Data:
    orders: np.ndarray
    speeds: np.ndarray
    radii: np.ndarray
    wheels: np.ndarray
    target_db: np.ndarray  # 20 log10(A / a)
    freq: np.ndarray
    groups: np.ndarray


def _data(pairs: Sequence[MeasuredPair] | Sequence[tuple[Any, ...]]) -> _Data:
    recs = [str(p[0]) for p in pairs]
    names = list(dict.fromkeys(recs))
    wheels = []
    for p in pairs:
        w = str(p[1]).upper()
        if w not in WHEEL_NAMES:
            raise ValueError(f"pair {p[0]} {p[1]} order {p[2]}: wheel must be a position 1L-4R, was {p[1]!r}")
        wheels.append(WHEEL_NAMES.index(w))
    arr = np.asarray([[float(p[2]), float(p[3]), float(p[4]), float(p[5]), float(p[6])] for p in pairs])
    order, speed, radius, acc, amp = arr.T
    bad = ~np.isfinite(arr).all(axis=1) | (order < 1) | (speed <= 0) | (radius <= 0) | (acc <= 0) | (amp <= 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"pair {pairs[i]!r}: order >= 1, speed, radius, acceleration and amplitude must be > 0")
    return _Data(order, speed, radius, np.asarray(wheels), 20 * np.log10(acc / amp),
                 order * speed / 3.6 / (2 * math.pi * radius), np.asarray([names.index(r) for r in recs]))


def _phys(x: np.ndarray, start: PhysicalParameters, names: Sequence[str]) -> PhysicalParameters:
    values = start.as_dict()
    for name, xi in zip(names, x, strict=True):
        values[name] = values[name] * math.exp(float(xi))
    return PhysicalParameters(**values)


def _model_db(x: np.ndarray, d: _Data, params: ParameterSet, start: PhysicalParameters,
              names: Sequence[str], base: str) -> np.ndarray:
    acc, _ = transfer_matrix(d.orders, d.speeds, params, _phys(x, start, names), radius_m=d.radii,
                             track_base=base, **TABLE_GRID)
    own = np.abs(acc[np.arange(d.orders.size), d.wheels, d.wheels])
    return 20 * np.log10(own)


def _fit_physical(d: _Data, params: ParameterSet, start: PhysicalParameters, names: Sequence[str], base: str,
                  x0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fitted log-ratios, their covariance, and the pair residuals (model - measured, dB)."""
    from scipy.optimize import least_squares

    sigma_prior = math.log(PRIOR_FACTOR)

    def resid(x: np.ndarray) -> np.ndarray:
        return np.concatenate((_model_db(x, d, params, start, names, base) - d.target_db, x / sigma_prior))

    lim = math.log(BOUND_FACTOR)
    x_init = np.zeros(len(names)) if x0 is None else np.clip(x0, -lim * 0.999, lim * 0.999)
    sol = least_squares(resid, x_init, bounds=(-lim, lim), x_scale=0.3, diff_step=1e-3, xtol=1e-6, ftol=1e-8)
    r = sol.fun[: d.orders.size]
    dof = max(d.orders.size - len(names), 1)
    s2 = max(float(np.sum(r**2) / dof), MODEL_ERROR_DB**2)
    # the posterior covariance: the data rows weighted by the residual variance, the prior by its own
    # spread (not scaled by the residual), so that a quantity the data do not fix keeps the prior's
    # width (a factor PRIOR_FACTOR) instead of a tight, wrong one
    jac = sol.jac[: d.orders.size]
    cov = np.linalg.inv(jac.T @ jac / s2 + np.eye(len(names)) / sigma_prior**2)
    return sol.x, cov, r


def _basis(freq: np.ndarray, lo: float, hi: float, size: int) -> np.ndarray:
    """Quadratic B-spline basis of ``size`` functions in log frequency on [lo, hi], held constant outside."""
    from scipy.interpolate import BSpline

    deg = 2
    inner = np.linspace(math.log(lo), math.log(hi), size - deg + 1)
    knots = np.concatenate(([inner[0]] * deg, inner, [inner[-1]] * deg))
    u = np.clip(np.log(freq), inner[0], inner[-1])
    return BSpline.design_matrix(u, knots, deg).toarray()


def correction_db(correction: dict[str, Any], frequency_hz: float) -> float:
    """The fitted correction (dB) at one frequency, from a report's ``correction`` entry (0 when not applied)."""
    if not correction or not correction.get("applied"):
        return 0.0
    lo, hi = (float(x) for x in correction["range_hz"])
    coef = np.asarray(correction["coefficients_db"], dtype=np.float64)
    return float((_basis(np.asarray([frequency_hz]), lo, hi, coef.size) @ coef)[0])


def _fit_correction(freq: np.ndarray, resid: np.ndarray, lo: float, hi: float,
                    form: tuple[int, float, float]) -> np.ndarray:
    """Coefficients (dB) of the smooth bounded correction of ``form`` (coefficients, penalty width dB,
    prior width dB) that removes ``resid`` (model - measured)."""
    from scipy.optimize import lsq_linear

    n, smooth_db, prior_db = form
    b = _basis(freq, lo, hi, n)
    sigma = max(float(np.sqrt(np.mean(resid**2))), 0.3)
    second = np.diff(np.eye(n), 2, axis=0)
    a = np.vstack((b / sigma, np.eye(n) / prior_db, second / smooth_db))
    rhs = np.concatenate((-resid / sigma, np.zeros(n), np.zeros(n - 2)))
    return np.asarray(lsq_linear(a, rhs, bounds=(-CORRECTION_BOUND_DB, CORRECTION_BOUND_DB)).x)


def _fold(job: tuple[_Data, int, ParameterSet, PhysicalParameters, tuple[str, ...], str, np.ndarray, float, float]
          ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Recording ``g`` left out: its pairs' prediction errors (dB) by the physical fit of the others, and
    with each of :data:`CORRECTION_FORMS`' corrections fitted to the others' residuals."""
    d, g, params, start, names, base, x0, lo, hi = job
    keep = d.groups != g
    train = _Data(*(getattr(d, f.name)[keep] for f in dataclasses.fields(d)))
    test = _Data(*(getattr(d, f.name)[~keep] for f in dataclasses.fields(d)))
    x, _, r = _fit_physical(train, params, start, names, base, x0)
    pred = _model_db(x, test, params, start, names, base) - test.target_db
    return np.flatnonzero(~keep), pred, [pred + _basis(test.freq, lo, hi, f[0]) @ _fit_correction(train.freq, r, lo, hi, f)
                                         for f in CORRECTION_FORMS]


def fit_calibration(
    pairs: Sequence[MeasuredPair] | Sequence[tuple[Any, ...]],
    params: ParameterSet | None = None,
    *,
    fit_parameters: Sequence[str] = DEFAULT_FIT_PARAMETERS,
    correction: bool = True,
    orders: Sequence[int] = TABLE_ORDERS,
    speeds_kmh: Sequence[float] = TABLE_SPEEDS_KMH,
    workers: int = 1,
    vehicle: str = "",
    track_base: str = "rigid-foundation",
) -> tuple[Calibration, FitReport]:
    """Fit the vehicle-track transfer to measured pairs; the calibration table from the fitted model.

    Parameters
    ----------
    pairs : sequence of MeasuredPair or plain tuples
        ``(recording id, wheel position 1L-4R, order, speed_kmh, radius_m, line acceleration m/s²,
        measured amplitude mm)`` each.
    params : ParameterSet, optional
        The starting vehicle and track (default: the seed's Table 1); what is not fitted is kept.
    fit_parameters : sequence of str
        Quantities of :class:`PhysicalParameters` to fit.
    correction : bool
        Allow the smooth correction over frequency (kept only where it lowers the CV error).
    orders, speeds_kmh : sequences
        The table's grid.
    workers : int
        Processes for the cross-validation folds.
    vehicle : str
        Name of the vehicle, for the provenance.
    track_base : str
        What carries the slab in the model, one of :data:`~polywheel.calibration.receptance.TRACK_BASES`
        (the simulator's ``track_base``).

    Returns
    -------
    (Calibration, FitReport)

    Raises
    ------
    ValueError
        Too few pairs for the parameters (or fewer than 2 recordings), an unknown parameter or
        track base, a malformed pair.
    """
    p = params or default_parameters()
    names = tuple(fit_parameters)
    unknown = [n for n in names if n not in FIT_PARAMETER_UNITS]
    if unknown or not names or len(set(names)) != len(names):
        raise ValueError(f"fit_parameters must be distinct names of {', '.join(FIT_PARAMETER_UNITS)}, was {names!r}")
    need = min_pairs(len(names))
    if len(pairs) < need:
        raise ValueError(
            f"too few measurements: {len(pairs)} usable measured pairs, {need} needed to fit "
            f"{len(names)} parameters ({', '.join(names)})"
        )
    d = _data(pairs)
    n_rec = int(d.groups.max()) + 1
    if n_rec < 2:
        raise ValueError("too few measurements: all pairs come from one recording; 2 or more are needed "
                         "(the error is cross-validated leaving one recording out)")
    choice(track_base, "track_base", TRACK_BASES)
    start = PhysicalParameters.from_parameters(p)
    x, cov, r = _fit_physical(d, p, start, names, track_base)
    lo, hi = float(d.freq.min()), float(d.freq.max())
    jobs = [(d, g, p, start, names, track_base, x, lo, hi) for g in range(n_rec)]
    folds = list(ordered_map(_fold, jobs, workers))
    cv_phys = np.zeros(d.orders.size)
    cv_forms = np.zeros((len(CORRECTION_FORMS), d.orders.size))
    for idx, a, b in folds:
        cv_phys[idx] = a
        for k, pred in enumerate(b):
            cv_forms[k, idx] = pred
    err_phys = float(np.sqrt(np.mean(cv_phys**2)))
    err_forms = np.sqrt(np.mean(cv_forms**2, axis=1))
    best = int(np.argmin(err_forms))  # the first of equal errors: the stiffest
    form, cv_corr, err_corr = CORRECTION_FORMS[best], cv_forms[best], float(err_forms[best])
    size = form[0]
    coef = _fit_correction(d.freq, r, lo, hi, form) if correction and hi > lo else np.zeros(size)
    applied = bool(correction and hi > lo and err_corr < err_phys)
    if not applied:
        why = "not asked for" if not correction else (
            "one frequency only" if hi <= lo else
            f"it does not lower the cross-validation error ({err_corr:.2f} vs {err_phys:.2f} dB)")
        coef_used = np.zeros(size)
    else:
        why = ""
        coef_used = coef
    r_final = r + _basis(d.freq, lo, hi, size) @ coef_used
    cv_error = err_corr if applied else err_phys

    phys = _phys(x, start, names)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    parameters: dict[str, dict[str, Any]] = {}
    for name, v0 in start.as_dict().items():
        fitted = name in names
        value = phys.as_dict()[name]
        rel = float(sd[names.index(name)]) if fitted else 0.0
        identified = bool(fitted and rel < IDENTIFIED_FRACTION * math.log(PRIOR_FACTOR))
        parameters[name] = {"value": value, "start": v0, "fitted": fitted, "unit": FIT_PARAMETER_UNITS[name],
                            "uncertainty": value * rel, "relative_uncertainty": rel,
                            "range": [value * math.exp(-rel), value * math.exp(rel)], "identified": identified}

    o = np.asarray(orders, dtype=np.int64)
    s = np.asarray(speeds_kmh, dtype=np.float64)
    sens, force, crosstalk = sensitivity_table(o, s, p, phys, track_base=track_base, **TABLE_GRID)
    radius = p.vehicle.wheel_radius
    grid_f = o[:, None] * s[None, :] / 3.6 / (2 * math.pi * radius)
    corr_db = (_basis(grid_f.ravel(), lo, hi, size) @ coef_used).reshape(grid_f.shape) if hi > lo else 0.0 * grid_f
    sens = sens * 10 ** (corr_db / 20)
    v = p.vehicle
    scale = phys.unsprung_mass / (v.wheelset_mass + 2 * v.axlebox_mass)
    static = v.static_wheel_load + (scale - 1) * (v.wheelset_mass + 2 * v.axlebox_mass) * 9.81 / 2
    contact_loss = sens * static / np.maximum(force * 10 ** (corr_db / 20), 1e-9)

    coverage = {
        "orders": [float(d.orders.min()), float(d.orders.max())],
        "speeds_kmh": [float(d.speeds.min()), float(d.speeds.max())],
        "frequency_hz": [lo, hi],
    }
    at_hz = np.geomspace(lo, hi, 5) if hi > lo else np.asarray([lo])
    corr_info = {
        "applied": applied,
        "why": why,
        "form": f"quadratic B-spline in log frequency, {size} coefficients, second differences penalised at "
                f"{form[1]:g} dB, prior {form[2]:g} dB (the lowest cross-validation error of the forms tried), "
                f"bounded +-{CORRECTION_BOUND_DB:g} dB, constant outside the measured range",
        "cv_error_by_form_db": {f"{n}/{w:g}/{pr:g}": round(float(e), 3)
                                for (n, w, pr), e in zip(CORRECTION_FORMS, err_forms, strict=True)},
        "range_hz": [lo, hi],
        "coefficients_db": [round(float(c), 4) for c in coef_used],
        "at_hz": [round(float(f), 2) for f in at_hz],
        "values_db": [round(float(c), 3) for c in (_basis(at_hz, lo, hi, size) @ coef_used if hi > lo else [0.0])],
    }
    residuals = [
        {"recording": str(pp[0]), "wheel": str(pp[1]), "order": int(pp[2]), "speed_kmh": round(float(pp[3]), 2),
         "frequency_hz": round(float(f), 2), "measured_mm": float(pp[6]),
         "predicted_mm": float(pp[6]) * 10 ** (-float(res) / 20),
         "residual_db": round(float(res), 3), "cv_residual_db": round(float(cvr), 3)}
        for pp, f, res, cvr in zip(pairs, d.freq, r_final, cv_corr if applied else cv_phys, strict=True)
    ]
    report = FitReport(
        parameters=parameters, residuals=residuals, rms_db=float(np.sqrt(np.mean(r_final**2))),
        cv_error_db=cv_error, cv_error_physical_db=err_phys,
        cv_error_corrected_db=err_corr if correction else None, correction=corr_info, coverage=coverage,
        n_pairs=int(d.orders.size), n_recordings=n_rec, track_base=track_base,
    )
    not_identified = [name for name, prm in parameters.items() if prm["fitted"] and not prm["identified"]]
    if not_identified:
        report.warnings.append(
            f"not identified by these measurements: {', '.join(not_identified)} (each known to a factor "
            f"{math.exp(IDENTIFIED_FRACTION * math.log(PRIOR_FACTOR)):.2f} or worse, the prior alone gives "
            f"{PRIOR_FACTOR:g}; measure other orders or speeds, or set them in --params)")
    gaps = frequency_gaps(d.freq)
    if gaps:
        listed = ", ".join(f"{a:.0f}-{b:.0f} Hz ({math.log2(b / a):.2f} octave)" for a, b, _ in gaps)
        report.warnings.append(
            f"the measured lines leave {listed} without a line: an amplitude read there is the trend between "
            f"its neighbours, stated with up to {max(extra for _, _, extra in gaps):.1f} dB more uncertainty; "
            "measure runs whose orders and speeds put lines there")
    for name, prm in parameters.items():
        if prm["fitted"] and abs(math.log(prm["value"] / prm["start"])) > 0.98 * math.log(BOUND_FACTOR):
            hint = ("; the model may lack a resonance of this vehicle or track (a slab on a subgrade: "
                    "--track-base subgrade)" if track_base == TRACK_BASES[0] else "")
            report.warnings.append(f"{name} stopped at its bound (x{prm['value'] / prm['start']:.2f} of the start)"
                                   + hint)
    from polywheel import __version__
    from polywheel.params import parameters_to_dict

    meta: dict[str, Any] = {
        "source": "polywheel calibrate --measured",
        "model": "polywheel.calibration.receptance (frequency domain), fitted to measured wheels",
        "provenance": {"kind": "measured", "vehicle": vehicle or "measured vehicle",
                       "description": f"fitted to {report.n_pairs} measured wheel orders in {n_rec} recordings",
                       # a wheel measured in two recordings counts twice (its position is all a pair knows)
                       "n_wheels": len({(tuple(pp)[0], tuple(pp)[1]) for pp in pairs}), "n_recordings": n_rec},
        "track_base": track_base,
        "uncertainty_db": max(cv_error, MODEL_ERROR_DB),
        "cv_error_db": cv_error,
        "coverage": coverage,
        # Calibration.uncertainty_db widens with the distance from the nearest of them
        "measured_frequencies_hz": sorted({round(float(f), 2) for f in d.freq}),
        "fit": report.to_dict(),
        "static_wheel_load_n": static,
        "polywheel_version": __version__,
        "params": parameters_to_dict(p),
        "crosstalk": {
            src: {name: {"re": np.round(r_.real, 5).tolist(), "im": np.round(r_.imag, 5).tolist()}
                  for name, r_ in table.items()}
            for src, table in crosstalk.items()
        },
    }
    cal = Calibration(orders=o, speeds_kmh=s, sensitivity=sens, contact_loss_ms2=contact_loss,
                      wheel_radius_m=radius, metadata=meta)
    return cal, report


def frequency_gaps(frequencies_hz: Any, min_extra_db: float = GAP_WARNING_DB) -> list[tuple[float, float, float]]:
    """The gaps between neighbouring measured line frequencies whose middle is far enough from both that
    :meth:`Calibration.uncertainty_db` adds at least ``min_extra_db`` there (in quadrature), widest first,
    at most :data:`GAPS_LISTED`.

    Returns
    -------
    list of (float, float, float)
        The gap's ends (Hz) and the uncertainty added at its middle (dB).
    """
    f = np.unique(np.asarray(frequencies_hz, dtype=np.float64))
    out = []
    for a, b in zip(f[:-1], f[1:], strict=True):
        extra = EXTRAPOLATION_DB_PER_OCTAVE * math.log2(b / a) / 2
        if extra >= min_extra_db:
            out.append((float(a), float(b), extra))
    return sorted(out, key=lambda g: -g[2])[:GAPS_LISTED]


def check_lines(check: dict[str, Any]) -> list[str]:
    """Terminal summary of :func:`check_calibration`'s result."""
    out = [f"check with the full simulator at the fitted parameters ({check['runs']} runs, "
           f"{check['signal_s']:g} s of signal): RMS {check['rms_db']:.2f} dB, worst {check['max_abs_db']:.2f} dB "
           f"(stated uncertainty {check['uncertainty_db']:.2f} dB)"]
    for c in check["cells"]:
        mark = "  <- exceeds the uncertainty" if c["exceeds"] else ""
        out.append(f"  order {c['order']:>2} at {c['speed_kmh']:>5g} km/h ({c['frequency_hz']:>6.0f} Hz): "
                   f"simulated {c['simulated_ms2_per_mm']:.4g}, table {c['table_ms2_per_mm']:.4g} m/s^2 per mm, "
                   f"{c['difference_db']:+.2f} dB{mark}")
    return out
