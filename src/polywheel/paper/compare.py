"""Comparison maths: linear fits, ratio tables and trend agreement.

Everything here is plain NumPy on small tables; nothing knows about the
simulator. "Increasing" is defined two ways, both reported:

- *trend*: the least-squares slope along the axis is positive;
- *monotonic*: every step along the axis is non-negative (no decrease).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import rankdata

__all__ = [
    "LinearFit",
    "kinematic_slope",
    "linear_fit",
    "ratio_table",
    "increasing_fraction",
    "rank_correlation",
    "trend_agreement",
    "growth_per_order",
    "table3_implied_by_table2",
    "interpolate_amplitudes",
]


@dataclass(frozen=True)
class LinearFit:
    """Least-squares line ``y = slope * x + intercept`` and its coefficient of determination."""

    slope: float
    intercept: float
    r2: float
    n: int


def _as_1d(name: str, values: object) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {array.shape}")
    return array


def linear_fit(x: object, y: object) -> LinearFit:
    """Fit a straight line to ``(x, y)`` by least squares.

    Parameters
    ----------
    x, y : array_like, 1-D
        Abscissae and ordinates, same length, at least 2 distinct ``x``.

    Returns
    -------
    LinearFit
        ``r2`` is ``1 - SS_res / SS_tot``; 1.0 when ``y`` is constant and the
        line reproduces it exactly.

    Raises
    ------
    ValueError
        If the lengths differ, fewer than 2 points are given, ``x`` has fewer
        than two distinct values, or a value is not finite.
    """
    xa = _as_1d("x", x)
    ya = _as_1d("y", y)
    if xa.size != ya.size:
        raise ValueError(f"x and y must have the same length, got {xa.size} and {ya.size}")
    if xa.size < 2:
        raise ValueError(f"x must hold at least 2 points, got {xa.size}")
    if not (np.isfinite(xa).all() and np.isfinite(ya).all()):
        raise ValueError("x and y must be finite")
    if np.ptp(xa) == 0:
        raise ValueError(f"x must hold at least 2 distinct values, got {np.unique(xa).tolist()}")
    xm, ym = xa.mean(), ya.mean()
    sxx = float(np.sum((xa - xm) ** 2))
    slope = float(np.sum((xa - xm) * (ya - ym)) / sxx)
    intercept = float(ym - slope * xm)
    residual = ya - (slope * xa + intercept)
    ss_res = float(np.sum(residual**2))
    ss_tot = float(np.sum((ya - ym) ** 2))
    if ss_tot == 0.0:
        r2 = 1.0 if ss_res <= 1e-30 else 0.0
    else:
        r2 = 1.0 - ss_res / ss_tot
    return LinearFit(slope=slope, intercept=intercept, r2=r2, n=int(xa.size))


def ratio_table(ours: object, theirs: object) -> np.ndarray:
    """Element-wise ``ours / theirs``; NaN where either is NaN or ``theirs`` is 0.

    Raises
    ------
    ValueError
        If the shapes differ.
    """
    a = np.asarray(ours, dtype=np.float64)
    b = np.asarray(theirs, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"ours and theirs must have the same shape, got {a.shape} and {b.shape}")
    out = np.full(a.shape, np.nan)
    ok = np.isfinite(a) & np.isfinite(b) & (b != 0)
    out[ok] = a[ok] / b[ok]
    return out


def _lines(table: object, axis: int) -> np.ndarray:
    t = np.asarray(table, dtype=np.float64)
    if t.ndim != 2:
        raise ValueError(f"table must be 2-D, got shape {t.shape}")
    if axis not in (0, 1):
        raise ValueError(f"axis must be 0 or 1, was {axis!r}")
    return t if axis == 1 else t.T


def increasing_fraction(table: object, *, axis: int = 1, kind: str = "trend") -> float:
    """Fraction of the table's lines that increase along ``axis``.

    Parameters
    ----------
    table : array_like, 2-D
    axis : {0, 1}
        1: each row is a line, read along the columns (Table 2: does a row
        increase with speed?); 0: each column is a line, read down the rows.
    kind : {"trend", "monotonic"}
        ``"trend"``: positive least-squares slope against the index;
        ``"monotonic"``: no step decreases.

    Returns
    -------
    float
        In [0, 1]; lines holding a NaN are left out (NaN if none is left).

    Raises
    ------
    ValueError
        On a table that is not 2-D, a bad ``axis`` or ``kind``.
    """
    lines = _lines(table, axis)
    if kind not in ("trend", "monotonic"):
        raise ValueError(f"kind must be 'trend' or 'monotonic', was {kind!r}")
    good = [line for line in lines if np.isfinite(line).all() and line.size >= 2]
    if not good:
        return float("nan")
    index = np.arange(lines.shape[1], dtype=np.float64)
    hits = 0
    for line in good:
        if kind == "trend":
            hits += linear_fit(index, line).slope > 0
        else:
            hits += bool(np.all(np.diff(line) >= 0))
    return hits / len(good)


def rank_correlation(a: object, b: object) -> float:
    """Spearman rank correlation of two 1-D sequences; NaN when either is constant or has NaN.

    Raises
    ------
    ValueError
        If the lengths differ.
    """
    x = _as_1d("a", a)
    y = _as_1d("b", b)
    if x.size != y.size:
        raise ValueError(f"a and b must have the same length, got {x.size} and {y.size}")
    if x.size < 2 or not (np.isfinite(x).all() and np.isfinite(y).all()):
        return float("nan")
    rx = rankdata(x)
    ry = rankdata(y)
    rx -= rx.mean()
    ry -= ry.mean()
    denom = float(np.sqrt(np.sum(rx**2) * np.sum(ry**2)))
    if denom == 0.0:
        return float("nan")
    return float(np.sum(rx * ry) / denom)


def trend_agreement(ours: object, theirs: object, *, axis: int = 1) -> list[dict[str, float | bool]]:
    """Per line (row when ``axis=1``), do ours and theirs move the same way?

    Returns
    -------
    list of dict
        One entry per line: ``rho`` (Spearman correlation of ours with theirs
        along the line), ``ours_slope`` and ``theirs_slope`` (least-squares
        slope against the index, normalised by the line's mean), and
        ``same_sign`` (both slopes of the same sign).

    Raises
    ------
    ValueError
        If the shapes differ or a table is not 2-D.
    """
    a = _lines(ours, axis)
    b = _lines(theirs, axis)
    if a.shape != b.shape:
        raise ValueError(f"ours and theirs must have the same shape, got {a.shape} and {b.shape}")
    index = np.arange(a.shape[1], dtype=np.float64)
    out: list[dict[str, float | bool]] = []
    for la, lb in zip(a, b, strict=True):
        entry: dict[str, float | bool] = {"rho": rank_correlation(la, lb)}
        if np.isfinite(la).all() and np.isfinite(lb).all() and la.size >= 2:
            sa = linear_fit(index, la).slope / (abs(la.mean()) or 1.0)
            sb = linear_fit(index, lb).slope / (abs(lb.mean()) or 1.0)
            entry.update(ours_slope=sa, theirs_slope=sb, same_sign=bool(np.sign(sa) == np.sign(sb)))
        else:
            entry.update(ours_slope=float("nan"), theirs_slope=float("nan"), same_sign=False)
        out.append(entry)
    return out


def growth_per_order(orders: object, accelerations: object) -> LinearFit:
    """Table 3's quantity: slope of acceleration (m/s²) against harmonic order, per order.

    Raises
    ------
    ValueError
        As :func:`linear_fit`; NaN entries are dropped first.
    """
    o = _as_1d("orders", orders)
    acc = _as_1d("accelerations", accelerations)
    if o.size != acc.size:
        raise ValueError(f"orders and accelerations must have the same length, got {o.size} and {acc.size}")
    keep = np.isfinite(acc)
    return linear_fit(o[keep], acc[keep])


def table3_implied_by_table2(
    table2: object, orders: object, amplitudes_mm: object
) -> np.ndarray:
    """Table 3 as Table 2 implies it when acceleration = slope × amplitude.

    For each speed column the growth per order is ``amplitude × d(slope)/d(order)``
    (least squares over ``orders``): a consistency check of the published tables.

    Returns
    -------
    numpy.ndarray, shape (len(amplitudes_mm), n_speeds)

    Raises
    ------
    ValueError
        If ``table2`` does not have one row per order.
    """
    t2 = np.asarray(table2, dtype=np.float64)
    o = _as_1d("orders", orders)
    amp = _as_1d("amplitudes_mm", amplitudes_mm)
    if t2.ndim != 2 or t2.shape[0] != o.size:
        raise ValueError(f"table2 must have one row per order ({o.size}), got shape {t2.shape}")
    per_order = np.array([growth_per_order(o, t2[:, j]).slope for j in range(t2.shape[1])])
    return amp[:, None] * per_order[None, :]


def interpolate_amplitudes(
    amplitudes_mm: object, values: object, targets_mm: object
) -> np.ndarray:
    """Linear interpolation (and extrapolation from the end segments) in amplitude.

    Used to fill Table 3 rows at amplitudes that were not simulated; the
    report marks such rows. ``values`` has the amplitude axis first.

    Raises
    ------
    ValueError
        If fewer than two amplitudes are given or the lengths differ.
    """
    amp = _as_1d("amplitudes_mm", amplitudes_mm)
    vals = np.asarray(values, dtype=np.float64)
    tgt = _as_1d("targets_mm", targets_mm)
    if amp.size < 2:
        raise ValueError(f"amplitudes_mm must hold at least 2 values, got {amp.size}")
    if vals.shape[0] != amp.size:
        raise ValueError(f"values must have {amp.size} rows (one per amplitude), got {vals.shape[0]}")
    order = np.argsort(amp)
    amp = amp[order]
    vals = vals[order]
    idx = np.clip(np.searchsorted(amp, tgt, side="right") - 1, 0, amp.size - 2)
    a0, a1 = amp[idx], amp[idx + 1]
    w = (tgt - a0) / (a1 - a0)
    shape = (-1,) + (1,) * (vals.ndim - 1)
    return vals[idx] * (1 - w).reshape(shape) + vals[idx + 1] * w.reshape(shape)


def kinematic_slope(order: int | np.ndarray, speed_kmh: float | np.ndarray, radius_m: float = 0.46):
    """``(2 pi f_n)^2 × 1 mm`` in m·s⁻²·mm⁻¹: the acceleration per mm of a wheel that follows its polygon.

    An analytic reference beside both tables: at low orders (below the P2
    resonance) the unsprung mass rides the profile, so a slope much above
    this bound means the "maximum" holds more than the polygon's own line.
    """
    f = np.asarray(order, dtype=np.float64) * (np.asarray(speed_kmh, dtype=np.float64) / 3.6) / (
        2 * np.pi * radius_m
    )
    return (2 * np.pi * f) ** 2 * 1e-3
