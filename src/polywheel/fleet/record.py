"""The fleet record: one car run's result, as a worker sends it and the store writes it.

A worker returns a plain dict (the wire format, the same through a process pool
and Dask; its keys are listed in :mod:`polywheel.fleet.worker`).
:meth:`FleetRecord.from_mapping` turns it into a typed :class:`FleetRecord`,
checking everything the store cannot hold as it is *before* anything is
written: required keys, statuses, train and car names, file entries, excluded
lines. :meth:`polywheel.fleet.store.Store.write_result` takes either.

The channels stay the detector's per-channel dicts (``channel``,
``wheel_position``, ``status``, ``orders``, ``excluded_lines`` ...), checked
here, so that one record shape serves the store and the JSON summaries.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from polywheel.detect.findings import UNRESOLVED_REASONS
from polywheel.fleet.names import CAR_CHARS, TRAIN_CHARS, check_vehicle_name
from polywheel.fleet.store_schema import RULE_CODE_CHARS, check_section

__all__ = ["FleetRecord", "RunFile", "RECORD_STATUSES", "CHANNEL_STATUSES"]

#: How a car run's analysis ended.
RECORD_STATUSES = ("ok", "failed")
#: What a channel's verdict can be.
CHANNEL_STATUSES = ("judged", "not_judged")
#: What a file of a run can be.
FILE_STATUSES = ("ok", "failed")


@dataclass(frozen=True)
class RunFile:
    """One file of a car run: its path, axle box, content hash and whether it could be used."""

    path: str
    status: str
    wheel: str | None = None
    content_hash: str | None = None
    error: str | None = None

    @classmethod
    def from_mapping(cls, entry: Any) -> RunFile:
        """A file entry of a record.

        Raises
        ------
        ValueError
            If it is not a dict with a ``path`` and a status ``ok`` / ``failed``.
        """
        if not isinstance(entry, dict) or not entry.get("path") or entry.get("status") not in FILE_STATUSES:
            raise ValueError(f"result record: a file entry needs a path and status 'ok'/'failed': {entry!r:.120}")
        return cls(
            path=str(entry["path"]),
            status=str(entry["status"]),
            wheel=_opt_str(entry.get("wheel")),
            content_hash=_opt_str(entry.get("content_hash")),
            error=None if entry.get("error") is None else str(entry["error"]),
        )


@dataclass(frozen=True)
class FleetRecord:
    """One car run's result with one set of settings (see :meth:`from_mapping`)."""

    content_hash: str
    settings_hash: str
    source: str
    status: str
    error: str | None = None
    recorded_at: datetime | None = None
    train: str | None = None
    car: str | None = None
    #: The run's wheel when it is one axle-box file, else ``None``.
    wheel: str | None = None
    #: ``train/car/time`` of the car run (``None`` when one of them is unknown).
    run_key: str | None = None
    section: str | None = None
    #: Failed because its workers did (not the recording): analysed again by the next batch.
    retryable: bool = False
    files: tuple[RunFile, ...] = ()
    channels: tuple[dict[str, Any], ...] = ()
    skipped_rules: dict[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    calibration_kind: str | None = None
    calibration_hash: str | None = None
    calibration_id: int | None = None

    @property
    def ok(self) -> bool:
        """Whether the run was analysed."""
        return self.status == "ok"

    @classmethod
    def from_mapping(cls, record: Mapping[str, Any]) -> FleetRecord:
        """The typed record of a worker's dict, checked before anything is written.

        Raises
        ------
        ValueError
            If it lacks ``content_hash``, ``settings_hash``, ``source`` or
            ``status``; has an unknown record or channel status, a not-judged
            channel with orders or without a reason, a malformed excluded line
            (non-finite value, rule code not a short string), an order whose
            ``unresolved_because`` is not a list of codes of
            :data:`polywheel.detect.findings.UNRESOLVED_REASONS`, a train or car name
            :func:`polywheel.fleet.names.check_vehicle_name` refuses, a malformed
            file entry, ``skipped_rules`` that are not a dict, or a bad section.
        """
        for key in ("content_hash", "settings_hash", "source", "status"):
            if not record.get(key):
                raise ValueError(f"result record lacks {key!r}: {record!r}")
        channels = tuple(record.get("channels") or ())
        for ch in channels:
            _check_channel(ch)
        if record["status"] not in RECORD_STATUSES:
            raise ValueError(f"result record status must be 'ok' or 'failed', was {record['status']!r}")
        train = check_vehicle_name(record.get("train"), what="result record train", limit=TRAIN_CHARS)
        car = check_vehicle_name(record.get("car"), what="result record car", limit=CAR_CHARS)
        files = tuple(RunFile.from_mapping(f) for f in record.get("files") or ())
        skipped = record.get("skipped_rules") or {}
        if not isinstance(skipped, dict):
            raise ValueError(f"result record: skipped_rules must be a dict, was {skipped!r:.60}")
        recorded_at = record.get("recorded_at")
        if isinstance(recorded_at, str):
            recorded_at = datetime.fromisoformat(recorded_at)
        cal_id = record.get("calibration_id")
        return cls(
            content_hash=str(record["content_hash"]),
            settings_hash=str(record["settings_hash"]),
            source=str(record["source"]),
            status=str(record["status"]),
            error=record.get("error"),
            recorded_at=recorded_at,
            train=train,
            car=car,
            wheel=_opt_str(record.get("wheel")),
            run_key=_opt_str(record.get("run_key")),
            section=check_section(record.get("section"), what="result record: section"),
            retryable=bool(record.get("retryable", False)),
            files=files,
            channels=channels,
            skipped_rules=dict(skipped),
            warnings=tuple(str(w) for w in record.get("warnings") or ()),
            calibration_kind=_opt_str(record.get("calibration_kind")),
            calibration_hash=_opt_str(record.get("calibration_hash")),
            calibration_id=None if cal_id is None else int(cal_id),
        )


def _check_channel(ch: Any) -> None:
    status = ch.get("status", "judged")
    if status not in CHANNEL_STATUSES:
        raise ValueError(f"channel {ch.get('channel')!r}: status must be 'judged' or 'not_judged', was {status!r}")
    if status == "not_judged" and (ch.get("orders") or not ch.get("status_reason")):
        raise ValueError(f"channel {ch.get('channel')!r}: a not_judged channel needs a status_reason and no orders")
    for line in ch.get("excluded_lines") or []:
        _check_excluded_line(line, ch.get("channel"))
    for order in ch.get("orders") or []:
        _check_unresolved_because(order, ch.get("channel"))


def _check_unresolved_because(order: Any, channel: Any) -> None:
    """Refuse reasons the store's comma-separated column cannot hold as codes (before anything is written)."""
    because = order.get("unresolved_because") if isinstance(order, Mapping) else None
    if not because:
        return
    where = f"channel {channel!r}: order {order.get('order')!r}: unresolved_because"
    if isinstance(because, str) or not isinstance(because, list | tuple):
        raise ValueError(f"{where} must be a list of codes, was {because!r:.60}")
    unknown = [r for r in because if r not in UNRESOLVED_REASONS]
    if unknown:
        raise ValueError(f"{where} must be among {UNRESOLVED_REASONS}, got {unknown!r:.80}")


def _check_excluded_line(line: Any, channel: Any) -> None:
    """Refuse an excluded line the table cannot hold as it is (before anything is written)."""
    where = f"channel {channel!r}: excluded line"
    if not isinstance(line, dict):
        raise ValueError(f"{where} must be a dict, was {type(line).__name__}")
    for key in ("frequency_hz", "acceleration_ms2"):
        value = line.get(key)
        if not _finite_number(value):
            raise ValueError(f"{where}: {key} must be a finite number, was {value!r}")
    order = line.get("order_estimate")
    if order is not None and not _finite_number(order):
        raise ValueError(f"{where}: order_estimate must be a finite number or None, was {order!r}")
    rule = line.get("rule", "")
    if rule is None:
        rule = ""
    if not isinstance(rule, str) or len(rule) > RULE_CODE_CHARS:
        raise ValueError(f"{where}: rule must be a code of at most {RULE_CODE_CHARS} characters, was {rule!r:.60}")
    if not isinstance(line.get("reason"), str):
        raise ValueError(f"{where}: reason must be text, was {line.get('reason')!r:.60}")


def _finite_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _opt_str(value: Any) -> str | None:
    return None if value is None or value == "" else str(value)
