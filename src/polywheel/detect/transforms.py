"""Two transforms the stages share: a few bins of a long DFT, and the resampling's cubic spline.

:func:`partial_dft` (a chirp-z transform with exact integer phases) gives bins ``k0 ..
k0 + count - 1`` of an ``n``-point DFT at the cost of two FFTs of a fast length near
``x.size + count``, whatever ``n``'s factors: the axle delays, the fastener test's band and
the track cancellation read a few hundred bins of records whose lengths have large prime
factors. :func:`cubic_spline` is SciPy's not-a-knot ``CubicSpline`` built with its own
arithmetic but once (the angle resampling builds one per channel); :func:`cubic_spline_values`
its values at given points, with what depends on the knots and points alone kept for the next
channel (the channels of a car share their time grid and, at one speed, their angle grid).
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from typing import ParamSpec, TypeVar

import numpy as np
from scipy.interpolate import CubicSpline, PPoly
from scipy.linalg import LinAlgError, solve_banded
from scipy.linalg.lapack import dgttrf, dgttrs

from polywheel.detect.analysis_cache import current_cache, keep, kept

__all__ = ["partial_dft", "real_partial_dft", "chirp_factors_kept", "keeps_chirp_factors", "cubic_spline",
           "cubic_spline_values"]


def partial_dft(x: np.ndarray, n: int, k0: int, count: int) -> np.ndarray:
    """Bins ``k0 .. k0 + count - 1`` of the ``n``-point DFT of ``x`` zero-padded (chirp-z transform).

    ``x`` may be 2-D: each row is transformed (the values a row alone gives).

    ``n k = (n^2 + k^2 - (k - n)^2) / 2`` turns the partial DFT into one
    convolution, done by FFTs of a length with small factors
    (``scipy.fft.next_fast_len``); the chirp phases are reduced modulo ``2 n``
    in integers, so they stay exact for long records. The work is two FFTs of
    about ``x.size + count`` points, whatever ``n``'s factors: a few bins of a
    long or awkwardly sized transform cost less than the whole.

    Examples
    --------
    >>> x = np.random.default_rng(0).standard_normal(100)
    >>> bool(np.allclose(partial_dft(x, 1000, 10, 5), np.fft.fft(x, 1000)[10:15]))
    True
    """
    import scipy.fft

    m = x.shape[-1]
    size = scipy.fft.next_fast_len(m + count - 1)
    premultiplier, kernel_spectrum, postmultiplier = _factors(n, m, k0, count, size)
    spectrum = scipy.fft.fft(x * premultiplier, size, axis=-1, overwrite_x=True)
    spectrum *= kernel_spectrum
    out = scipy.fft.ifft(spectrum, axis=-1, overwrite_x=True)[..., m - 1 : m - 1 + count]
    return out * postmultiplier


def real_partial_dft(rows: np.ndarray, n: int, k0: int, count: int) -> np.ndarray:
    """:func:`partial_dft` of each real row of ``rows`` (2-D), two rows in one complex transform.

    With ``z = a + i b`` the bins ``-(k0 + count - 1) .. k0 + count - 1`` of ``z`` (one chirp-z
    transform through zero) give both rows' bins: ``A[k] = (Z[k] + conj(Z[-k])) / 2`` and
    ``B[k] = (Z[k] - conj(Z[-k])) / 2i`` (equal to rounding, at about half the work while
    ``k0`` is below the rows' length). ``k0 >= 0``.
    """
    if rows.ndim != 2 or k0 < 0:
        raise ValueError(f"real_partial_dft needs 2-D rows and k0 >= 0, had shape {rows.shape} and k0 {k0}")
    if rows.shape[0] < 2 or k0 >= rows.shape[1]:
        return partial_dft(rows, n, k0, count)
    top = k0 + count - 1
    pairs = rows.shape[0] // 2
    z = rows[0 : 2 * pairs : 2] + 1j * rows[1 : 2 * pairs : 2]
    both = partial_dft(z, n, -top, 2 * top + 1)  # column j: bin j - top
    pos = both[:, top + k0 :]
    neg = np.conj(both[:, top - k0 :: -1])  # conj(Z[-k]), k = k0 .. top
    out = np.empty((rows.shape[0], count), dtype=np.complex128)
    out[0 : 2 * pairs : 2] = (pos + neg) * 0.5
    out[1 : 2 * pairs : 2] = (pos - neg) * (-0.5j)
    if rows.shape[0] % 2:
        out[-1] = partial_dft(rows[-1], n, k0, count)
    return out


#: The factors of :func:`partial_dft` up to this many points are kept (records of one length share them).
_KERNEL_CACHE_MAX = 1 << 20


def _chirp_factors(n: int, m: int, k0: int, count: int, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`partial_dft`'s premultiplier, kernel spectrum and postmultiplier, from one table of the chirp.

    With ``c[s] = exp(i pi s^2 / n)`` (phase reduced modulo ``2 n`` in integers; even in ``s``):
    the premultiplier ``exp(-i pi t (2 k0 + t) / n) = conj(c[t + k0]) c[k0]`` (``t = 0 .. m - 1``),
    the kernel ``c[t]`` (``t = 1 - m .. count - 1``, its ``size``-point FFT) and the
    postmultiplier ``conj(c[t])`` (``t = 0 .. count - 1``): one exponential per point of the
    longest, where each factor had its own.
    """
    import scipy.fft

    reach = max(m, count, abs(k0) + 1, abs(m - 1 + k0) + 1)
    if reach > 2 * (m + count):  # a far first bin: the premultiplier's phases directly, the table short
        t = np.arange(m, dtype=np.int64)
        pre = np.exp((-1j * math.pi / n) * ((t * (2 * k0 + t)) % (2 * n)))
        reach = max(m, count)
        chirp = _chirp_table(n, reach)
    else:
        chirp = _chirp_table(n, reach)
        pre = np.conj(chirp[np.abs(np.arange(k0, m + k0, dtype=np.int64))])
        pre *= chirp[abs(k0)]
    kernel = np.zeros(size, dtype=np.complex128)
    kernel[: m - 1] = chirp[m - 1 : 0 : -1]
    kernel[m - 1 : m - 1 + count] = chirp[:count]
    kernel = scipy.fft.fft(kernel, overwrite_x=True)
    post = np.conj(chirp[:count])
    for a in (pre, kernel, post):
        a.flags.writeable = False
    return pre, kernel, post


def _chirp_table(n: int, length: int) -> np.ndarray:
    """``exp(i pi s^2 / n)``, ``s = 0 .. length - 1`` (the phase ``s^2`` reduced modulo ``2 n`` in integers).

    For an even ``n`` (``h = n / 2``) the chirp is symmetric about ``h``: ``(h + r)^2 - (h - r)^2 = 2 n r``,
    so ``c[h + r] = c[h - r]``, and ``(h - r)^2 = h^2 - n r + r^2`` gives ``c[h - r] = i^h (-1)^r c[r]``:
    up to ``n`` points need the exponentials of the first quarter only, the rest by exact unit factors.
    For an odd ``n``, ``(n - r)^2 = n^2 - 2 n r + r^2`` and ``n^2 = n`` (mod ``2 n``) give
    ``c[n - r] = -c[r]``: the first half's exponentials, the rest negated.
    """
    if n % 2 and n // 2 + 2 < length <= n:
        h = n // 2 + 1  # c[0 .. h - 1] directly; c[n - r] for r = 1 .. n - h from them
        s = np.arange(h, dtype=np.int64)
        out = np.empty(length, dtype=np.complex128)
        out[:h] = np.exp((1j * math.pi / n) * ((s * s) % (2 * n)))
        np.negative(out[n - np.arange(h, length, dtype=np.int64)], out=out[h:])
        return out
    if n % 2 or length <= n // 4 + 2 or length > n:
        s = np.arange(length, dtype=np.int64)
        return np.exp((1j * math.pi / n) * ((s * s) % (2 * n)))
    h = n // 2
    q = h // 2 + 1  # c[0 .. q - 1] directly; every c[h - r] with r < q is then at hand
    s = np.arange(q, dtype=np.int64)
    out = np.empty(length, dtype=np.complex128)
    out[:q] = np.exp((1j * math.pi / n) * ((s * s) % (2 * n)))
    upper = min(length, h + 1)
    if upper > q:
        r = h - np.arange(q, upper, dtype=np.int64)  # h - s for s = q .. upper - 1, all < q
        unit = (1, 1j, -1, -1j)[h % 4]  # i^h
        out[q:upper] = out[r] * np.where(r % 2 == 1, -unit, unit)
    if length > h + 1:
        out[h + 1 :] = out[n - np.arange(h + 1, length, dtype=np.int64)]  # c[h + r] = c[h - r]
    return out


_cached_chirp_factors = functools.lru_cache(maxsize=4)(_chirp_factors)

_Factors = tuple[np.ndarray, np.ndarray, np.ndarray]
#: The factors :func:`chirp_factors_kept` keeps (key -> factors), with their bytes; ``None`` outside it.
_kept_factors: ContextVar[tuple[dict[tuple[int, ...], _Factors], list[int]] | None] = ContextVar(
    "polywheel_kept_chirp_factors", default=None)
#: :func:`chirp_factors_kept` keeps factors up to this many bytes in all.
_KEPT_FACTORS_BYTES = 1 << 25


def _factors(n: int, m: int, k0: int, count: int, size: int) -> _Factors:
    """:func:`_chirp_factors`, from the small cache (up to :data:`_KERNEL_CACHE_MAX` points) or the kept ones."""
    key = (n, m, k0, count, size)
    kept = _kept_factors.get()
    if kept is not None and key in kept[0]:
        return kept[0][key]
    got = (_cached_chirp_factors if size <= _KERNEL_CACHE_MAX else _chirp_factors)(*key)
    if kept is not None:
        nbytes = sum(a.nbytes for a in got)
        if kept[1][0] + nbytes <= _KEPT_FACTORS_BYTES:
            kept[0][key] = got
            kept[1][0] += nbytes
    return got


@contextlib.contextmanager
def chirp_factors_kept() -> Iterator[None]:
    """Within it, every :func:`partial_dft` factor computed is kept until the end (up to 32 MB in all).

    A car's axle search correlates the same pairs of axles on both rails, and for both directions
    of travel, on grids of the same length: they share the chirp-z factors, which cost about as
    much as the correlation itself and outnumber the four the small cache holds.
    """
    token = _kept_factors.set(({}, [0]))
    try:
        yield
    finally:
        _kept_factors.reset(token)


_P = ParamSpec("_P")
_R = TypeVar("_R")


def keeps_chirp_factors(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """``fn`` run within :func:`chirp_factors_kept`."""
    return chirp_factors_kept()(fn)  # contextlib's decorator form: entered anew at every call


def cubic_spline(x: np.ndarray, y: np.ndarray) -> PPoly:
    """``scipy.interpolate.CubicSpline(x, y)`` (not-a-knot) of a 1-D float64 ``y``: the same bits, less overhead.

    The same arithmetic in the same order (the tridiagonal system for the
    slopes, then the Hermite coefficients) built once, where ``CubicSpline``
    validates its input and takes the differences twice (it is a
    ``CubicHermiteSpline`` built from its own slopes); the polynomial is
    evaluated by the same :class:`~scipy.interpolate.PPoly` code. Fewer than 4
    points go to ``CubicSpline`` itself.

    Raises
    ------
    ValueError
        On a non-finite value or ``x`` not strictly increasing (as ``CubicSpline``).
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n = x.size
    if n < 4 or x.ndim != 1 or y.shape != x.shape:
        return CubicSpline(x, y)
    _check_finite(y)
    dx = _knot_steps(x)
    slope = np.diff(y) / dx
    a = _slope_matrix(x, dx)
    b = _slope_rhs(x, dx, slope)
    s = solve_banded((1, 1), a, b.reshape(n, -1), overwrite_ab=True, overwrite_b=True,
                     check_finite=False).reshape(n)
    c = np.empty((4, n - 1))
    _hermite(s, slope, dx, y, c)
    return PPoly.construct_fast(c, x, extrapolate=True)


def _check_finite(values: np.ndarray) -> None:
    """``CubicSpline``'s error on a non-finite knot or value."""
    if not np.all(np.isfinite(values)):
        raise ValueError("`x` and `y` must contain only finite values.")


def _knot_steps(x: np.ndarray) -> np.ndarray:
    """``np.diff(x)``; ``CubicSpline``'s errors when ``x`` is not finite or not strictly increasing."""
    _check_finite(x)
    dx = np.diff(x)
    if np.any(dx <= 0):
        raise ValueError("`x` must be strictly increasing sequence.")
    return dx


def _slope_matrix(x: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """``CubicSpline``'s banded slope system (``scipy.interpolate._cubic``, not-a-knot at both ends)."""
    n = x.size
    a = np.zeros((3, n))
    a[1, 1:-1] = 2 * (dx[:-1] + dx[1:])
    a[0, 2:] = dx[:-1]
    a[-1, :-2] = dx[1:]
    a[1, 0] = dx[1]
    a[0, 1] = x[2] - x[0]
    a[1, -1] = dx[-2]
    a[-1, -2] = x[-1] - x[-3]
    return a


def _slope_rhs(x: np.ndarray, dx: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """The right-hand side of :func:`_slope_matrix`'s system."""
    b = np.empty(x.size)
    b[1:-1] = 3 * (dx[1:] * slope[:-1] + dx[:-1] * slope[1:])
    d = x[2] - x[0]
    b[0] = ((dx[0] + 2 * d) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d
    d = x[-1] - x[-3]
    b[-1] = (dx[-1] ** 2 * slope[-2] + (2 * d + dx[-1]) * dx[-2] * slope[-1]) / d
    return b


def _hermite(s: np.ndarray, slope: np.ndarray, dx: np.ndarray, y: np.ndarray, c: np.ndarray) -> None:
    """``CubicHermiteSpline``'s coefficients from the slopes ``s``, into ``c`` (4 rows)."""
    t = (s[:-1] + s[1:] - 2 * slope) / dx
    np.divide(t, dx, out=c[0])
    np.subtract((slope - s[:-1]) / dx, t, out=c[1])
    c[2] = s[:-1]
    c[3] = y[:-1]


#: :func:`cubic_spline_values` keeps its knots' and points' work up to this many knots (~5 arrays
#: of the knots and 5 of the points: ~14 MB at this size).
_VALUES_KEPT_MAX = 1 << 18


@dataclass(frozen=True, eq=False)
class _KnotsAndPoints:
    """What :func:`cubic_spline_values` needs of the knots ``x`` and the points ``at`` alone."""

    x: np.ndarray
    at: np.ndarray
    dx: np.ndarray
    #: the slope system's LU factors (LAPACK ``gttrf``: the elimination ``gtsv`` does, kept)
    factors: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    #: each point's interval (as ``PPoly`` finds it), its offset ``u`` in it, ``u u`` and ``(u u) u``
    interval: np.ndarray
    offset: np.ndarray
    offset2: np.ndarray
    offset3: np.ndarray

    def matches(self, x: np.ndarray, at: np.ndarray) -> bool:
        return (x.shape == self.x.shape and at.shape == self.at.shape
                and np.array_equal(x, self.x) and np.array_equal(at, self.at))


#: The analysis cache's slot of :func:`_knots_and_points`.
_KNOTS_SLOT = "transforms.spline_knots_and_points"


def _knots_and_points(x: np.ndarray, at: np.ndarray) -> _KnotsAndPoints:
    """The analysis's kept :class:`_KnotsAndPoints` when ``x`` and ``at`` are its last call's, else new ones
    (kept within an analysis: :mod:`polywheel.detect.analysis_cache`)."""
    got = kept(_KNOTS_SLOT, lambda e: e.matches(x, at))
    if got is not None:
        return got
    dx = _knot_steps(x)
    a = _slope_matrix(x, dx)
    dl, d, du, du2, ipiv, info = dgttrf(a[2, :-1], a[1], a[0, 1:])
    if info > 0:
        raise LinAlgError("singular matrix")
    # PPoly's interval: x[i] <= at < x[i + 1], the first below x[0], the last at or above x[-1]
    interval = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    offset = at - x[interval]
    offset2 = offset * offset
    if current_cache() is None:  # nothing kept outside an analysis: no copies of the knots and points
        return _KnotsAndPoints(x, at, dx, (dl, d, du, du2, ipiv), interval, offset, offset2, offset2 * offset)
    new = _KnotsAndPoints(x.copy(), at.copy(), dx, (dl, d, du, du2, ipiv), interval, offset, offset2,
                          offset2 * offset)
    keep(_KNOTS_SLOT, new)
    return new


def cubic_spline_values(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """``cubic_spline(x, y)(at)`` of a 1-D ``at``: the same bits, the work of ``x`` and ``at`` done once.

    What does not depend on ``y`` -- the slope system's factors (LAPACK ``gttrf``, whose
    solve ``gttrs`` repeats ``gtsv``'s elimination step for step) and each point's interval,
    offset, its square and cube -- is kept within an analysis for the next call with the same ``x``
    and ``at`` (up to :data:`_VALUES_KEPT_MAX` knots; checked by equality, one call's worth kept). The
    polynomial is summed as ``PPoly`` sums it (``c3 + c2 s + c1 s^2 + c0 s^3``, the powers by
    repeated products), in NumPy.

    Raises
    ------
    ValueError
        As :func:`cubic_spline`.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    at = np.asarray(at, dtype=np.float64)
    n = x.size
    if n < 4 or x.ndim != 1 or y.shape != x.shape or at.ndim != 1 or n > _VALUES_KEPT_MAX:
        return np.asarray(cubic_spline(x, y)(at))
    work = _knots_and_points(x, at)
    _check_finite(y)
    dx = work.dx
    slope = np.diff(y) / dx
    s, info = dgttrs(*work.factors, _slope_rhs(x, dx, slope), overwrite_b=1)
    if info != 0:
        raise LinAlgError(f"gttrs failed ({info})")
    c = np.empty((4, n - 1))
    _hermite(s, slope, dx, y, c)
    i = work.interval
    out = c[3][i] + c[2][i] * work.offset
    out += c[1][i] * work.offset2
    out += c[0][i] * work.offset3
    return out
