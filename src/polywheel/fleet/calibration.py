"""``polywheel fleet calibrate``: a vehicle's calibration fitted to workshop measurements, from the store.

1. The measurement file (:func:`read_fleet_measurements`) names each wheel by ``train,car,wheel``
   and the day it was measured (``date``), not by a recording: columns
   ``train,car,wheel,date,order,amplitude_mm`` (or ``...,wavelength_m,level_db``, the spectrum
   form of :mod:`polywheel.calibration.measurements`).
2. Each measured wheel is joined (:func:`join_measurements`) with the nearest stored recording of
   that train, car and axle box within ``window_days`` of its date (ties: the latest analysis). The
   pair's line acceleration is the one the store kept for that order (schema 7: the own part
   after the cross-talk separation that the analysis inverted into the amplitude), read at the
   channel's stored speed and radius: no recording is read again.
3. The transfer is fitted (:func:`polywheel.calibration.fit.fit_calibration`) and stored in the
   ``calibrations`` table for the vehicle and its trains; then every stored finding of those
   trains is re-read with it (:func:`reread_amplitudes`): amplitude, level, class, uncertainty,
   the recording's calibration. Findings stored before schema 7 have no line acceleration and
   keep their old amplitude (the summary counts them).

What a re-read cannot change: the cross-talk separation (the own part of a line) was made with
the analysis calibration's ratios; where the fitted vehicle's ratios differ from those by more
than :data:`polywheel.calibration.workflow.RATIO_TOLERANCE` at the measured cells, a warning says
so (analyse the recordings again to separate them with the new ratios). Under a varying speed
the analysis averaged per-segment readings; the re-read reads the equivalent line acceleration
at the mean speed (exact at a constant speed).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

from polywheel._moved import moved_names
from polywheel.calibration.measurements import MeasurementRow, RowWheel, read_measurement_table
from polywheel.calibration.model import Calibration
from polywheel.calibration.pairs import MeasuredPair
from polywheel.calibration.reread import ReRead, reread_stored
from polywheel.fleet.store import Store

__all__ = [
    "FleetMeasurement",
    "read_fleet_measurements",
    "join_measurements",
    "JoinResult",
    "reread_amplitudes",
    "ReRead",
    "fleet_calibrate",
    "FleetCalibration",
    "DEFAULT_WINDOW_DAYS",
    "WHEEL_POSITIONS",
]

#: Re-reading a finding is calibration's, not the store's (old path warns until 0.3).
MOVED = {"reread_finding": "polywheel.calibration.reread"}
__getattr__, __dir__ = moved_names(__name__, MOVED, removal="0.3", own=__all__)

#: A measurement is joined with the nearest recording within this many days (either side).
DEFAULT_WINDOW_DAYS = 14.0
#: The axle-box positions a measured wheel may name.
WHEEL_POSITIONS = tuple(f"{axle}{side}" for axle in range(1, 5) for side in "LR")

_KEYS = ("train", "car", "wheel", "date")


@dataclass(frozen=True)
class FleetMeasurement:
    """One measured order of one wheel of the fleet: the row and the day it was measured (aware UTC)."""

    row: MeasurementRow
    measured_at: datetime

    @property
    def wheel_id(self) -> str:
        """``TRAIN/CAR/POSITION``."""
        return f"{self.row.train}/{self.row.car}/{self.row.wheel}"

    def describe(self, source: str | Path) -> str:
        """``FILE line N: wheel T01/1/2L measured 2026-01-03 order 20`` for messages."""
        what = f"order {self.row.order}" if self.row.order is not None else f"wavelength {self.row.wavelength_m:g} m"
        return f"{self.row.where(source)}: wheel {self.wheel_id} measured {self.measured_at.date()} {what}"


def read_fleet_measurements(path: str | Path) -> tuple[list[FleetMeasurement], str]:
    """Read and check a fleet measurement file.

    Returns
    -------
    (measurements, form)
        The rows (file order) as :class:`FleetMeasurement` and the form, as
        :func:`~polywheel.calibration.measurements.read_measurement_table` gives them.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        On a missing or unknown column (``recording`` included: the fleet joins by
        train, car, wheel and date), both forms mixed, an empty value, a wheel that is not
        an axle-box position 1L-4R, a date that is not ISO-8601, a negative or zero amplitude,
        an order out of range, a duplicate row, or one wheel, order and date measured twice
        with different values. The message names the file and line; the checks and messages
        shared with ``polywheel calibrate --measured`` are
        :func:`polywheel.calibration.measurements.read_measurement_table`'s.
    """
    from polywheel.fleet.worker import parse_timestamp

    path = Path(path)

    def identify(values: dict[str, str], where: str) -> RowWheel:
        wheel = values["wheel"].upper()
        if wheel not in WHEEL_POSITIONS:
            raise ValueError(f"{where}: unknown wheel {values['wheel']!r} (an axle-box position 1L-4R)")
        when = parse_timestamp(values["date"], what=f"{where}: date")
        assert when is not None
        return RowWheel(key=(values["train"], values["car"], wheel, when.isoformat()),
                        label=f"wheel {values['train']}/{values['car']}/{wheel} on {values['date']}",
                        recording=path, recording_text="", wheel=wheel)

    rows, form = read_measurement_table(path, keys=_KEYS, identify=identify, refused={"recording": _RECORDING_REFUSED})
    return [FleetMeasurement(row=r, measured_at=_measured_at(r)) for r in rows], form


def _measured_at(row: MeasurementRow) -> datetime:
    """The row's date as the reader checked it (aware UTC)."""
    from polywheel.fleet.worker import parse_timestamp

    when = parse_timestamp(row.date)
    assert when is not None
    return when


