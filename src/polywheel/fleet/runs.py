"""Car runs: the files of one car recorded together, grouped so that they are analysed as one.

The multi-channel rules of the detector (cross-talk, track cancellation, track-fixed
lines) compare the axle boxes of one car; a file per axle box analysed alone gets its
neighbours' polygons as phantoms. :func:`group_runs` groups the recordings of a batch
by ``(train, car)`` and recording time: a file joins the run whose first file is at
most ``tolerance_s`` earlier (inclusive) and that has no file of its axle box yet.
A file whose train, car or time is unknown is a run of its own (a file with all
channels of a car is one run anyway).

A run's identity in the store is :func:`run_hash` of its files' content hashes (and
axle boxes), so a run is analysed again when any of its files changes; a run of one
file keeps that file's content hash. A catalog's car geometry (``wheelbase_m``,
``bogie_distance_m``) is the run's :attr:`CarRun.geometry` and part of its hash: a
corrected wheelbase analyses the run again.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from polywheel.fleet.discovery import RecordingItem

__all__ = ["CarRun", "DEFAULT_GROUP_TOLERANCE_S", "group_runs", "run_hash", "run_geometry", "run_section", "check_tolerance"]

#: Files of one car whose recording times differ by at most this (s) are one run.
DEFAULT_GROUP_TOLERANCE_S = 60.0


@dataclass(frozen=True)
class CarRun:
    """The files of one car run, in axle-box order, with the run's identity.

    ``recorded_at`` is the time of the run's first file; ``notes`` say how the
    grouping went where it was not plain (an axle box recorded twice).
    """

    items: tuple[RecordingItem, ...]
    train: str | None = None
    car: str | None = None
    recorded_at: str | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    #: 2, 3, ... for further runs of the car starting at the same time (an axle box recorded twice).
    index: int = 1
    #: The car geometry (m) its catalog lines give (``wheelbase_m``, ``bogie_distance_m``); empty: none.
    geometry: dict[str, float] = field(default_factory=dict)
    #: The route section its catalog lines give (``None``: not given).
    section: str | None = None

    @property
    def key(self) -> str | None:
        """``"train/car/time"``: the same car run across batches (``None`` when not all are known)."""
        if self.train is None or self.car is None or self.recorded_at is None:
            return None
        suffix = f"#{self.index}" if self.index > 1 else ""
        return f"{self.train}/{self.car}/{self.recorded_at}{suffix}"

    @property
    def label(self) -> str:
        """The run as a source text: its one file's path, or the first path and the count."""
        if len(self.items) == 1:
            return self.items[0].path
        return f"{self.items[0].path} (+{len(self.items) - 1} file(s) of car run {self.key or '?'})"


def check_tolerance(value: Any) -> float:
    """``value`` as a grouping tolerance in s.

    Raises
    ------
    ValueError
        If it is not a finite number >= 0.
    """
    try:
        out = float(value)
    except (TypeError, ValueError):
        out = math.nan
    if isinstance(value, bool) or not math.isfinite(out) or out < 0:
        raise ValueError(f"group tolerance must be a number of seconds >= 0, was {value!r}")
    return out


#: A run being built: the time of its first file, its files, its notes.
_Building = tuple[datetime, list[RecordingItem], list[str]]


def run_geometry(items: Sequence[RecordingItem]) -> tuple[dict[str, float], list[str]]:
    """The car geometry the run's catalog lines give, and a note for each value they disagree on.

    A value given on some lines only is the run's; where lines give different values the
    first file's (in axle-box order) is used and the note names both files.
    """
    geometry: dict[str, float] = {}
    first: dict[str, str] = {}
    notes: list[str] = []
    for item in items:
        for key, value in item.geometry.items():
            if key not in geometry:
                geometry[key], first[key] = value, item.path
            elif value != geometry[key]:
                notes.append(
                    f"catalog: {key} {value:g} m for {item.path} but {geometry[key]:g} m for {first[key]} "
                    f"of the same car run; {geometry[key]:g} m is used"
                )
    return geometry, notes


