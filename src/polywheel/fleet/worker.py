"""What runs on a worker: one car run (its files) in, one small result record (a plain dict) out.

A worker never touches the store. :func:`analyze_task` reads nothing but the
files of the run it is given (:mod:`polywheel.fleet.runs`), combines them into
one multi-channel recording (:func:`polywheel.fleet.combine.combine_recordings`),
calls the injectable ``analyze_recording(recording, settings)`` and packs the
findings into a record the coordinator writes:

.. code-block:: python

    {"content_hash": "run:sha256:…" | "sha256:…", "settings_hash": "…",
     "source": "/data/T01/…h5", "run_key": "T01/1/2026-01-03T08:00:00+00:00" | None,
     "status": "ok" | "failed", "error": None | "…",
     "recorded_at": "2026-01-03T08:00:00+00:00" | None, "train": "T01", "car": "1",
     "wheel": "2L" | None,                      # a run of one axle-box file only
     "section": "B" | None,                     # route section: catalog, else metadata "section"
     "files": [{"path": …, "wheel": "2L" | None, "content_hash": …,
                "status": "ok" | "failed", "error": None | "…"}],
     "skipped_rules": {"crosstalk": "bogie 2 lacks axle box 4R: …"},
     "warnings": ["…"],
     "channels": [{"channel": "axlebox_2L", "wheel_position": "2L", "speed_kmh": 300.0,
                   "wheel_radius_m": 0.46,
                   "status": "judged" | "not_judged", "status_reason": None | "dead sensor (…)",
                   "worst_severity": "medium",
                   "orders": [{"order": 20, "frequency_hz": …, "amplitude_mm": …,
                               "roughness_db": …, "acceleration_ms2": …, "severity": …,
                               "line_acceleration_ms2": …,
                               "attribution": "wheel" | "unresolved", "possible_wheels": ["2L", "1L"],
                               "state": "confirmed" | "tentative", "unresolved_because": ["rail"]}],
                   "excluded_lines": [{"frequency_hz": …, "order_estimate": … | None,
                                       "acceleration_ms2": …, "rule": "fastener",
                                       "reason": "…"}]}],
     "calibration_kind": "measured", "calibration_hash": "sha256:…",
     "calibration_id": 3 | None,                # the store's calibration of the train, if one
     "elapsed_s": 0.4, "worker": "host:pid"}

A file of the run that cannot be read is marked failed in ``files`` and the run
is analysed with the others; the run fails only when no file is left.
Errors are split in two. A *bad recording* (``ValueError`` — every
``polywheel.io`` read error is one, a missing file included) is
deterministic: the record comes back with ``status="failed"`` and the error,
and is not retried (nor analysed again by a later batch unless asked). Anything else (``MemoryError``, an ``OSError`` of a
network file system, a bug) is raised, so the engine retries the task.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import socket
import time
from collections.abc import Callable, Mapping
from datetime import UTC, date, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from polywheel._json import to_jsonable
from polywheel.fleet._files import EXCERPT_CHARS, require_regular_file, short_repr
from polywheel.fleet.names import CAR_CHARS, check_vehicle_name

if TYPE_CHECKING:
    from polywheel.io import Recording

__all__ = [
    "AnalyzeRecording",
    "PERMANENT_ERRORS",
    "analyze_task",
    "content_hash",
    "default_analyze_file",
    "default_analyze_recording",
    "settings_hash",
    "parse_timestamp",
    "safe_message",
    "STORE_CALIBRATIONS_KEY",
    "calibration_hash",
    "store_calibration_settings",
]

#: ``analyze_recording(recording, settings) -> dict`` with a ``"channels"`` list laid out as
#: :meth:`polywheel.detect.Findings.to_dict`, optionally ``"skipped_rules"`` and ``"metadata"``.
AnalyzeRecording = Callable[["Recording", Mapping[str, Any]], dict[str, Any]]

#: Exceptions that mean "this recording is bad": recorded as failed, not retried.
#: Every read error of :mod:`polywheel.io` is a ``ValueError`` (a missing recording
#: too: ``MissingFileError``); other errors (a missing calibration file, memory, a
#: network file system) are the worker's and are retried.
PERMANENT_ERRORS: tuple[type[BaseException], ...] = (ValueError,)

_CHUNK = 1 << 20


def content_hash(path: str | os.PathLike[str]) -> str:
    """``"sha256:<hex>"`` of a file's bytes.

    Raises
    ------
    FileNotFoundError, IsADirectoryError, PermissionError
        If the file cannot be read.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            digest.update(chunk)
    return "sha256:" + digest.hexdigest()