#: Why a fleet measurement file may not name recordings.
_RECORDING_REFUSED = (
    "fleet calibrate joins measurements with the store's recordings by train,car,wheel,date "
    "(use 'polywheel calibrate --measured' for a file naming recordings)"
)


@dataclass
class JoinResult:
    """Measured pairs from the store, and the measurements that gave none (one line each, why)."""

    pairs: list[MeasuredPair]
    #: The stored recording (id) each pair came from, and its train, in pair order.
    recording_ids: list[int]
    trains: list[str] = field(default_factory=list)
    unmatched: list[str] = field(default_factory=list)
    left_out: list[str] = field(default_factory=list)


def join_measurements(
    store: Store, measurements: Sequence[FleetMeasurement], *, window_days: float = DEFAULT_WINDOW_DAYS,
    source: str | Path = "measurements",
) -> JoinResult:
    """Pair each measured order with the stored line of the nearest recording of its wheel.

    Parameters
    ----------
    store : Store
    measurements : sequence of FleetMeasurement
        From :func:`read_fleet_measurements`.
    window_days : float
        Largest time (days) between the measurement and the recording.
    source : str or path
        The measurement file, for messages.

    Returns
    -------
    JoinResult
        ``unmatched``: measurements without a recording (unknown train, car or wheel, none
        within the window), each with why; ``left_out``: matched ones without a usable stored
        line (none found, excluded by a rule, stored before schema 7, spectrum wavelength that
        is no order of the wheel).

    Raises
    ------
    ValueError
        If ``window_days`` is not a number > 0.
    """
    if not (isinstance(window_days, int | float) and math.isfinite(window_days) and window_days > 0):
        raise ValueError(f"window_days must be a number > 0, was {window_days!r}")
    window = timedelta(days=float(window_days))
    trains = {m.row.train for m in measurements}
    obs = [o for o in store.observations() if o["train"] in trains and o.get("status", "judged") == "judged"]
    by_wheel: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    cars: dict[str, set[str]] = {}
    for o in obs:
        car = str(o["car"] or "")
        cars.setdefault(str(o["train"]), set()).add(car)
        if o["wheel_position"] and o["recorded_at"] is not None:
            by_wheel.setdefault((str(o["train"]), car, str(o["wheel_position"]).upper()), []).append(o)
    out = JoinResult(pairs=[], recording_ids=[])
    for m in measurements:
        r = m.row
        where = m.describe(source)
        if r.train not in cars:
            out.unmatched.append(f"{where}: train {r.train!r} has no judged recording in the store")
            continue
        if r.car not in cars[r.train]:
            known = ", ".join(sorted(cars[r.train])) or "none"
            out.unmatched.append(f"{where}: train {r.train!r} has no car {r.car!r} in the store (its cars: {known})")
            continue
        candidates = by_wheel.get((r.train, r.car, r.wheel), [])
        if not candidates:
            out.unmatched.append(f"{where}: no judged timed recording of wheel {m.wheel_id} in the store")
            continue
        best = min(candidates, key=lambda o: (abs(o["recorded_at"] - m.measured_at), -int(o["recording_id"])))
        gap = abs(best["recorded_at"] - m.measured_at)
        if gap > window:
            out.unmatched.append(
                f"{where}: no recording within +-{window_days:g} days (nearest {best['recorded_at'].date()}, "
                f"{gap.total_seconds() / 86400:.1f} days away)")
            continue
        pair = _pair(m, best, where)
        if isinstance(pair, str):
            out.left_out.append(pair)
            continue
        out.pairs.append(pair)
        out.recording_ids.append(int(best["recording_id"]))
        out.trains.append(r.train)
    return out


