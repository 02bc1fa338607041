"""Reading the store: recordings, their files, counts, per-channel observations, excluded lines."""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from polywheel.fleet.store_schema import (
    _from_db_time,
    calibrations_table,
    channel_results_table,
    excluded_lines_table,
    findings_table,
    local_defects_table,
    recordings_table,
    run_files_table,
    runs_table,
)

__all__ = ["StoredRecording", "Queries"]


@dataclass(frozen=True)
class StoredRecording:
    """What the store knows about one recording (see :meth:`Store.recordings`)."""

    id: int
    content_hash: str
    settings_hash: str
    source: str
    recorded_at: datetime | None
    train: str | None
    car: str | None
    wheel: str | None
    status: str
    error: str | None
    retryable: bool
    run_id: int
    n_channels: int
    #: The car run (``train/car/time``; schema 5) or ``None``; how many files made it (``None``:
    #: stored before schema 5); the detector's rules that could not run for lack of channels.
    run_key: str | None = None
    n_files: int | None = None
    skipped_rules: dict[str, str] | None = None
    #: The route section the run was recorded on (schema 8; ``None``: not known).
    section: str | None = None


def _stored_recording(r: Any) -> StoredRecording:
    """A ``recordings`` row as a :class:`StoredRecording`: each field its column of that name, a few decoded."""
    decoded: dict[str, Any] = {
        "recorded_at": _from_db_time(r["recorded_at"]),
        "retryable": bool(r["retryable"]),
        "skipped_rules": _decode_skipped(r["skipped_rules_json"]),
    }
    plain = {f.name: r[f.name] for f in fields(StoredRecording) if f.name not in decoded}
    return StoredRecording(**plain, **decoded)


