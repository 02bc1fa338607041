"""Check a fitted calibration with the full simulator at the fitted parameters.

The fit uses the frequency-domain model (:mod:`polywheel.calibration.receptance`); this
check runs :func:`polywheel.dynamics.simulate` (full coupled model: discrete fasteners,
time integration, Hertz contact) with the fitted vehicle written back
(:meth:`~polywheel.calibration.receptance.PhysicalParameters.to_parameters`) and
measures the line per mm exactly as the simulator-built table does
(:mod:`polywheel.calibration.build`): a polygon of several 1 µm harmonics on wheel 1L,
smooth track, no sensor noise, the angle-domain Hann line amplitude of ``axlebox_1L``
with a round-wheel run on the same track subtracted (complex). Each difference
``20 log10(simulated / table)`` is compared with the calibration's stated uncertainty.

Cost: for each of at most :data:`CHECK_SPEEDS` speeds, one round-wheel run and one run per
group of orders (orders whose sums, differences or doubles meet are run apart, as the
table's interleaved groups are): typically 2 runs per speed, each
``max(0.6 s, 10 wheel revolutions)`` of signal (0.6 s at >= 150 km/h, 3.5 s at 30 km/h).
The speeds run in parallel on ``workers`` processes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from polywheel._parallel import ordered_map
from polywheel.calibration.fit import check_lines, correction_db
from polywheel.calibration.model import Calibration
from polywheel.params import ParameterSet

__all__ = ["check_calibration", "check_cells", "check_lines", "CHECK_SPEEDS", "CHECK_ORDERS_PER_SPEED", "CHECK_AMPLITUDE_MM"]

#: Speeds checked (the table speeds nearest the lowest, middle and highest measured speed).
CHECK_SPEEDS = 3
#: Orders checked at each speed (spread over the measured frequency range).
CHECK_ORDERS_PER_SPEED = 3
#: Amplitude of each harmonic of the check polygon (mm): the table's linear range.
CHECK_AMPLITUDE_MM = 0.001
#: Shortest record of a check run (s), and the fewest wheel revolutions it covers.
_MIN_DURATION_S = 0.6
_MIN_REVOLUTIONS = 10.0


def check_cells(cal: Calibration, n_speeds: int = CHECK_SPEEDS,
                n_orders: int = CHECK_ORDERS_PER_SPEED) -> list[tuple[int, float]]:
    """The (order, table speed km/h) cells that span the measured range of a fitted calibration.

    Speeds: the table speeds nearest the lowest, the (geometric) middle and the highest measured
    speed; at each, the table orders nearest ``n_orders`` frequencies spread (geometrically) over
    the measured frequency range, kept where they lie inside it (the nearest one otherwise).

    Raises
    ------
    ValueError
        If the calibration records no coverage (``metadata["coverage"]``).
    """
    cov = cal.metadata.get("coverage")
    if not isinstance(cov, dict) or "speeds_kmh" not in cov or "frequency_hz" not in cov:
        raise ValueError("the calibration records no measured coverage (metadata['coverage']): nothing to check")
    v_lo, v_hi = (float(x) for x in cov["speeds_kmh"])
    f_lo, f_hi = (float(x) for x in cov["frequency_hz"])
    wanted = np.geomspace(v_lo, v_hi, n_speeds) if v_hi > v_lo else np.asarray([v_lo])
    speeds = list(dict.fromkeys(float(cal.speeds_kmh[np.argmin(np.abs(cal.speeds_kmh - v))]) for v in wanted))
    cells: list[tuple[int, float]] = []
    for v in speeds:
        per_order_hz = v / 3.6 / (2 * math.pi * cal.wheel_radius_m)
        table_f = cal.orders * per_order_hz
        inside = (table_f >= f_lo * (1 - 1e-9)) & (table_f <= f_hi * (1 + 1e-9))
        targets = np.geomspace(f_lo, f_hi, n_orders) if f_hi > f_lo else np.asarray([f_lo])
        chosen: list[int] = []
        for f in targets:
            pool = np.flatnonzero(inside) if inside.any() else np.arange(cal.orders.size)
            i = int(pool[np.argmin(np.abs(table_f[pool] - f))])
            chosen.append(int(cal.orders[i]))
        cells += [(n, v) for n in sorted(set(chosen))]
    return cells


def _groups(orders: Sequence[int]) -> list[list[int]]:
    """Orders split so that no order of a group is a sum, difference or double of two in it."""
    groups: list[list[int]] = []
    for n in sorted(orders):
        for g in groups:
            hits = {a + b for a in g for b in (*g, n)} | {abs(a - b) for a in g for b in (*g, n)} | {2 * n}
            if n not in hits and not any(m in hits for m in g):
                g.append(n)
                break
        else:
            groups.append([n])
    return groups


def _check_speed(job: tuple[ParameterSet, float, tuple[int, ...], str, str]) -> dict[str, Any]:
    from polywheel.calibration.build import calibration_line_amplitudes, simulate_calibration_run

    params, speed_kmh, orders, model, track_base = job
    radius = params.vehicle.wheel_radius
    v = speed_kmh / 3.6
    duration = max(_MIN_DURATION_S, _MIN_REVOLUTIONS * 2 * math.pi * radius / v)
    amp_m = CHECK_AMPLITUDE_MM * 1e-3
    all_orders = np.asarray(orders)
    rec0, _ = simulate_calibration_run(params, speed_kmh, "1L", np.zeros(0, dtype=int), amp_m, duration, model,
                                       track_base)
    base = calibration_line_amplitudes(rec0.channels["axlebox_1L"], rec0.fs, v, radius, all_orders)
    sens: dict[int, float] = {}
    groups = _groups(orders)
    for g in groups:
        sel = np.asarray(g)
        rec, _ = simulate_calibration_run(params, speed_kmh, "1L", sel, amp_m, duration, model, track_base)
        y = calibration_line_amplitudes(rec.channels["axlebox_1L"], rec.fs, v, radius, sel)
        for n, yn in zip(g, y, strict=True):
            sens[int(n)] = float(abs(yn - base[orders.index(n)]) / CHECK_AMPLITUDE_MM)
    return {"speed_kmh": speed_kmh, "sensitivity": sens, "runs": 1 + len(groups), "duration_s": duration}


def check_calibration(
    cal: Calibration,
    fitted_params: ParameterSet,
    *,
    cells: Sequence[tuple[int, float]] | None = None,
    model: str = "full",
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Simulate the fitted vehicle at a few cells and compare with the calibration's table.

    Parameters
    ----------
    cal : Calibration
        A fitted calibration (``metadata["coverage"]``, and ``metadata["fit"]["correction"]``
        for the correction's share).
    fitted_params : ParameterSet
        The fitted vehicle and track (:meth:`PhysicalParameters.to_parameters`).
    cells : sequence of (order, speed km/h), optional
        Table cells to check (default :func:`check_cells`); each speed must be a table speed.
    model : {"full", "wheelset"}
        Simulator model.
    workers : int
        Processes (one speed each).
    progress : callable, optional
        ``progress(done, total)`` after each speed.

    Returns
    -------
    dict
        ``cells``: per cell ``order``, ``speed_kmh``, ``frequency_hz``, ``simulated_ms2_per_mm``,
        ``table_ms2_per_mm``, ``difference_db`` (simulated vs table), ``correction_db`` (the
        fitted correction's share of the table there) and ``exceeds`` (``|difference| >``
        ``uncertainty_db``); ``rms_db``, ``max_abs_db``, ``uncertainty_db``, ``runs``,
        ``signal_s`` (simulated seconds in all), ``method`` and ``warnings``.

    Raises
    ------
    ValueError
        On a cell outside the table, an unknown model, workers < 1.
    """

    if model not in ("full", "wheelset"):
        raise ValueError(f"model must be 'full' or 'wheelset', was {model!r}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, was {workers}")
    chosen = list(cells) if cells is not None else check_cells(cal)
    index: dict[tuple[int, float], tuple[int, int]] = {}
    for n, v in chosen:
        hit = np.flatnonzero(np.isclose(cal.speeds_kmh, v))
        if not 1 <= int(n) <= int(cal.orders[-1]) or hit.size == 0:
            raise ValueError(f"check cell order {n} at {v} km/h is not in the calibration's table")
        index[(int(n), float(v))] = (int(n) - int(cal.orders[0]), int(hit[0]))
    speeds = sorted({v for _n, v in index})
    jobs = [(fitted_params, v, tuple(n for n, s in index if s == v), model, cal.track_base) for v in speeds]
    results = list(ordered_map(_check_speed, jobs, workers, progress=progress))
    unc = float(cal.metadata.get("uncertainty_db", 0.0))
    corr = cal.metadata.get("fit", {}).get("correction", {})
    out_cells = []
    for res in results:
        v = res["speed_kmh"]
        for n, sim in sorted(res["sensitivity"].items()):
            i, j = index[(n, v)]
            table = float(cal.sensitivity[i, j])
            f = n * v / 3.6 / (2 * math.pi * cal.wheel_radius_m)
            diff = 20 * math.log10(sim / table)
            out_cells.append({
                "order": n, "speed_kmh": v, "frequency_hz": round(f, 2),
                "simulated_ms2_per_mm": sim, "table_ms2_per_mm": table, "difference_db": round(diff, 3),
                "correction_db": round(correction_db(corr, f), 3), "exceeds": bool(abs(diff) > unc),
            })
    diffs = np.asarray([c["difference_db"] for c in out_cells])
    warnings = [
        f"check: order {c['order']} at {c['speed_kmh']:g} km/h ({c['frequency_hz']:.0f} Hz): the full simulator at "
        f"the fitted parameters differs from the table by {c['difference_db']:+.2f} dB, more than the stated "
        f"uncertainty {unc:.2f} dB" + (f" (the fitted correction is {c['correction_db']:+.2f} dB there)"
                                       if c["correction_db"] else "")
        for c in out_cells if c["exceeds"]
    ]
    return {
        "method": "polywheel.dynamics.simulate at the fitted parameters, model " + model + ": polygon of "
                  f"{CHECK_AMPLITUDE_MM * 1e3:g} um harmonics on wheel 1L, smooth track, no noise, line of "
                  "axlebox_1L minus the round-wheel run's (as polywheel.calibration.build)",
        "cells": out_cells,
        "rms_db": float(np.sqrt(np.mean(diffs**2))) if diffs.size else 0.0,
        "max_abs_db": float(np.max(np.abs(diffs))) if diffs.size else 0.0,
        "uncertainty_db": unc,
        "runs": int(sum(r["runs"] for r in results)),
        "signal_s": round(float(sum(r["runs"] * r["duration_s"] for r in results)), 2),
        "warnings": warnings,
    }