def _pair(m: FleetMeasurement, obs: dict[str, Any], where: str) -> MeasuredPair | str:
    """The pair of ``m`` on the stored channel ``obs``, or why there is none."""
    rec = f"recording {obs['recording_id']} ({obs['recorded_at'].date()})"
    radius = obs.get("wheel_radius_m")
    row = m.row
    if row.order is None:
        if radius is None:
            return f"{where}: {rec} was stored before schema 7 (no wheel radius to turn the wavelength into an order)"
        try:
            row = row.resolved(float(radius), row.recording)
        except ValueError as exc:
            return f"{exc} (wheel {m.wheel_id}, {rec}); left out"
    assert row.order is not None and row.amplitude_mm is not None
    found = next((o for o in obs["orders"] if int(o["order"]) == row.order), None)
    if found is None:
        excluded = next((e for e in obs.get("excluded_lines") or []
                         if e.get("order_estimate") is not None and round(e["order_estimate"]) == row.order), None)
        why = "no line" if excluded is None else f"its line was excluded ({excluded['rule'] or excluded['reason']})"
        return f"{where}: {why} in {rec}; left out"
    acc = found.get("line_acceleration_ms2")
    if acc is None or radius is None or obs.get("speed_kmh") is None or not acc > 0:
        return f"{where}: {rec} was stored before schema 7 (its line acceleration is unknown); left out"
    return MeasuredPair(recording=rec, wheel=str(obs["wheel_position"]).upper(), order=int(row.order),
                        speed_kmh=float(obs["speed_kmh"]), radius_m=float(radius), acceleration_ms2=float(acc),
                        amplitude_mm=float(row.amplitude_mm))


def _thresholds_by_run(store: Store) -> dict[int, tuple[float, float, float]]:
    from polywheel.detect.config import AnalysisConfig

    default = AnalysisConfig().severity_thresholds_db
    out: dict[int, tuple[float, float, float]] = {}
    for run in store.runs():
        th = (run["settings"].get("config") or {}).get("severity_thresholds_db")
        out[int(run["id"])] = tuple(float(t) for t in th) if th else default  # type: ignore[assignment]
    return out


def reread_amplitudes(store: Store, trains: Sequence[str], cal: Calibration, *, calibration_id: int,
                      calibration_hash: str) -> ReRead:
    """Re-read every stored finding of ``trains`` with ``cal`` and write it (one transaction).

    Returns
    -------
    ReRead
        Counts, class changes and the findings stored before schema 7 (not re-read).
    """
    thresholds = _thresholds_by_run(store)

    def thresholds_of(row: Mapping[str, Any]) -> tuple[float, float, float]:
        th = thresholds.get(int(row["run_id"]))
        assert th is not None
        return th

    updates, old_recordings, result = reread_stored(store.reread_findings(list(trains)), cal, thresholds_of)
    # the recordings re-read, and those written at schema 7 without a finding (round wheels)
    schema7 = store.schema7_recording_ids(list(trains))
    recording_ids = sorted(({int(u["recording_id"]) for u in updates} | schema7) - old_recordings)
    result.n_recordings = len(recording_ids)
    result.n_recordings_not_reread = len(old_recordings)
    kind = str(cal.provenance["kind"])
    store.apply_reread(updates, recording_ids=recording_ids, calibration_id=calibration_id,
                       calibration_hash=calibration_hash, kind=kind, summary=result.to_dict())
    return result


@dataclass
class FleetCalibration:
    """The result of :func:`fleet_calibrate`."""

    calibration_id: int
    calibration: Calibration
    report: Any
    join: JoinResult
    reread: ReRead
    vehicle: str
    trains: list[str]
    warnings: list[str] = field(default_factory=list)


