"""Build the severity calibration with the simulator (the seed's Table 2, ours).

For each speed, the car (:func:`polywheel.dynamics.simulate`, full coupled
model by default) runs over a smooth track with no sensor noise and a
polygon on wheel 1L made of several small harmonics at once; the line
amplitude of each order in ``axlebox_1L`` is measured with the same
angle-domain estimator as the analysis (:mod:`polywheel.detect.orders`) and
divided by the harmonic's amplitude in mm.

A round-wheel run on the same track is subtracted (complex line amplitudes) so
that the track's own lines (fastener passing and its harmonics, which leak
into neighbouring orders) do not enter the table. Harmonics are run in
``n_groups`` groups of orders congruent modulo
``n_groups`` (1, 6, 11, ...): second-order intermodulation of the Hertz
contact (sums and differences of two orders, double orders) then never lands on
an order of the same group. The cross-talk ratios need the trailing axle's
wheel 2L as a source too; a run carries a group on 1L and another on 2L where
neither group meets the second-order products of the other, or those of the
two together (:func:`_runs_of_speed`: 6 runs instead of 10 for 5 groups), and
each speed's round-wheel run is simulated once. Every run is one task of the
process pool. The amplitude per harmonic (default 1 µm) is small
against the static contact compression (~0.07 mm), well inside the linear
range. The dynamic contact force per mm gives the loss-of-contact limit:
the polygon amplitude at which the force line reaches the static wheel load,
stored as the matching line acceleration (``contact_loss_ms2``).

Past loss of contact the response is less than linear
(:func:`extend_large_amplitude`): in each (order, speed) cell where the
linear prediction for the largest amplitude reaches ``threshold`` times the
contact-loss acceleration, a polygon of that ONE order (contact loss is a
global nonlinearity: several harmonics at once would interact) runs at each
amplitude of a grid, on the same smooth track, with the round-wheel run
subtracted as above. The curve is scaled to meet the linear table at its
first (anchor) amplitude, still in the linear range.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from polywheel import __version__
from polywheel._checks import choice, count
from polywheel._parallel import available_cpus, ordered_map

if TYPE_CHECKING:
    from polywheel.params import ParameterSet
from polywheel.calibration.model import MIN_ELASTICITY, Calibration, LargeAmplitudeTable
from polywheel.calibration.receptance import TRACK_BASES
from polywheel.calibration.speed_grid import speed_shape
from polywheel.detect.orders import angle_resample

__all__ = [
    "build_calibration",
    "calibration_line_amplitudes",
    "simulate_calibration_run",
    "extend_large_amplitude",
    "DEFAULT_SPEEDS_KMH",
    "DEFAULT_LARGE_AMPLITUDES_MM",
    "DEFAULT_LINEAR_LIMIT_MM",
    "DEFAULT_MAX_ORDER",
    "DEFAULT_MIN_REVOLUTIONS",
    "run_duration_s",
    "runs_per_speed",
]

log = logging.getLogger(__name__)

#: Speeds of the shipped table (km/h): metro (30-120) to high speed (150-400).
DEFAULT_SPEEDS_KMH: tuple[float, ...] = (
    30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 120.0,
    150.0, 175.0, 200.0, 225.0, 250.0, 275.0, 300.0, 325.0, 350.0, 375.0, 400.0,
)

#: Highest order of the shipped table: on its 0.46 m wheel, order 40 is a 72 mm wavelength, below
#: the shortest polygon wavelengths seen in service (~80-90 mm) and the detector's default 80 mm.
DEFAULT_MAX_ORDER = 40

#: Wheel revolutions each calibration run lasts at least (5 last 0.6 s at 87 km/h; slower, they set the record): the
#: shortest record whose table matches that of 8 revolutions (the default up to 2026-12) to 0.007 dB
#: at 30 and 60 km/h, orders 1-40 (4 revolutions: 0.02 dB), against the 0.9 dB the table
#: claims (:data:`~polywheel.calibration.model.SIMULATED_UNCERTAINTY_DB`;
#: ``benchmarks/history/2026-12-24-calroom.md``). The 0.6 s floor stays: at 300 km/h a 0.4 s record
#: moves a cell by 0.22 dB (the vehicle's transients decay in time, not in revolutions).
DEFAULT_MIN_REVOLUTIONS = 5.0

#: OOR amplitudes (mm) of the shipped large-amplitude curves: past the 0.10 mm of the test
#: grid with margin, up to where the curve flattens at high orders.
DEFAULT_LARGE_AMPLITUDES_MM: tuple[float, ...] = (0.02, 0.04, 0.06, 0.08, 0.10, 0.12, 0.15, 0.20, 0.25)

#: Anchor of the large-amplitude curves (mm): linear to 0.2 % even at the most sensitive cells.
DEFAULT_LINEAR_LIMIT_MM = 0.01


def run_duration_s(speed_kmh: float, radius_m: float, duration: float, min_revolutions: float) -> float:
    """Simulated record (s) of a calibration run: ``duration``, longer when that is under ``min_revolutions``.

    Examples
    --------
    >>> round(run_duration_s(30.0, 0.46, 0.6, 8.0), 3)  # 8 revolutions of 2.89 m at 8.33 m/s
    2.775
    >>> run_duration_s(300.0, 0.46, 0.6, 8.0)
    0.6
    """
    return max(float(duration), float(min_revolutions) * 2.0 * math.pi * radius_m / (speed_kmh / 3.6))


def runs_per_speed(max_order: int = DEFAULT_MAX_ORDER, model: str = "full", n_groups: int = 5) -> int:
    """Simulated runs per speed of :func:`build_calibration`: the round-wheel run and the polygon runs.

    Examples
    --------
    >>> runs_per_speed()  # 5 groups on 1L and 2L in 6 runs, and the round wheels
    7
    >>> runs_per_speed(model="wheelset")
    6
    """
    sources = ("1L", "2L") if model == "full" else ("1L",)
    return 1 + len(_runs_of_speed(tuple(range(1, max_order + 1)), n_groups, sources))


def calibration_line_amplitudes(x: np.ndarray, fs: float, speed_ms: float, radius: float, orders: np.ndarray) -> np.ndarray:
    """Complex Hann-DFT line amplitudes at integer ``orders`` (|.| = peak amplitude).

    The measuring method of the calibration table: ``x`` resampled to the wheel
    angle at the constant ``speed_ms`` and ``radius`` (m), one DFT per order.
    """
    return _line_amplitudes({"x": x}, fs, speed_ms, radius, orders)["x"]


def _line_amplitudes(signals: dict[str, np.ndarray], fs: float, speed_ms: float, radius: float,
                     orders: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`calibration_line_amplitudes` of several signals of one run (one DFT matrix for all)."""
    out: dict[str, np.ndarray] = {}
    ph: np.ndarray | None = None
    revs: np.ndarray | None = None
    w = np.zeros(0)
    for name, x in signals.items():
        sig = angle_resample(x, fs, speed_ms, radius)
        v = sig.values - sig.values.mean()
        if ph is None or revs is None or not np.array_equal(revs, sig.revs):
            revs = sig.revs
            w = np.hanning(v.size + 1)[:-1]
            ph = np.exp(-2j * math.pi * np.outer(orders, revs))
        out[name] = 2.0 * (ph @ (v * w)) / w.sum()
    return out


