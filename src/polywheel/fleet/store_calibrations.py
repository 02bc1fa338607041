"""The calibrations a store keeps (schema 7) and the re-read of stored amplitudes with a new one.

:mod:`polywheel.fleet.calibration` fits and re-reads; this module only stores and
reads: a calibration per ``fleet calibrate``, the findings to re-read, and the re-read
written back in one transaction.
"""

from __future__ import annotations

import json
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from polywheel._json import dumps as json_dumps
from polywheel.detect.findings import SEVERITY_CLASSES
from polywheel.fleet.store_results import _uncertainty_columns
from polywheel.fleet.store_schema import (
    _from_db_time,
    _now,
    calibrations_table,
    channel_results_table,
    findings_table,
    recordings_table,
)

__all__ = ["CalibrationRecords"]


class CalibrationRecords:
    """The :class:`polywheel.fleet.store.Store` methods of the ``calibrations`` table."""

    engine: Engine

    def add_calibration(
        self,
        *,
        vehicle: str,
        trains: list[str],
        calibration: dict[str, Any],
        calibration_hash: str,
        kind: str,
        uncertainty_db: float | None,
        cv_error_db: float | None,
        source: str | None,
        n_pairs: int | None,
        fit: dict[str, Any] | None,
    ) -> int:
        """Insert a calibration (:meth:`Calibration.to_dict` document) for ``vehicle``; return its id."""
        if not vehicle or not trains:
            raise ValueError("a stored calibration needs a vehicle name and at least one train")
        with self.engine.begin() as conn:
            result = conn.execute(
                calibrations_table.insert().values(
                    vehicle=str(vehicle)[:128],
                    trains_json=json_dumps(sorted(set(trains))),
                    calibration_json=json_dumps(calibration),
                    calibration_hash=calibration_hash,
                    kind=kind,
                    uncertainty_db=uncertainty_db,
                    cv_error_db=cv_error_db,
                    source=source,
                    n_pairs=n_pairs,
                    fit_json=None if fit is None else json_dumps(fit),
                    created_at=_now(),
                )
            )
            return int(result.inserted_primary_key[0])  # type: ignore[index]

    def calibrations(self, *, with_document: bool = False) -> list[dict[str, Any]]:
        """The stored calibrations, oldest first.

        Returns
        -------
        list of dict
            ``id``, ``vehicle``, ``trains``, ``calibration_hash``, ``kind``,
            ``uncertainty_db``, ``cv_error_db``, ``source``, ``n_pairs``, ``fit``,
            ``reread``, ``created_at`` (aware UTC) and, with ``with_document``,
            ``calibration`` (the JSON document).
        """
        t = calibrations_table
        cols = [c for c in t.c if with_document or c.name != "calibration_json"]
        with self.engine.connect() as conn:
            rows = conn.execute(sa.select(*cols).order_by(t.c.id)).mappings().all()
        out = []
        for row in rows:
            item = dict(row)
            item["trains"] = json.loads(item.pop("trains_json"))
            fit, reread = item.pop("fit_json"), item.pop("reread_json")
            item["fit"] = None if fit is None else json.loads(fit)
            item["reread"] = None if reread is None else json.loads(reread)
            if with_document:
                item["calibration"] = json.loads(item.pop("calibration_json"))
            item["created_at"] = _from_db_time(item["created_at"])
            out.append(item)
        return out

    def calibrations_by_train(self, *, with_document: bool = False) -> dict[str, dict[str, Any]]:
        """Train -> its current calibration (the newest stored row naming it)."""
        out: dict[str, dict[str, Any]] = {}
        for row in self.calibrations(with_document=with_document):
            for train in row["trains"]:
                out[str(train)] = row
        return out

    def reread_findings(self, trains: list[str]) -> list[dict[str, Any]]:
        """Every finding of the ``ok`` recordings of ``trains``, with what re-reading it needs.

        Returns
        -------
        list of dict
            ``finding_id``, ``recording_id``, ``channel_result_id``, ``run_id``, ``train``,
            ``order``, ``amplitude_mm``, ``severity``, ``line_acceleration_ms2`` (None: stored
            before schema 7), ``separation_uncertainty_db`` (None: none, or stored before
            schema 13), ``speed_kmh`` and ``wheel_radius_m`` of its channel.
        """
        r, c, f = recordings_table, channel_results_table, findings_table
        query = (
            sa.select(
                f.c.id.label("finding_id"), r.c.id.label("recording_id"), c.c.id.label("channel_result_id"),
                r.c.run_id, r.c.train, f.c.harmonic_order.label("order"), f.c.amplitude_mm, f.c.severity,
                f.c.line_acceleration_ms2, f.c.separation_uncertainty_db, c.c.speed_kmh, c.c.wheel_radius_m,
            )
            .select_from(f.join(c, c.c.id == f.c.channel_result_id).join(r, r.c.id == f.c.recording_id))
            .where((r.c.status == "ok") & r.c.train.in_(list(trains)))
            .order_by(f.c.id)
        )
        with self.engine.connect() as conn:
            return [dict(row) for row in conn.execute(query).mappings().all()]

    def schema7_recording_ids(self, trains: list[str]) -> set[int]:
        """Ids of the ``ok`` recordings of ``trains`` stored with a known calibration hash (schema 7)."""
        r = recordings_table
        query = sa.select(r.c.id).where(
            (r.c.status == "ok") & r.c.train.in_(list(trains)) & r.c.calibration_hash.is_not(None)
        )
        with self.engine.connect() as conn:
            return {int(row[0]) for row in conn.execute(query).all()}

    def apply_reread(
        self,
        updates: list[dict[str, Any]],
        *,
        recording_ids: list[int],
        calibration_id: int,
        calibration_hash: str,
        kind: str,
        summary: dict[str, Any],
    ) -> None:
        """Write re-read findings, their channels' worst class and their recordings' calibration.

        One transaction: all or nothing. ``updates`` are dicts with ``finding_id`` and the new
        ``amplitude_mm``, ``roughness_db``, ``severity``, ``amplitude_uncertainty_db``,
        ``amplitude_range_mm`` and ``possible_severities``; ``recording_ids`` the recordings
        re-read (their ``calibration_*`` columns are set); ``summary`` is kept on the calibration.
        """
        f, c, r = findings_table, channel_results_table, recordings_table
        rank = {s: i for i, s in enumerate(SEVERITY_CLASSES)}
        with self.engine.begin() as conn:
            for u in updates:
                conn.execute(
                    f.update().where(f.c.id == u["finding_id"]).values(
                        amplitude_mm=float(u["amplitude_mm"]),
                        roughness_db=float(u["roughness_db"]),
                        severity=u["severity"],
                        **_uncertainty_columns(u),
                    )
                )
            for start in range(0, len(recording_ids), 500):
                chunk = recording_ids[start:start + 500]
                rows = conn.execute(
                    sa.select(f.c.channel_result_id, f.c.severity).where(f.c.recording_id.in_(chunk))
                ).all()
                worst: dict[int, str] = {}
                for ch_id, sev in rows:
                    if rank.get(sev, -1) > rank.get(worst.get(ch_id, ""), -1):
                        worst[int(ch_id)] = sev
                for ch_id, sev in worst.items():
                    conn.execute(c.update().where(c.c.id == ch_id).values(worst_severity=sev))
                conn.execute(
                    r.update().where(r.c.id.in_(chunk)).values(
                        calibration_id=calibration_id, calibration_hash=calibration_hash, calibration_kind=kind
                    )
                )
            conn.execute(
                calibrations_table.update().where(calibrations_table.c.id == calibration_id).values(
                    reread_json=json_dumps(summary)
                )
            )