def fleet_calibrate(
    store: Store,
    measurements: Sequence[FleetMeasurement],
    *,
    params: Any = None,
    window_days: float = DEFAULT_WINDOW_DAYS,
    vehicle: str | None = None,
    trains: Sequence[str] | None = None,
    workers: int = 1,
    source: str | Path = "measurements",
    warn: Callable[[str], None] | None = None,
    track_base: str = "rigid-foundation",
) -> FleetCalibration:
    """Join, fit, store the calibration for the vehicle and re-read the vehicle's stored amplitudes.

    Parameters
    ----------
    store, measurements
        As in :func:`join_measurements`.
    params : ParameterSet, optional
        The starting vehicle and track (default the seed's Table 1).
    window_days : float
        Join window (days either side of a measurement).
    vehicle : str, optional
        Name of the vehicle (type). Default: the one train whose recordings the measurements pair with.
    trains : sequence of str, optional
        The trains the calibration applies to (default those whose recordings gave pairs).
    workers : int
        Processes for the fit's cross-validation.
    source : str or path
        The measurement file (messages, provenance).
    warn : callable, optional
        Receives one line per measurement left out or not matched.
    track_base : str
        What carries the slab in the fitted model (:func:`~polywheel.calibration.fit.fit_calibration`).

    Returns
    -------
    FleetCalibration

    Raises
    ------
    ValueError
        Several trains measured without ``vehicle``; too few pairs left to fit (the message
        names the first measurements that were not matched and why); what the fit raises.
    """
    from polywheel.calibration.fit import DEFAULT_FIT_PARAMETERS, fit_calibration, min_pairs
    from polywheel.calibration.model import default_calibration
    from polywheel.calibration.workflow import RATIO_TOLERANCE, ratio_change
    from polywheel.fleet.worker import calibration_hash
    from polywheel.params import default_parameters

    joined = join_measurements(store, measurements, window_days=window_days, source=source)
    for line in (*joined.unmatched, *joined.left_out):
        if warn is not None:
            warn(line)
    measured_trains = sorted(set(joined.trains))
    if vehicle is None and len(measured_trains) > 1:
        raise ValueError(f"the measurements pair with recordings of trains {', '.join(measured_trains)}: give "
                         "--vehicle NAME for the vehicle type they share (one calibration for all), or calibrate "
                         "each train on its own")
    need = min_pairs(len(DEFAULT_FIT_PARAMETERS))
    if len(joined.pairs) < need or len(set(joined.recording_ids)) < 2:
        problems = [*joined.unmatched, *joined.left_out]
        shown = "; ".join(problems[:3]) + (f"; ... and {len(problems) - 3} more" if len(problems) > 3 else "")
        raise ValueError(
            f"too few measurements: {len(joined.pairs)} usable measured pairs from "
            f"{len(set(joined.recording_ids))} stored recording(s) of {len(measurements)} measured orders, "
            f"{need} pairs from 2 or more recordings needed to fit {len(DEFAULT_FIT_PARAMETERS)} parameters"
            + (f" ({shown})" if shown else ""))
    vehicle = vehicle or measured_trains[0]
    applies = sorted(set(trains) if trains else set(measured_trains))
    p = params or default_parameters()
    cal, report = fit_calibration(joined.pairs, p, workers=workers, vehicle=vehicle, track_base=track_base)
    warnings = list(report.warnings)
    by_id = {row["id"]: row for row in store.calibrations(with_document=True)}
    analysed_with = {int(o["recording_id"]): o.get("calibration_id") for o in store.observations()}
    before: dict[Any, Calibration] = {}
    worst = 0.0
    for pair, rid in zip(joined.pairs, joined.recording_ids, strict=True):
        cid = analysed_with.get(rid)
        if cid not in before:
            before[cid] = (Calibration.from_dict(by_id[cid]["calibration"]) if cid in by_id
                           else default_calibration())
        worst = max(worst, max(ratio_change([pair], before[cid], cal).values(), default=0.0))
    if worst > RATIO_TOLERANCE:
        warnings.append(
            f"the fitted vehicle's cross-talk ratios differ from those the stored lines were separated with by up to "
            f"{worst:.3f} (tolerance {RATIO_TOLERANCE:g}): the re-read amplitudes keep the old separation; analyse "
            "the recordings again (fleet analyze on a new store, or polywheel calibrate --measured) to separate "
            "them with the new ratios")
    cal.metadata["measurements"] = {"file": str(source), "rows": len(measurements), "pairs_used": len(joined.pairs),
                                    "window_days": float(window_days), "unmatched": list(joined.unmatched),
                                    "left_out": list(joined.left_out)}
    cal.metadata["source"] = "polywheel fleet calibrate"
    cal.metadata["fleet"] = {"vehicle": vehicle, "trains": applies, "largest_ratio_change": round(worst, 4)}
    doc = cal.to_dict()
    digest = calibration_hash(doc)
    fit_summary = {k: v for k, v in report.to_dict().items() if k != "residuals"}
    fit_summary["residuals"] = report.residuals[:200]
    cal_id = store.add_calibration(
        vehicle=vehicle, trains=applies, calibration=doc, calibration_hash=digest,
        kind=str(cal.provenance["kind"]), uncertainty_db=float(cal.metadata["uncertainty_db"]),
        cv_error_db=float(report.cv_error_db), source=str(source), n_pairs=len(joined.pairs), fit=fit_summary,
    )
    reread = reread_amplitudes(store, applies, cal, calibration_id=cal_id, calibration_hash=digest)
    return FleetCalibration(calibration_id=cal_id, calibration=cal, report=report, join=joined, reread=reread,
                            vehicle=vehicle, trains=applies, warnings=warnings)
