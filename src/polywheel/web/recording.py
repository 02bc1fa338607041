"""The report of one stored recording, read from the store only.

``fleet analyze`` stores each recording's findings when it analyses it: its
channels (speed, judged or not and why, worst class), every polygon order
found (frequency, amplitude with its range, level, class, the rule that
placed it on the track), the lines the detector excluded and why, the rules
that could not run, and the files a car run was made of. This module reads
those rows for one recording id and nothing else: a request never opens the
recording's file (which may have moved, changed, or become a FIFO), and never
analyses anything, so the page costs one small query.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Any

import sqlalchemy as sa

from polywheel.fleet.history import wheel_id
from polywheel.fleet.store import (
    Store,
    channel_results_table,
    findings_table,
    recordings_table,
    runs_table,
)
from polywheel.report.text import UNRESOLVED_WORDS, reasons_text

__all__ = ["RecordingNotFound", "stored_recording"]


class RecordingNotFound(LookupError):
    """The store holds no recording of that id."""


def _iso(value: datetime | None) -> str | None:
    if value is None:
        return None
    return (value.replace(tzinfo=UTC) if value.tzinfo is None else value).isoformat()


def _num(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _reasons_words(because: list[str], possible_wheels: list[str]) -> str:
    """Why a stored unresolved order is so, in the words the terminal and HTML report use
    (:func:`polywheel.report.text.reasons_text`); a code this polywheel has no words for
    (written by a newer one) is shown as it is, not dropped."""
    known = [r for r in because if r in UNRESOLVED_WORDS]
    return "; ".join(filter(None, [reasons_text(known, possible_wheels), *(r for r in because if r not in UNRESOLVED_WORDS)]))


def _flats_by_channel(store: Store, recording_id: int) -> dict[str, list[dict[str, Any]]]:
    """The recording's stored flats (``local_defects``), by channel name."""
    out: dict[str, list[dict[str, Any]]] = {}
    for row in store.local_defects(recording_id=recording_id):
        lo, hi, dlo, dhi = (row.get(k) for k in ("length_lo_mm", "length_hi_mm", "depth_lo_mm", "depth_hi_mm"))
        out.setdefault(row["channel"], []).append({
            "recording_id": row["recording_id"], "recorded_at": _iso(row["recorded_at"]), "kind": row["kind"],
            "length_mm": _num(row["length_mm"]),
            "length_range_mm": None if lo is None or hi is None else [float(lo), float(hi)],
            "depth_range_mm": None if dlo is None or dhi is None else [float(dlo), float(dhi)],
            "angle_deg": float(row["angle_deg"]), "impact_ms2": float(row["impact_ms2"]),
            "impact_force_kn": _num(row["impact_force_kn"]), "severity": row["severity"],
            "exceeded": row["exceeded"] or "", "limits": row["limits"] or "", "confidence": _num(row["confidence"]),
            "attribution": row["attribution"] or "this_wheel", "possible_wheels": row["possible_wheels"] or "",
        })
    return out


