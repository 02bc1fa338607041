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
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.fft
from scipy.interpolate import PPoly

from polywheel._renamed import renamed_parameter
from polywheel.detect.analysis_cache import current_cache, keep, kept
from polywheel.detect.centred import CentredRecord
from polywheel.detect.decimated_dft import band_pieces, decimated_dft, hann_piece
from polywheel.detect.transforms import cubic_spline, cubic_spline_values
from polywheel.excitation.wheel import characteristic_frequency

__all__ = [
    "CentredRecord", "characteristic_frequency", "harmonic_frequencies", "order_tolerance", "fastener_order",
    "AngleSignal", "angle_resample", "OrderSpectrum", "AngleSpectrum", "order_spectrum", "harmonic_amplitude",
    "segment_amplitudes", "decimated_dft", "hann", "periodic_hann", "dft_complex", "dft_complex_grid",
    "dft_amplitude",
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


@renamed_parameter("speed_ms", "speed_mps")
def harmonic_frequencies(speed_mps: float, radius_m: float, max_order: int = 25) -> np.ndarray:
    """``f_n`` for ``n = 1 .. max_order`` (Hz)."""
    if max_order < 1:
        raise ValueError(f"max_order must be >= 1, was {max_order!r}")
    return np.arange(1, max_order + 1) * characteristic_frequency(1.0, speed_mps, radius_m)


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


class AngleSignal:
    """A signal on a uniform grid of wheel rotation angle.

    ``values[k]`` is the signal at revolution ``revs[k]`` (``revs`` in
    revolutions from the start of the kept span); ``times`` the matching
    times (s) and ``speed`` the speed (m/s) there.

    ``revs`` and ``times`` may be held as arrays or computed on demand (a
    long record's :func:`angle_resample` keeps neither: ``revs`` is
    ``arange(n) / samples_per_rev`` and ``times`` a function of a range);
    :meth:`revs_range` and :meth:`times_range` give a part without building
    the whole. Read-only, like a frozen dataclass.
    """

    __slots__ = ("values", "speed", "samples_per_rev", "n_revs", "_revs", "_times", "_spectrum", "_fine")
    values: np.ndarray
    speed: np.ndarray
    samples_per_rev: int
    n_revs: int
    _revs: np.ndarray | None
    _times: np.ndarray | Callable[[int, int], np.ndarray]
    _spectrum: np.ndarray | None  # the whole-record complex order spectrum, once computed (order_spectrum)
    _fine: tuple[bool, np.ndarray | None, float] | bool | None  # the fine search's grid check and matrix

    def __init__(
        self,
        values: np.ndarray,
        revs: np.ndarray | None,
        times: np.ndarray | Callable[[int, int], np.ndarray],
        speed: np.ndarray,
        samples_per_rev: int,
        n_revs: int,
    ) -> None:
        """``revs=None``: the grid ``arange(values.size) / samples_per_rev``; ``times`` an array or ``times(a, b)``."""
        for name, value in (("values", values), ("speed", speed), ("samples_per_rev", samples_per_rev),
                            ("n_revs", n_revs), ("_revs", revs), ("_times", times), ("_spectrum", None),
                            ("_fine", None)):
            object.__setattr__(self, name, value)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"AngleSignal is read-only (cannot set {name!r})")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"AngleSignal is read-only (cannot delete {name!r})")

    def __repr__(self) -> str:
        return f"AngleSignal(n={self.values.size}, samples_per_rev={self.samples_per_rev}, n_revs={self.n_revs})"

    @property
    def revs(self) -> np.ndarray:
        """Revolutions at each sample (built whole on each call when computed on demand)."""
        return self.revs_range(0, self.values.size) if self._revs is None else self._revs

    @property
    def times(self) -> np.ndarray:
        """Time (s) at each sample (built whole on each call when computed on demand)."""
        return self.times_range(0, self.values.size) if callable(self._times) else self._times

    def revs_range(self, start: int, stop: int) -> np.ndarray:
        """``revs[start:stop]`` (a view of the stored array, or computed: the same values)."""
        if self._revs is not None:
            return self._revs[start:stop]
        start, stop, _ = slice(start, stop).indices(self.values.size)
        return np.arange(start, max(start, stop)) / self.samples_per_rev

    def times_range(self, start: int, stop: int) -> np.ndarray:
        """``times[start:stop]`` (a view of the stored array, or computed: the same values)."""
        if not callable(self._times):
            return self._times[start:stop]
        start, stop, _ = slice(start, stop).indices(self.values.size)
        return self._times(start, max(start, stop))


