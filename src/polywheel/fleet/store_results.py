"""Writing results: one recording's result in one transaction, and what later steps set on stored rows.

:meth:`ResultWriter.write_result` checks a worker's record (statuses, excluded
lines, names) and writes its recording, files, channels, findings and excluded lines
at once: a crash or a full disk loses nothing finished and leaves nothing half
written. Later steps set a section (:meth:`ResultWriter.set_sections`), the place
rule's verdicts (:meth:`ResultWriter.set_track_place_reasons`) and a catalog's
corrected train, car or time (:meth:`ResultWriter.correct_identities`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from polywheel._json import dumps as json_dumps
from polywheel.fleet.record import FleetRecord
from polywheel.fleet.store_schema import (
    _iso,
    _now,
    _to_db_time,
    channel_results_table,
    excluded_lines_table,
    findings_table,
    local_defects_table,
    recordings_table,
    run_files_table,
)

__all__ = ["ResultWriter"]

#: The ``recordings`` columns stored as the analysed recording's attribute of the same name.
_RECORD_COLUMNS = (
    "content_hash", "settings_hash", "source", "train", "car", "wheel", "status", "error", "retryable",
    "calibration_kind", "calibration_id", "calibration_hash", "section",
)

#: The store's logger (one name for all its modules).
log = logging.getLogger("polywheel.fleet.store")



class ResultWriter:
    """The :class:`polywheel.fleet.store.Store` methods that write results."""

    engine: Engine

    def known(self, settings_hash: str) -> dict[str, str]:
        """Content hash → status of every recording stored with these settings.

        The status is ``"ok"``, ``"failed"`` (a bad recording) or ``"retryable"``
        (failed because its workers did: a later batch analyses it again).
        """
        r = recordings_table
        with self.engine.connect() as conn:
            rows = conn.execute(
                sa.select(r.c.content_hash, r.c.status, r.c.retryable).where(
                    r.c.settings_hash == settings_hash
                )
            ).all()
        return {h: ("retryable" if (s == "failed" and retry) else s) for h, s, retry in rows}

    def write_result(
        self, record: FleetRecord | Mapping[str, Any], *, run_id: int, replace_failed: bool = False
    ) -> bool:
        """Write one recording's result (and its channels and findings) in one transaction.

        Parameters
        ----------
        record : FleetRecord or dict
            A result record, typed or as a worker sends it (checked by
            :meth:`polywheel.fleet.record.FleetRecord.from_mapping` first): ``content_hash``,
            ``settings_hash``, ``source``, ``status``, ``error``, ``recorded_at``
            (datetime or ISO text or None), ``train``, ``car``, ``wheel`` and
            ``channels`` (list of channel dicts with ``orders`` and optionally
            ``excluded_lines``: dicts with ``frequency_hz``, ``order_estimate``,
            ``acceleration_ms2``, ``rule`` and ``reason``), optionally
            ``retryable`` (a failure of the workers, not of the recording).
        run_id : int
            The run that produced it.
        replace_failed : bool
            Replace an earlier *failed* row of the same recording and settings.

        Returns
        -------
        bool
            ``True`` if written, ``False`` if the store already holds this
            recording with these settings (another coordinator, or a duplicate).

        Raises
        ------
        ValueError
            As :meth:`polywheel.fleet.record.FleetRecord.from_mapping`: the record lacks
            a required key, has an unknown status, a malformed excluded line, a
            train or car name that would merge two wheels ... (nothing is written).
        """
        rec = record if isinstance(record, FleetRecord) else FleetRecord.from_mapping(record)
        files, channels, skipped, run_key = rec.files, rec.channels, rec.skipped_rules, rec.run_key
        try:
            with self.engine.begin() as conn:
                if run_key is not None and rec.ok:
                    # the same car run analysed again with these settings from other files (one
                    # was unreadable before, or changed): the new analysis replaces the old one
                    r = recordings_table
                    conn.execute(
                        r.delete().where(
                            (r.c.run_key == run_key)
                            & (r.c.settings_hash == rec.settings_hash)
                            & (r.c.content_hash != rec.content_hash)
                        )
                    )
                if replace_failed:
                    conn.execute(
                        recordings_table.delete().where(
                            (recordings_table.c.content_hash == rec.content_hash)
                            & (recordings_table.c.settings_hash == rec.settings_hash)
                            & (recordings_table.c.status == "failed")
                        )
                    )
                rec_id = conn.execute(
                    recordings_table.insert().values(
                        **{column: getattr(rec, column) for column in _RECORD_COLUMNS},
                        recorded_at=_to_db_time(rec.recorded_at),
                        run_id=run_id,
                        analysed_at=_now(),
                        n_channels=len(channels),
                        run_key=run_key,
                        n_files=len(files) if files else None,
                        skipped_rules_json=json_dumps(skipped, sort_keys=True) if skipped else None,
                    )
                ).inserted_primary_key[0]  # type: ignore[index]
                if files:
                    conn.execute(
                        run_files_table.insert(),
                        [
                            {
                                "recording_id": rec_id,
                                "path": f.path,
                                "wheel": f.wheel,
                                "content_hash": f.content_hash,
                                "status": f.status,
                                "error": f.error,
                            }
                            for f in files
                        ],
                    )
                for ch in channels:
                    orders = ch.get("orders") or []
                    excluded = ch.get("excluded_lines") or []
                    judged = ch.get("status", "judged") == "judged"
                    ch_id = conn.execute(
                        channel_results_table.insert().values(
                            recording_id=rec_id,
                            channel=ch["channel"],
                            wheel_position=ch.get("wheel_position"),
                            speed_kmh=ch.get("speed_kmh"),
                            # Not judged (dead sensor): neither round (0) nor polygonised (1).
                            polygon_detected=bool(orders) if judged else None,
                            worst_severity=ch.get("worst_severity"),
                            status="judged" if judged else "not_judged",
                            status_reason=None if judged else ch.get("status_reason"),
                            n_excluded_lines=len(excluded),
                            wheel_radius_m=_opt_finite(ch.get("wheel_radius_m")),
                            **_roughness_columns(ch),
                        )
                    ).inserted_primary_key[0]  # type: ignore[index]
                    if excluded:
                        conn.execute(
                            excluded_lines_table.insert(),
                            [
                                {
                                    "channel_result_id": ch_id,
                                    "frequency_hz": float(e["frequency_hz"]),
                                    "order_estimate": None
                                    if e.get("order_estimate") is None
                                    else float(e["order_estimate"]),
                                    "acceleration_ms2": float(e["acceleration_ms2"]),
                                    "rule": e.get("rule") or "",
                                    "reason": str(e["reason"]),
                                }
                                for e in excluded
                            ],
                        )
                    if orders:
                        conn.execute(
                            findings_table.insert(),
                            [
                                {
                                    "recording_id": rec_id,
                                    "channel_result_id": ch_id,
                                    "harmonic_order": int(o["order"]),
                                    "frequency_hz": float(o["frequency_hz"]),
                                    "amplitude_mm": float(o["amplitude_mm"]),
                                    "roughness_db": float(o["roughness_db"]),
                                    "acceleration_ms2": float(o["acceleration_ms2"]),
                                    "severity": o["severity"],
                                    "confidence": o.get("confidence"),
                                    **_uncertainty_columns(o),
                                    "line_acceleration_ms2": _opt_finite(o.get("line_acceleration_ms2")),
                                    "attribution": o.get("attribution"),
                                    "possible_wheels": ",".join(o.get("possible_wheels") or ()) or None,
                                    "state": o.get("state"),
                                    "unresolved_because": ",".join(o.get("unresolved_because") or ()) or None,
                                    "separation_uncertainty_db": _opt_finite(o.get("separation_uncertainty_db")),
                                }
                                for o in orders
                            ],
                        )
                    if ch.get("local_defects"):
                        conn.execute(local_defects_table.insert(), _local_defect_rows(ch_id, ch["local_defects"]))
        except sa.exc.IntegrityError:
            log.info(
                "store already holds %s with these settings; not written again", rec.source
            )
            return False
        return True

    # -- places (schema 8) ----------------------------------------------------
    def set_track_place_reasons(
        self, reasons: dict[int, str | None], *, clear_ids: list[int] | None = None
    ) -> None:
        """Set ``findings.track_place_reason`` (finding id -> text, ``None`` clears) in one transaction.

        ``clear_ids``: further findings whose reason is cleared (the findings the rule
        judged again and did not flag).
        """
        f = findings_table
        cleared = [i for i in (clear_ids or []) if i not in reasons]
        with self.engine.begin() as conn:
            for finding_id, reason in reasons.items():
                conn.execute(f.update().where(f.c.id == finding_id).values(track_place_reason=reason))
            for start in range(0, len(cleared), 500):
                chunk = cleared[start:start + 500]
                conn.execute(
                    f.update()
                    .where(f.c.id.in_(chunk) & f.c.track_place_reason.is_not(None))
                    .values(track_place_reason=None)
                )

    def set_sections(self, sections: dict[str, str], *, settings_hash: str) -> int:
        """Set the section of stored recordings (content hash -> section) of ``settings_hash``.

        Used when a catalog gives a run's section and the run is already stored (the catalog
        wins over what was stored). Returns how many rows changed.
        """
        r = recordings_table
        changed = 0
        with self.engine.begin() as conn:
            for digest, section in sections.items():
                result = conn.execute(
                    r.update()
                    .where(
                        (r.c.content_hash == digest)
                        & (r.c.settings_hash == settings_hash)
                        & ((r.c.section.is_(None)) | (r.c.section != section))
                    )
                    .values(section=section)
                )
                changed += int(result.rowcount or 0)
        return changed

    def correct_identities(self, given: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
        """Take a catalog's correction of stored runs' train, car or time (content hash -> values).

        ``given`` maps a run's content hash to the ``train``, ``car``,
        ``recorded_at`` (ISO text) and ``run_key`` a catalog now gives it; ``None``
        values are not given and change nothing. Every stored row of that run (any
        settings) whose values differ is updated, in one transaction: the store
        follows the catalog, the user's record of which train a file is.

        A ``wheel`` (a one-file run's wheel position) that differs is *not* taken:
        the position decided which channels were the wheel's neighbours in the
        analysis, so the stored result would not be the corrected wheel's. It is
        returned under ``refused`` (the run must be analysed again, into a new store).

        Returns
        -------
        list of dict
            One per run that differs: ``source``, ``rows`` (how many rows changed),
            ``changes`` (field -> ``[stored, now]``, times as ISO text) and
            ``refused`` (the same, for what was not taken).
        """
        r = recordings_table
        fields = ("train", "car", "recorded_at", "run_key", "wheel")
        out: list[dict[str, Any]] = []
        with self.engine.begin() as conn:
            for digest, values in given.items():
                wanted = {k: v for k, v in values.items() if k in fields and v is not None}
                if "recorded_at" in wanted:
                    wanted["recorded_at"] = _to_db_time(datetime.fromisoformat(str(wanted["recorded_at"])))
                if not wanted:
                    continue
                rows = conn.execute(
                    sa.select(r.c.id, r.c.source, *(r.c[k] for k in wanted)).where(r.c.content_hash == digest)
                ).mappings().all()
                changes: dict[str, list[Any]] = {}
                refused: dict[str, list[Any]] = {}
                ids = []
                taken = {k: v for k, v in wanted.items() if k != "wheel"}
                for row in rows:
                    if "wheel" in wanted and row["wheel"] is not None and row["wheel"] != wanted["wheel"]:
                        refused.setdefault("wheel", [row["wheel"], wanted["wheel"]])
                    differ = {k: v for k, v in taken.items() if row[k] != v}
                    if not differ:
                        continue
                    ids.append(row["id"])
                    for k, v in differ.items():
                        changes.setdefault(k, [_iso(row[k]), _iso(v)])
                if ids:
                    conn.execute(r.update().where(r.c.id.in_(ids)).values(**taken))
                if ids or refused:
                    out.append({"source": rows[0]["source"], "rows": len(ids), "changes": changes,
                                "refused": refused})
        return out


def _uncertainty_columns(o: dict[str, Any]) -> dict[str, Any]:
    """The schema-5 columns of one finding (NULL where the finding has no uncertainty)."""
    rng = o.get("amplitude_range_mm")
    u = o.get("amplitude_uncertainty_db")
    return {
        "amplitude_uncertainty_db": None if u is None else float(u),
        "amplitude_lo_mm": None if rng is None else float(rng[0]),
        "amplitude_hi_mm": None if rng is None else float(rng[1]),
        "possible_severities": ",".join(o.get("possible_severities") or ()) or None,
    }


def _opt_finite(value: Any) -> float | None:
    """``float(value)``, or None for None / non-finite (a line acceleration the store cannot use)."""
    if value is None:
        return None
    out = float(value)
    return out if math.isfinite(out) else None


def _roughness_columns(ch: Mapping[str, Any]) -> dict[str, Any]:
    """The schema-9 columns of one channel (NULL without a spectrum)."""
    rs = ch.get("roughness_spectrum")
    worst = (rs or {}).get("worst_band") or {}
    return {
        "roughness_json": None if rs is None else json_dumps(rs, sort_keys=True),
        "roughness_worst_wavelength_m": _opt_finite(worst.get("wavelength_m")),
        "roughness_worst_exceedance_db": _opt_finite(worst.get("exceedance_db")),
    }


def _local_defect_rows(channel_result_id: int, defects: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``local_defects`` rows of one channel from its ``channels[].local_defects`` entries."""
    rows = []
    for d in defects:
        lr, dr = d.get("length_range_mm") or (None, None), d.get("depth_range_mm") or (None, None)
        rows.append({
            "channel_result_id": channel_result_id, "kind": str(d["kind"]),
            "length_mm": _opt_finite(d.get("length_mm")), "length_lo_mm": _opt_finite(lr[0]),
            "length_hi_mm": _opt_finite(lr[1]), "depth_lo_mm": _opt_finite(dr[0]), "depth_hi_mm": _opt_finite(dr[1]),
            "angle_deg": float(d["angle_deg"]), "impact_ms2": float(d["impact_ms2"]),
            "impact_force_kn": _opt_finite(d.get("impact_force_kn")), "severity": str(d["severity"]),
            "exceeded": "; ".join(d.get("exceeded") or ()), "limits": str(d.get("limits") or ""),
            "confidence": float(d.get("confidence", 1.0)), "attribution": str(d.get("attribution") or "this_wheel"),
            "possible_wheels": ",".join(d.get("possible_wheels") or ()),
        })
    return rows
