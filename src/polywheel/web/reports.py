"""The HTML report of one stored recording, made on request from the recording's file.

The store keeps findings, not pictures: the report (with its order spectra and
WVD / EEMD-WVD pictures) is made again by analysing the recording's file with
the settings of the run that stored it. The file is the one the store names
for that recording id; a request only ever gives the id. The content hash must
match the stored one, so a changed or replaced file is refused rather than
shown as if it were the analysed recording. Reports are kept in a small cache.
"""

from __future__ import annotations

import tempfile
import threading
from collections import OrderedDict
from pathlib import Path

from polywheel.fleet.store import Store

__all__ = ["ReportUnavailable", "ReportMaker"]


class ReportUnavailable(Exception):
    """The report cannot be made (unknown id, failed recording, file gone or changed)."""

    def __init__(self, message: str, status_code: int = 404) -> None:
        super().__init__(message)
        self.status_code = status_code


class ReportMaker:
    """Make and cache the HTML report of stored recordings, by id.

    Parameters
    ----------
    store : Store
    cache_size : int
        Reports kept in memory.
    """

    def __init__(self, store: Store, *, cache_size: int = 8) -> None:
        self.store = store
        self.cache_size = cache_size
        self._cache: OrderedDict[tuple[int, str], str] = OrderedDict()
        self._lock = threading.Lock()

    def html(self, recording_id: int) -> str:
        """The report page of recording ``recording_id``.

        Raises
        ------
        ReportUnavailable
            If the store has no such recording, it failed, or its file is gone or changed.
        """
        rec = next((r for r in self.store.recordings() if r.id == recording_id), None)
        if rec is None:
            raise ReportUnavailable(f"no recording {recording_id} in the store")
        if rec.status != "ok":
            raise ReportUnavailable(
                f"recording {recording_id} failed to analyse: {rec.error}", status_code=409
            )
        key = (rec.id, rec.content_hash)
        with self._lock:
            if key in self._cache:
                self._cache.move_to_end(key)
                return self._cache[key]
        settings = next(
            (run["settings"] for run in self.store.runs() if run["id"] == rec.run_id), None
        )
        if settings is None:
            raise ReportUnavailable(f"recording {recording_id}: its run is not in the store", 409)
        text = self._make(rec.source, rec.content_hash, settings)
        with self._lock:
            self._cache[key] = text
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return text

    @staticmethod
    def _make(source: str, expected_hash: str, settings: dict) -> str:
        from polywheel.detect import AnalysisConfig, analyze
        from polywheel.fleet.worker import content_hash
        from polywheel.io import read_recording
        from polywheel.report import write_report

        try:
            actual = content_hash(source)
        except OSError:
            raise ReportUnavailable(
                "the recording's file is no longer where the store says it is", 410
            ) from None
        if actual != expected_hash:
            raise ReportUnavailable(
                "the recording's file changed since it was analysed; not shown", 409
            )
        try:
            recording = read_recording(source)
            if recording.speed is None and settings.get("speed_kmh") is not None:
                recording = recording.with_speed(float(settings["speed_kmh"]) / 3.6)
            config = AnalysisConfig.from_dict(dict(settings.get("config") or {}))
            findings = analyze(
                recording, config=config, channels=settings.get("channels"), pictures=True
            )
        except ValueError as exc:
            raise ReportUnavailable(f"the recording cannot be analysed again: {exc}", 409) from None
        with tempfile.TemporaryDirectory(prefix="polywheel-web-") as tmp:
            index = write_report(
                Path(tmp) / "report",
                findings,
                recording=recording,
                details=dict(findings.pictures),
                settings=config.to_flat_dict(),
            )
            return index.read_text(encoding="utf-8")