def simulate_calibration_run(params: ParameterSet, speed_kmh: float, wheel: str, orders: np.ndarray, amp_m: float,
                    duration: float, model: str, track_base: str = "rigid-foundation") -> tuple[Any, dict[str, Any]]:
    """One calibration run: the car on a smooth track, no noise, ``orders`` of ``amp_m`` (m) on ``wheel``.

    Returns the simulated recording and the simulator's details (contact forces).
    """
    return _simulate_polygons(params, speed_kmh, {wheel: tuple(int(n) for n in orders)}, amp_m, duration, model,
                              track_base)


def _simulate_polygons(params: ParameterSet, speed_kmh: float, orders_by_wheel: dict[str, tuple[int, ...]],
                       amp_m: float, duration: float, model: str,
                       track_base: str = "rigid-foundation") -> tuple[Any, dict[str, Any]]:
    """A calibration run with ``orders_by_wheel[w]`` of ``amp_m`` (m) on each wheel ``w`` (none: round wheels)."""
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import Harmonic

    polygons = {
        wheel: tuple(Harmonic(int(n), amp_m, phase=0.7 * k) for k, n in enumerate(orders))
        for wheel, orders in orders_by_wheel.items()
        if len(orders)
    }
    sc = Scenario(
        speed_kmh=speed_kmh,
        duration=duration,
        polygons=polygons,
        track_irregularity=None,
        noise_rms=0.0,
        seed=0,
        params=params,
        model=model,
        track_base=track_base,
    )
    return simulate(sc, return_details=True)


