"""Measured pairs: a wheel's measured OOR amplitude beside the line the detector finds for it.

For every recording named in the measurement file, the recording is read and
analysed exactly as ``polywheel analyze FILE`` does (:func:`polywheel.io.loading.load_for_analysis`,
:func:`polywheel.detect.analyze` with the analysis configuration in force). For each measured
(wheel, order) the finding of that order on the wheel's channel gives the line acceleration:
its own part, after the detector's cross-talk separation (the finding's acceleration scaled by
the ratio of its amplitude to the inverse of its raw acceleration). The reader options
(``read_options``: units, sampling rate, CSV decimal mark ...) are those ``analyze`` takes. A measured order without a
finding is left out with a warning that names it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from polywheel._parallel import ordered_map
from polywheel.calibration.measurements import MeasurementRow

__all__ = ["MeasuredPair", "collect_pairs"]


class MeasuredPair(NamedTuple):
    """One measured order of one wheel and the line the detector measures for it (SI but mm)."""

    recording: str
    wheel: str
    order: int
    speed_kmh: float
    radius_m: float
    acceleration_ms2: float
    amplitude_mm: float


def _file_options(path: Path, cfg: Any, read_options: Mapping[str, Any] | None) -> dict[str, Any]:
    """``load_for_analysis`` options as ``polywheel analyze`` gives them: the reader options ``path``'s
    format takes (a CSV-only ``decimal`` is left out for an HDF5 file), and an explicit order range."""
    from polywheel.io.loading import reader_options_for

    kept, _left_out = reader_options_for(path, dict(read_options or {}))
    if cfg.max_order is not None:  # the default range is cut to the record's band, as in analyze
        kept["max_order"] = cfg.max_order
    return kept


def _analyse(job: tuple[Path, Any, Any, Mapping[str, Any] | None]) -> Any:
    """Findings of one recording, read and analysed as ``polywheel analyze`` does."""
    from polywheel.detect import analyze
    from polywheel.io.loading import load_for_analysis

    path, cfg, cal, read_options = job
    rec, _warnings = load_for_analysis(path, **_file_options(path, cfg, read_options))
    return analyze(rec, config=cfg, calibration=cal)


def _channels(path: Path, cfg: Any, read_options: Mapping[str, Any] | None = None) -> dict[str, tuple[str, float]]:
    """Channel -> (wheel position or "", rolling radius) of a recording (read, not analysed)."""
    from polywheel.io.loading import load_for_analysis

    rec, _warnings = load_for_analysis(path, **_file_options(path, cfg, read_options))
    radius = rec.wheel_radius
    return {
        name: (str(rec.positions[name]) if name in rec.positions else "",
               float(radius[name]) if isinstance(radius, Mapping) else float(radius))
        for name in rec.channel_names
    }


def collect_pairs(
    rows: Sequence[MeasurementRow],
    *,
    config: Any = None,
    source: str | Path = "measurements",
    workers: int = 1,
    warn: Callable[[str], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    calibration: Any = None,
    recordings: Sequence[Path] | None = None,
    read_options: Mapping[str, Any] | None = None,
    stated: dict[tuple[Path, str], set[int]] | None = None,
) -> list[MeasuredPair]:
    """Analyse each recording once and pair every measured order with its line.

    Parameters
    ----------
    rows : sequence of MeasurementRow
        From :func:`polywheel.calibration.measurements.read_measurements`.
    config : AnalysisConfig, optional
        The analysis configuration (default ``AnalysisConfig()``).
    source : str or path
        The measurement file, for messages.
    workers : int
        Processes analysing recordings.
    warn : callable, optional
        Receives one line per measured order left out (no line in its recording).
    progress : callable, optional
        ``progress(done, total)`` after each recording.
    calibration : Calibration, optional
        The calibration the recordings are analysed with (its cross-talk ratios separate each
        line's own part); default that of ``config`` (or the shipped one).
    recordings : sequence of paths, optional
        Only the rows of these recordings (default all).
    read_options : mapping, optional
        Reader options (``units``, ``fs``, ``decimal`` ... as :func:`polywheel.io.read_recording`
        takes them; ``polywheel calibrate``'s reader flags and ``[io]`` settings), applied to every
        recording whose format takes them (:func:`polywheel.io.loading.reader_options_for`).
    stated : dict, optional
        Filled with (recording, channel) -> the orders the analysis states as that wheel's own
        polygon (attribution ``"wheel"``), for every channel of every recording analysed.

    Returns
    -------
    list of MeasuredPair

    Raises
    ------
    ValueError
        On a wheel that is neither a position nor a channel of its recording, or a spectrum
        wavelength that is no integer order of the wheel; what reading a recording raises.
    """
    from polywheel.calibration.model import default_calibration, load_calibration
    from polywheel.detect.config import AnalysisConfig

    cfg = config or AnalysisConfig()
    if calibration is not None:
        cal = calibration
    else:
        cal = load_calibration(cfg.calibration) if cfg.calibration else default_calibration()
    if recordings is not None:
        wanted = set(recordings)
        rows = [r for r in rows if r.recording in wanted]
    paths = list(dict.fromkeys(r.recording for r in rows))
    # every row checked (wheel, order of a spectrum wavelength, duplicates) before the slow analyses
    infos = {p: _channels(p, cfg, read_options) for p in paths}
    resolved: list[tuple[MeasurementRow, MeasurementRow, str, str]] = []
    seen: dict[tuple[Path, str, int], int] = {}
    for r in rows:
        info = infos[r.recording]
        channel = _channel_of(r, info, source)
        position, radius = info[channel]
        if not position:
            raise ValueError(f"{r.where(source)}: channel {channel} of {r.recording_text} has no wheel position "
                             "(name it 1L-4R in the recording's channel map)")
        row = r.resolved(radius, source)
        assert row.order is not None
        key = (r.recording, channel, row.order)
        if key in seen:
            raise ValueError(
                f"{r.where(source)}: duplicate row: recording {r.recording_text}, wheel {r.wheel} "
                f"(channel {channel}), order {row.order} already on line {seen[key]}"
            )
        seen[key] = r.line
        resolved.append((r, row, channel, position))
    jobs = [(p, cfg, cal, read_options) for p in paths]
    results = list(ordered_map(_analyse, jobs, workers, progress=progress))
    by_path = dict(zip(paths, results, strict=True))
    if stated is not None:
        for path, found in by_path.items():
            for ch in found.channels:
                stated[(path, ch.channel)] = {int(o.order) for o in ch.orders if o.attribution == "wheel"}
    pairs: list[MeasuredPair] = []
    for r, row, channel, position in resolved:
        assert row.order is not None and row.amplitude_mm is not None
        findings = by_path[r.recording]
        ch = findings.channel(channel)
        found = next((o for o in ch.orders if o.order == row.order), None)
        if found is None:
            if warn is not None:
                excluded = next(
                    (e for e in ch.excluded if e.order_estimate is not None and round(e.order_estimate) == row.order),
                    None,
                )
                why = "no line" if excluded is None else f"its line was excluded ({excluded.rule or excluded.reason})"
                warn(
                    f"{r.where(source)}: recording {r.recording_text} wheel {r.wheel} order {row.order}: "
                    f"{why} in the recording; pair left out"
                )
            continue
        acc = float(found.acceleration_ms2)
        raw_mm = cal.amplitude_mm(acc, row.order, ch.speed_kmh) if cal.orders[-1] >= row.order else 0.0
        own = acc * (found.amplitude_mm / raw_mm) if raw_mm > 0 else acc
        pairs.append(MeasuredPair(
            recording=r.recording_text, wheel=position, order=int(row.order),
            speed_kmh=float(ch.speed_kmh), radius_m=float(ch.wheel_radius_m), acceleration_ms2=own,
            amplitude_mm=float(row.amplitude_mm),
        ))
    return pairs


def _channel_of(row: MeasurementRow, info: dict[str, tuple[str, float]], source: str | Path) -> str:
    if row.wheel in info:
        return row.wheel
    hits = [name for name, (pos, _r) in info.items() if pos and pos == row.wheel.upper()]
    if len(hits) == 1:
        return hits[0]
    known = ", ".join(f"{name} ({pos})" if pos else name for name, (pos, _r) in info.items())
    if not hits:
        raise ValueError(
            f"{row.where(source)}: unknown wheel {row.wheel!r} in recording {row.recording_text} "
            f"(its channels: {known})"
        )
    raise ValueError(f"{row.where(source)}: wheel {row.wheel!r} is on several channels of {row.recording_text}: "
                     f"{', '.join(hits)}")
