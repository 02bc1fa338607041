"""Cancel the track's own low-order content using the other axles of the same rail.

Long-wave track irregularity puts a large, broadband signal under the lowest
wheel orders (order 1 is a 2.9 m wavelength on a 0.46 m wheel): in a few
seconds of record it is as large as a 0.01 mm eccentricity. Every wheel of a
rail rolls over the same profile, the trailing ones later by their distance
from the leading axle; a polygon belongs to one wheel only. So, on a grid of
track position ``X = s(t) + p_axle`` (``s`` the distance run), the axle boxes
of one rail share one component ``h_j(k) T(k)`` per spatial frequency ``k``,
and each wheel adds its own polygon lines:

    Z_j(k) = h_j(k) T(k) + P_j(k) + noise.

Steps, per rail with at least ``MIN_AXLES`` axle boxes:

1. distances from the speed; the axle positions measured from the data
   (:func:`polywheel.detect.geometry.axles.measure_axle_positions`);
2. the spectra of the aligned records over the stretch every axle has seen;
3. in bands half an order wide (whole orders on a stretch of fewer than 16
   revolutions, :func:`band_orders`), the common transfer ``h`` as the principal
   vector of the cross-spectral matrix, by iteratively reweighted fits so that
   bins holding a polygon line (not common to the axles) do not steer it; the
   band is cancelled while that rank-one part holds ``track_coherence`` of the
   power (contiguous from the longest wavelengths);
4. per bin, ``T`` from the largest group of axle boxes that agree on it: a
   polygon line (with its cross-talk onto neighbouring wheels) disagrees and
   stays in its own residual instead of leaking into the other wheels';
5. the track part ``h_j T`` back on each channel's time axis; the residual
   record is what the analysis reads the low orders from.

A rail with fewer axle boxes, no coherent band, or an axle whose delay cannot
be confirmed is left alone (the analysis then reads the raw record).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.fft

from polywheel._renamed import renamed_parameter
from polywheel.detect.geometry.axles import (
    MIN_AXLES,
    distance_run,
    measure_axle_positions,
)
from polywheel.detect.grouping import radius_of
from polywheel.detect.transforms import partial_dft, real_partial_dft

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig
    from polywheel.io.recording import Recording

__all__ = ["TrackCancelled", "cancel_track", "band_orders", "MIN_AXLES"]

log = logging.getLogger(__name__)

#: Band width (orders of the rail's median wheel) of one transfer estimate.
_BAND_ORDERS = 0.5
#: Bins one band's transfer is estimated from (at least): a rank-one fit of four axle boxes over
#: fewer bins holds most of the power whatever the bins hold.
_MIN_BAND_BINS = 8


def band_orders(n_revs: int) -> float:
    """The band width (orders) of the transfer estimates on a stretch of ``n_revs`` revolutions.

    The spectrum of a whole number of revolutions has ``n_revs`` bins per order, so a half-order
    band holds ``n_revs / 2`` bins; where that is under :data:`_MIN_BAND_BINS` (a stretch of fewer
    than 16 revolutions: a 2 s record of a 20 m car at 80-120 km/h) the bands are whole orders,
    still centred on the integer orders. Half-order bands there would end the cancellation
    after the first band, and order 1 would be read from the raw record, where the track's
    long-wave irregularity (2-4 m, order 1 of a 0.46 m wheel) stands at the size of a
    0.05-0.1 mm eccentricity.

    Examples
    --------
    >>> band_orders(24), band_orders(16), band_orders(12), band_orders(8)
    (0.5, 0.5, 1.0, 1.0)
    """
    return _BAND_ORDERS if n_revs * _BAND_ORDERS >= _MIN_BAND_BINS else 2 * _BAND_ORDERS


_IRLS_STEPS = 4


#: The wheels of one rail follow the same profile: a band whose common vector has
#: magnitudes this unequal (peak-to-peak / mean) is a polygon line and its cross-talk, not track.
_MAX_TRANSFER_SPREAD = 0.5


#: Two channels agree on a bin's track content within this many of their noise levels.
_AGREEMENT = 4.0


@dataclass(frozen=True)
class TrackCancelled:
    """One channel's record with the rail's common track component removed.

    Attributes
    ----------
    values : 1-D array
        Residual acceleration (m/s²) for the samples ``start:stop`` of the channel.
    start, stop : int
        The channel samples the residual covers (the stretch every axle of the rail has seen).
    max_order : float
        The residual is cancelled up to this order of this wheel; above it,
        it equals the raw record.
    """

    values: np.ndarray
    start: int
    stop: int
    max_order: float


@renamed_parameter("speed_ms", "speed_mps")
def cancel_track(
    recording: Recording, speed_mps: np.ndarray, cfg: AnalysisConfig, positions: dict[str, float] | None = None
) -> dict[str, TrackCancelled]:
    """Residual records of every channel on a rail with enough axle boxes.

    Parameters
    ----------
    recording : Recording
        With wheel positions; channels without one are not used.
    speed_mps : 1-D array
        Speed per sample (m/s), > 0.
    cfg : AnalysisConfig
        ``track_coherence``, ``track_cancel_max_order`` and those of
        :func:`measure_axle_positions`.
    positions : dict, optional
        :func:`measure_axle_positions`'s result (measured here if not given).

    Returns
    -------
    dict
        Channel name -> :class:`TrackCancelled`; channels left alone are absent.
    """
    fs = float(recording.fs)
    v = np.asarray(speed_mps, dtype=np.float64)
    if positions is None:
        positions = measure_axle_positions(recording, v, cfg)
    if not positions:  # nothing measured: no whole-record distance to build
        return {}
    distance = distance_run(speed_mps, fs)
    if distance is None:
        return {}
    # the measured rails, each whole and in axle order (measure_axle_positions keeps that order)
    rails: dict[str, list[str]] = {}
    for name in positions:
        rails.setdefault(recording.positions[name].side, []).append(name)
    out: dict[str, TrackCancelled] = {}
    for names in rails.values():
        out.update(_cancel_rail(recording, names, [positions[n] for n in names], distance, v, fs, cfg))
    return out


def _cancel_rail(
    recording: Recording,
    names: list[str],
    positions: list[float],
    distance: np.ndarray,
    v: np.ndarray,
    fs: float,
    cfg: AnalysisConfig,
) -> dict[str, TrackCancelled]:
    radius = float(np.median([radius_of(recording, n) for n in names]))
    step = float(np.mean(v)) / fs
    records = [np.asarray(recording.channels[n], dtype=np.float64) for n in names]
    lo = max(distance[0] + p for p in positions)
    hi = min(distance[-1] + p for p in positions)
    # a whole number of revolutions: integer orders of the wheel sit on bins (no leakage)
    n_revs = int((hi - lo) / (2 * math.pi * radius))
    m = int(round(n_revs * 2 * math.pi * radius / step))
    if n_revs < 8 or m < 256:
        return {}
    step = n_revs * 2 * math.pi * radius / m
    grid = lo + step * np.arange(m)
    aligned = np.array([np.interp(grid, distance + p, x) for x, p in zip(records, positions, strict=True)])
    aligned -= aligned.mean(axis=1, keepdims=True)
    order_of_bin = np.arange(m // 2 + 1) / (m * step) * 2 * math.pi * radius
    width = band_orders(n_revs)
    n_bands = int(min(cfg.track_cancel_max_order, order_of_bin[-1]) / width)
    # only the bins the bands read (up to the last band's upper edge, as the loop computes it)
    reach = int(np.searchsorted(order_of_bin, ((n_bands - 1) + 1.5) * width, side="right"))
    spectra = _low_bins(aligned, max(reach, 1))
    order_of_bin = order_of_bin[: spectra.shape[1]]
    transfer = np.zeros_like(spectra)
    residual_level = np.zeros(spectra.shape)
    top_bin = 0
    first_coherence = 0.0
    for b in range(n_bands):
        edge_lo, edge_hi = (b + 0.5) * width if b else 0.0, (b + 1.5) * width
        sel = np.flatnonzero((order_of_bin > edge_lo) & (order_of_bin <= edge_hi))
        sel = sel[sel > 0]
        if sel.size < _MIN_BAND_BINS:
            break
        h, coherence, spread = _common_transfer(spectra[:, sel])
        if b == 0:
            first_coherence = coherence
        if coherence < cfg.track_coherence or np.ptp(np.abs(h)) > _MAX_TRANSFER_SPREAD * np.mean(np.abs(h)):
            break
        transfer[:, sel] = h[:, None]
        residual_level[:, sel] = spread[:, None]
        top_bin = int(sel[-1])
    if top_bin == 0:
        log.debug("track cancellation: %s not coherent (%.3f)", names, first_coherence)
        return {}
    band = slice(1, top_bin + 1)
    common = _consensus_common(spectra[:, band], transfer[:, band], residual_level[:, band])
    track_part = np.zeros_like(spectra)
    track_part[:, band] = transfer[:, band] * common[None, :]
    track = _synthesis(track_part[:, : top_bin + 1], m)
    top_order = float(order_of_bin[top_bin])

    out: dict[str, TrackCancelled] = {}
    for j, name in enumerate(names):
        seen = distance + positions[j]
        start = int(np.searchsorted(seen, lo, side="left"))
        stop = int(np.searchsorted(seen, grid[-1], side="right"))
        residual = records[j][start:stop] - np.interp(seen[start:stop], grid, track[j])
        wheel_order = top_order * radius_of(recording, name) / radius
        out[name] = TrackCancelled(
            values=residual,
            start=start,
            stop=stop,
            max_order=wheel_order,
        )
    log.debug("track cancellation on %s up to order %.2f (coherence %.4f)", names, top_order, first_coherence)
    return out


def _low_bins(rows: np.ndarray, count: int) -> np.ndarray:
    """``rfft(rows, axis=1)[:, :count]``: the few low bins by a chirp-z transform when they are few.

    The grid's length is a whole number of revolutions, often with a large prime factor (its
    whole ``rfft`` then takes a Bluestein step); a few hundred bins of it cost two FFTs of a
    fast length per row instead (:func:`polywheel.detect.transforms.partial_dft`, equal to rounding).
    """
    m = rows.shape[1]
    if 4 * count >= m:
        return scipy.fft.rfft(rows, axis=1)[:, :count]
    return real_partial_dft(rows, m, 0, count)  # two rows in one transform


def _synthesis(low: np.ndarray, m: int) -> np.ndarray:
    """``irfft(X, n=m, axis=1)`` of spectra whose bins beyond ``low``'s (and bin 0) are zero.

    With ``X_0 = 0`` and no bin at or past ``m / 2``, ``irfft`` is
    ``(2 / m) Re sum_k X_k exp(2 pi i k t / m)`` = ``(2 / m) Re DFT_m(conj X)[t]``: one chirp-z
    transform of the few bins to all ``m`` samples (equal to rounding).
    """
    count = low.shape[1]
    if 2 * count >= m or np.any(low[:, 0] != 0):
        full = np.zeros((low.shape[0], m // 2 + 1), dtype=np.complex128)
        full[:, :count] = low
        return scipy.fft.irfft(full, n=m, axis=1)
    return (2.0 / m) * partial_dft(np.conj(low), m, 0, m).real


def _common_transfer(z: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """Principal vector of the channels' cross-spectral matrix over bins ``z`` (channels x bins).

    Each bin is normalised to unit length and the fit iteratively reweighted:
    a bin whose content is not along the current vector (a polygon line on
    one wheel) gets the weight ``1 / residual``.
    Returns the vector (first element real, norm sqrt(channels)), the
    fraction of the (unweighted, outlier-trimmed) power it holds, and each
    channel's median residual off the common part (its noise level per bin).
    """
    # each bin normalised: a strong polygon line is one bin of the band, not most of its power
    u = z / np.maximum(np.linalg.norm(z, axis=0), 1e-300)
    weights = np.ones(z.shape[1])
    h = np.ones(z.shape[0], dtype=complex) / math.sqrt(z.shape[0])
    for _ in range(_IRLS_STEPS):
        s = (u * weights) @ u.conj().T
        _, vectors = np.linalg.eigh(s)
        h = vectors[:, -1]
        residual = np.linalg.norm(u - np.outer(h, h.conj() @ u), axis=0)
        weights = 1.0 / np.maximum(residual, 1e-6)
    power = np.sum(np.abs(z) ** 2, axis=0)
    along = np.abs(h.conj() @ z) ** 2
    keep = power <= np.quantile(power, 0.95)  # the strongest bins may hold polygon lines
    coherence = float(np.sum(along[keep]) / max(np.sum(power[keep]), 1e-300))
    spread = np.median(np.abs(z - np.outer(h, h.conj() @ z)), axis=1)
    h = h * np.exp(-1j * np.angle(h[0])) * math.sqrt(z.shape[0])
    return h, coherence, spread


def _consensus_common(z: np.ndarray, h: np.ndarray, level: np.ndarray) -> np.ndarray:
    """Per bin, the common ``T`` from the largest group of channels that agree on it.

    Each channel alone says ``T_j = z_j / h_j``; two agree when they differ by
    less than ``_AGREEMENT`` times their noise levels. The channel with most
    partners and its partners are the inliers, ``T`` their least-squares
    value. A polygon line (and its cross-talk onto the neighbouring wheels)
    disagrees and keeps its own residual; where no two channels agree nothing
    is cancelled (``T = 0``).
    """
    safe_h = np.where(np.abs(h) > 0, h, 1.0)
    single = z / safe_h
    tol = level / np.maximum(np.abs(safe_h), 1e-300)
    k = z.shape[0]
    agree = np.zeros((k, k, z.shape[1]), dtype=bool)
    for i in range(k):
        for j in range(i + 1, k):
            ok = np.abs(single[i] - single[j]) <= _AGREEMENT * (tol[i] + tol[j])
            agree[i, j] = agree[j, i] = ok
    partners = agree.sum(axis=1)
    best = np.argmax(partners, axis=0)
    cols = np.arange(z.shape[1])
    inliers = agree[best, :, cols].T.copy()
    inliers[best, cols] = True
    weight = inliers * np.abs(h) ** 2
    num = np.sum(inliers * h.conj() * z, axis=0)
    den = np.sum(weight, axis=0)
    t = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return np.where(partners[best, cols] > 0, t, 0.0)