def _product_classes(c: int, first: int, n_groups: int) -> set[int]:
    """Groups (orders ``n`` with ``(n - first) % n_groups``) that second-order products of group ``c`` reach.

    Two orders of the group sum to group ``2c + first`` and differ by a multiple of ``n_groups``
    (group ``-first``); a double order is a sum.
    """
    return {(2 * c + first) % n_groups, (-first) % n_groups}


def _runs_of_speed(orders: tuple[int, ...], n_groups: int, sources: tuple[str, ...]) -> list[dict[str, tuple[int, ...]]]:
    """The polygon runs of one speed: every (source wheel, group) once, two sources per run where that is clean.

    Two wheels share a run when neither group meets the other's second-order products
    (:func:`_product_classes`), nor the products of one with the other through the rail
    (sum and differences of an order of each); a group that can share with none runs alone.
    Each returned run maps a source wheel to its orders.
    """
    first = orders[0]
    groups = [g for g in range(n_groups) if any((n - first) % n_groups == g for n in orders)]
    sel = {g: tuple(n for n in orders if (n - first) % n_groups == g) for g in groups}

    def clean(a: int, b: int) -> bool:
        cross = {(a + b + first) % n_groups, (a - b - first) % n_groups, (b - a - first) % n_groups}
        return a != b and not ({a, b} & (_product_classes(a, first, n_groups) | _product_classes(b, first, n_groups)
                                         | cross))

    if len(sources) != 2:
        return [{src: sel[g]} for src in sources for g in groups]
    left = {(src, g) for src in sources for g in groups}
    runs: list[dict[str, tuple[int, ...]]] = []
    for a in groups:
        for b in groups:
            if (sources[0], a) in left and (sources[1], b) in left and clean(a, b):
                runs.append({sources[0]: sel[a], sources[1]: sel[b]})
                left -= {(sources[0], a), (sources[1], b)}
    runs.extend({src: sel[g]} for src in sources for g in groups if (src, g) in left)
    return runs


def _run_point(job: tuple[Any, float, dict[str, tuple[int, ...]], tuple[int, ...], float, float, str, str]
               ) -> dict[str, Any]:
    """One simulated run of the grid: the complex line amplitudes of every channel (and 1L's contact force)."""
    params, speed_kmh, orders_by_wheel, orders, amp_m, duration, model, track_base = job
    radius = params.vehicle.wheel_radius
    v = speed_kmh / 3.6
    all_orders = np.asarray(orders)
    rec, details = _simulate_polygons(params, speed_kmh, orders_by_wheel, amp_m, duration, model, track_base)
    # the round-wheel run at every order; a polygon run at its own orders only
    wanted = np.asarray(sorted({n for o in orders_by_wheel.values() for n in o})) if orders_by_wheel else all_orders
    signals = dict(rec.channels)
    signals[" force 1L"] = np.asarray(details["contact_force"]["1L"], dtype=np.float64)
    got = _line_amplitudes(signals, rec.fs, v, radius, wanted)
    rows = np.searchsorted(all_orders, wanted)

    def on_all_orders(z: np.ndarray) -> np.ndarray:
        full = np.full(all_orders.size, np.nan + 0j)
        full[rows] = z
        return full

    force = on_all_orders(got.pop(" force 1L"))
    lines = {name: on_all_orders(z) for name, z in got.items()}
    return {"lines": lines, "force": force, "static_load": float(details["static_contact_force"]["1L"])}


def _speed_table(speed_kmh: float, orders: tuple[int, ...], amp_m: float, runs: list[dict[str, tuple[int, ...]]],
                 results: list[dict[str, Any]]) -> dict[str, Any]:
    """Sensitivity, force per mm and cross-talk of one speed from its round-wheel run and polygon runs.

    ``results[0]`` is the round-wheel run; ``results[1:]`` the runs of ``runs``. The round-wheel
    run's complex lines (fastener passing and its harmonics, which leak into neighbouring
    orders such as 9 next to 8.89) are subtracted from each.
    """
    base, rest = results[0], results[1:]
    index = {n: i for i, n in enumerate(orders)}
    sens = np.zeros(len(orders))
    force = np.zeros(len(orders))
    crosstalk: dict[str, dict[str, np.ndarray]] = {}
    for run, res in zip(runs, rest, strict=True):
        for src, src_orders in run.items():
            sel = np.asarray([index[n] for n in src_orders], dtype=int)
            own = f"axlebox_{src}"
            y = res["lines"][own][sel] - base["lines"][own][sel]
            if src == "1L":
                sens[sel] = np.abs(y) / (amp_m * 1e3)
                force[sel] = np.abs(res["force"][sel] - base["force"][sel]) / (amp_m * 1e3)
            table = crosstalk.setdefault(src, {})
            for name, lines in res["lines"].items():
                if name != own:
                    yo = lines[sel] - base["lines"][name][sel]
                    table.setdefault(name, np.zeros(len(orders), dtype=complex))[sel] = yo / y
    return {"speed_kmh": speed_kmh, "sensitivity": sens, "force_per_mm": force,
            "static_load": base["static_load"], "crosstalk": crosstalk}


