"""Re-reading stored findings with another calibration: the amplitude, level, class and uncertainty.

A finding stored with its line acceleration (the store's schema 7 on) is read again, without
its recording, as the analysis reads it (:func:`reread_finding`); :func:`reread_stored` does
so for the rows of a store and sums up what changed (:class:`ReRead`). The store's side, which
rows to read and where to write them, is :func:`polywheel.fleet.calibration.reread_amplitudes`.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from polywheel.calibration.model import Calibration
from polywheel.calibration.reading import calibration_order
from polywheel.detect.severity import roughness_level_db, severity_class
from polywheel.detect.sizing import amplitude_uncertainty

__all__ = ["ReRead", "reread_finding", "reread_stored"]


@dataclass
class ReRead:
    """What re-reading the stored amplitudes of a vehicle with a calibration changed."""

    n_findings: int = 0
    n_recordings: int = 0
    #: ``"medium->high"`` -> findings that changed class so.
    class_changes: dict[str, int] = field(default_factory=dict)
    median_change_db: float | None = None
    #: Findings (and their recordings) that could not be re-read: stored before schema 7.
    n_not_reread: int = 0
    n_recordings_not_reread: int = 0

    @property
    def n_changed_class(self) -> int:
        """Findings whose class changed."""
        return sum(self.class_changes.values())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"n_findings": self.n_findings, "n_recordings": self.n_recordings,
                "n_changed_class": self.n_changed_class, "class_changes": dict(self.class_changes),
                "median_change_db": self.median_change_db, "n_not_reread": self.n_not_reread,
                "n_recordings_not_reread": self.n_recordings_not_reread}

    def lines(self) -> list[str]:
        """Terminal summary."""
        change = "" if self.median_change_db is None else f", median change {self.median_change_db:+.2f} dB"
        out = [f"re-read {self.n_findings} stored amplitude(s) of {self.n_recordings} recording(s){change}; "
               f"{self.n_changed_class} changed class"
               + (": " + ", ".join(f"{k} {v}" for k, v in sorted(self.class_changes.items()))
                  if self.class_changes else "")]
        if self.n_not_reread:
            out.append(f"not re-read: {self.n_not_reread} amplitude(s) of {self.n_recordings_not_reread} recording(s) "
                       "stored before schema 7 (their line acceleration is unknown; they keep their old "
                       "calibration until analysed again)")
        return out


def reread_finding(line_acceleration_ms2: float, order: int, speed_kmh: float, radius_m: float,
                   cal: Calibration, thresholds_db: tuple[float, float, float],
                   separation_db: float | None = None) -> dict[str, Any]:
    """A finding's amplitude, level, class and uncertainty read from its line acceleration with ``cal``.

    As the analysis reads them (:func:`polywheel.detect.analysis._graded`): the calibration at the
    order of the same frequency on its own wheel and the channel's mean speed; ``critical`` from
    the calibration's loss of contact on. ``separation_db``, the finding's cross-talk separation
    uncertainty (its line acceleration is the own part that separation left), is kept and added
    to the new calibration's in quadrature, as the ``crosstalk`` rule does.
    """

    n_cal = calibration_order(order, radius_m, cal)
    amp = cal.amplitude_mm(line_acceleration_ms2, n_cal, speed_kmh)
    level = round(roughness_level_db(amp), 2)
    sev = severity_class(level, thresholds_db)
    limit = cal.contact_loss_at(n_cal, speed_kmh)
    if limit is not None and line_acceleration_ms2 >= limit:
        sev = "critical"
    unc = amplitude_uncertainty(amp, sev, order, radius_m, speed_kmh, cal, thresholds_db, separation_db)
    return {"amplitude_mm": round(amp, 5), "roughness_db": level, "severity": sev,
            "amplitude_uncertainty_db": unc.uncertainty_db, "amplitude_range_mm": unc.range_mm,
            "possible_severities": unc.possible_severities}


def reread_stored(
    rows: Iterable[Mapping[str, Any]], cal: Calibration,
    thresholds_of: Callable[[Mapping[str, Any]], tuple[float, float, float]],
) -> tuple[list[dict[str, Any]], set[int], ReRead]:
    """Re-read stored findings with ``cal``.

    Parameters
    ----------
    rows : iterable of mapping
        One stored finding each: ``finding_id``, ``recording_id``, ``order``, ``amplitude_mm``,
        ``severity`` and the ``line_acceleration_ms2``, ``speed_kmh`` and ``wheel_radius_m`` it was
        read at (``None`` for a finding stored before schema 7, which is not re-read); optionally
        its ``separation_uncertainty_db``.
    cal : Calibration
    thresholds_of : callable
        The severity thresholds (dB) a row's analysis used.

    Returns
    -------
    (updates, old_recordings, summary)
        ``updates``: per re-read finding its ids and the new fields (:func:`reread_finding`);
        ``old_recordings``: the recordings with findings that could not be re-read; ``summary``:
        ``n_findings``, ``class_changes``, ``median_change_db`` and ``n_not_reread`` set (the
        recording counts are the store's to set).
    """
    rows = list(rows)
    result = ReRead()
    updates: list[dict[str, Any]] = []
    changes_db: list[float] = []
    old_recordings: set[int] = set()
    for row in rows:
        acc, speed, radius = row["line_acceleration_ms2"], row["speed_kmh"], row["wheel_radius_m"]
        if acc is None or speed is None or radius is None:
            old_recordings.add(int(row["recording_id"]))
            continue
        sep = row.get("separation_uncertainty_db")
        new = reread_finding(float(acc), int(row["order"]), float(speed), float(radius), cal, thresholds_of(row),
                             None if sep is None else float(sep))
        if row["amplitude_mm"] > 0 and new["amplitude_mm"] > 0:
            changes_db.append(20 * math.log10(new["amplitude_mm"] / row["amplitude_mm"]))
        if new["severity"] != row["severity"]:
            key = f"{row['severity']}->{new['severity']}"
            result.class_changes[key] = result.class_changes.get(key, 0) + 1
        updates.append({"finding_id": row["finding_id"], "recording_id": row["recording_id"], **new})
    result.n_findings = len(updates)
    result.median_change_db = round(statistics.median(changes_db), 3) if changes_db else None
    result.n_not_reread = sum(1 for r in rows if int(r["recording_id"]) in old_recordings)
    return updates, old_recordings, result