#: Above this many samples :func:`angle_resample` keeps a constant speed as one number.
_RESAMPLE_DIRECT_MAX = 1 << 22


@renamed_parameter("speed_ms", "speed_mps")
def angle_resample(
    x: np.ndarray | CentredRecord,
    fs: float,
    speed_mps: float | np.ndarray,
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
    x : 1-D array or CentredRecord
        Signal sampled at ``fs`` (a :class:`CentredRecord` of a long record is
        read a block at a time: the same values as of ``np.asarray(x)``).
    fs : float
        Sampling rate, Hz.
    speed_mps : float or 1-D array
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
    # a long record less its mean is read a block at a time by the long path below
    lazy = x if isinstance(x, CentredRecord) and x.size > _RESAMPLE_DIRECT_MAX else None
    x = np.zeros(8) if lazy is not None else np.ascontiguousarray(x, dtype=np.float64)  # zeros: unused
    if x.ndim != 1 or x.size < 8:
        raise ValueError(f"x must be 1-D with >= 8 samples, got shape {x.shape}")
    if not fs > 0:
        raise ValueError(f"fs must be > 0, was {fs!r}")
    if not radius_m > 0:
        raise ValueError(f"radius_m must be > 0, was {radius_m!r}")
    v = np.broadcast_to(np.asarray(speed_mps, dtype=np.float64), x.shape if lazy is None else lazy.shape)
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError("speed must be finite and > 0 m/s for the angle domain")
    if lazy is not None:
        constant = np.ndim(speed_mps) == 0 or _is_broadcast_constant(speed_mps)
        return _angle_resample_blocks(lazy, fs, v, constant, radius_m, samples_per_rev)
    # a long record at one constant speed keeps the speed and revolution rate as one number
    # (broadcast views: the same values, without two whole-record arrays)
    if x.size > _RESAMPLE_DIRECT_MAX:
        constant = np.ndim(speed_mps) == 0 or _is_broadcast_constant(speed_mps)
        return _angle_resample_blocks(x, fs, v, constant, radius_m, samples_per_rev)
    t, grid, t_grid, v_grid, n_revs, samples_per_rev = _angle_times(v, fs, radius_m, samples_per_rev)
    sig = AngleSignal(values=_spline(t, x, t_grid), revs=grid, times=t_grid, speed=v_grid,
                      samples_per_rev=int(samples_per_rev), n_revs=n_revs)
    object.__setattr__(sig, "_fine", True)  # grid is arange(n_revs * spr) / spr: on its revolution grid
    return sig


#: :func:`_angle_times` keeps its grids up to this many samples (~2 MB each at 76k).
_TIMES_KEPT_MAX = 1 << 18
#: The analysis cache's slot of :func:`_angle_times` (key, speed, grids).
_TIMES_SLOT = "orders.angle_times"


def _angle_times(
    v: np.ndarray, fs: float, radius_m: float, samples_per_rev: int | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int]:
    """``(t, grid, t_grid, v_grid, n_revs, samples_per_rev)`` of :func:`angle_resample` (a record of ``v.size``
    samples): its times, the angle grid, the times the wheel reaches it and the speed there.

    Within an analysis the last call's again (``t`` read-only, the others copies) when ``v``, ``fs``,
    ``radius_m`` and ``samples_per_rev`` are the same: the channels of a car at one speed share them
    (:mod:`polywheel.detect.analysis_cache`).
    """
    key = (float(fs), float(radius_m), samples_per_rev)
    got = kept(_TIMES_SLOT, lambda e: e[0] == key and e[1].shape == v.shape and np.array_equal(e[1], v))
    if got is not None:
        t, grid, t_grid, v_grid, n_revs, spr = got[2]
        return t, grid.copy(), t_grid.copy(), v_grid.copy(), n_revs, spr
    t = np.arange(v.size) / fs
    rate = v / (2.0 * math.pi * radius_m)  # rev/s
    # revs = [0, cumsum(0.5 * (rate[1:] + rate[:-1]) / fs)], built in place (same operations, same bits)
    step = rate[1:] + rate[:-1]
    step *= 0.5
    step /= fs
    revs = np.empty(v.size)
    revs[0] = 0.0
    np.cumsum(step, out=revs[1:])
    del step
    n_revs, spr = _angle_grid(float(revs[-1]), fs, samples_per_rev, rate.min)
    del rate
    grid = np.arange(n_revs * spr) / spr
    # times at which the wheel reaches each grid angle (revs is increasing)
    t_grid = np.interp(grid, revs, t)
    del revs
    v_grid = np.interp(t_grid, t, v)
    if v.size <= _TIMES_KEPT_MAX and current_cache() is not None:
        t.flags.writeable = False
        keep(_TIMES_SLOT, (key, v.copy(), (t, grid.copy(), t_grid.copy(), v_grid.copy(), n_revs, spr)))
    return t, grid, t_grid, v_grid, n_revs, spr


def _angle_grid(
    total_revs: float, fs: float, samples_per_rev: int | None, rate_min: Callable[[], float]
) -> tuple[int, int]:
    """The whole revolutions a record covers and its angle samples per revolution (checked).

    ``samples_per_rev`` ``None``: the even count that keeps the angle grid at least as dense as
    the time grid at the lowest revolution rate ``rate_min()`` (rev/s).
    """
    n_revs = int(math.floor(total_revs + 1e-9))
    if n_revs < 2:
        raise ValueError(
            f"record holds {total_revs:.2f} wheel revolutions; at least 2 are needed"
        )
    if samples_per_rev is None:
        samples_per_rev = int(math.ceil(fs / float(rate_min())))
        samples_per_rev += samples_per_rev % 2
    if samples_per_rev < 4:
        raise ValueError(f"samples_per_rev must be >= 4, was {samples_per_rev!r}")
    return n_revs, samples_per_rev


def _is_broadcast_constant(speed: object) -> bool:
    """``speed`` is a 1-D view of one number (``np.broadcast_to(v, n)``: stride 0)."""
    return isinstance(speed, np.ndarray) and speed.ndim == 1 and speed.size > 1 and speed.strides == (0,)


#: :func:`angle_resample` of a long record integrates and interpolates blocks of this many time samples.
_RESAMPLE_BLOCK = 1 << 20


def _angle_resample_blocks(
    x: np.ndarray | CentredRecord, fs: float, v: np.ndarray, constant: bool, radius_m: float, samples_per_rev: int | None
) -> AngleSignal:
    """:func:`angle_resample` of a long record, block by block: the same operations, the same values.

    No whole-record time, rate, step or revolution array is built: they are
    recomputed per block of :data:`_RESAMPLE_BLOCK` samples (the revolution
    count's cumulative sum carried from block to block, element by element as
    one ``np.cumsum``), and ``np.interp`` of a block's grid points on the
    block's samples finds the same brackets as on the whole record. The
    signal's ``revs`` and ``times`` are not kept: they are computed on demand
    (:class:`_ResampleClock`), and the spline is evaluated a piece of the angle
    grid at a time.
    """
    clock = _ResampleClock(fs, v, constant, 2.0 * math.pi * radius_m, x.size)
    n_revs, samples_per_rev = _angle_grid(float(clock.carries[-1]), fs, samples_per_rev, lambda: clock.rate_min)
    clock.samples_per_rev = int(samples_per_rev)
    m = n_revs * samples_per_rev
    spline = _PiecewiseSpline(lambda a, b: np.arange(a, b) / fs, x)
    values = np.empty(m)
    v_grid: np.ndarray
    if constant:
        # what interp of a constant gives, as a read-only view of the one number
        v_grid = np.broadcast_to(np.float64(v[0]), (m,))
    else:
        v_grid = np.empty(m)
        # a grid time goes to the block whose samples bracket it (as searchsorted of b / fs did)
        v_edges = np.array([min(a + clock.block, x.size - 1) for a in clock.starts[:-1]], dtype=np.float64) / fs
    for g0 in range(0, m, clock.block):
        g1 = min(m, g0 + clock.block)
        t_grid = clock(g0, g1)  # times at which the wheel reaches these grid angles
        values[g0:g1] = spline(t_grid)
        if not constant:
            for i, s, e in _block_runs(t_grid, v_edges):
                a, b = clock.span(i)
                v_grid[g0 + s : g0 + e] = np.interp(t_grid[s:e], np.arange(a, b + 1) / fs, v[a : b + 1])
    return AngleSignal(
        values=values,
        revs=None,
        times=clock,
        speed=v_grid,
        samples_per_rev=int(samples_per_rev),
        n_revs=n_revs,
    )


def _block_runs(points: np.ndarray, edges: np.ndarray) -> list[tuple[int, int, int]]:
    """``(block, start, stop)``: the runs of increasing ``points`` by block.

    Block ``i`` holds the points ``edges[i - 1] <= p < edges[i]`` (the last
    block the rest): what filling block after block up to
    ``searchsorted(points, edges[i], "left")`` assigns, piece by piece alike.
    """
    if points.size == 0:
        return []
    idx = np.searchsorted(edges, points, side="right")
    cuts = [0, *(np.flatnonzero(idx[1:] != idx[:-1]) + 1).tolist(), points.size]
    return [(int(idx[s]), s, e) for s, e in zip(cuts[:-1], cuts[1:], strict=True)]


class _ResampleClock:
    """The times at which the wheel reaches angle-grid points, computed per range (``clock(a, b)``).

    What :func:`angle_resample`'s long path gives as ``AngleSignal.times``:
    the revolution count of a block of time samples is recomputed from the
    speed (the cumulative sum carried into the block as it was built), and
    ``np.interp`` of the grid points on it gives the same values as the one
    whole-record time grid.
    """

    def __init__(self, fs: float, v: np.ndarray, constant: bool, two_pi_r: float, n: int) -> None:
        self.fs, self.v, self.constant, self.two_pi_r, self.n = fs, v, constant, two_pi_r, n
        self.block = _RESAMPLE_BLOCK
        self.rate0 = np.float64(v[0]) / two_pi_r
        self.samples_per_rev = 0  # set once known
        self.starts = list(range(0, n - 1, self.block)) or [0]
        self.carries: list[float] = []  # revs at each block's first sample, then at the last sample
        carry, rate_min = 0.0, math.inf
        for i, a in enumerate(self.starts):
            self.carries.append(carry)
            carry = float(self.revs(i)[-1])
            rate_min = min(rate_min, float(self._rate(a, self.span(i)[1] + 1).min()))
        self.carries.append(carry)
        self.rate_min = rate_min
        # a grid point goes to the block whose revolutions bracket it (as searchsorted on the grid did)
        self.edges = np.array(self.carries[1:-1], dtype=np.float64)

    def span(self, i: int) -> tuple[int, int]:
        """First and last time sample of block ``i``."""
        a = self.starts[i]
        return a, min(a + self.block, self.n - 1)

    def _rate(self, a: int, b: int) -> np.ndarray:  # rate[a:b], rev/s
        return np.broadcast_to(self.rate0, (b - a,)) if self.constant else self.v[a:b] / self.two_pi_r

    def revs(self, i: int) -> np.ndarray:
        """``revs[a:b + 1]`` of block ``i`` (``revs[a]`` the carry into it)."""
        a, b = self.span(i)
        r = self._rate(a, b + 1)
        step = r[1:] + r[:-1]
        step *= 0.5
        step /= self.fs
        out = np.empty(b - a + 1)
        out[0] = carry = self.carries[i]
        if b > a:
            step[0] += carry  # revs[a + 1] = revs[a] + step[a], as the one-piece cumsum adds
            np.cumsum(step, out=out[1:])
        return out

    def __call__(self, g0: int, g1: int) -> np.ndarray:
        grid = np.arange(g0, g1) / self.samples_per_rev
        out = np.empty(grid.size)
        for i, s, e in _block_runs(grid, self.edges):
            a, b = self.span(i)
            out[s:e] = np.interp(grid[s:e], self.revs(i), np.arange(a, b + 1) / self.fs)
        return out


#: Above this many samples the spline is built block by block (its one-piece build peaks at ~17x the signal).
_SPLINE_BLOCK = 1 << 16
_SPLINE_WHOLE_MAX = 1 << 19
#: Samples of overlap on each side of a block: a cubic spline's dependence on a distant
#: sample falls by 2 - sqrt(3) ~ 0.27 per sample, so 0.27**64 ~ 1e-37 -- far below rounding.
_SPLINE_PAD = 64


def _spline(
    t: np.ndarray | Callable[[int, int], np.ndarray], x: np.ndarray, at: np.ndarray
) -> np.ndarray:
    """The not-a-knot cubic spline through ``(t, x)`` evaluated at increasing ``at``.

    Long signals are interpolated in blocks with an overlap, which gives the
    whole-signal spline's values to rounding while holding only a block's
    coefficients and solver work space at a time. ``t`` may be a function
    ``t(a, b)`` giving the times ``t[a:b]`` (a long record's time grid is then
    never built whole).
    """
    n = x.size
    times = t if callable(t) else (lambda a, b: t[a:b])
    if n <= _SPLINE_WHOLE_MAX:
        return cubic_spline_values(times(0, n), x, at)
    out = np.empty(at.size)
    start = 0  # first index of ``at`` not yet filled
    for a in range(0, n - 1, _SPLINE_BLOCK):
        b = min(a + _SPLINE_BLOCK, n - 1)  # this block serves t[a] <= at < t[b]
        stop = at.size if b == n - 1 else int(np.searchsorted(at, times(b, b + 1)[0], side="left"))
        if stop > start:
            lo, hi = max(0, a - _SPLINE_PAD), min(n, b + 1 + _SPLINE_PAD)
            out[start:stop] = cubic_spline(times(lo, hi), x[lo:hi])(at[start:stop])
            start = stop
    return out


class _PiecewiseSpline:
    """:func:`_spline` of ``(t, x)`` evaluated over increasing points given a piece at a time (the same values).

    A point goes to the spline block :func:`_spline` gives it (by its value),
    and each block's spline is built as there, so no whole evaluation grid is
    needed; the last block's spline is kept for the next piece.
    """

    def __init__(self, t: Callable[[int, int], np.ndarray], x: np.ndarray | CentredRecord) -> None:
        self.t, self.x, self.n = t, x, x.size
        self.whole = cubic_spline(t(0, self.n), np.asarray(x)) if self.n <= _SPLINE_WHOLE_MAX else None
        self.size = _SPLINE_BLOCK
        self.starts = list(range(0, self.n - 1, self.size))
        # t[b] of every block but the last (b = a + size there)
        bounds = [t(a + self.size, a + self.size + 1) for a in self.starts[:-1]]
        self.edges = np.concatenate(bounds) if bounds else np.zeros(0)
        self._kept: tuple[int, PPoly] | None = None

    def _block(self, i: int) -> PPoly:
        if self._kept is None or self._kept[0] != i:
            a = self.starts[i]
            b = min(a + self.size, self.n - 1)
            lo, hi = max(0, a - _SPLINE_PAD), min(self.n, b + 1 + _SPLINE_PAD)
            self._kept = (i, cubic_spline(self.t(lo, hi), np.asarray(self.x[lo:hi])))
        return self._kept[1]

    def __call__(self, at: np.ndarray) -> np.ndarray:
        if self.whole is not None:
            return np.asarray(self.whole(at))
        out = np.empty(at.size)
        for i, s, e in _block_runs(at, self.edges):
            out[s:e] = self._block(i)(at[s:e])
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


#: An angle-resampled record, its order spectrum and the spectrum's noise floor (m/s² per bin):
#: what :func:`polywheel.detect.lines.angle_spectrum` gives and the line extractors take as ``angle``.
AngleSpectrum = tuple[AngleSignal, OrderSpectrum, np.ndarray]


def order_spectrum(signal: AngleSignal, *, max_order: float | None = None) -> OrderSpectrum:
    """Hann-windowed amplitude spectrum of an angle-domain signal.

    The span is a whole number of revolutions, so an integer order sits
    exactly on a bin and its peak reads its amplitude without scalloping loss.
    """
    if max_order is not None and signal.values.size > _ORDER_DIRECT_MAX:
        return _order_spectrum_band(signal, max_order)
    spec = _whole_spectrum(signal)
    count = _bins_up_to(spec.size, signal.n_revs, max_order)
    # the bins k / n_revs <= max_order (a prefix: the orders increase), copied
    orders, spec = np.arange(count) / signal.n_revs, spec[:count].copy()
    amp = np.abs(spec)
    return OrderSpectrum(
        orders=orders,
        amplitude=amp,
        resolution=1.0 / signal.n_revs,
        n_revs=signal.n_revs,
        complex_amplitude=spec,
    )


def _bins_up_to(size: int, n_revs: int, max_order: float | None) -> int:
    """How many of the bins ``k = 0 .. size - 1`` have ``k / n_revs <= max_order`` (all when ``None``)."""
    if max_order is None:
        return size
    if not math.isfinite(max_order * n_revs):
        return int(np.count_nonzero(np.arange(size) / n_revs <= max_order))
    k = max(-1, min(size - 1, int(math.floor(max_order * n_revs))))
    while k + 1 < size and (k + 1) / n_revs <= max_order:
        k += 1
    while k >= 0 and k / n_revs > max_order:
        k -= 1
    return k + 1


def _whole_spectrum(signal: AngleSignal) -> np.ndarray:
    """``2 rfft(x w) / sum(w)`` of the signal less its mean (periodic Hann ``w``), taken once per signal
    (kept on it, read-only, up to ``_ORDER_DIRECT_MAX`` samples: a second ``max_order`` reads the same bins)."""
    spec = signal._spectrum
    if spec is None:
        x = signal.values - signal.values.mean()
        w = periodic_hann(x.size)  # periodic Hann: exact on-bin amplitude
        xw = x * w
        spec = 2.0 * scipy.fft.rfft(xw) / w.sum()  # numpy's bits (the same pocketfft), less time
        spec.flags.writeable = False
        if x.size <= _ORDER_DIRECT_MAX:  # a long record's whole spectrum is not held beside it
            object.__setattr__(signal, "_spectrum", spec)
        if x.size <= _FINE_KEPT_MAX:  # the fine search's windowed record is this one
            _fine_search_matrix(signal, xw)
    return spec


#: Above this many samples :func:`order_spectrum` computes only the bins up to ``max_order``,
#: in at most :data:`~polywheel.detect.decimated_dft.MAX_PIECES` pieces (one piece's FFT is
#: ``1 / pieces`` of the record).
_ORDER_DIRECT_MAX = 1 << 22


def _order_spectrum_band(signal: AngleSignal, max_order: float) -> OrderSpectrum:
    """:func:`order_spectrum` of a long signal: the bins up to ``max_order`` only, equal to rounding.

    The windowed record ``y`` (``N = P Q`` samples) is split by decimation in
    time: bin ``k`` of its DFT is ``sum_n1 exp(-2 pi i n1 k / N) Y_n1[k mod Q]``,
    ``Y_n1`` the ``Q``-point DFT of ``y[n1::P]``. One ``Q``-point FFT exists at a
    time besides the kept bins (about ``max_order / (samples_per_rev / 2)`` of
    the record's), instead of the whole record's mean-removed, windowed and
    complex copies.
    """
    values = signal.values
    n = values.size
    n_bins = n // 2 + 1
    # the kept bins k / n_revs <= max_order (as the one-piece path's comparison rounds)
    k_max = min(n_bins - 1, int(math.floor(max_order * signal.n_revs)))
    while k_max + 1 < n_bins and (k_max + 1) / signal.n_revs <= max_order:
        k_max += 1
    while k_max >= 0 and k_max / signal.n_revs > max_order:
        k_max -= 1
    pieces = band_pieces(n)
    ks = np.arange(k_max + 1)
    piece = hann_piece(values, pieces)

    spec, wsum = decimated_dft(piece, n, pieces, ks)
    spec *= 2.0
    spec /= wsum
    return OrderSpectrum(
        orders=ks / signal.n_revs,
        amplitude=np.abs(spec),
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

    Returns ``(amplitude, floor, mean_time_s, mean_speed_mps)`` per segment;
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
    t = np.empty(n_seg)
    precompute = rows < n_seg and len(orders) * m <= _SEGMENT_DIRECT_MAX
    kernels = [np.exp(-2j * math.pi * o * r) * w for o in orders] if precompute else None
    for lo in range(0, n_seg, rows):
        vals = all_vals[lo : lo + rows]
        vals = vals - vals.mean(axis=1, keepdims=True)
        for i, o in enumerate(orders):
            k = (np.exp(-2j * math.pi * o * r) * w if kernels is None else kernels[i])[0]
            # the real record against the kernel's two parts: two matrix-vector products, not a complex product
            amps[i, lo : lo + rows] = 2.0 * np.abs(vals @ k.real + 1j * (vals @ k.imag)) / wsum
        del vals
        # each segment's mean time, from the times of these rows only (computed on demand when not kept)
        hi = min(n_seg, lo + rows)
        t[lo:hi] = signal.times_range(lo * m, hi * m).reshape(hi - lo, m).mean(axis=1)
    amp = amps[0]
    others = amps[1:]
    floor = np.median(others, axis=0) if others.size else np.zeros(n_seg)
    v = signal.speed[: n_seg * m].reshape(n_seg, m).mean(axis=1)
    return amp, floor, t, v

# Above this many samples :func:`dft_complex` sums chunks of this size instead of building
# whole-record window, phasor and complex temporaries (~5 GB for one hour at 25.6 kHz).
_DFT_DIRECT_MAX = 1 << 22
_DFT_CHUNK = 1 << 20


def dft_complex(sig: AngleSignal, order: float) -> complex:
    """Hann-weighted single-order DFT over the whole angle signal (|.| = peak amplitude, no scalloping).

    Above ``_DFT_DIRECT_MAX`` samples the sums are taken over chunks of
    ``_DFT_CHUNK`` samples (the same terms, summed in another order: equal to
    rounding, see ``tests/detect/test_memory_bounds.py``).
    """
    n = sig.values.size
    if n <= _DFT_DIRECT_MAX:
        if _fine_search_matrix(sig)[0]:  # on its revolution grid
            return complex(_dft_by_revolution(sig, np.array([order], dtype=np.float64))[0])
        x = sig.values - sig.values.mean()
        w = periodic_hann(x.size)
        ph = np.exp(-2j * math.pi * order * sig.revs)
        return complex(2.0 * np.dot(x * w, ph) / w.sum())
    mean = float(sig.values.mean())
    total = 0j
    wsum = 0.0
    for start in range(0, n, _DFT_CHUNK):
        stop = min(n, start + _DFT_CHUNK)
        # np.hanning(n + 1)[:-1]: 0.5 - 0.5 cos(2 pi k / n), k = 0 .. n - 1
        w = 0.5 - 0.5 * np.cos((2.0 * math.pi / n) * np.arange(start, stop))
        wsum += float(w.sum())
        xw = sig.values[start:stop] - mean
        xw *= w
        ph = np.exp(-2j * math.pi * order * sig.revs_range(start, stop))
        total += complex(np.dot(xw, ph))
    return complex(2.0 * total / wsum)


def dft_complex_grid(sig: AngleSignal, orders: np.ndarray) -> np.ndarray:
    """:func:`dft_complex` at each of ``orders`` (a fine peak search), as one computation where it can."""
    grid = np.asarray(orders, dtype=np.float64)
    if grid.ndim != 1:
        raise ValueError(f"orders must be 1-D, got shape {grid.shape}")
    if sig.values.size <= _DFT_DIRECT_MAX and _fine_search_matrix(sig)[0]:
        return _dft_by_revolution(sig, grid)
    return np.array([dft_complex(sig, float(o)) for o in grid], dtype=np.complex128)


#: The fine search's grid check and windowed matrix are kept on signals of up to this many samples.
_FINE_KEPT_MAX = 1 << 20


def _fine_search_matrix(sig: AngleSignal, windowed: np.ndarray | None = None) -> tuple[bool, np.ndarray | None, float]:
    """Whether ``sig`` is on its revolution grid (``revs`` is ``arange(n_revs * spr) / spr``; ``_fine``
    True: angle_resample made it so) and, if so, :func:`_dft_by_revolution`'s windowed matrix
    (read-only) and window sum, kept on the signal (a channel's searches and the record rules read
    one signal several times). ``windowed``: the record less its mean times the window, when at hand."""
    if isinstance(sig._fine, tuple):
        return sig._fine
    spr = sig.samples_per_rev
    n = sig.values.size
    on_grid = sig._fine is True or (spr > 0 and n == sig.n_revs * spr and sig.revs.shape == (n,) and bool(
        np.array_equal(sig.revs, np.arange(n) / spr)))
    xw, wsum = None, 0.0
    if on_grid:
        w = periodic_hann(n)
        xw = ((sig.values - sig.values.mean()) * w if windowed is None else windowed).reshape(sig.n_revs, spr)
        xw.flags.writeable = False
        wsum = float(w.sum())
    if n <= _FINE_KEPT_MAX:
        object.__setattr__(sig, "_fine", (on_grid, xw, wsum))
    return on_grid, xw, wsum


def _dft_by_revolution(sig: AngleSignal, orders: np.ndarray) -> np.ndarray:
    """The Hann DFT of :func:`dft_complex` at ``orders`` on a whole-revolution grid.

    Sample ``i = r spr + q`` (revolution ``r``, step ``q`` within it) sits at
    ``revs = r + q / spr``, so its phasor is ``exp(-2 pi i o r) exp(-2 pi i o q / spr)``:
    the record as an ``n_revs x spr`` matrix times the within-revolution
    phasors, then summed over revolutions with theirs. That is
    ``n_revs + spr`` complex exponentials per order instead of one per sample.
    """
    _, xw, wsum = _fine_search_matrix(sig)
    if xw is None:
        raise ValueError("the signal is not on its whole-revolution grid")
    spr, n_revs = sig.samples_per_rev, sig.n_revs
    total = np.empty(orders.size, dtype=np.complex128)
    # every order's phasors at once (each element as one order's alone: the same values)
    turns = -2j * math.pi * np.asarray(orders, dtype=np.float64)
    within_all = np.exp(turns[:, None] * (np.arange(spr) / spr))
    per_rev_all = np.exp(turns[:, None] * np.arange(n_revs, dtype=np.float64))
    # one order at a time: matrix-vector products of the real record (a small matrix-matrix
    # product is ~30x slower when the BLAS threads contend for the cores)
    for k in range(orders.size):
        within = within_all[k]
        per_rev = xw @ within.real + 1j * (xw @ within.imag)
        total[k] = np.dot(per_rev, per_rev_all[k])
    return 2.0 * total / wsum


def dft_amplitude(sig: AngleSignal, order: float) -> float:
    """Magnitude of :func:`dft_complex`."""
    return abs(dft_complex(sig, order))