def _run_large_speed(job: tuple[Any, float, tuple[int, ...], tuple[float, ...], float, str, str]) -> dict[str, Any]:
    params, speed_kmh, orders, amps_mm, duration, model, track_base = job
    radius = params.vehicle.wheel_radius
    v = speed_kmh / 3.6
    orders_arr = np.asarray(orders, dtype=int)
    rec0, _ = simulate_calibration_run(params, speed_kmh, "1L", np.zeros(0, dtype=int), 0.0, duration, model,
                                       track_base)
    base = calibration_line_amplitudes(rec0.channels["axlebox_1L"], rec0.fs, v, radius, orders_arr)
    acc: dict[int, list[float]] = {}
    for i, n in enumerate(orders):
        row = []
        for a in amps_mm:
            rec, _ = simulate_calibration_run(params, speed_kmh, "1L", orders_arr[i : i + 1], a * 1e-3, duration, model,
                                              track_base)
            y = calibration_line_amplitudes(rec.channels["axlebox_1L"], rec.fs, v, radius, orders_arr[i : i + 1])[0]
            row.append(float(abs(y - base[i])))
        acc[int(n)] = row
    return {"speed_kmh": speed_kmh, "acceleration": acc}


def _same_parameters(p: ParameterSet, recorded: Any) -> bool:
    """Whether ``recorded`` (a calibration's ``metadata["params"]``) is the parameter set ``p``.

    Keys added to the parameters since the file was written take their defaults there.
    """
    from polywheel.params import parameters_to_dict

    if json.loads(json.dumps(parameters_to_dict(p))) == recorded:
        return True
    return isinstance(recorded, dict) and _recorded_parameters(recorded) == p


def _recorded_parameters(recorded: dict[str, Any]) -> ParameterSet | None:
    """The parameter set a calibration's ``metadata["params"]`` records (``None`` if unreadable)."""
    from polywheel.params import parameters_from_dict

    try:
        return parameters_from_dict(recorded)
    except (ValueError, TypeError):
        return None


def _map(fn: Callable[[Any], dict[str, Any]], jobs: list[Any], workers: int,
         progress: Callable[[int, int], None] | None) -> list[dict[str, Any]]:
    return list(ordered_map(fn, jobs, workers, progress=progress))


