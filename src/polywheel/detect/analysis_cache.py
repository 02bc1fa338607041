"""Work one analysis shares between its channels and stages, kept for that analysis only.

The channels of a car share their time grid, their speed and, at one radius, their angle
grid; the spatial spectra, the axle search and the track cancellation read the same distance
run; the wheels read the same calibration uncertainty and roughness bands. What a stage
computes from those alone is kept in the :class:`AnalysisCache` of the running analysis
(:func:`polywheel.detect.analyze` opens one per call, :func:`analysis_cache`) and read back by
the next channel or stage that asks with the same inputs (each reader compares them, so a
different record is computed afresh). The cache lives in a :class:`contextvars.ContextVar`:
two analyses in two threads each see their own, the channel threads of one analysis see its
cache (:func:`in_cache`), and nothing is kept once the analysis returns. Outside an analysis
nothing is kept at all: every call computes its own.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from typing import Any, ParamSpec, TypeVar

__all__ = ["AnalysisCache", "analysis_cache", "current_cache", "in_cache", "kept", "keep", "with_analysis_cache"]

_P = ParamSpec("_P")
_R = TypeVar("_R")


class AnalysisCache:
    """One entry per slot (the last one kept), and how often each slot was read back.

    A slot holds what its reader needs to check that the entry is the one it asks for (its
    inputs) and the work; the reader compares and either uses it or computes and keeps
    its own. Reads and writes of a slot are single dictionary operations (safe between the
    channel threads of one analysis).
    """

    def __init__(self) -> None:
        self._slots: dict[str, Any] = {}
        self._lock = threading.Lock()
        #: slot -> times its entry was read back (:func:`kept`)
        self.hits: dict[str, int] = {}

    def get(self, slot: str) -> Any | None:
        """The slot's entry, ``None`` when empty."""
        return self._slots.get(slot)

    def put(self, slot: str, value: Any) -> None:
        """Keep ``value`` in ``slot`` (replacing the last one)."""
        self._slots[slot] = value

    def hit(self, slot: str) -> None:
        """Count one use of the slot's entry."""
        with self._lock:
            self.hits[slot] = self.hits.get(slot, 0) + 1

    def clear(self) -> None:
        """Let every entry go."""
        self._slots.clear()

    def __len__(self) -> int:
        return len(self._slots)


_current: ContextVar[AnalysisCache | None] = ContextVar("polywheel_analysis_cache", default=None)


def current_cache() -> AnalysisCache | None:
    """The running analysis's cache, ``None`` outside one."""
    return _current.get()


@contextlib.contextmanager
def analysis_cache() -> Iterator[AnalysisCache]:
    """A new :class:`AnalysisCache` for the work within; emptied and let go at the end."""
    cache = AnalysisCache()
    token = _current.set(cache)
    try:
        yield cache
    finally:
        _current.reset(token)
        cache.clear()


def with_analysis_cache(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """``fn`` run within its own :func:`analysis_cache` (an analysis: one per call)."""
    return analysis_cache()(fn)  # contextlib's decorator form: entered anew at every call


def in_cache(cache: AnalysisCache | None, fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """``fn`` run with ``cache`` as the current one (a channel thread of the analysis that holds it)."""

    def run(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        token = _current.set(cache)
        try:
            return fn(*args, **kwargs)
        finally:
            _current.reset(token)

    return run


def kept(slot: str, matches: Callable[[Any], bool]) -> Any | None:
    """The running analysis's entry in ``slot`` when ``matches(entry)`` (a use, counted), else ``None``
    (outside an analysis, an empty slot or another input's entry)."""
    cache = _current.get()
    entry = None if cache is None else cache.get(slot)
    if entry is None or not matches(entry):
        return None
    assert cache is not None
    cache.hit(slot)
    return entry


def keep(slot: str, value: Any) -> None:
    """Keep ``value`` in the running analysis's ``slot`` (nothing outside an analysis)."""
    cache = _current.get()
    if cache is not None:
        cache.put(slot, value)
