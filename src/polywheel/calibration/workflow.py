"""``polywheel calibrate --measured`` as a library call: pairs, fit, cross-talk pass, check.

1. The recordings are analysed with the analysis configuration's calibration (the shipped one
   by default) and each measured order paired with its line's own part
   (:func:`~polywheel.calibration.pairs.collect_pairs`); the transfer is fitted
   (:func:`~polywheel.calibration.fit.fit_calibration`).
2. The own part of a line came from the *starting* calibration's cross-talk ratios, the fitted
   calibration carries the fitted vehicle's. Where those differ at a pair's cell (order, speed)
   by more than :data:`RATIO_TOLERANCE` (absolute, any relation of the bogie), the recording is
   read again with the fitted calibration and the fit repeated on the re-read pairs, pass after
   pass (at most :data:`MAX_CROSSTALK_PASSES`) until the refitted vehicle's ratios differ from
   those the pairs were re-read with by no more than :data:`RATIO_TOLERANCE` at the pairs' cells:
   it has settled. The report says how much the passes changed the pairs and the table; when the
   passes run out unsettled, a warning says so, with the table change of the last pass (the size
   of the error still possible).
   Each fitted calibration's ratios are replaced by those the runs themselves show where they
   cover the cell's frequency (:mod:`polywheel.calibration.measured_ratios`: a measured order no
   other wheel of its bogie carries is a lone source, its line on the bogie's other boxes a
   measured ratio); the passes then re-read the recordings with those.
3. Optionally (``check=True``) the full simulator at the fitted parameters checks the table
   (:func:`~polywheel.calibration.check.check_calibration`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from polywheel.calibration.fit import FitReport, fit_calibration
from polywheel.calibration.measured_ratios import measure_ratio_samples, with_measured_ratios
from polywheel.calibration.measurements import MeasurementRow
from polywheel.calibration.model import Calibration
from polywheel.calibration.pairs import MeasuredPair, collect_pairs
from polywheel.params import ParameterSet, default_parameters

__all__ = [
    "calibrate_measured", "MeasuredCalibration", "RATIO_TOLERANCE", "ratio_change",
    "fitted_parameters_text", "save_fitted_parameters",
]

#: Largest change of a cross-talk ratio (absolute, the source's line = 1) at a pair's cell that
#: does not call for reading its recording again: it moves the own part by < 0.1 dB where the
#: other wheels' lines are no stronger than the wheel's own.
RATIO_TOLERANCE = 0.01
#: Passes of reading the recordings again with the fitted vehicle's ratios and refitting, at most. Each
#: moves the ratios less (on a vehicle of the independent car model 0.20, 0.05, 0.024, 0.011 after
#: passes 1-4; on a modal car 0.076, 0.018, 0.005): one pass alone warned of table changes of up to
#: 6 dB where the next passes moved the table by 0.55 dB and less.
MAX_CROSSTALK_PASSES = 4


@dataclass
class MeasuredCalibration:
    """The result of :func:`calibrate_measured`."""

    calibration: Calibration
    report: FitReport
    pairs: list[MeasuredPair]
    fitted_params: ParameterSet


def ratio_change(pairs: Sequence[MeasuredPair], before: Calibration, after: Calibration) -> dict[str, float]:
    """Largest change of any bogie cross-talk ratio at each pair's (order, speed), per recording.

    The ratios are read at the calibration order of the pair's frequency, as the ``crosstalk``
    rule reads them; a calibration without ratios counts as all zero.
    """
    from polywheel.calibration.reading import calibration_order
    from polywheel.detect.rules.crosstalk import crosstalk_table, table_at

    def ratios(cal: Calibration, p: MeasuredPair) -> np.ndarray:
        table = crosstalk_table(cal)
        if table is None:
            return np.zeros(6, dtype=complex)
        n_cal = calibration_order(p.order, p.radius_m, cal)
        return np.asarray([table_at(table[key], n_cal, p.speed_kmh, cal.speeds_kmh) for key in sorted(table)])

    change: dict[str, float] = {}
    for p in pairs:
        d = float(np.max(np.abs(ratios(after, p) - ratios(before, p))))
        change[p.recording] = max(change.get(p.recording, 0.0), d)
    return change


def _table_change_db(a: Calibration, b: Calibration) -> float:
    """Largest |dB| difference of two fitted tables over the measured frequency range of ``b``."""
    lo, hi = b.metadata["coverage"]["frequency_hz"]
    f = a.orders[:, None] * a.speeds_kmh[None, :] / 3.6 / (2 * math.pi * a.wheel_radius_m)
    inside = (f >= lo) & (f <= hi)
    diff = np.abs(20 * np.log10(b.sensitivity / a.sensitivity))
    return float(diff[inside].max()) if inside.any() else float(diff.max())


def calibrate_measured(
    rows: Sequence[MeasurementRow],
    params: ParameterSet | None = None,
    *,
    config: Any = None,
    source: str | Path = "measurements",
    workers: int = 1,
    vehicle: str = "",
    check: bool = False,
    warn: Callable[[str], None] | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    fit_options: dict[str, Any] | None = None,
    read_options: dict[str, Any] | None = None,
    measured_ratios: bool = True,
) -> MeasuredCalibration:
    """Fit a calibration to measured wheels (pairs, fit, cross-talk passes, optional simulator check).

    Parameters
    ----------
    rows : sequence of MeasurementRow
        From :func:`polywheel.calibration.measurements.read_measurements`.
    params : ParameterSet, optional
        The starting vehicle and track (default: the seed's Table 1).
    config : AnalysisConfig, optional
        How the recordings are analysed (default ``AnalysisConfig()``).
    source : str or path
        The measurement file, for messages.
    workers : int
        Processes (recordings, cross-validation folds, check speeds).
    vehicle : str
        Name of the vehicle, for the provenance.
    check : bool
        Also check the table with the full simulator at the fitted parameters.
    warn : callable, optional
        Receives one line per measured order left out.
    progress : callable, optional
        ``progress(stage, done, total)``; stage ``"analyse"``, ``"re-read"`` or ``"check"``.
    fit_options : dict, optional
        More keyword arguments of :func:`fit_calibration` (``fit_parameters``, ``correction``).
    read_options : dict, optional
        Reader options for the recordings (``units``, ``fs`` ...; :func:`collect_pairs`).
    measured_ratios : bool
        Replace the fitted vehicle's cross-talk ratios by those the runs show where they cover
        (:func:`~polywheel.calibration.measured_ratios.with_measured_ratios`); ``False`` keeps the model's.

    Returns
    -------
    MeasuredCalibration
        The calibration (``metadata["fit"]`` with the report, ``metadata["crosstalk_pass"]``,
        ``metadata["check"]`` when checked), the report, the pairs used and the fitted parameter set.

    Raises
    ------
    ValueError
        What :func:`collect_pairs` and :func:`fit_calibration` raise.
    """
    from polywheel.calibration.model import default_calibration, load_calibration
    from polywheel.detect.config import AnalysisConfig

    p = params or default_parameters()
    cfg = config or AnalysisConfig()
    opts = dict(fit_options or {})

    def stage(name: str) -> Callable[[int, int], None] | None:
        if progress is None:
            return None
        return lambda done, total: progress(name, done, total)

    first_cal = load_calibration(cfg.calibration) if cfg.calibration else default_calibration()
    stated: dict[tuple[Path, str], set[int]] = {}
    pairs = collect_pairs(rows, config=cfg, source=source, workers=workers, warn=warn, progress=stage("analyse"),
                          calibration=first_cal, read_options=read_options, stated=stated)
    samples = (measure_ratio_samples(rows, config=cfg, source=source, workers=workers, read_options=read_options,
                                     stated=stated) if measured_ratios else [])
    cal, report = fit_calibration(pairs, p, workers=workers, vehicle=vehicle, **opts)
    cal = with_measured_ratios(cal, samples)

    change = ratio_change(pairs, first_cal, cal)
    to_reread = sorted(rec for rec, d in change.items() if d > RATIO_TOLERANCE)
    info: dict[str, Any] = {
        "ratio_tolerance": RATIO_TOLERANCE,
        "largest_ratio_change": round(max(change.values(), default=0.0), 4),
        "recordings_reread": to_reread,
    }
    paths = {r.recording_text: r.recording for r in rows}
    first_pairs, first_cv = len(pairs), report.cv_error_db
    moved: list[float] = []
    table_db = 0.0
    n_passes = 0
    said: set[str] = set()

    def warn_once(message: str) -> None:  # a pair left out in every pass is said once
        if warn is not None and message not in said:
            said.add(message)
            warn(f"cross-talk pass {n_passes} (the fitted vehicle's ratios): {message}")

    while to_reread and n_passes < MAX_CROSSTALK_PASSES:
        n_passes += 1
        reread = collect_pairs(rows, config=cfg, source=source, workers=workers, calibration=cal,
                               recordings=[paths[t] for t in to_reread], progress=stage("re-read"),
                               read_options=read_options, warn=warn_once)
        kept = [q for q in pairs if q.recording not in set(to_reread)]
        new_pairs = kept + reread
        old_acc = {(q.recording, q.wheel, q.order): q.acceleration_ms2 for q in pairs}
        moved += [abs(20 * math.log10(q.acceleration_ms2 / old_acc[(q.recording, q.wheel, q.order)]))
                  for q in reread if (q.recording, q.wheel, q.order) in old_acc]
        cal2, report2 = fit_calibration(new_pairs, p, workers=workers, vehicle=vehicle, **opts)
        cal2 = with_measured_ratios(cal2, samples)
        table_db = _table_change_db(cal, cal2)
        change = ratio_change(new_pairs, cal, cal2)
        cal, report, pairs = cal2, report2, new_pairs
        to_reread = sorted(rec for rec, d in change.items() if d > RATIO_TOLERANCE)
    still = max(change.values(), default=0.0)
    settled = still <= RATIO_TOLERANCE
    if n_passes:
        info.update({
            "passes": n_passes,
            "pairs_largest_change_db": round(max(moved, default=0.0), 3),
            "pairs_before": first_pairs, "pairs_after": len(pairs),
            "table_change_db": round(table_db, 3),
            "cv_error_before_db": round(first_cv, 3),
            "cv_error_after_db": round(report.cv_error_db, 3),
            "ratio_change_after": round(still, 4),
            "settled": settled,
            "summary": (
                f"{len(info['recordings_reread'])} recording(s) re-read with the fitted vehicle's ratios (they moved "
                f"by up to {info['largest_ratio_change']:.3f}) and refitted, {n_passes} pass(es); pairs changed by up "
                f"to {max(moved, default=0.0):.2f} dB, the last pass moved the table by up to {table_db:.2f} dB over "
                "the measured range (" + ("settled" if settled else f"not settled: ratios still move by {still:.3f}")
                + ")"
            ),
        })
        if not settled:
            report.warnings.append(
                f"the cross-talk has not settled: after {n_passes} passes with the fitted vehicle's ratios they still "
                f"move by {still:.3f} (tolerance {RATIO_TOLERANCE:g}); the last pass changed the table by "
                f"{table_db:.2f} dB, amplitudes may be off by about that much")
    else:
        info.update({
            "passes": 0,
            "settled": True,
            "summary": (f"the fitted vehicle's ratios differ from the starting calibration's by at most "
                        f"{info['largest_ratio_change']:.3f} at the measured cells (tolerance {RATIO_TOLERANCE:g}): "
                        "no second pass"),
        })
    if "crosstalk_measured" in cal.metadata:
        m = cal.metadata["crosstalk_measured"]
        info["measured_ratios"] = m
        used = [f"{rel} {m['cells'][rel]} cells (RMS error up to {max(r['bin_rms']):.3f}, the model's {r['model_rms']:.3f})"
                for rel, r in m["reach"].items() if r["max_octaves"] > 0]
        info["summary"] += (
            f"; cross-talk ratios measured on the runs' lone sources ({max(m['samples'].values())} a relation, "
            f"{m['frequency_hz'][0]:g}-{m['frequency_hz'][1]:g} Hz) replace the model's: "
            + (", ".join(used) if used else "nowhere (the model's are as good at the samples)"))
    elif measured_ratios:
        info["summary"] += "; no lone source in the runs measured a cross-talk ratio: the fitted model's are used"
    report.crosstalk_pass = info
    fitted = report.physical().to_parameters(p)
    if check:
        from polywheel.calibration.check import check_calibration

        cal.metadata["fit"] = report.to_dict()
        report.check = check_calibration(cal, fitted, workers=workers, progress=stage("check"))
        report.warnings += report.check["warnings"]
    cal.metadata["fit"] = report.to_dict()
    cal.metadata["crosstalk_pass"] = info
    if report.check is not None:
        cal.metadata["check"] = report.check
    return MeasuredCalibration(calibration=cal, report=report, pairs=list(pairs), fitted_params=fitted)


def fitted_parameters_text(fitted: ParameterSet, report: FitReport, source: str | Path) -> str:
    """The TOML text of a fitted parameter file: the marker, a comment per fitted value, the whole set.

    ``load_parameters`` reads it back as ``fitted``; ``is_polywheel_parameters`` recognises it.
    """
    from polywheel.params import PARAMETERS_MARKER, parameters_to_dict, to_toml

    head = [PARAMETERS_MARKER,
            f"# Fitted by polywheel calibrate --measured {source} ({report.n_pairs} measured orders, "
            f"{report.n_recordings} recordings; leave-one-recording-out error {report.cv_error_db:.2f} dB).",
            "# Fitted quantities (value +- standard uncertainty, start):"]
    for name, prm in report.parameters.items():
        if prm["fitted"]:
            note = "" if prm.get("identified", True) else "  NOT IDENTIFIED by the measurements"
            head.append(f"#   {name} = {prm['value']:.5g} +- {prm['uncertainty']:.2g} {prm['unit']} "
                        f"(start {prm['start']:.5g}){note}")
    head.append("# Written into: unsprung mass -> vehicle.wheelset_mass, wheelset_roll_inertia, axlebox_mass (scaled);")
    head.append("# contact -> contact.hertz_constant_override; pads -> track.fastener_*; rail -> "
                "track.rail_mass_per_length; slab -> track.slab_density.")
    return "\n".join(head) + "\n" + to_toml(parameters_to_dict(fitted))


def save_fitted_parameters(path: str | Path, fitted: ParameterSet, report: FitReport, source: str | Path) -> None:
    """Write :func:`fitted_parameters_text` atomically; an existing file is replaced only if polywheel wrote it.

    Raises
    ------
    polywheel._files.OutputRefusedError
        If ``path`` holds a file polywheel did not write.
    """
    from polywheel._files import atomic_output
    from polywheel.params import is_polywheel_parameters

    text = fitted_parameters_text(fitted, report, source)
    atomic_output(path, lambda tmp: tmp.write_text(text, encoding="utf-8"), replaceable=is_polywheel_parameters)
