"""Wheel orders: characteristic frequencies, angle-domain resampling, order spectra.

A polygon of order ``n`` on a wheel of rolling radius ``R`` running at speed
``v`` excites the axle box at ``f_n = n v / (2 pi R)`` (the seed, Sec. 4.2).
Resampled onto a uniform grid of the wheel's rotation angle
``theta(t) = integral of v / R dt``, the polygon becomes a line at the fixed
order ``n`` whatever the speed does: this is the order spectrum, the cheap and
strong detector that the decision and the amplitude rest on.

Amplitude convention (used everywhere in :mod:`polywheel.detect`, in the
calibration and in the analysis alike): the *acceleration amplitude of a line*
is the peak amplitude ``A`` of its harmonic component ``A sin(n theta + phi)``
in the axle-box acceleration, m/s².
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from polywheel.excitation.wheel import characteristic_frequency

__all__ = [
    "characteristic_frequency",
    "harmonic_frequencies",
    "order_tolerance",
    "fastener_order",
    "AngleSignal",
    "angle_resample",
    "OrderSpectrum",
    "order_spectrum",
    "harmonic_amplitude",
    "segment_amplitudes",
    "hann",
    "periodic_hann",
]


#: Windows up to this many points are kept (a few, read-only): the stages take many DFTs of one record.
_WINDOW_CACHE_MAX = 1 << 20


@functools.lru_cache(maxsize=8)
def _cached_hann(n: int, periodic: bool) -> np.ndarray:
    w = np.hanning(n + 1)[:-1] if periodic else np.hanning(n)
    w.flags.writeable = False
    return w


def hann(n: int) -> np.ndarray:
    """``np.hanning(n)`` (read-only when cached)."""
    return _cached_hann(n, False) if n <= _WINDOW_CACHE_MAX else np.hanning(n)


def periodic_hann(n: int) -> np.ndarray:
    """``np.hanning(n + 1)[:-1]``, the periodic Hann window (read-only when cached)."""
    return _cached_hann(n, True) if n <= _WINDOW_CACHE_MAX else np.hanning(n + 1)[:-1]


def harmonic_frequencies(speed_ms: float, radius_m: float, max_order: int = 25) -> np.ndarray:
    """``f_n`` for ``n = 1 .. max_order`` (Hz)."""
    if max_order < 1:
        raise ValueError(f"max_order must be >= 1, was {max_order!r}")
    return np.arange(1, max_order + 1) * characteristic_frequency(1.0, speed_ms, radius_m)


def fastener_order(radius_m: float, spacing_m: float = 0.65) -> float:
    """Wheel order of the fastener passing line, ``2 pi R / l_s`` (0.46 m, 0.65 m -> 4.45)."""
    if radius_m <= 0 or spacing_m <= 0:
        raise ValueError(f"radius_m and spacing_m must be > 0, were {radius_m!r}, {spacing_m!r}")
    return 2.0 * math.pi * radius_m / spacing_m


def order_tolerance(
    order: float,
    *,
    order_resolution: float,
    speed_uncertainty: float = 0.002,
    radius_uncertainty: float = 0.0,
    resolution_bins: float = 1.5,
    max_tolerance: float = 0.3,
) -> float:
    """Half-width (orders) within which a line at ``order`` matches an integer order.

    Two independent parts, added in quadrature:

    - resolution: ``resolution_bins`` bins of the order spectrum
      (``order_resolution = 1 / n_revolutions``; a line's peak can sit anywhere
      within about a bin of its true order);
    - scale: a relative error ``e`` of the rotation rate (speed and radius
      uncertainty in quadrature) moves order ``n`` to ``n (1 + e)``, so
      ``n * sqrt(speed_unc**2 + radius_unc**2)``.

    The result is capped at ``max_tolerance`` (< 0.5) so that neighbouring
    orders and non-integer lines such as fastener passing (order ≈ 4.45)
    stay distinguishable.
    """
    if order_resolution <= 0:
        raise ValueError(f"order_resolution must be > 0, was {order_resolution!r}")
    scale = abs(order) * math.hypot(speed_uncertainty, radius_uncertainty)
    res = resolution_bins * order_resolution
    return float(min(math.hypot(res, scale), max_tolerance))


@dataclass(frozen=True, eq=False)
class AngleSignal:
    """A signal on a uniform grid of wheel rotation angle.

    ``values[k]`` is the signal at revolution ``revs[k]`` (``revs`` in
    revolutions from the start of the kept span); ``times`` the matching
    times (s) and ``speed`` the speed (m/s) there.
    """

    values: np.ndarray
    revs: np.ndarray
    times: np.ndarray
    speed: np.ndarray
    samples_per_rev: int
    n_revs: int


#: Above this many samples :func:`angle_resample` keeps a constant speed as one number.
_RESAMPLE_DIRECT_MAX = 1 << 22


def angle_resample(
    x: np.ndarray,
    fs: float,
    speed_ms: float | np.ndarray,
    radius_m: float,
    *,
    samples_per_rev: int | None = None,
) -> AngleSignal:
    """Resample ``x`` onto a uniform grid of the wheel's rotation angle.

    ``theta(t) = integral of v / R dt`` (trapezoid); the kept span is a whole
    number of revolutions, so integer orders fall exactly on order-spectrum
    bins. The interpolation is a cubic spline (linear interpolation would
    lose ~2 % of a 25th-order line's amplitude).

    Parameters
    ----------
    x : 1-D array
        Signal sampled at ``fs``.
    fs : float
        Sampling rate, Hz.
    speed_ms : float or 1-D array
        Speed in m/s, constant or one value per sample.
    radius_m : float
        Rolling radius, m.
    samples_per_rev : int, optional
        Angle samples per revolution. Default: enough that the angle grid is
        at least as dense as the time grid at the lowest speed (no aliasing).

    Raises
    ------
    ValueError
        If the speed is not positive everywhere, the record holds fewer than
        two revolutions, or the arrays do not match.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 1 or x.size < 8:
        raise ValueError(f"x must be 1-D with >= 8 samples, got shape {x.shape}")
    if not fs > 0:
        raise ValueError(f"fs must be > 0, was {fs!r}")
    if not radius_m > 0:
        raise ValueError(f"radius_m must be > 0, was {radius_m!r}")
    v = np.broadcast_to(np.asarray(speed_ms, dtype=np.float64), x.shape)
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError("speed must be finite and > 0 m/s for the angle domain")
    # a long record at one constant speed keeps the speed and revolution rate as one number
    # (broadcast views: the same values, without two whole-record arrays)
    constant = np.ndim(speed_ms) == 0 and x.size > _RESAMPLE_DIRECT_MAX
    t = np.arange(x.size) / fs
    if constant:
        rate = np.broadcast_to(np.float64(v[0]) / (2.0 * math.pi * radius_m), x.shape)
    else:
        rate = v / (2.0 * math.pi * radius_m)  # rev/s
    # revs = [0, cumsum(0.5 * (rate[1:] + rate[:-1]) / fs)], built in place (same operations, same bits)
    step = rate[1:] + rate[:-1]
    step *= 0.5
    step /= fs
    revs = np.empty(x.size)
    revs[0] = 0.0
    np.cumsum(step, out=revs[1:])
    del step
    n_revs = int(math.floor(revs[-1] + 1e-9))
    if n_revs < 2:
        raise ValueError(
            f"record holds {revs[-1]:.2f} wheel revolutions; at least 2 are needed"
        )
    if samples_per_rev is None:
        samples_per_rev = int(math.ceil(fs / float(rate.min())))
        samples_per_rev += samples_per_rev % 2
    del rate
    if samples_per_rev < 4:
        raise ValueError(f"samples_per_rev must be >= 4, was {samples_per_rev!r}")
    grid = np.arange(n_revs * samples_per_rev) / samples_per_rev
    # times at which the wheel reaches each grid angle (revs is increasing)
    t_grid = np.interp(grid, revs, t)
    del revs
    values = _spline(t, x, t_grid)
    if constant:
        del t
        v_grid = np.full(t_grid.size, v[0])  # what interp of a constant gives
    else:
        v_grid = np.interp(t_grid, t, v)
    return AngleSignal(
        values=values,
        revs=grid,
        times=t_grid,
        speed=v_grid,
        samples_per_rev=int(samples_per_rev),
        n_revs=n_revs,
    )


#: Above this many samples the spline is built block by block (its one-piece build peaks at ~17x the signal).
_SPLINE_BLOCK = 1 << 16
_SPLINE_WHOLE_MAX = 1 << 19
#: Samples of overlap on each side of a block: a cubic spline's dependence on a distant
#: sample falls by 2 - sqrt(3) ~ 0.27 per sample, so 0.27**64 ~ 1e-37 -- far below rounding.
_SPLINE_PAD = 64


def _spline(t: np.ndarray, x: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The not-a-knot cubic spline through ``(t, x)`` evaluated at increasing ``at``.

    Long signals are interpolated in blocks with an overlap, which gives the
    whole-signal spline's values to rounding while holding only a block's
    coefficients and solver work space at a time.
    """
    n = t.size
    if n <= _SPLINE_WHOLE_MAX:
        return CubicSpline(t, x)(at)
    out = np.empty(at.size)
    start = 0  # first index of ``at`` not yet filled
    for a in range(0, n - 1, _SPLINE_BLOCK):
        b = min(a + _SPLINE_BLOCK, n - 1)  # this block serves t[a] <= at < t[b]
        stop = at.size if b == n - 1 else int(np.searchsorted(at, t[b], side="left"))
        if stop > start:
            lo, hi = max(0, a - _SPLINE_PAD), min(n, b + 1 + _SPLINE_PAD)
            out[start:stop] = CubicSpline(t[lo:hi], x[lo:hi])(at[start:stop])
            start = stop
    return out


@dataclass(frozen=True, eq=False)
class OrderSpectrum:
    """Amplitude spectrum over wheel order.

    ``amplitude[k]`` is the peak amplitude (m/s²) of a harmonic at
    ``orders[k]`` (Hann window, amplitude-corrected); ``resolution`` the bin
    width in orders (``1 / n_revs``).
    """

    orders: np.ndarray
    amplitude: np.ndarray
    resolution: float
    n_revs: int
    complex_amplitude: np.ndarray | None = None  # 2 X / sum(w): |.| = amplitude, with phase


def order_spectrum(signal: AngleSignal, *, max_order: float | None = None) -> OrderSpectrum:
    """Hann-windowed amplitude spectrum of an angle-domain signal.

    The span is a whole number of revolutions, so an integer order sits
    exactly on a bin and its peak reads its amplitude without scalloping loss.
    """
    x = signal.values - signal.values.mean()
    w = periodic_hann(x.size)  # periodic Hann: exact on-bin amplitude
    spec = 2.0 * np.fft.rfft(x * w) / w.sum()
    amp = np.abs(spec)
    orders = np.arange(amp.size) / signal.n_revs
    if max_order is not None:
        keep = orders <= max_order
        orders, amp, spec = orders[keep], amp[keep], spec[keep]
    return OrderSpectrum(
        orders=orders,
        amplitude=amp,
        resolution=1.0 / signal.n_revs,
        n_revs=signal.n_revs,
        complex_amplitude=spec,
    )


def harmonic_amplitude(values: np.ndarray, revs: np.ndarray, order: float) -> float:
    """Least-squares amplitude of ``A sin(2 pi order revs + phi)`` in ``values`` (mean removed)."""
    phase = 2.0 * math.pi * order * revs
    basis = np.column_stack((np.cos(phase), np.sin(phase), np.ones_like(phase)))
    coef, *_ = np.linalg.lstsq(basis, values, rcond=None)
    return float(math.hypot(coef[0], coef[1]))


# above this many samples :func:`segment_amplitudes` works on blocks of segments
_SEGMENT_DIRECT_MAX = 1 << 22


def segment_amplitudes(
    signal: AngleSignal,
    order: float,
    *,
    segment_revs: int,
    floor_offsets: tuple[float, ...] = (-0.5, -0.375, -0.25, 0.25, 0.375, 0.5),
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Amplitude of the line at ``order`` in consecutive segments of ``segment_revs`` revolutions.

    Returns ``(amplitude, floor, mean_time_s, mean_speed_ms)`` per segment;
    ``floor`` is the median amplitude at nearby non-integer orders
    (``order + floor_offsets``), the segment's local noise level.
    A Hann-weighted DFT at the exact order is used (a segment holds a whole
    number of revolutions, so an integer order is on-bin).
    """
    spr = signal.samples_per_rev
    n_seg = signal.n_revs // segment_revs
    if n_seg < 1:
        raise ValueError(
            f"record holds {signal.n_revs} revolutions, fewer than one segment of {segment_revs}"
        )
    m = segment_revs * spr
    all_vals = signal.values[: n_seg * m].reshape(n_seg, m)
    r = (np.arange(m) / spr)[None, :]
    w = periodic_hann(m)
    wsum = w.sum()
    orders = [order] + [order + d for d in floor_offsets if order + d > 0]
    # a long record's segments are taken a block of rows at a time (each row's sums are the
    # same), so that no whole-record mean-removed or complex temporary is built
    rows = n_seg if n_seg * m <= _SEGMENT_DIRECT_MAX else max(1, _SEGMENT_DIRECT_MAX // (4 * m))
    amps = np.empty((len(orders), n_seg))
    precompute = rows < n_seg and len(orders) * m <= _SEGMENT_DIRECT_MAX
    kernels = [np.exp(-2j * math.pi * o * r) * w for o in orders] if precompute else None
    for lo in range(0, n_seg, rows):
        vals = all_vals[lo : lo + rows]
        vals = vals - vals.mean(axis=1, keepdims=True)
        for i, o in enumerate(orders):
            k = np.exp(-2j * math.pi * o * r) * w if kernels is None else kernels[i]
            amps[i, lo : lo + rows] = 2.0 * np.abs((vals * k).sum(axis=1)) / wsum
        del vals
    amp = amps[0]
    others = amps[1:]
    floor = np.median(others, axis=0) if others.size else np.zeros(n_seg)
    t = signal.times[: n_seg * m].reshape(n_seg, m).mean(axis=1)
    v = signal.speed[: n_seg * m].reshape(n_seg, m).mean(axis=1)
    return amp, floor, t, v