def run_section(items: Sequence[RecordingItem]) -> tuple[str | None, list[str]]:
    """The route section the run's catalog lines give, and a note where they disagree (the first is used)."""
    section: str | None = None
    first = ""
    notes: list[str] = []
    for item in items:
        if item.section is None:
            continue
        if section is None:
            section, first = item.section, item.path
        elif item.section != section:
            notes.append(
                f"catalog: section {item.section!r} for {item.path} but {section!r} for {first} "
                f"of the same car run; {section!r} is used"
            )
    return section, notes


def _wheel_order(item: RecordingItem) -> tuple[int, str, str]:
    wheel = item.wheel or ""
    return (0 if wheel else 1, wheel, item.path)


def group_runs(
    items: Iterable[RecordingItem], *, tolerance_s: float = DEFAULT_GROUP_TOLERANCE_S
) -> list[CarRun]:
    """Group recordings into car runs by ``(train, car)`` and time within ``tolerance_s``.

    Parameters
    ----------
    items : iterable of RecordingItem
        The batch (see :func:`polywheel.fleet.discover`).
    tolerance_s : float
        Largest time (s) from a run's first file to another file of the run (inclusive).

    Returns
    -------
    list of CarRun
        In a stable order (by train, car, time; runs of one unknown-identity file
        by path, last). Every item is in exactly one run.

    Raises
    ------
    ValueError
        If ``tolerance_s`` is not a number >= 0.
    """
    tolerance_s = check_tolerance(tolerance_s)
    by_car: dict[tuple[str, str], list[tuple[datetime, RecordingItem]]] = {}
    alone: list[CarRun] = []
    for item in items:
        if item.train is None or item.car is None or item.recorded_at is None:
            alone.append(
                CarRun((item,), item.train, item.car, item.recorded_at, geometry=item.geometry, section=item.section)
            )
            continue
        by_car.setdefault((item.train, item.car), []).append(
            (datetime.fromisoformat(item.recorded_at), item)
        )
    runs: list[CarRun] = []
    for (train, car), timed in sorted(by_car.items()):
        timed.sort(key=lambda ti: (ti[0], _wheel_order(ti[1])))
        open_runs: list[_Building] = []
        closed: list[_Building] = []
        for when, item in timed:
            still: list[_Building] = []
            for run in open_runs:
                (still if (when - run[0]).total_seconds() <= tolerance_s else closed).append(run)
            open_runs = still
            target = None
            for run in open_runs:
                wheels = {i.wheel for i in run[1]}
                if item.wheel is None or item.wheel not in wheels:
                    target = run
                    break
                run[2].append(
                    f"axle box {item.wheel} recorded twice within {tolerance_s:g} s "
                    f"({run[1][[i.wheel for i in run[1]].index(item.wheel)].path} and {item.path}): "
                    "the second starts another run"
                )
            if target is None:
                open_runs.append((when, [item], []))
            else:
                target[1].append(item)
        closed.extend(open_runs)
        starts: dict[datetime, int] = {}
        for when, members, notes in sorted(closed, key=lambda r: (r[0], r[1][0].path)):
            starts[when] = starts.get(when, 0) + 1
            ordered = tuple(sorted(members, key=_wheel_order))
            geometry, disagreements = run_geometry(ordered)
            section, section_notes = run_section(ordered)
            runs.append(
                CarRun(
                    ordered,
                    train,
                    car,
                    when.isoformat(),
                    (*notes, *disagreements, *section_notes),
                    starts[when],
                    geometry,
                    section,
                )
            )
    alone.sort(key=lambda r: r.items[0].path)
    return runs + alone


def run_hash(files: Sequence[Mapping[str, Any]], geometry: Mapping[str, float] | None = None) -> str:
    """The content identity of a run: ``"run:sha256:<hex>"`` of its files' (wheel, content hash).

    A run of one file is that file's content hash (so that a whole-car file is the
    same recording as before car runs were grouped), unless the catalog gives the car's
    ``geometry``: that is hashed with the files (another wheelbase, another analysis).
    """
    if len(files) == 1 and not geometry:
        return str(files[0]["content_hash"])
    pairs = sorted((str(f.get("wheel") or ""), str(f["content_hash"])) for f in files)
    payload: Any = pairs if not geometry else {"files": pairs, "geometry": dict(sorted(geometry.items()))}
    text = json.dumps(payload, separators=(",", ":"))
    return "run:sha256:" + hashlib.sha256(text.encode()).hexdigest()
