"""A channel's analysed record and angle signal, rebuilt on demand instead of kept.

A long record's samples are not held beside its angle signal: the angle resampling, the rules, the
pictures and the record rules rebuild them from the recording with the same operations (the same
values), a slice at a time where they can (:class:`~polywheel.detect.orders.CentredRecord`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from polywheel.detect.centred import CentredRecord
from polywheel.detect.lines import record_for_resampling
from polywheel.detect.orders import AngleSignal, angle_resample

__all__ = ["REBUILDABLE_SIGNAL", "rebuild_samples", "rebuild_signal"]


#: Extractors whose ``LineTable.signal`` is ``angle_resample(x, fs, speed, radius)`` of their input,
#: so the record rules can rebuild it instead of keeping it.
REBUILDABLE_SIGNAL = frozenset({"order-spectrum", "eemd-wvd"})


def rebuild_samples(given: np.ndarray, start: int, stop: int, trimmed: bool) -> Callable[[], np.ndarray]:
    """A function giving the channel's analysed record again: the same operations, the same values."""
    return _RebuiltSamples(given, start, stop, trimmed)


class _RebuiltSamples:
    """``samples()``: the channel's trimmed, mean-removed record built again; ``centred()`` the
    same as a :class:`~.orders.CentredRecord` (the same values a slice at a time, for the
    angle resampling)."""

    def __init__(self, given: np.ndarray, start: int, stop: int, trimmed: bool) -> None:
        self.given, self.start, self.stop, self.trimmed = given, start, stop, trimmed

    def _record(self) -> np.ndarray:
        x = np.asarray(self.given, dtype=np.float64)
        return x[self.start : self.stop] if self.trimmed else x

    def __call__(self) -> np.ndarray:
        x = self._record()
        return x - x.mean()

    def centred(self) -> CentredRecord:
        return CentredRecord(self._record())


def rebuild_signal(
    samples: np.ndarray | Callable[[], np.ndarray], fs: float, v: np.ndarray, radius_m: float
) -> Callable[[], AngleSignal]:
    # a constant speed is kept as one number: angle_resample broadcasts it to the same values
    speed: float | np.ndarray = float(v[0]) if v.size and float(np.ptp(v)) == 0.0 else v

    def signal() -> AngleSignal:
        return angle_resample(record_for_resampling(samples), fs, speed, radius_m)

    return signal
