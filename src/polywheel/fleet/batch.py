"""The coordinator: discover, skip what is done, analyse the rest on an engine, store as results arrive.

:func:`analyze_fleet` is idempotent and resumable: a recording already in the
store with the same settings (same content hash and settings hash) is
skipped, and every result is written in its own transaction the moment it
arrives, so after Ctrl-C or a crash the same call picks up where it stopped.
A broken file becomes a ``failed`` recording with its error; the batch goes on.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from polywheel.fleet._files import require_regular_file
from polywheel.fleet.discovery import RecordingItem
from polywheel.fleet.engines import Engine, LocalEngine
from polywheel.fleet.store import Store
from polywheel.fleet.worker import (
    AnalyzeFile,
    analyze_task,
    content_hash,
    safe_message,
    settings_hash,
)

__all__ = ["BatchSummary", "BatchEvent", "analyze_fleet", "default_settings"]

log = logging.getLogger(__name__)


@dataclass
class BatchSummary:
    """What a batch did.

    ``done`` counts recordings analysed and stored now, ``failed`` those stored
    as failed now, ``skipped`` those already in the store (or listed twice).
    """

    run_id: int
    total: int
    done: int = 0
    skipped: int = 0
    failed: int = 0
    errors: list[dict[str, str]] = field(default_factory=list)
    #: Channels analysed now but not judged (dead sensor): ``source``, ``channel``, ``reason``.
    not_judged: list[dict[str, str]] = field(default_factory=list)
    elapsed_s: float = 0.0
    status: str = "running"
    settings_hash: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "run_id": self.run_id,
            "status": self.status,
            "total": self.total,
            "done": self.done,
            "skipped": self.skipped,
            "failed": self.failed,
            "errors": list(self.errors),
            "not_judged": list(self.not_judged),
            "elapsed_s": self.elapsed_s,
            "settings_hash": self.settings_hash,
        }


@dataclass(frozen=True)
class BatchEvent:
    """Passed to ``on_event`` after each recording: ``kind`` is ``"done"``, ``"skipped"`` or ``"failed"``."""

    kind: str
    source: str
    summary: BatchSummary
    record: Mapping[str, Any] | None = None


def default_settings(
    config: Any = None, *, channels: list[str] | None = None, speed_kmh: float | None = None
) -> dict[str, Any]:
    """The settings dict of a batch: ``{"config": {...}, "channels": ..., "speed_kmh": ...}``.

    Parameters
    ----------
    config : AnalysisConfig or dict, optional
        Analysis settings (``None``: the defaults of :class:`polywheel.detect.AnalysisConfig`).
    channels : list of str, optional
        Channels to analyse (``None``: all).
    speed_kmh : float, optional
        Speed for files that carry none.

    Raises
    ------
    ValueError
        If ``config`` is neither an ``AnalysisConfig``, a dict nor ``None``, or
        ``speed_kmh`` is not a positive number.
    """
    if config is None:
        config_dict: dict[str, Any] = {}
        try:
            from polywheel.detect import AnalysisConfig

            config_dict = AnalysisConfig().to_flat_dict()
        except ImportError:  # detect not available: the worker uses its defaults
            config_dict = {}
    elif isinstance(config, Mapping):
        config_dict = dict(config)
    elif hasattr(config, "to_flat_dict"):
        config_dict = config.to_flat_dict()  # flat keys: the store's settings and hash keep their form
    elif hasattr(config, "to_dict"):
        config_dict = config.to_dict()
    else:
        raise ValueError(
            f"config must be an AnalysisConfig, a dict or None, was {type(config).__name__}"
        )
    if speed_kmh is not None and (isinstance(speed_kmh, bool) or not float(speed_kmh) > 0):
        raise ValueError(f"speed_kmh must be a number > 0, was {speed_kmh!r}")
    return {
        "config": config_dict,
        "channels": None if channels is None else list(channels),
        "speed_kmh": None if speed_kmh is None else float(speed_kmh),
    }


def _version() -> str:
    from polywheel import __version__

    return __version__


def analyze_fleet(
    items: Iterable[RecordingItem],
    store: Store,
    *,
    settings: Mapping[str, Any] | None = None,
    engine: Engine | None = None,
    analyze_file: AnalyzeFile | None = None,
    retry_failed: bool = False,
    on_event: Callable[[BatchEvent], None] | None = None,
) -> BatchSummary:
    """Analyse every recording not yet in the store and write each result as it arrives.

    Parameters
    ----------
    items : iterable of RecordingItem
        The recordings (see :func:`polywheel.fleet.discover`).
    store : Store
        Where results go (only this process writes it).
    settings : mapping, optional
        Analysis settings (JSON-able), passed to ``analyze_file``; default
        :func:`default_settings`. Their hash is part of a recording's identity.
    engine : Engine, optional
        Where to run (default: a :class:`LocalEngine` with all cores, closed at the end).
        A given engine is not closed.
    analyze_file : callable, optional
        ``analyze_file(path, settings) -> dict`` run on the workers (a
        module-level function); default :func:`polywheel.fleet.worker.default_analyze_file`.
    retry_failed : bool
        Analyse again recordings stored as failed (bad recordings) with these
        settings; by default they are skipped like the successful ones.
        Recordings whose *workers* failed (retries exhausted, unreadable on the
        coordinator) are always analysed again.
    on_event : callable, optional
        Called with a :class:`BatchEvent` after each recording (progress bars).

    Returns
    -------
    BatchSummary

    Raises
    ------
    ValueError
        If the settings are not JSON-serialisable.
    KeyboardInterrupt
        Re-raised after the run is marked ``interrupted``; everything finished
        before it is in the store.
    """
    items = list(items)
    settings = dict(settings) if settings is not None else default_settings()
    digest = settings_hash(settings)
    own_engine = engine is None
    engine = engine or LocalEngine()
    started = time.perf_counter()
    aborted = store.mark_stale_runs()
    if aborted:
        log.warning(
            "marked %d earlier run(s) aborted (their coordinator died): %s",
            len(aborted),
            ", ".join(map(str, aborted)),
        )
    run_id = store.start_run(
        settings=settings,
        settings_hash=digest,
        engine=engine.name,
        workers=engine.workers,
        n_total=len(items),
        version=_version(),
    )
    summary = BatchSummary(run_id=run_id, total=len(items), settings_hash=digest)
    heartbeat = _Heartbeat(store, run_id)

    def emit(kind: str, source: str, record: Mapping[str, Any] | None = None) -> None:
        if on_event is not None:
            on_event(BatchEvent(kind, source, summary, record))

    def store_record(record: dict[str, Any]) -> None:
        written = store.write_result(record, run_id=run_id, replace_failed=True)
        if not written:
            summary.skipped += 1
            emit("skipped", record["source"], record)
        elif record["status"] == "ok":
            summary.done += 1
            for ch in record.get("channels") or []:
                if ch.get("status", "judged") != "judged":
                    summary.not_judged.append(
                        {
                            "source": str(record["source"]),
                            "channel": str(ch["channel"]),
                            "reason": str(ch.get("status_reason")),
                        }
                    )
            emit("done", record["source"], record)
        else:
            summary.failed += 1
            summary.errors.append({"source": record["source"], "error": str(record.get("error"))})
            emit("failed", record["source"], record)

    try:
        known = store.known(digest)
        tasks = []
        items_by_key: dict[str, dict[str, Any]] = {}
        seen: set[str] = set()
        for item in items:
            try:
                # Never open a FIFO or a device: reading it would hang or never end.
                require_regular_file(item.path, what="recording")
                digest_file = content_hash(item.path)
            except (OSError, ValueError) as exc:
                # Unreadable here: a failed recording keyed by its path (a later, readable
                # file gets its real content hash and is analysed then). Not a regular file
                # is the recording's fault (not retried); an OSError may pass (retried).
                import hashlib

                digest_file = "path:" + hashlib.sha256(item.path.encode()).hexdigest()
                if digest_file in seen or (known.get(digest_file) == "failed" and not retry_failed):
                    summary.skipped += 1
                    emit("skipped", item.path)
                    continue
                seen.add(digest_file)
                store_record(
                    {
                        **_identity(item),
                        "content_hash": digest_file,
                        "settings_hash": digest,
                        "status": "failed",
                        "error": safe_message(f"{type(exc).__name__}: {exc}", keep=(item.path,)),
                        "retryable": isinstance(exc, OSError),
                        "channels": [],
                    }
                )
                continue
            status = known.get(digest_file)
            if digest_file in seen or status == "ok" or (status == "failed" and not retry_failed):
                summary.skipped += 1
                emit("skipped", item.path)
                continue
            seen.add(digest_file)
            task_item = {**item.to_dict(), "content_hash": digest_file}
            items_by_key[digest_file] = task_item
            tasks.append(
                (_task_key(digest_file, digest), (task_item, settings, digest, analyze_file))
            )
        key_to_hash = {_task_key(h, digest): h for h in items_by_key}
        store.update_run(run_id, n_skipped=summary.skipped, n_failed=summary.failed)
        last_update = time.monotonic()
        for outcome in engine.run(analyze_task, tasks):
            item_dict = items_by_key[key_to_hash[outcome.key]]
            if outcome.error is not None:
                record = {
                    **_identity_dict(item_dict),
                    "content_hash": item_dict["content_hash"],
                    "settings_hash": digest,
                    "status": "failed",
                    "error": f"worker failed: {outcome.error}",
                    "retryable": True,
                    "channels": [],
                }
            else:
                record = outcome.result
            store_record(record)
            now = time.monotonic()
            if now - last_update >= 1.0:  # the run's counts, at most once a second
                last_update = now
                store.update_run(
                    run_id, n_done=summary.done, n_skipped=summary.skipped, n_failed=summary.failed
                )
        summary.status = "finished"
    except KeyboardInterrupt:
        summary.status = "interrupted"
        raise
    except BaseException:
        summary.status = "failed"
        raise
    finally:
        heartbeat.stop()
        summary.elapsed_s = time.perf_counter() - started
        try:
            store.update_run(
                run_id,
                status=summary.status,
                n_done=summary.done,
                n_skipped=summary.skipped,
                n_failed=summary.failed,
            )
        finally:
            if own_engine:
                engine.close()
    return summary


class _Heartbeat:
    """A daemon thread that touches the run's ``heartbeat_at`` every ``interval_s`` (a long
    analysis writes nothing else), so that other hosts can tell a live run from a dead one."""

    def __init__(self, store: Store, run_id: int, interval_s: float = 60.0) -> None:
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._beat, args=(store, run_id, interval_s), daemon=True, name="heartbeat"
        )
        self._thread.start()

    def _beat(self, store: Store, run_id: int, interval_s: float) -> None:
        while not self._stop.wait(interval_s):
            try:
                store.update_run(run_id)
            except Exception as exc:  # a busy store: the next beat tries again
                log.debug("heartbeat of run %d failed: %s", run_id, exc)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


def _task_key(file_digest: str, settings_digest: str) -> str:
    return f"{file_digest.split(':')[-1][:24]}-{settings_digest[:12]}"


def _identity(item: RecordingItem) -> dict[str, Any]:
    return _identity_dict(item.to_dict())


def _identity_dict(item: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "source": item["path"],
        "train": item.get("train"),
        "car": item.get("car"),
        "wheel": item.get("wheel"),
        "recorded_at": item.get("recorded_at"),
    }