def extend_large_amplitude(
    cal: Calibration,
    params: ParameterSet | None = None,
    *,
    amplitudes_mm: Sequence[float] = DEFAULT_LARGE_AMPLITUDES_MM,
    linear_limit_mm: float = DEFAULT_LINEAR_LIMIT_MM,
    threshold: float = 0.5,
    duration: float | None = None,
    min_revolutions: float | None = None,
    model: str | None = None,
    workers: int | None = 1,
    progress: Callable[[int, int], None] | None = None,
    reuse: Calibration | None = None,
    min_speed_kmh: float = 0.0,
    simulate: np.ndarray | None = None,
    orders_per_job: int | None = None,
) -> Calibration:
    """Add the large-amplitude (past loss of contact) curves to a linear calibration.

    In every cell where ``sensitivity * max(amplitudes_mm) > threshold *
    contact_loss_ms2`` (every cell when the contact-loss limit is unknown),
    a polygon of that single order on wheel 1L runs at ``linear_limit_mm``
    (the anchor) and at each of ``amplitudes_mm``, on a smooth track without
    sensor noise; the order's line amplitude in ``axlebox_1L`` is measured as
    in :func:`build_calibration` (round-wheel run subtracted) and the curve
    scaled by ``s · linear_limit_mm / A(linear_limit_mm)`` so that it meets the
    linear table at the anchor. The linear table is not changed.

    Parameters
    ----------
    cal : Calibration
        The linear calibration (an existing large-amplitude table is replaced).
    params : ParameterSet, optional
        The parameters ``cal`` was built with (default: the seed's Table 1);
        checked against ``cal.metadata["params"]`` when that is recorded.
    amplitudes_mm : sequence of float
        OOR amplitudes of the curve points (mm), increasing, above ``linear_limit_mm``.
    linear_limit_mm : float
        Anchor amplitude (mm), in (0, 0.01]: the linear table holds up to it.
    threshold : float
        Fraction (>= 0) of the contact-loss acceleration that the linear
        prediction for the largest amplitude must exceed for a cell to get a curve.
    duration : float, optional
        Simulated record per run (s); default ``cal.metadata["duration_s"]`` or 0.6.
    min_revolutions : float, optional
        Each run lasts at least this many wheel revolutions (:func:`run_duration_s`);
        default ``cal.metadata["min_revolutions"]`` or 0 (``duration`` at every speed).
    model : {"full", "wheelset"}, optional
        Simulator model; default ``cal.metadata["model"]`` or ``"full"``. The track base is the
        table's (``cal.metadata["track_base"]``, the rigid foundation for a file without one).
    workers : int or None
        Processes (one speed per task); ``None``: one per CPU this process may use.
    progress : callable, optional
        ``progress(done, total)`` after each speed.
    reuse : Calibration, optional
        An earlier calibration of the same parameters, model, anchor and
        amplitudes: a cell it has a curve for (same order and speed, its run
        as long as this one's) is taken from it instead of simulated. A run
        does not depend on the linear table, so the copy is what the runs
        would give; only the anchor scale follows the new table
        (``s_new / s_old``).
    min_speed_kmh : float
        Only speeds from this one up get curves (their cells below stay linear:
        past loss of contact the amplitude is then a lower bound).
    simulate : ndarray of bool, shape (n_orders, n_speeds), optional
        Only these cells are simulated (default: all); a qualifying cell outside
        it gets ``reuse``'s curve or none. With ``reuse`` set to the previous
        chunk's result this builds the table in chunks that can be saved and
        resumed (a curve does not depend on which other cells are built).
    orders_per_job : int, optional
        Split each speed's orders into tasks of at most this many (default: one
        task per speed), so that ``workers`` share a speed; every task repeats
        the speed's round-wheel run, which gives the same numbers.

    Returns
    -------
    Calibration
        ``cal`` with ``large_amplitude`` set and ``metadata["large_amplitude"]``
        recording how it was built.

    Raises
    ------
    ValueError
        On bad arguments (the message names the argument).
    """
    from polywheel.params import ParameterSet, default_parameters

    if not isinstance(cal, Calibration):
        raise ValueError(f"cal must be a Calibration, got {type(cal).__name__}")
    p = params if params is not None else default_parameters()
    if not isinstance(p, ParameterSet):
        raise ValueError(f"params must be a ParameterSet, got {type(p).__name__}")
    recorded = cal.metadata.get("params")
    if recorded is not None and not _same_parameters(p, recorded):
        raise ValueError("params differ from those the calibration was built with (metadata['params'])")
    if not math.isclose(p.vehicle.wheel_radius, cal.wheel_radius_m, rel_tol=1e-9):
        raise ValueError(
            f"params: wheel radius {p.vehicle.wheel_radius} m differs from the calibration's {cal.wheel_radius_m} m"
        )
    if not (isinstance(linear_limit_mm, int | float) and 0 < linear_limit_mm <= 0.01):
        raise ValueError(f"linear_limit_mm must be in (0, 0.01] mm (linear range), was {linear_limit_mm!r}")
    amps = [float(a) for a in amplitudes_mm]
    if not amps or amps[0] <= linear_limit_mm or any(b <= a for a, b in zip(amps, amps[1:], strict=False)) \
            or not all(math.isfinite(a) for a in amps):
        raise ValueError(
            f"amplitudes_mm must be increasing and above linear_limit_mm ({linear_limit_mm}), was {list(amplitudes_mm)!r}"
        )
    if not (isinstance(threshold, int | float) and math.isfinite(threshold) and threshold >= 0):
        raise ValueError(f"threshold must be a finite number >= 0, was {threshold!r}")
    dur = float(cal.metadata.get("duration_s", 0.6)) if duration is None else duration
    if not (isinstance(dur, int | float) and math.isfinite(dur) and dur > 0):
        raise ValueError(f"duration must be > 0 s, was {duration!r}")
    revs = float(cal.metadata.get("min_revolutions", 0.0)) if min_revolutions is None else min_revolutions
    if not (isinstance(revs, int | float) and math.isfinite(revs) and revs >= 0):
        raise ValueError(f"min_revolutions must be a finite number >= 0, was {min_revolutions!r}")
    mdl = str(cal.metadata.get("model", "full")) if model is None else model
    if mdl not in ("full", "wheelset"):
        raise ValueError(f"model must be 'full' or 'wheelset', was {model!r}")
    workers = available_cpus() if workers is None else count(workers, "workers")

    if cal.contact_loss_ms2 is None:
        cells = np.ones(cal.sensitivity.shape, dtype=bool)
    else:
        cells = cal.sensitivity * amps[-1] > threshold * cal.contact_loss_ms2
    if not (isinstance(min_speed_kmh, int | float) and math.isfinite(min_speed_kmh)):
        raise ValueError(f"min_speed_kmh must be a finite number, was {min_speed_kmh!r}")
    qualifying = int(cells.sum())
    cells = cells & (cal.speeds_kmh >= min_speed_kmh)[None, :]
    if simulate is None:
        wanted = np.ones(cells.shape, dtype=bool)
    else:
        wanted = np.asarray(simulate)
        if wanted.dtype != bool or wanted.shape != cells.shape:
            raise ValueError(f"simulate must be a bool array of shape {cells.shape} (orders x speeds), "
                             f"was {wanted.dtype} {wanted.shape}")
    if orders_per_job is not None:
        orders_per_job = count(orders_per_job, "orders_per_job")
    grid = (float(linear_limit_mm), *amps)
    base = cal.track_base
    copied = _reusable_curves(reuse, cal, p, cells, amps, float(linear_limit_mm), mdl, dur, revs)
    todo = cells & ~np.isfinite(copied[:, :, 0]) & wanted
    jobs = []
    for j, v in enumerate(cal.speeds_kmh):
        orders_v = tuple(int(n) for n in cal.orders[todo[:, j]])
        step = len(orders_v) if orders_per_job is None else orders_per_job
        # tasks of near-equal size (the runs of one speed all last the same)
        n_jobs = math.ceil(len(orders_v) / step) if orders_v else 0
        for k in range(n_jobs):
            jobs.append((p, float(v), orders_v[k::n_jobs], grid,
                         run_duration_s(float(v), p.vehicle.wheel_radius, dur, revs), mdl, base))
    results: dict[float, dict[int, list[float]]] = {}
    for r in _map(_run_large_speed, jobs, workers, progress):
        results.setdefault(r["speed_kmh"], {}).update(r["acceleration"])
    acc = np.full((*cal.sensitivity.shape, len(amps)), np.nan)
    for i, n in enumerate(cal.orders):
        for j, v in enumerate(cal.speeds_kmh):
            if todo[i, j]:
                row = np.asarray(results[float(v)][int(n)])
                acc[i, j] = row[1:] * (cal.sensitivity[i, j] * linear_limit_mm / row[0])
            elif cells[i, j]:
                acc[i, j] = copied[i, j]  # NaN where neither reused nor simulated (no curve)
    table = LargeAmplitudeTable(linear_limit_mm=float(linear_limit_mm), amplitudes_mm=np.asarray(amps),
                                acceleration_ms2=acc)
    meta = dict(cal.metadata)
    meta["large_amplitude"] = {
        "source": "polywheel.calibration.build.extend_large_amplitude",
        "runs": "one order per run on wheel 1L, smooth track, no sensor noise, seed 0; "
        "line amplitude of axlebox_1L minus the round-wheel run's (complex)",
        "cells": f"sensitivity * {amps[-1]} mm > {threshold:g} * contact_loss_ms2",
        "n_cells": int(np.isfinite(acc[:, :, 0]).sum()),
        "n_cells_reused": int(np.isfinite(copied[:, :, 0]).sum()),
        "n_cells_without_curve": int((cells & ~np.isfinite(acc[:, :, 0])).sum()),
        "n_cells_qualifying": qualifying,
        "min_speed_kmh": float(min_speed_kmh),
        "threshold": threshold,
        "linear_limit_mm": float(linear_limit_mm),
        "amplitudes_mm": amps,
        "anchor": "each curve scaled by s * linear_limit_mm / A(linear_limit_mm)",
        "min_elasticity": MIN_ELASTICITY,
        "model": mdl,
        "duration_s": float(dur),
        "min_revolutions": float(revs),
        "polywheel_version": __version__,
    }
    return dataclasses.replace(cal, large_amplitude=table, metadata=meta)