def stored_recording(store: Store, recording_id: int) -> dict[str, Any]:
    """Everything the store holds about one recording, as plain JSON-ready values.

    Parameters
    ----------
    store : Store
    recording_id : int
        The recording's id in the store.

    Returns
    -------
    dict
        ``recording_id``, ``source``, ``recorded_at``, ``train``, ``car``,
        ``status``, ``error``, ``run_id``, ``analysed_at``, ``settings_hash``,
        ``calibration_kind``, ``section``, ``skipped_rules``, ``files`` and
        ``channels`` (each with its ``orders``, ``excluded_lines`` and ``local_defects``, the wheel flats;
        an order's ``unresolved_because`` are its codes, ``unresolved_words`` the same in words).

    Raises
    ------
    RecordingNotFound
        If the store has no recording ``recording_id``.
    """
    r, c, f = recordings_table, channel_results_table, findings_table
    with store.engine.connect() as conn:
        rec = conn.execute(sa.select(r).where(r.c.id == recording_id)).mappings().first()
        if rec is None:
            raise RecordingNotFound(f"no recording {recording_id} in the store")
        run = (
            conn.execute(
                sa.select(runs_table.c.status, runs_table.c.polywheel_version).where(
                    runs_table.c.id == rec["run_id"]
                )
            )
            .mappings()
            .first()
        )
        channels = (
            conn.execute(sa.select(c).where(c.c.recording_id == recording_id).order_by(c.c.id))
            .mappings()
            .all()
        )
        findings = (
            conn.execute(sa.select(f).where(f.c.recording_id == recording_id).order_by(f.c.id))
            .mappings()
            .all()
        )
    excluded = store.excluded_lines(recording_id=recording_id)
    flats_by_channel = _flats_by_channel(store, recording_id)
    files = store.run_files(recording_id=recording_id)
    by_channel: dict[int, list[dict[str, Any]]] = {}
    for row in findings:
        lo, hi = _num(row["amplitude_lo_mm"]), _num(row["amplitude_hi_mm"])
        wheels = [w for w in (row["possible_wheels"] or "").split(",") if w]
        because = [r for r in (row["unresolved_because"] or "").split(",") if r]  # NULL: stored before schema 12
        by_channel.setdefault(row["channel_result_id"], []).append(
            {
                "order": row["harmonic_order"],
                "frequency_hz": _num(row["frequency_hz"]),
                "amplitude_mm": _num(row["amplitude_mm"]),
                "amplitude_range_mm": None if lo is None or hi is None else [lo, hi],
                "roughness_db": _num(row["roughness_db"]),
                "amplitude_uncertainty_db": _num(row["amplitude_uncertainty_db"]),
                "acceleration_ms2": _num(row["acceleration_ms2"]),
                "severity": row["severity"],
                "possible_severities": [s for s in (row["possible_severities"] or "").split(",") if s],
                "track_place_reason": row["track_place_reason"],
                "confidence": _num(row["confidence"]),
                # NULL on rows stored before attribution: not attributed, shown as such (not as "wheel")
                "attribution": row["attribution"],
                "possible_wheels": wheels,
                "state": row["state"],
                "unresolved_because": because,
                "unresolved_words": _reasons_words(because, wheels),
            }
        )
    lines_by_channel: dict[int, list[dict[str, Any]]] = {}
    for line in excluded:
        lines_by_channel.setdefault(line["channel_result_id"], []).append(
            {
                "frequency_hz": _num(line["frequency_hz"]),
                "order_estimate": _num(line["order_estimate"]),
                "acceleration_ms2": _num(line["acceleration_ms2"]),
                "rule": line["rule"],
                "reason": line["reason"],
            }
        )
    out_channels = []
    for ch in channels:
        position = ch["wheel_position"]
        judged = ch["status"] != "not_judged"
        out_channels.append(
            {
                "channel": ch["channel"],
                "wheel_position": position,
                "wheel": wheel_id(rec["train"], rec["car"], position)
                if rec["train"] and position
                else None,
                "speed_kmh": _num(ch["speed_kmh"]),
                "wheel_radius_m": _num(ch["wheel_radius_m"]),
                "status": "judged" if judged else "not_judged",
                "status_reason": ch["status_reason"],
                "polygon_detected": None
                if ch["polygon_detected"] is None
                else bool(ch["polygon_detected"]),
                "worst_severity": ch["worst_severity"]
                or ("none" if judged and ch["polygon_detected"] is False else None),
                "orders": by_channel.get(ch["id"], []),
                "excluded_lines": lines_by_channel.get(ch["id"], []),
                "local_defects": flats_by_channel.get(ch["channel"], []),
            }
        )
    skipped = rec["skipped_rules_json"]
    if skipped:
        import json

        skipped_rules = {str(k): str(v) for k, v in json.loads(skipped).items()}
    else:
        skipped_rules = {}
    return {
        "recording_id": rec["id"],
        "source": rec["source"],
        "recorded_at": _iso(rec["recorded_at"]),
        "train": rec["train"],
        "car": rec["car"],
        "wheel": rec["wheel"],
        "status": rec["status"],
        "error": rec["error"],
        "run_id": rec["run_id"],
        "run_status": None if run is None else run["status"],
        "polywheel_version": None if run is None else run["polywheel_version"],
        "analysed_at": _iso(rec["analysed_at"]),
        "settings_hash": rec["settings_hash"],
        "content_hash": rec["content_hash"],
        "calibration_kind": rec["calibration_kind"],
        "section": rec["section"],
        "skipped_rules": skipped_rules,
        "files": [
            {"path": x["path"], "wheel": x["wheel"], "status": x["status"], "error": x["error"]}
            for x in files
        ],
        "channels": out_channels,
    }