class Queries:
    """The :class:`polywheel.fleet.store.Store` methods that read results."""

    engine: Engine

    def recordings(
        self, *, settings_hash: str | None = None, status: str | None = None
    ) -> list[StoredRecording]:
        """The stored recordings, by id, optionally only those of some settings or status."""
        query = sa.select(recordings_table).order_by(recordings_table.c.id)
        if settings_hash is not None:
            query = query.where(recordings_table.c.settings_hash == settings_hash)
        if status is not None:
            query = query.where(recordings_table.c.status == status)
        with self.engine.connect() as conn:
            rows = conn.execute(query).mappings().all()
        return [_stored_recording(r) for r in rows]

    def run_files(self, *, recording_id: int | None = None) -> list[dict[str, Any]]:
        """The files each stored car run was made of (schema 5), in the order written.

        Returns
        -------
        list of dict
            ``recording_id``, ``path``, ``wheel``, ``content_hash``, ``status``
            (``"ok"``: analysed in the run; ``"failed"``: could not be used) and ``error``.
        """
        f = run_files_table
        query = sa.select(
            f.c.recording_id, f.c.path, f.c.wheel, f.c.content_hash, f.c.status, f.c.error
        ).order_by(f.c.id)
        if recording_id is not None:
            query = query.where(f.c.recording_id == recording_id)
        with self.engine.connect() as conn:
            return [dict(row) for row in conn.execute(query).mappings().all()]

    def counts(self) -> dict[str, int]:
        """Row counts of every table (for checks and ``status``)."""
        out = {}
        with self.engine.connect() as conn:
            for table in (
                runs_table,
                recordings_table,
                channel_results_table,
                findings_table,
                excluded_lines_table,
                run_files_table,
                calibrations_table,
            ):
                out[table.name] = int(
                    conn.execute(sa.select(sa.func.count()).select_from(table)).scalar_one()
                )
        return out

    def observations(self, *, settings_hash: str | None = None) -> list[dict[str, Any]]:
        """Every analysed channel of every ``ok`` recording, with its findings.

        Returns
        -------
        list of dict
            One dict per channel result: ``recording_id``, ``source``,
            ``recorded_at`` (aware UTC or None), ``train``, ``car``,
            ``wheel_position``, ``settings_hash``, ``calibration_kind``,
            ``calibration_id`` (schema 7; None unless read with a calibration of
            the store), ``section`` (schema 8; None: not known), ``speed_kmh``, ``wheel_radius_m`` (None before schema 7),
            ``status`` (``"judged"`` / ``"not_judged"``), ``status_reason`` and ``orders``
            (list of dicts with ``order``, ``frequency_hz``, ``amplitude_mm``,
            ``roughness_db``, ``acceleration_ms2``, ``severity``, the uncertainty
            ``line_acceleration_ms2``, None before schema 7, ``finding_id`` and
            ``track_place_reason``, schema 8: set when the fleet found the finding to be
            the track's at the run's section, see :mod:`polywheel.fleet.track_place`;
            ``attribution``, ``possible_wheels`` and ``state``, schema 11, None / ``()``: not
            attributed; ``unresolved_because``, schema 12, the codes of
            :data:`polywheel.detect.findings.UNRESOLVED_REASONS`, ``()`` on older rows), and
            the roughness spectrum's worst band ``roughness_worst_wavelength_m`` /
            ``roughness_worst_exceedance_db`` (schema 9; None: no spectrum).
        """
        r, c, f = recordings_table, channel_results_table, findings_table
        query = (
            sa.select(
                c.c.id.label("channel_result_id"),
                r.c.id.label("recording_id"),
                r.c.source,
                r.c.recorded_at,
                r.c.train,
                r.c.car,
                r.c.settings_hash,
                r.c.skipped_rules_json,
                r.c.calibration_kind,
                r.c.calibration_id,
                r.c.section,
                c.c.channel,
                c.c.wheel_position,
                c.c.speed_kmh,
                c.c.wheel_radius_m,
                c.c.status,
                c.c.status_reason,
                c.c.n_excluded_lines,
                c.c.roughness_worst_wavelength_m,
                c.c.roughness_worst_exceedance_db,
            )
            .select_from(r.join(c, c.c.recording_id == r.c.id))
            .where(r.c.status == "ok")
            .order_by(r.c.recorded_at, c.c.id)
        )
        if settings_hash is not None:
            query = query.where(r.c.settings_hash == settings_hash)
        fquery = sa.select(f).order_by(f.c.id)
        e = excluded_lines_table
        equery = sa.select(e.c.channel_result_id, *_excluded_columns(e)).order_by(e.c.id)
        with self.engine.connect() as conn:
            channel_rows = conn.execute(query).mappings().all()
            finding_rows = conn.execute(fquery).mappings().all()
            excluded_rows = conn.execute(equery).mappings().all()
        excluded_by_channel: dict[int, list[dict[str, Any]]] = {}
        for row in excluded_rows:
            item = dict(row)
            excluded_by_channel.setdefault(item.pop("channel_result_id"), []).append(item)
        by_channel: dict[int, list[dict[str, Any]]] = {}
        for row in finding_rows:
            by_channel.setdefault(row["channel_result_id"], []).append(
                {
                    "order": row["harmonic_order"],
                    "frequency_hz": row["frequency_hz"],
                    "amplitude_mm": row["amplitude_mm"],
                    "roughness_db": row["roughness_db"],
                    "acceleration_ms2": row["acceleration_ms2"],
                    "severity": row["severity"],
                    "confidence": row["confidence"],
                    "amplitude_uncertainty_db": row["amplitude_uncertainty_db"],
                    "amplitude_range_mm": None
                    if row["amplitude_lo_mm"] is None or row["amplitude_hi_mm"] is None
                    else (row["amplitude_lo_mm"], row["amplitude_hi_mm"]),
                    "possible_severities": tuple(filter(None, (row["possible_severities"] or "").split(","))),
                    "line_acceleration_ms2": row["line_acceleration_ms2"],
                    "finding_id": row["id"],
                    "track_place_reason": row["track_place_reason"],
                    "attribution": row["attribution"],
                    "possible_wheels": tuple(filter(None, (row["possible_wheels"] or "").split(","))),
                    "state": row["state"],
                    "unresolved_because": tuple(filter(None, (row["unresolved_because"] or "").split(","))),
                    "separation_uncertainty_db": row["separation_uncertainty_db"],
                }
            )
        out = []
        for row in channel_rows:
            item = dict(row)
            item["recorded_at"] = _from_db_time(item["recorded_at"])
            item["skipped_rules"] = _decode_skipped(item.pop("skipped_rules_json")) or {}
            ch_id = item.pop("channel_result_id")
            item["orders"] = by_channel.get(ch_id, [])
            # NULL count: stored before schema 4, the excluded lines were not kept.
            kept = item.pop("n_excluded_lines") is not None
            item["excluded_lines"] = excluded_by_channel.get(ch_id, []) if kept else None
            out.append(item)
        return out

    def local_defects(self, *, recording_id: int | None = None) -> list[dict[str, Any]]:
        """The stored wheel flats (schema 10), oldest first, optionally of one recording.

        Returns
        -------
        list of dict
            ``recording_id``, ``recorded_at``, ``train``, ``car``, ``channel``, ``wheel_position`` and the
            columns of ``local_defects`` (lengths, depths in mm, ``angle_deg``,
            ``impact_ms2``, ``impact_force_kn``, ``severity``, ``exceeded`` and
            ``possible_wheels`` as ``"; "`` / ``","``-joined text).
        """
        d, c, r = local_defects_table, channel_results_table, recordings_table
        query = (
            sa.select(c.c.recording_id, r.c.recorded_at, r.c.train, r.c.car, c.c.channel, c.c.wheel_position,
                      *[col for col in d.c if col.name not in ("channel_result_id",)])
            .select_from(d.join(c, c.c.id == d.c.channel_result_id).join(r, r.c.id == c.c.recording_id))
            .order_by(r.c.recorded_at, d.c.id)
        )
        if recording_id is not None:
            query = query.where(c.c.recording_id == recording_id)
        with self.engine.connect() as conn:
            return [dict(row) for row in conn.execute(query).mappings().all()]

    def roughness_spectra(
        self, train: str, car: str | None, position: str, *, settings_hash: str | None = None
    ) -> list[dict[str, Any]]:
        """One wheel's roughness spectra over time (``ok`` recordings, oldest first, untimed last).

        Returns
        -------
        list of dict
            ``recording_id``, ``source``, ``recorded_at`` (aware UTC or None), ``settings_hash``,
            ``speed_kmh``, ``calibration_kind`` and ``spectrum``: the
            ``roughness_spectrum`` document of the findings (schema 9). Channels without one
            (not judged, stored before schema 9) are left out.
        """
        r, c = recordings_table, channel_results_table
        query = (
            sa.select(r.c.id, r.c.source, r.c.recorded_at, r.c.settings_hash, r.c.calibration_kind,
                      c.c.speed_kmh, c.c.roughness_json)
            .select_from(r.join(c, c.c.recording_id == r.c.id))
            .where(r.c.status == "ok", r.c.train == train, c.c.wheel_position == position,
                   c.c.roughness_json.is_not(None))
            .order_by(r.c.recorded_at.is_(None), r.c.recorded_at, r.c.id)
        )
        query = query.where(r.c.car.is_(None) if car is None else r.c.car == car)
        if settings_hash is not None:
            query = query.where(r.c.settings_hash == settings_hash)
        with self.engine.connect() as conn:
            rows = conn.execute(query).mappings().all()
        return [
            {
                "recording_id": row["id"],
                "source": row["source"],
                "recorded_at": _from_db_time(row["recorded_at"]),
                "settings_hash": row["settings_hash"],
                "speed_kmh": row["speed_kmh"],
                "calibration_kind": row["calibration_kind"],
                "spectrum": json.loads(row["roughness_json"]),
            }
            for row in rows
        ]

    def excluded_lines(
        self, *, recording_id: int | None = None, rule: str | None = None
    ) -> list[dict[str, Any]]:
        """The stored excluded lines, in the order written, optionally of one recording or rule.

        Parameters
        ----------
        recording_id : int, optional
            Only the lines of this recording (:attr:`StoredRecording.id`).
        rule : str, optional
            Only the lines excluded by this rule code (``"fastener"``, ...; ``""``
            for lines whose analysis gave no code).

        Returns
        -------
        list of dict
            ``id``, ``recording_id``, ``channel_result_id``, ``channel``,
            ``wheel_position``, ``frequency_hz`` (Hz), ``order_estimate`` (None
            when none), ``acceleration_ms2`` (m/s²), ``rule`` and ``reason``.
        """
        e, c = excluded_lines_table, channel_results_table
        query = (
            sa.select(
                e.c.id,
                c.c.recording_id,
                e.c.channel_result_id,
                c.c.channel,
                c.c.wheel_position,
                *_excluded_columns(e),
            )
            .select_from(e.join(c, c.c.id == e.c.channel_result_id))
            .order_by(e.c.id)
        )
        if recording_id is not None:
            query = query.where(c.c.recording_id == recording_id)
        if rule is not None:
            query = query.where(e.c.rule == rule)
        with self.engine.connect() as conn:
            return [dict(row) for row in conn.execute(query).mappings().all()]


def _excluded_columns(e: sa.Table) -> tuple[sa.ColumnElement[Any], ...]:
    return (e.c.frequency_hz, e.c.order_estimate, e.c.acceleration_ms2, e.c.rule, e.c.reason)


def _decode_skipped(text: str | None) -> dict[str, str] | None:
    return None if text is None else {str(k): str(v) for k, v in json.loads(text).items()}