def _reusable_curves(reuse: Calibration | None, cal: Calibration, p: ParameterSet, cells: np.ndarray,
                     amps: list[float], linear_limit_mm: float, model: str, duration: float,
                     min_revolutions: float) -> np.ndarray:
    """``reuse``'s curves rescaled to ``cal``'s table where they are what a run would give (NaN elsewhere)."""
    out = np.full((*cal.sensitivity.shape, len(amps)), np.nan)
    t = None if reuse is None else reuse.large_amplitude
    if reuse is None or t is None:
        return out
    meta = reuse.metadata.get("large_amplitude", {})
    same = (
        _same_parameters(p, reuse.metadata.get("params"))
        and reuse.track_base == cal.track_base
        and meta.get("model") == model
        and math.isclose(t.linear_limit_mm, linear_limit_mm)
        and t.amplitudes_mm.size == len(amps) and np.allclose(t.amplitudes_mm, amps)
    )
    if not same:
        raise ValueError("reuse: its large-amplitude table was built with other parameters, track base, model, anchor "
                         "or amplitudes")
    old_dur = float(meta.get("duration_s", 0.6))
    old_revs = float(meta.get("min_revolutions", 0.0))
    radius = p.vehicle.wheel_radius
    rows = {int(n): i for i, n in enumerate(reuse.orders)}
    for j, v in enumerate(cal.speeds_kmh):
        hit = np.flatnonzero(np.isclose(reuse.speeds_kmh, v))
        if hit.size == 0:
            continue
        jj = int(hit[0])
        if not math.isclose(run_duration_s(float(v), radius, old_dur, old_revs),
                            run_duration_s(float(v), radius, duration, min_revolutions)):
            continue
        for i, n in enumerate(cal.orders):
            ii = rows.get(int(n))
            if cells[i, j] and ii is not None and t.has_curve[ii, jj]:
                out[i, j] = t.acceleration_ms2[ii, jj] * (cal.sensitivity[i, j] / reuse.sensitivity[ii, jj])
    return out


