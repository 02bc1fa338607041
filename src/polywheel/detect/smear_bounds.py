"""The smear check's bounds (:func:`polywheel.detect.speed.smeared_lines`): what lets it stop early.

Each segment's :func:`~polywheel.detect.speed.band_peak` peak is at most the sum of its windowed
samples' magnitudes (:func:`segment_peak_bounds`); with the segments read so far and those
bounds, :func:`smear_settled` tells when no values of the unread ones can change the check's
answer. :class:`SegmentPeaks` reads a segment's peak from the fastener profile's windowed
segments on demand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from polywheel._median import median as _median
from polywheel.detect.orders import hann

__all__ = ["LOWER_BOUND_MARGIN", "SegmentPeaks", "segment_peak_bounds", "smear_settled"]


#: A lower bound of ``band_peak``'s peak decides only when it clears the threshold by this (relative).
LOWER_BOUND_MARGIN = 1e-9


@dataclass(frozen=True, eq=False)
class SegmentPeaks:
    """Each windowed segment's :func:`~polywheel.detect.speed.band_peak` in the smear check's band, by index.

    Attributes
    ----------
    xw : 2-D array
        The windowed segments (mean removed, Hann), one per row.
    n : int
        ``band_peak``'s padded length for them.
    smear_band : (int, int) or None
        The band's first and last bin of the ``n``-point spectrum (a run of bins, alone made real).
    w_sum : float
        The window's sum.

    Calling it with ``i`` gives segment ``i``'s ``(peak, median)``; :meth:`bounds` are
    :func:`segment_peak_bounds` of the same rows.
    """

    xw: np.ndarray
    n: int
    smear_band: tuple[int, int] | None
    w_sum: float

    def __call__(self, i: int) -> tuple[float, float]:
        if self.smear_band is None:
            return 0.0, math.inf
        first, last = self.smear_band
        half = np.abs(np.fft.rfft(self.xw[i], self.n)[first : last + 1])
        half *= 2.0
        half /= self.w_sum
        return float(half.max()), float(_median(half))

    def bounds(self) -> list[float]:
        scale = 2.0 / self.w_sum * (1.0 + LOWER_BOUND_MARGIN)
        return [float(np.abs(row).sum()) * scale for row in self.xw]


def smear_settled(
    read: list[tuple[float, float]], bounds: list[float], low: float | None, min_snr: float, max_ratio: float
) -> bool:
    """Whether :func:`~polywheel.detect.speed.smeared_lines` says nothing whatever the unread segments hold.

    Either fewer than 4 clear lines can come out, or the lower bound ``low`` of the whole record's
    peak reaches ``max_ratio`` of the largest median of the clear peaks they can give (the median
    grows with each value: the largest ``t`` unread segments, ``t = 0 ..``, at their bounds).

    Parameters
    ----------
    read : list of (float, float)
        The segments read so far: ``(peak, median)``.
    bounds : list of float
        An upper bound of each unread segment's peak.
    low : float or None
        A lower bound of the whole record's peak (``None``: none, never settled).
    min_snr, max_ratio : float
        :func:`~polywheel.detect.speed.smeared_lines`' tests.

    Returns
    -------
    bool
    """
    if low is None:
        return False
    clear = [p for p, med in read if med > 0 and p >= min_snr * med]
    top = sorted(bounds, reverse=True)
    largest = None
    for t in range(len(top) + 1):
        if len(clear) + t < 4:
            continue
        values = sorted(clear + top[:t])
        k = len(values)
        median = values[k // 2] if k % 2 else (values[k // 2 - 1] + values[k // 2]) / 2.0
        largest = median if largest is None else max(largest, median)
    return largest is None or low >= max_ratio * largest * (1.0 + LOWER_BOUND_MARGIN)


def segment_peak_bounds(x: np.ndarray, n_segments: int, seg: int) -> list[float]:
    """An upper bound of each segment's :func:`~polywheel.detect.speed.band_peak` peak.

    ``|sum_n y_n e^(-i w n)| <= sum_n |y_n|`` of the windowed segment ``y`` at any frequency, as
    ``2 sum |y| / sum(w)``, raised by :data:`LOWER_BOUND_MARGIN` (far above the FFT's rounding).

    Parameters
    ----------
    x : 1-D array
        The record.
    n_segments, seg : int
        The segments: ``x[i seg : (i + 1) seg]``, ``i < n_segments``.

    Returns
    -------
    list of float
    """
    w = hann(seg)
    scale = 2.0 / float(w.sum()) * (1.0 + LOWER_BOUND_MARGIN)
    out = []
    for i in range(n_segments):
        xs = x[i * seg : (i + 1) * seg]
        out.append(float(np.abs((xs - xs.mean()) * w).sum()) * scale)
    return out