#: Settings key of the store's calibrations a batch reads with (:func:`store_calibration_settings`):
#: left out of :func:`settings_hash`, because ``fleet calibrate`` re-reads the stored amplitudes of a
#: new calibration in place (a recording stored before it is not analysed again).
STORE_CALIBRATIONS_KEY = "store_calibrations"


def settings_hash(settings: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of the canonical JSON of the analysis settings (without :data:`STORE_CALIBRATIONS_KEY`).

    Raises
    ------
    ValueError
        If the settings are not JSON-serialisable.
    """
    try:
        # The one JSON encoding (NumPy values as numbers); NaN kept so that it is refused.
        plain = to_jsonable({k: v for k, v in settings.items() if k != STORE_CALIBRATIONS_KEY}, non_finite="keep")
        text = json.dumps(plain, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"analysis settings must be JSON-serialisable: {exc}") from exc
    return hashlib.sha256(text.encode()).hexdigest()


def parse_timestamp(value: Any, *, what: str = "timestamp") -> datetime | None:
    """An aware UTC datetime from ISO-8601 text, a datetime or POSIX seconds; ``None`` for empty.

    A time without a zone is taken as UTC.

    Raises
    ------
    ValueError
        If ``value`` is not a time (the message names ``what`` and the value).
    """
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    if isinstance(value, datetime):
        out = value
    elif isinstance(value, int | float) and not isinstance(value, bool):
        out = datetime.fromtimestamp(float(value), UTC)
    elif isinstance(value, str):
        text = value.strip()
        if text.endswith("Z"):
            text = text[:-1] + "+00:00"
        try:
            out = datetime.fromisoformat(text)
        except ValueError:
            raise ValueError(f"{what} must be an ISO-8601 time, was {value!r}") from None
    else:
        raise ValueError(f"{what} must be an ISO-8601 time, was {value!r}")
    if out.tzinfo is None:
        out = out.replace(tzinfo=UTC)
    return out.astimezone(UTC)


def default_analyze_recording(recording: Recording, settings: Mapping[str, Any]) -> dict[str, Any]:
    """Analyse a (car run's) recording with :func:`polywheel.detect.analyze`.

    Parameters
    ----------
    recording : Recording
        The run's channels (one file's, or the combination of a car run's files).
    settings : mapping
        ``"config"``: keyword settings of :class:`polywheel.detect.AnalysisConfig`
        (``{}`` for the defaults); ``"channels"``: channel names to analyse or
        ``None`` for all; ``"speed_kmh"``: speed used when the recording has none
        (``None``: such a recording fails); ``"flat_vehicle"`` (optional): the
        :class:`~polywheel.detect.flat_sizing.FlatVehicle` fields the flats are sized
        for (``analyze --flat-vehicle``'s :func:`~polywheel.detect.local_defects.resize_flats`).
        (``"read_options"``, the ``[io]`` settings, are used where the run's files are read.)

    Returns
    -------
    dict
        :meth:`Findings.to_dict` (with ``skipped_rules``) plus ``"metadata"``, the recording's.

    Raises
    ------
    ValueError
        On a bad recording or bad settings (from :mod:`polywheel.detect`).
    """
    from polywheel.calibration.model import Calibration, default_calibration, load_calibration
    from polywheel.detect import AnalysisConfig, analyze

    if recording.speed is None and settings.get("speed_kmh") is not None:
        recording = recording.with_speed(float(settings["speed_kmh"]) / 3.6)
    config = AnalysisConfig.from_dict(dict(settings.get("config") or {}))
    channels = settings.get("channels")
    if channels is not None:
        channels = [c for c in channels if c in recording.channels] or list(channels)
    document = settings.get("calibration_document")
    if document is not None:  # the store's calibration of this train (analyze_task chose it)
        cal = Calibration.from_dict(dict(document))
        digest = str(settings.get("calibration_hash") or calibration_hash(document))
    elif config.calibration:
        cal = load_calibration(config.calibration)
        digest = calibration_hash(cal.to_dict())
    else:
        cal = default_calibration()
        digest = _DEFAULT_HASH or _default_hash(cal)
    findings = analyze(recording, config=config, channels=channels, calibration=cal)
    if settings.get("flat_vehicle") is not None:  # the flats sized for the user's vehicle, as analyze does
        from polywheel.detect.flat_sizing import FlatVehicle
        from polywheel.detect.local_defects import resize_flats

        findings = resize_flats(findings, FlatVehicle(**dict(settings["flat_vehicle"])))
    out = findings.to_dict()
    out.setdefault("calibration", {})["hash"] = digest
    out["metadata"] = _plain_metadata(recording.metadata, str(recording.provenance.get("source")))
    return out


_DEFAULT_HASH: str | None = None


def _default_hash(cal: Any) -> str:
    global _DEFAULT_HASH
    _DEFAULT_HASH = calibration_hash(cal.to_dict())
    return _DEFAULT_HASH


def calibration_hash(document: Mapping[str, Any]) -> str:
    """``"sha256:<hex>"`` of a calibration document's canonical JSON (its identity in the store)."""
    plain = to_jsonable(dict(document))
    text = json.dumps(plain, sort_keys=True, separators=(",", ":"))
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()


def store_calibration_settings(by_train: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The :data:`STORE_CALIBRATIONS_KEY` setting of a batch from the store's calibrations.

    Parameters
    ----------
    by_train : mapping
        Train -> stored calibration row with its document
        (:meth:`polywheel.fleet.store.Store.calibrations_by_train` ``(with_document=True)``).

    Returns
    -------
    dict
        ``{"by_train": {train: id}, "documents": {id: {"calibration": doc, "hash": ...}}}``
        (ids as text: the settings are JSON).
    """
    documents = {
        str(row["id"]): {"calibration": row["calibration"], "hash": row["calibration_hash"]}
        for row in by_train.values()
    }
    return {"by_train": {str(t): str(row["id"]) for t, row in by_train.items()}, "documents": documents}


def _settings_for_train(settings: Mapping[str, Any], train: Any) -> tuple[Mapping[str, Any], int | None]:
    """The settings a run of ``train`` is analysed with, and the id of the store's calibration in them."""
    chosen = settings.get(STORE_CALIBRATIONS_KEY) or {}
    cal_id = (chosen.get("by_train") or {}).get(str(train)) if train is not None else None
    if cal_id is None:
        return settings, None
    doc = chosen["documents"][cal_id]
    out = {k: v for k, v in settings.items() if k != STORE_CALIBRATIONS_KEY}
    out["calibration_document"] = doc["calibration"]
    out["calibration_hash"] = doc["hash"]
    return out, int(cal_id)


def default_analyze_file(path: str, settings: Mapping[str, Any]) -> dict[str, Any]:
    """Read one recording file and analyse it (:func:`default_analyze_recording`).

    Raises
    ------
    ValueError
        On a bad file or bad settings (from :mod:`polywheel.io` / :mod:`polywheel.detect`).
    """
    from polywheel.io import read_recording
    from polywheel.io.loading import reader_options_for

    read_options, _ = reader_options_for(path, settings.get("read_options") or {})
    recording = read_recording(path, **read_options)
    out = default_analyze_recording(recording, settings)
    reader_warnings = [str(w) for w in recording.provenance.get("warnings", []) if w not in out["warnings"]]
    out["warnings"] = [*reader_warnings, *out["warnings"]]
    return out


def _metadata_value(value: Any) -> Any:
    """The JSON form of the metadata values readers give that JSON has none for."""
    if isinstance(value, bytes):  # HDF5 attributes
        return value.decode("utf-8", errors="replace")
    if isinstance(value, datetime | date):  # read back by parse_timestamp
        return value.isoformat()
    return NotImplemented


def _plain_metadata(metadata: Mapping[str, Any], path: str) -> dict[str, Any]:
    """``metadata`` as plain JSON values (:func:`polywheel._json.to_jsonable`, NaN -> None).

    Raises
    ------
    ValueError
        If a value has no JSON form (the recording is stored as failed, naming it).
    """
    try:
        plain = to_jsonable(dict(metadata), default=_metadata_value)
    except TypeError as exc:
        raise ValueError(f"{path}: metadata: {exc}") from None
    return dict(plain)


_TRAIN_KEYS = ("train", "vehicle", "train_id", "vehicle_id", "unit")
_CAR_KEYS = ("car", "car_id", "coach")
_SECTION_KEYS = ("section", "location", "route_section")
_TIME_KEYS = ("timestamp", "recorded_at", "time", "datetime", "start", "date")


def _first(meta: Mapping[str, Any], keys: tuple[str, ...]) -> Any:
    lowered = {str(k).lower(): v for k, v in meta.items()}
    for key in keys:
        value = lowered.get(key)
        if value not in (None, ""):
            return value
    return None


def _opt_float(value: Any) -> float | None:
    return None if value is None else float(value)


def _channel_record(ch: Mapping[str, Any], severities: tuple[str, ...]) -> dict[str, Any]:
    orders = [
        {
            "order": int(o["order"]),
            "frequency_hz": float(o["frequency_hz"]),
            "amplitude_mm": float(o["amplitude_mm"]),
            "roughness_db": float(o["roughness_db"]),
            "acceleration_ms2": float(o["acceleration_ms2"]),
            "severity": str(o["severity"]),
            "confidence": float(o.get("confidence", 1.0)),
            "amplitude_uncertainty_db": _opt_float(o.get("amplitude_uncertainty_db")),
            "amplitude_range_mm": None if o.get("amplitude_range_mm") is None
            else [float(x) for x in o["amplitude_range_mm"]],
            "possible_severities": [str(x) for x in o.get("possible_severities") or []],
            "line_acceleration_ms2": _opt_float(o.get("line_acceleration_ms2")),
            # whose polygon and how firmly: without them the store counts every line as firm
            "attribution": str(o.get("attribution", "wheel")),
            "possible_wheels": [str(w) for w in o.get("possible_wheels") or []],
            "state": str(o.get("state", "confirmed")),
            "unresolved_because": [str(r) for r in o.get("unresolved_because") or []],
            "separation_uncertainty_db": _opt_float(o.get("separation_uncertainty_db")),
        }
        for o in ch.get("orders", [])
    ]
    excluded = [_excluded_record(e, ch["channel"]) for e in ch.get("excluded_lines") or []]
    worst = max((o["severity"] for o in orders), key=severities.index, default=None)
    status = str(ch.get("status", "judged"))
    reason = ch.get("status_reason")
    if status not in ("judged", "not_judged"):
        raise ValueError(f"channel {ch['channel']!r}: unknown status {status!r}")
    if status == "not_judged" and (orders or not reason):
        raise ValueError(
            f"channel {ch['channel']!r}: a not_judged channel must have a reason and no orders"
        )
    return {
        "channel": str(ch["channel"]),
        "wheel_position": ch.get("wheel_position"),
        "speed_kmh": None if ch.get("speed_kmh") is None else float(ch["speed_kmh"]),
        "wheel_radius_m": _opt_float(ch.get("wheel_radius_m")),
        "status": status,
        "status_reason": None if status == "judged" else str(reason),
        "worst_severity": worst,
        "orders": orders,
        "excluded_lines": excluded,
        "roughness_spectrum": _roughness_record(ch.get("roughness_spectrum"), ch["channel"]),
        # the wheel flats (the store's local_defects table; fleet status and history alarm on them)
        "local_defects": [dict(d) for d in ch.get("local_defects") or []],
    }


def _roughness_record(rs: Any, channel: str) -> dict[str, Any] | None:
    """The channel's roughness spectrum as the findings give it (``None``: none, older findings)."""
    if rs is None:
        return None
    if not isinstance(rs, Mapping) or not isinstance(rs.get("wavelength_m"), list):
        raise ValueError(f"channel {channel!r}: roughness_spectrum must be a table with a wavelength_m list")
    return dict(rs)


def _excluded_record(line: Mapping[str, Any], channel: Any) -> dict[str, Any]:
    """One excluded line of :meth:`ExcludedLine` layout as the store keeps it (plain floats).

    Raises
    ------
    ValueError
        If its frequency, acceleration or order estimate is not a finite number.
    """

    def number(key: str, *, optional: bool = False) -> float | None:
        value = line.get(key)
        if value is None and optional:
            return None
        try:
            out = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            out = math.nan
        if not math.isfinite(out):
            raise ValueError(f"channel {channel!r}: excluded line {key} must be finite, was {value!r}")
        return out

    return {
        "frequency_hz": number("frequency_hz"),
        "order_estimate": number("order_estimate", optional=True),
        "acceleration_ms2": number("acceleration_ms2"),
        "rule": str(line.get("rule") or ""),
        "reason": str(line.get("reason", "")),
    }


class _NoUsableFile(ValueError):
    """No file of a run could be used (the message joins the files' errors)."""


def _read_run(
    files: list[dict[str, Any]],
    read_options: Mapping[str, Any] | None = None,
    geometry: Mapping[str, float] | None = None,
) -> tuple[Recording | None, list[str], str | None]:
    """Read the run's files (each failure recorded on its entry of ``files``) and combine them.

    ``geometry``: the car geometry a catalog gives, put into the recording's metadata.

    Returns the run's recording (``None`` when no file is left), the warnings of the
    combination, and an error text when no file could be used.
    """
    from polywheel.fleet.combine import RunPart, combine_recordings
    from polywheel.io import read_recording
    from polywheel.io.loading import reader_options_for

    parts = []
    reader_warnings: list[str] = []
    for entry in files:
        if entry["status"] != "ok":
            continue
        path = str(entry["path"])
        try:
            try:
                require_regular_file(path, what="recording")
            except OSError as exc:  # gone or unreadable since discovery: a bad recording
                raise ValueError(str(exc)) from None
            options, _ = reader_options_for(path, dict(read_options or {}))
            recording = read_recording(path, **options)
            reader_warnings.extend(f"{Path(path).name}: {w}" for w in recording.provenance.get("warnings", []))
            parts.append(RunPart(path, entry.get("wheel"), recording))
        except PERMANENT_ERRORS as exc:
            entry["status"], entry["error"] = "failed", _error_text(exc, path=path)
    combined = combine_recordings(parts, geometry)
    for entry in files:
        if entry["path"] in combined.rejected:
            text = safe_message(combined.rejected[entry["path"]], keep=(str(entry["path"]),))
            entry["status"], entry["error"] = "failed", text
    if combined.recording is None:
        errors = [f"{e['error']}" for e in files if e["status"] != "ok"]
        return None, [*reader_warnings, *combined.warnings], "; ".join(errors) or "no recording in the run"
    return combined.recording, [*reader_warnings, *combined.warnings], None


def analyze_task(
    item: Mapping[str, Any],
    settings: Mapping[str, Any],
    settings_digest: str,
    analyze_recording: AnalyzeRecording | None = None,
) -> dict[str, Any]:
    """Analyse one car run (its files read, combined into one recording) and return its result record.

    Parameters
    ----------
    item : mapping
        The run: ``files`` (each ``path``, ``wheel`` (the catalog's axle box or
        ``None``), ``content_hash``, and ``status``/``error`` when the coordinator
        could not read it), ``content_hash`` (the run's, :func:`polywheel.fleet.runs.run_hash`),
        ``run_key`` and the catalog's ``train``, ``car``, ``recorded_at`` (each may be
        ``None``; catalog values win over the files' metadata), ``geometry`` (the catalog's
        ``wheelbase_m`` / ``bogie_distance_m``, optional). A plain one-file item
        (``path``, ``wheel``, ``content_hash``) is a run of that file.
    settings : mapping
        The analysis settings passed to ``analyze_recording``.
    settings_digest : str
        :func:`settings_hash` of ``settings`` (stored with the result).
    analyze_recording : callable, optional
        ``analyze_recording(recording, settings) -> dict``; default
        :func:`default_analyze_recording`. Must be importable by the worker.

    Returns
    -------
    dict
        The result record (module docstring) with ``files`` (each file's ``status``
        and ``error``: a file that cannot be read is recorded and the run analysed
        without it) and ``skipped_rules``. A run with no usable file, or a bad
        analysis, gives ``status="failed"`` with the error instead of raising.

    Raises
    ------
    Exception
        Anything but :data:`PERMANENT_ERRORS` (the engine retries).
    """
    from polywheel.detect.findings import SEVERITY_CLASSES

    func = analyze_recording or default_analyze_recording
    raw_files = item.get("files") or [
        {"path": item["path"], "wheel": item.get("wheel"), "content_hash": item["content_hash"]}
    ]
    files = [
        {
            "path": str(f["path"]),
            "wheel": f.get("wheel"),
            "content_hash": f.get("content_hash"),
            "status": f.get("status", "ok"),
            "error": f.get("error"),
        }
        for f in raw_files
    ]
    path = str(item.get("source") or files[0]["path"])
    started = time.perf_counter()
    record: dict[str, Any] = {
        "content_hash": item["content_hash"],
        "settings_hash": settings_digest,
        "source": path,
        "status": "ok",
        "error": None,
        "recorded_at": item.get("recorded_at"),
        "train": item.get("train"),
        "car": item.get("car"),
        "wheel": files[0]["wheel"] if len(files) == 1 else None,
        "run_key": item.get("run_key"),
        "section": item.get("section"),
        "channels": [],
        "skipped_rules": {},
        "warnings": list(item.get("notes") or []),
        "files": files,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    try:
        recording, warnings, error = _read_run(files, settings.get("read_options"), item.get("geometry"))
        record["warnings"].extend(warnings)
        if recording is None:
            raise _NoUsableFile(error)
        run_settings, cal_id = _settings_for_train(settings, record["train"])
        result = func(recording, run_settings)
        if not isinstance(result, Mapping) or not isinstance(result.get("channels"), list):
            raise ValueError(
                f"{path}: the analysis must return a dict with a 'channels' list, got {type(result).__name__}"
            )
        record["channels"] = [_channel_record(ch, SEVERITY_CLASSES) for ch in result["channels"]]
        record["skipped_rules"] = {str(k): str(v) for k, v in (result.get("skipped_rules") or {}).items()}
        calibration = result.get("calibration")
        if isinstance(calibration, Mapping) and calibration.get("kind"):
            record["calibration_kind"] = str(calibration["kind"])
        if isinstance(calibration, Mapping) and calibration.get("hash"):
            record["calibration_hash"] = str(calibration["hash"])
        record["calibration_id"] = cal_id
        meta = result.get("metadata") or {}
        if not record["train"]:
            record["train"] = check_vehicle_name(_first(meta, _TRAIN_KEYS), what=f"{path}: metadata train")
        if not record["car"]:
            record["car"] = check_vehicle_name(_first(meta, _CAR_KEYS), what=f"{path}: metadata car", limit=CAR_CHARS)
        if not record["recorded_at"]:
            stamp = parse_timestamp(_first(meta, _TIME_KEYS), what=f"{path}: metadata timestamp")
            record["recorded_at"] = None if stamp is None else stamp.isoformat()
        record["section"], section_note = _run_section(record["section"], meta, path)
        if section_note:
            record["warnings"].append(section_note)
        record["warnings"].extend(_warnings_of(result))
    except PERMANENT_ERRORS as exc:
        record["status"] = "failed"
        paths = tuple(str(f["path"]) for f in files)
        record["error"] = (
            safe_message(str(exc), keep=paths) if isinstance(exc, _NoUsableFile) else _error_text(exc, path=path)
        )
        record["channels"] = []
        record["skipped_rules"] = {}
    record["elapsed_s"] = time.perf_counter() - started
    return record


def _run_section(catalog: str | None, meta: Mapping[str, Any], path: str) -> tuple[str | None, str | None]:
    """The run's route section: the catalog's, else the metadata's ``section`` key; and a note.

    The note says when the two disagree (the catalog's is used) or when the metadata's value
    cannot be stored (too long, not text: not used).
    """
    from polywheel.fleet.store import check_section

    raw = _first(meta, _SECTION_KEYS)
    try:
        from_file = check_section(None if raw is None else str(raw), what=f"{path}: metadata section")
    except ValueError as exc:
        return catalog, f"{exc}; not used"
    if catalog is None:
        return from_file, None
    if from_file is not None and from_file != catalog:
        return catalog, (
            f"section: the catalog says {catalog!r}, the file's metadata {from_file!r}; the catalog's is used"
        )
    return catalog, None


def _warnings_of(result: Mapping[str, Any]) -> list[str]:
    """The recording's warnings, then each channel's as ``<channel>: <warning>`` (for the CLI's summary).

    A recording-level warning that every channel also carries (a geometry or speed doubt) is listed once.
    """
    out = [str(w) for w in result.get("warnings") or []]
    own = set(out)
    for ch in result["channels"]:
        out.extend(f"{ch.get('channel')}: {w}" for w in ch.get("warnings") or [] if str(w) not in own)
    return out


#: Longest error text stored or printed for a recording.
_MAX_ERROR_CHARS = 400
_QUOTED = re.compile(r"'((?:[^'\\]|\\.)*)'" + r'|"((?:[^"\\]|\\.)*)"')


def _error_text(exc: BaseException, *, path: str | None = None) -> str:
    """One line: the error's type and message, quoted values cut to a short excerpt.

    A reader's message may quote the file's content (``value 'sk-LIVE-…' at line 2``): what is
    stored and printed keeps at most :data:`~polywheel.fleet._files.EXCERPT_CHARS` characters of
    each quoted value, and the whole text is one line of at most ``_MAX_ERROR_CHARS``.
    """
    text = f"{exc.__class__.__name__}: {str(exc) or exc.__class__.__name__}"
    return safe_message(text, keep=() if path is None else (path,))


def safe_message(
    text: str, limit: int = _MAX_ERROR_CHARS, *, keep: tuple[str, ...] = ()
) -> str:
    """``text`` as one printable line, each quoted value cut to a short excerpt, at most ``limit`` chars.

    Quoted values equal to one of ``keep`` (the recording's own path) are left whole.
    """

    def cut(match: re.Match[str]) -> str:
        inner = match.group(1) if match.group(1) is not None else match.group(2)
        if len(inner) <= EXCERPT_CHARS or inner in keep:
            return match.group(0)
        return short_repr(inner)

    line = _QUOTED.sub(cut, text)
    line = "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in line)
    return line if len(line) <= limit else line[: limit - 1] + "…"
