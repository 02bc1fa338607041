"""Stage ``lines``: one channel's candidate lines, by a registered extractor.

An extractor turns one channel's samples into a :class:`LineTable`: the
candidate lines near integer orders (what may be a polygon), the other
significant lines (judged by the ``non_integer`` rule), the noise floor and
the angle-domain record the rules measure on.

Extractor interface (:data:`EXTRACTORS` maps a method name to one)::

    extractor(x, fs, speed_mps, radius_m, config, *, track=None, angle=None) -> LineTable

- ``x``: the channel's samples (m/s², mean removed, preprocessed);
- ``fs``: sampling rate (Hz); ``speed_mps``: speed per sample (m/s);
- ``radius_m``: rolling radius (m); ``config``: the :class:`AnalysisConfig`;
- ``track``: the channel's track-cancelled record, if any (an extractor may
  ignore it);
- ``angle``: :func:`angle_spectrum` of the same arguments when the speed stage
  has computed it (an extractor reading the order spectrum need not resample
  again);
- returns candidate lines, each a :class:`LineCandidate` with ``order``
  (float), ``nearest`` (integer order), ``amplitude`` (m/s²), ``floor``
  (m/s²) and ``tolerance`` (orders).

``"order-spectrum"`` (the default) reads the Hann-windowed order spectrum of
the angle-resampled record; ``"eemd-wvd"`` the seed's EEMD-WVD ridge lines
(:mod:`polywheel.detect.eemd_wvd_lines`, loaded on first use); others are
added with :func:`polywheel.detect.extractors.register_extractor`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np
from scipy import signal as sps
from scipy.ndimage import median_filter

from polywheel._renamed import renamed_parameter
from polywheel.detect.candidates import CancelledView, LineCandidate, LineTable
from polywheel.detect.orders import (
    AngleSignal,
    AngleSpectrum,
    CentredRecord,
    OrderSpectrum,
    angle_resample,
    dft_amplitude,
    dft_complex,
    dft_complex_grid,
    order_spectrum,
    order_tolerance,
)

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig
    from polywheel.detect.track_cancel import TrackCancelled

__all__ = [
    "LineCandidate",
    "LineTable",
    "Extractor",
    "order_spectrum_lines",
    "noise_floor",
    "refine_peak",
    "dft_complex",
    "dft_amplitude",
    "dft_complex_grid",
    "CancelledView",
    "ORDER_MARGIN",
    "NON_INTEGER_SNR_MARGIN",
    "NON_INTEGER_MIN_TOLERANCE_BINS",
    "LOW_ORDER_MIN_REVOLUTIONS",
    "low_order_record_warning",
]

#: Wheel revolutions a record needs for order 1: on the independent generator (3 µm broadband
#: rail roughness, 40-90 km/h) a 0.05 mm order-1 polygon is found in every seed from 24
#: revolutions on, in 0-2 of 3 below; orders 2-3 from 8 (benchmarks/RESULTS.md).
LOW_ORDER_MIN_REVOLUTIONS = 24


@renamed_parameter("speed_ms", "speed_mps")
def low_order_record_warning(n_revs: int, speed_mps: float, radius_m: float) -> str | None:
    """The warning for a record too short for order 1 (``LOW_ORDER_MIN_REVOLUTIONS``), or ``None``.

    Examples
    --------
    >>> low_order_record_warning(10, 68 / 3.6, 0.46)[:60]
    'record of 10 wheel revolutions: order 1 needs at least 24 re'
    >>> low_order_record_warning(30, 68 / 3.6, 0.46) is None
    True
    """
    if n_revs >= LOW_ORDER_MIN_REVOLUTIONS or not speed_mps > 0:
        return None
    need_s = LOW_ORDER_MIN_REVOLUTIONS * 2.0 * math.pi * radius_m / speed_mps
    return (
        f"record of {n_revs} wheel revolutions: order 1 needs at least {LOW_ORDER_MIN_REVOLUTIONS} revolutions "
        f"({need_s:.1f} s at {3.6 * speed_mps:.0f} km/h) to stand above the track's long-wave roughness; "
        "an order-1 polygon may be missed"
    )


#: The order spectrum is computed this many orders beyond ``max_order`` (room for the peak search).
ORDER_MARGIN = 2.0
#: A line away from integer orders needs ``detection_snr + NON_INTEGER_SNR_MARGIN`` over the floor:
#: many more bins are searched there (2 ** -25 per bin).
NON_INTEGER_SNR_MARGIN = 1.0
#: A non-integer line's tolerance (fastener / sideband match) is at least this many bins.
NON_INTEGER_MIN_TOLERANCE_BINS = 3.0
#: Non-integer lines searched from this order up (below it: the floor's edge).
_NON_INTEGER_MIN_ORDER = 0.5
#: A spectrum peak within this many bins of a candidate's refined order is that candidate.
_SAME_PEAK_BINS = 2.0
#: Smallest running-median window of the noise floor (bins).
_MIN_FLOOR_BINS = 5


class Extractor(Protocol):
    def __call__(
        self,
        x: np.ndarray,
        fs: float,
        speed_mps: np.ndarray,
        radius_m: float,
        config: AnalysisConfig,
        *,
        track: TrackCancelled | None = None,
        angle: AngleSpectrum | None = None,
    ) -> LineTable: ...


def noise_floor(spec: OrderSpectrum, window_orders: float) -> np.ndarray:
    """Running median of the order spectrum over ``window_orders`` (m/s² per bin, > 0)."""
    size = max(_MIN_FLOOR_BINS, int(round(window_orders / spec.resolution)) | 1)
    floor = median_filter(spec.amplitude, size=size, mode="nearest")
    tiny = np.finfo(float).tiny
    return np.maximum(floor, tiny)


def refine_peak(amp: np.ndarray, k: int, resolution: float, *, first_bin: int = 0) -> float:
    """Parabolic interpolation of the log amplitude around bin ``k`` -> order.

    ``first_bin``: the bin of the whole spectrum that ``amp[0]`` is, when
    ``amp`` is a band of it (the result is then read at bin ``first_bin + k``).
    """
    if 0 < k < amp.size - 1 and amp[k - 1] > 0 and amp[k + 1] > 0 and amp[k] > 0:
        a, b, c = np.log(amp[k - 1]), np.log(amp[k]), np.log(amp[k + 1])
        den = a - 2 * b + c
        delta = 0.5 * (a - c) / den if den < 0 else 0.0
        return (k + first_bin + float(np.clip(delta, -0.5, 0.5))) * resolution
    return (k + first_bin) * resolution


def _tolerance(order: float, spec: OrderSpectrum, cfg: AnalysisConfig, radius_uncertainty: float | None = None) -> float:
    """:func:`~polywheel.detect.orders.order_tolerance` under ``cfg``, at ``radius_uncertainty`` when given."""
    return order_tolerance(
        order,
        order_resolution=spec.resolution,
        speed_uncertainty=cfg.speed_uncertainty,
        radius_uncertainty=cfg.radius_uncertainty if radius_uncertainty is None else radius_uncertainty,
        resolution_bins=cfg.order_tolerance_bins,
        max_tolerance=cfg.max_order_tolerance,
    )


def integer_order_candidates(
    spec: OrderSpectrum, floor: np.ndarray, cfg: AnalysisConfig, sig: AngleSignal
) -> list[LineCandidate]:
    """The largest local maximum within the tolerance of each integer order, when ``detection_snr`` over the floor.

    With a ``radius_uncertainty`` the window is first searched as wide as it would be without it: a
    line there is the order's own; only without one is the widened window read (else a strong line
    beside it, a fastener harmonic 0.11 orders from order 9, takes the place of a weak polygon on
    its order). A candidate carries the tolerance of the window it was found in.
    """
    out = []
    for n in range(1, cfg.searched_max_order + 1):
        c = _candidate(n, _tolerance(n, spec, cfg, 0.0), spec, floor, cfg, sig) if cfg.radius_uncertainty > 0 else None
        if c is None:
            c = _candidate(n, _tolerance(n, spec, cfg), spec, floor, cfg, sig)
        if c is not None:
            out.append(c)
    return out


def _candidate(n: int, tol: float, spec: OrderSpectrum, floor: np.ndarray, cfg: AnalysisConfig,
               sig: AngleSignal) -> LineCandidate | None:
    """The largest local maximum within ``tol`` of order ``n``, when ``detection_snr`` over the floor."""
    amp = spec.amplitude
    lo = max(1, int(math.ceil((n - tol) / spec.resolution)))
    hi = min(amp.size - 2, int(math.floor((n + tol) / spec.resolution)))
    if hi < lo:
        return None
    k = lo + int(np.argmax(amp[lo : hi + 1]))
    if not (amp[k] >= amp[k - 1] and amp[k] >= amp[k + 1]):
        return None  # the window sits on the flank of a line elsewhere
    if amp[k] < cfg.detection_snr * floor[k]:
        return None
    o = refine_peak(amp, k, spec.resolution)
    if abs(o - n) > tol:
        return None
    return LineCandidate(order=o, amplitude=dft_amplitude(sig, o), floor=float(floor[k]), nearest=n, tolerance=tol)


def non_integer_peaks(
    spec: OrderSpectrum, floor: np.ndarray, cfg: AnalysisConfig, candidates: list[LineCandidate]
) -> list[LineCandidate]:
    """Significant peaks of the spectrum that are not integer-order candidates (nor within tolerance of one)."""
    amp = spec.amplitude
    lo = int(math.ceil(_NON_INTEGER_MIN_ORDER / spec.resolution))
    hi = min(amp.size - 2, int(math.floor((cfg.searched_max_order + 0.5) / spec.resolution)))
    if hi <= lo:
        return []
    seg = amp[lo : hi + 1]
    peaks, _ = sps.find_peaks(seg, height=(cfg.detection_snr + NON_INTEGER_SNR_MARGIN) * floor[lo : hi + 1])
    out = []
    for p in peaks:
        k = lo + int(p)
        o = refine_peak(amp, k, spec.resolution)
        n = int(round(o))
        if any(c.nearest == n and abs(c.order - o) <= _SAME_PEAK_BINS * spec.resolution for c in candidates):
            continue
        tol = _tolerance(o, spec, cfg)
        if n >= 1 and abs(o - n) <= tol:
            continue  # an integer-order line handled (or rejected) as a candidate
        out.append(
            LineCandidate(
                order=o,
                amplitude=float(amp[k]),
                floor=float(floor[k]),
                nearest=n,
                tolerance=max(tol, NON_INTEGER_MIN_TOLERANCE_BINS * spec.resolution),
            )
        )
    return out


def cancelled_view(
    track: TrackCancelled, fs: float, v: np.ndarray, radius_m: float, cfg: AnalysisConfig
) -> CancelledView | None:
    """The track-cancelled record of a channel in the angle domain, or ``None`` when it covers no order."""
    max_order = int(math.floor(track.max_order - cfg.max_order_tolerance))
    if max_order < 1 or track.stop > v.size:
        return None
    values = track.values - track.values.mean()
    try:
        sig = angle_resample(values, fs, v[track.start : track.stop], radius_m)
    except ValueError:
        return None
    spec = order_spectrum(sig, max_order=cfg.max_order_for(radius_m) + ORDER_MARGIN)
    rate = v[: track.start + 1] / (2.0 * math.pi * radius_m)
    rev_offset = float(np.sum(0.5 * (rate[1:] + rate[:-1])) / fs)
    return CancelledView(
        values=values,
        signal=sig,
        spectrum=spec,
        floor=noise_floor(spec, cfg.floor_window_orders),
        max_order=max_order,
        rev_offset=rev_offset,
    )


def record_for_resampling(x: np.ndarray | Callable[[], np.ndarray]) -> np.ndarray | CentredRecord:
    """``x`` itself, or what a rebuild function ``x`` gives (its ``centred()`` when it has one)."""
    if not callable(x):
        return x
    centred = getattr(x, "centred", None)
    return centred() if callable(centred) else x()


@renamed_parameter("speed_ms", "speed_mps")
def angle_spectrum(
    x: np.ndarray | Callable[[], np.ndarray], fs: float, speed_mps: np.ndarray, radius_m: float, cfg: AnalysisConfig
) -> AngleSpectrum:
    """Angle-resampled record, its order spectrum and noise floor.

    ``x`` may be a function giving the record: it is then built for the resampling only and not
    held while the spectrum is taken (a long record); a function with a ``centred`` attribute
    (:func:`polywheel.detect.analysis`'s rebuild) gives it as a :class:`~.orders.CentredRecord`,
    read a block at a time (the same values, without a whole mean-removed copy).
    """
    sig = angle_resample(record_for_resampling(x), fs, speed_mps, radius_m)
    spec = order_spectrum(sig, max_order=cfg.max_order_for(radius_m) + ORDER_MARGIN)
    return sig, spec, noise_floor(spec, cfg.floor_window_orders)


@renamed_parameter("speed_ms", "speed_mps")
def order_spectrum_lines(
    x: np.ndarray | Callable[[], np.ndarray],
    fs: float,
    speed_mps: np.ndarray,
    radius_m: float,
    config: AnalysisConfig,
    *,
    track: TrackCancelled | None = None,
    angle: AngleSpectrum | None = None,
) -> LineTable:
    """The ``"order-spectrum"`` extractor: lines of the Hann-windowed order spectrum.

    The floor is a running median over ``floor_window_orders``; a candidate is
    the largest local maximum within the order tolerance of an integer order
    ``n = 1..max_order`` at ``detection_snr`` times the floor. The orders a
    track-cancelled record covers are read from it instead. ``x`` may be a
    function giving the record (built only when ``angle`` is not given).

    Raises
    ------
    ValueError
        When the record cannot be angle-resampled (too slow, too short).
    """
    config = config.for_radius(radius_m)
    sig, spec, floor = angle if angle is not None else angle_spectrum(x, fs, speed_mps, radius_m, config)
    candidates = integer_order_candidates(spec, floor, config, sig)
    cancelled = cancelled_view(track, fs, speed_mps, radius_m, config) if track is not None else None
    if cancelled is not None:
        low = integer_order_candidates(cancelled.spectrum, cancelled.floor, config, cancelled.signal)
        for c in low:
            c.signal, c.samples = cancelled.signal, cancelled.values
        candidates = [c for c in low if c.nearest <= cancelled.max_order] + [
            c for c in candidates if c.nearest > cancelled.max_order
        ]
    others = non_integer_peaks(spec, floor, config, candidates)
    return LineTable(
        method="order-spectrum",
        candidates=candidates,
        others=others,
        signal=sig,
        spectrum=spec,
        floor=floor,
        cancelled=cancelled,
    )