def build_calibration(
    params: ParameterSet | None = None,
    *,
    speeds_kmh: Sequence[float] = DEFAULT_SPEEDS_KMH,
    max_order: int = DEFAULT_MAX_ORDER,
    amplitude_mm: float = 0.001,
    n_groups: int = 5,
    duration: float = 0.6,
    min_revolutions: float = DEFAULT_MIN_REVOLUTIONS,
    model: str = "full",
    workers: int | None = 1,
    progress: Callable[[int, int], None] | None = None,
    large_amplitudes_mm: Sequence[float] | None = None,
    track_base: str = "rigid-foundation",
) -> Calibration:
    """Simulate and tabulate axle-box acceleration per mm of OOR by order and speed.

    Parameters
    ----------
    params : ParameterSet, optional
        Vehicle/track/contact/sensor parameters (default: the seed's Table 1).
    speeds_kmh : sequence of float
        Table speeds, increasing.
    max_order : int
        Orders 1 .. max_order.
    amplitude_mm : float
        Radius-deviation amplitude of each calibration harmonic (mm).
    n_groups : int
        Orders are simulated in this many interleaved groups (see module notes).
    duration : float
        Simulated record per run (s), at least.
    min_revolutions : float
        Each run lasts at least this many wheel revolutions (longer than
        ``duration`` at low speed, see :func:`run_duration_s`): order 1 at 30 km/h
        needs a record of seconds.
    model : {"full", "wheelset"}
        Simulator model (``"wheelset"`` is the quick reduced model).
    workers : int or None
        Processes (one simulated run per task: the round-wheel run and the polygon runs of
        every speed); ``None``: one per CPU this process may use.
    progress : callable, optional
        ``progress(done, total)`` after each simulated run (and again, from 1, after each speed of the
        large-amplitude runs).
    large_amplitudes_mm : sequence of float, optional
        Also add the large-amplitude curves at these OOR amplitudes (mm) with
        :func:`extend_large_amplitude` (default settings otherwise); ``None``:
        the table is linear only.
    track_base : str
        What carries the slab in the simulator (``Scenario.track_base``, one of
        :data:`~polywheel.calibration.receptance.TRACK_BASES`); recorded as ``metadata["track_base"]``.

    Returns
    -------
    Calibration
        With ``contact_loss_ms2``, ``large_amplitude`` when asked for, and, in ``metadata["crosstalk"][source]``
        (source wheels 1L and 2L, the leading and trailing axle of a bogie), the
        complex ratio of the line on every other channel to that on the source's; ``speed_shape``
        (:func:`~polywheel.calibration.speed_grid.speed_shape`): how the line per mm bends between the
        simulated speeds, from the frequency-domain model of the same vehicle and track.

    Raises
    ------
    ValueError
        On bad arguments.
    """
    from polywheel.params import ParameterSet, default_parameters, parameters_to_dict

    p = params if params is not None else default_parameters()
    if not isinstance(p, ParameterSet):
        raise ValueError(f"params must be a ParameterSet, got {type(p).__name__}")
    speeds = [float(s) for s in speeds_kmh]
    if not speeds or any(s <= 0 for s in speeds) or any(b <= a for a, b in zip(speeds, speeds[1:], strict=False)):
        raise ValueError(f"speeds_kmh must be increasing and > 0, was {list(speeds_kmh)!r}")
    max_order = count(max_order, "max_order")
    if not (0 < amplitude_mm <= 0.01):
        raise ValueError(f"amplitude_mm must be in (0, 0.01] mm (linear range), was {amplitude_mm!r}")
    workers = available_cpus() if workers is None else count(workers, "workers")
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be > 0 s, was {duration!r}")
    if not (isinstance(min_revolutions, int | float) and math.isfinite(min_revolutions) and min_revolutions >= 0):
        raise ValueError(f"min_revolutions must be a finite number >= 0, was {min_revolutions!r}")
    if large_amplitudes_mm is not None and (
        isinstance(large_amplitudes_mm, str | bytes) or not isinstance(large_amplitudes_mm, Sequence)
    ):
        raise ValueError(f"large_amplitudes_mm must be a sequence of amplitudes (mm), was {large_amplitudes_mm!r}")
    choice(track_base, "track_base", TRACK_BASES)
    orders = tuple(range(1, max_order + 1))
    radius = p.vehicle.wheel_radius
    # 1L (leading axle of its bogie) and, for the full model, 2L (trailing): the rail
    # carries the line forwards and backwards with different phases
    runs = _runs_of_speed(orders, n_groups, ("1L", "2L") if model == "full" else ("1L",))
    durations = [run_duration_s(s, radius, duration, min_revolutions) for s in speeds]
    # one task per simulated run (the round-wheel run of a speed first), two sources per run where clean
    jobs = [
        (p, s, run, orders, amplitude_mm * 1e-3, d, model, track_base)
        for s, d in zip(speeds, durations, strict=True)
        for run in ({}, *runs)
    ]
    done = _map(_run_point, jobs, workers, progress)
    per_speed = 1 + len(runs)
    results = [
        _speed_table(s, orders, amplitude_mm * 1e-3, runs, done[k * per_speed:(k + 1) * per_speed])
        for k, s in enumerate(speeds)
    ]
    sens = np.column_stack([r["sensitivity"] for r in results])
    force = np.column_stack([r["force_per_mm"] for r in results])
    static = float(results[0]["static_load"])
    # polygon amplitude (mm) at which the force line reaches the static load -> its acceleration
    contact_loss = sens * static / np.maximum(force, 1e-9)
    crosstalk = {
        src: {
            name: {
                "re": np.round(np.column_stack([r["crosstalk"][src][name].real for r in results]), 5).tolist(),
                "im": np.round(np.column_stack([r["crosstalk"][src][name].imag for r in results]), 5).tolist(),
            }
            for name in results[0]["crosstalk"][src]
        }
        for src in results[0]["crosstalk"]
    }
    meta = {
        "source": "polywheel calibrate",
        "model": model,
        "track_base": track_base,
        "amplitude_mm_per_harmonic": amplitude_mm,
        "n_groups": n_groups,
        "duration_s": duration,
        "min_revolutions": float(min_revolutions),
        "run_duration_s": {f"{s:g}": round(d, 4) for s, d in zip(speeds, durations, strict=True)},
        "runs_per_speed": per_speed,
        "static_wheel_load_n": static,
        "polywheel_version": __version__,
        "params": parameters_to_dict(p),
        "crosstalk": crosstalk,
    }
    cal = Calibration(
        orders=np.asarray(orders),
        speeds_kmh=np.asarray(speeds),
        sensitivity=sens,
        contact_loss_ms2=contact_loss,
        wheel_radius_m=p.vehicle.wheel_radius,
        metadata=meta,
        speed_shape=speed_shape(p, orders, speeds, track_base),
    )
    if large_amplitudes_mm is None:
        return cal
    return extend_large_amplitude(
        cal, p, amplitudes_mm=large_amplitudes_mm, duration=duration, min_revolutions=min_revolutions, model=model,
        workers=workers, progress=progress
    )
