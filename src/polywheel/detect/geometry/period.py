"""The track's long period measured from the lines every axle box shares: slab length, rail joints.

A feature that recurs every ``L`` metres along the track (a slab joint every
4.93-6.45 m, a rail joint every 12.5 or 25 m, a sleeper spacing distinct from
the fastener spacing) excites every wheel at ``k v / L``: on a grid of distance
run (:func:`polywheel.detect.geometry.spatial_spectra`) a comb of lines at the
spatial frequencies ``k / L`` on every axle box, i.e. every ``2 pi R / L``
orders of a wheel (0.45 order for 6.45 m on a 0.46 m wheel). A harmonic of that
comb near an integer order looks like a low-order polygon.

:func:`track_period` finds the comb on the median (over the channels) of the
signal-to-floor spectra, so that one wheel's polygon lines do not count: the
peaks at least :data:`COMB_SNR` over their floor between ``1 / 30`` and
:data:`MAX_SPATIAL_FREQ_PER_M` cycles/m, less those of the fastener line's own
comb (``j / l_s`` of every short family the geometry stage found, and of the
spacing in force), and the common spacing ``1 / L`` (``L`` in
:data:`PERIOD_RANGE_M`) that at least :data:`MIN_HARMONICS` of them share as
harmonics, filling at least :data:`MIN_FILL` of the harmonic numbers between
its lowest and its highest matched one (a comb at ``1 / (2 L)`` matches the
same lines but only every other harmonic: it is not taken; of the combs that
fill enough, the one with the most harmonics, then a multiple of it that keeps
most of its lines). A peak within 4 bins of one 20 times stronger is that
line's window sidelobe (Hann: -31 dB) and not counted. The spacing is
the least-squares fit of the matched harmonics, ``1 / L = sum(m k_m) / sum(m^2)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "PERIOD_RANGE_M",
    "SLEEPER_MAX_M",
    "TrackPeriod",
    "track_period",
    "period_kind",
    "on_comb",
    "nearest_harmonic",
    "comb_harmonic",
    "wheel_circumference",
    "TOLERANCE_BINS",
    "PERIOD_RESOLUTION",
]

#: Periods searched (m): a slab (4.93-6.45 m, floating slabs up to ~25 m) or a rail joint (12.5, 25 m).
PERIOD_RANGE_M = (2.0, 30.0)
#: Comb lines are looked for up to this spatial frequency (cycles/m; a wavelength of 0.33 m).
MAX_SPATIAL_FREQ_PER_M = 3.0
#: A comb line stands this far over its floor (median over the channels of the signal-to-floor ratio).
COMB_SNR = 5.0
#: At least this many harmonics of one spacing.
MIN_HARMONICS = 3
#: ... filling at least this fraction of the harmonic numbers between the lowest and the highest matched.
MIN_FILL = 0.6
#: A comb at q times the spacing that keeps this fraction of the matched lines is the period instead.
_MULTIPLE_KEEPS = 0.75
#: A peak within this many bins of one this many times stronger is its window's sidelobe.
_SIDELOBE_BINS = 4.0
_SIDELOBE_RATIO = 20.0
#: A period shorter than this (m) is a sleeper spacing (distinct from the fastener spacing).
SLEEPER_MAX_M = 1.5


@dataclass(frozen=True)
class TrackPeriod:
    """A comb of lines every axle box shares: harmonics of ``1 / period_m`` cycles per metre.

    Attributes
    ----------
    period_m : float
        The period (m) at the speed the spectra were computed with.
    harmonics : tuple of int
        The harmonic numbers matched.
    resolution : float
        Relative uncertainty (one standard deviation) of ``period_m`` from the spectrum's bin width.
    snr : float
        Median signal-to-floor ratio of the matched lines.
    """

    period_m: float
    harmonics: tuple[int, ...]
    resolution: float
    snr: float

    @property
    def kind(self) -> str:
        """``"slab or joint"`` or ``"sleeper"`` (:func:`period_kind`)."""
        return period_kind(self.period_m)


def period_kind(period_m: float) -> str:
    """What a track period of ``period_m`` metres is: ``"sleeper"`` below :data:`SLEEPER_MAX_M`, else ``"slab or joint"``.

    Examples
    --------
    >>> period_kind(6.45), period_kind(1.2)
    ('slab or joint', 'sleeper')
    """
    return "sleeper" if period_m < SLEEPER_MAX_M else "slab or joint"


def _peaks(k: np.ndarray, ratio: np.ndarray, lo_k: float, hi_k: float) -> tuple[np.ndarray, np.ndarray]:
    """Refined spatial frequencies and ratios of the local maxima at least :data:`COMB_SNR` over the floor."""
    dk = float(k[1])
    lo = max(1, int(np.searchsorted(k, lo_k)))
    hi = min(int(np.searchsorted(k, hi_k)), k.size - 1)
    if hi <= lo:
        return np.zeros(0), np.zeros(0)
    inner = ratio[lo:hi]
    idx = lo + np.flatnonzero((inner >= ratio[lo - 1 : hi - 1]) & (inner > ratio[lo + 1 : hi + 1]) & (inner >= COMB_SNR))
    a, b, c = ratio[idx - 1], ratio[idx], ratio[idx + 1]
    den = a - 2 * b + c
    delta = np.where(den < 0, 0.5 * (a - c) / np.where(den < 0, den, -1.0), 0.0)
    return (idx + np.clip(delta, -0.5, 0.5)) * dk, b


def _match(kp: np.ndarray, spacing: float, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Peaks within ``tol`` of a harmonic of ``spacing``: (their indices, their harmonic numbers)."""
    m = np.rint(kp / spacing)
    ok = (m >= 1) & (np.abs(kp - m * spacing) <= tol)
    return np.flatnonzero(ok), m[ok].astype(np.int64)


def _fit(kp: np.ndarray, spacing: float, tol: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares spacing of the harmonics matched at ``spacing`` (twice: the fit moves the matches)."""
    idx, m = _match(kp, spacing, tol)
    for _ in range(2):
        if idx.size == 0:
            break
        spacing = float(np.sum(m * kp[idx]) / np.sum(m * m))
        idx, m = _match(kp, spacing, tol)
    return spacing, idx, m


def _fill(m: np.ndarray) -> float:
    return len(set(m.tolist())) / float(m.max() - m.min() + 1) if m.size else 0.0


def track_period(
    k: np.ndarray,
    ratio: np.ndarray,
    *,
    exclude_spacings_m: tuple[float, ...] = (),
    range_m: tuple[float, float] = PERIOD_RANGE_M,
) -> TrackPeriod | None:
    """The comb of common lines at one spacing ``1 / L``, ``L`` in ``range_m``; ``None`` when there is none.

    Parameters
    ----------
    k, ratio : 1-D arrays
        Spatial frequencies (cycles/m, uniform from 0) and the median
        signal-to-floor ratio there (:func:`polywheel.detect.geometry.spatial_spectra`).
    exclude_spacings_m : tuple of float
        Spacings (m) whose harmonics ``j / l`` are not comb lines (the fastener
        line's families).
    range_m : (float, float)
        Shortest and longest period searched (m).

    Returns
    -------
    TrackPeriod or None
    """
    if k.size < 8 or not range_m[0] < range_m[1]:
        return None
    dk = float(k[1])
    tol = 2.0 * dk  # one bin of the unpadded spectrum (the spectra are zero-padded twice)
    kp, snr = _peaks(k, ratio, 1.0 / range_m[1], MAX_SPATIAL_FREQ_PER_M)
    # a strong line's window sidelobes (Hann: -31 dB, within a few bins) are no lines of their own
    near = np.abs(kp[:, None] - kp[None, :]) <= _SIDELOBE_BINS * tol
    side = (near & (snr[None, :] >= _SIDELOBE_RATIO * snr[:, None])).any(axis=1)
    kp, snr = kp[~side], snr[~side]
    for spacing in exclude_spacings_m:
        if spacing > 0:
            j = np.rint(kp * spacing)
            keep = (j < 1) | (np.abs(kp - j / spacing) > max(tol, 0.003 * 1.0 / spacing))
            kp, snr = kp[keep], snr[keep]
    if kp.size < MIN_HARMONICS:
        return None
    lo_s, hi_s = 1.0 / range_m[1], 1.0 / range_m[0]
    best: tuple[int, float, float] | None = None  # (matched, fill, spacing)
    tried: set[int] = set()
    for p in kp:
        for m0 in range(1, int(p / lo_s) + 1):
            s0 = float(p / m0)
            if not lo_s <= s0 <= hi_s:
                continue
            key = int(round(s0 / (0.5 * dk)))
            if key in tried:
                continue
            tried.add(key)
            s, idx, m = _fit(kp, s0, tol)
            if idx.size < MIN_HARMONICS or not lo_s <= s <= hi_s:
                continue
            score = (len(set(m.tolist())), _fill(m), s)
            if score[1] >= MIN_FILL and (best is None or score > best):
                best = score
    if best is None:
        return None
    s = best[2]
    # the comb found may be a subharmonic of the true one with a few stray lines between: try multiples
    while True:
        _, idx0, _ = _fit(kp, s, tol)
        for q in (2, 3):
            sq, idx, m = _fit(kp, q * s, tol)
            if (
                sq <= hi_s
                and len(set(m.tolist())) >= MIN_HARMONICS
                and idx.size >= _MULTIPLE_KEEPS * idx0.size
                and _fill(m) >= MIN_FILL
            ):
                s = sq
                break
        else:
            break
    s, idx, m = _fit(kp, s, tol)
    if len(set(m.tolist())) < MIN_HARMONICS or _fill(m) < MIN_FILL:
        return None
    # each line's peak to about a quarter of a padded bin; the fit over sum(m^2)
    sigma_s = 0.25 * dk / math.sqrt(float(np.sum(m * m)))
    return TrackPeriod(
        period_m=1.0 / s,
        harmonics=tuple(sorted(set(m.tolist()))),
        resolution=sigma_s / s,
        snr=float(np.median(snr[idx])),
    )


#: A line on a comb harmonic this many times over the mean ratio of the neighbouring harmonics is not the comb's.
_OVER_NEIGHBOURS = 2.0


def on_comb(k1: float, snr: float, period: TrackPeriod, k: np.ndarray, ratio: np.ndarray) -> bool:
    """Whether a line at ``k1`` cycles/m (``snr`` over its floor) is a harmonic of ``period`` and no more.

    A harmonic of the comb ``m / L`` within a bin, not :data:`_OVER_NEIGHBOURS`
    times over the mean ratio at ``(m - 1) / L`` and ``(m + 1) / L``: the comb's
    ``m``-th line (e.g. harmonic 8 of 4.93 m at 0.616 m, in the fastener range).
    A support line on a harmonic (a slab of a whole number of fastener bays)
    stands far above its neighbours and stays.
    """
    dk = float(k[1])
    step = 1.0 / period.period_m
    m = int(round(k1 / step))
    if m < 1 or abs(k1 - m * step) > max(2.0 * dk, 0.003 * k1):
        return False
    around = []
    for j in (m - 1, m + 1):
        sel = np.abs(k - j * step) <= 2.0 * dk
        if j >= 1 and sel.any():
            around.append(float(np.max(ratio[sel])))
    return bool(around) and snr <= _OVER_NEIGHBOURS * float(np.mean(around))


#: A comb is a wheel's own when its period is that wheel's circumference within the radius
#: uncertainty and this many of the period's standard deviations.
_CIRCUMFERENCE_SIGMAS = 3.0


def wheel_circumference(
    period_m: float, resolution: float, radii_m: tuple[float, ...], radius_uncertainty: float
) -> float | None:
    """The radius of a recorded wheel whose circumference the comb's period ``period_m`` is, else ``None``.

    A comb every ``2 pi R`` metres has its harmonics on the integer orders of
    that wheel: the lines of its own polygons make it (three adjacent orders of
    a worn wheel fill it), and the median over the channels hides one wheel's
    lines only where there are three channels or more. Such a comb is no
    evidence of a slab or a joint: taken as one, it would remove the wheel's
    polygons as "harmonics of the track period". Where a track feature recurs
    at the wheel's circumference, its lines and the wheel's cannot be told apart
    by the period at all. The circumference matches within ``radius_uncertainty``
    and :data:`_CIRCUMFERENCE_SIGMAS` of the period's relative ``resolution``
    (:attr:`TrackPeriod.resolution`); ``period_m`` is read at the speed the
    wheels' orders are.

    Examples
    --------
    >>> wheel_circumference(2.715, 2e-4, (0.40, 0.4342), 0.006)
    0.4342
    >>> wheel_circumference(2.715, 2e-4, (0.46,), 0.006) is None
    True
    """
    tolerance = radius_uncertainty + _CIRCUMFERENCE_SIGMAS * resolution
    for radius in radii_m:
        if abs(2.0 * math.pi * radius / period_m - 1.0) <= tolerance:
            return radius
    return None


#: A line is on a comb harmonic within this many bins of the order spectrum ...
TOLERANCE_BINS = 1.5
#: ... and this relative resolution of the period times the harmonic's order (in quadrature).
PERIOD_RESOLUTION = 0.002


def nearest_harmonic(order: float, radius_m: float, period_m: float) -> tuple[int, float]:
    """``(m, o_m)``: the harmonic of the period nearest ``order`` and its order ``m 2 pi R / L`` (``m`` may be 0)."""
    step = 2.0 * math.pi * radius_m / period_m
    m = int(round(order / step))
    return m, m * step


def comb_harmonic(order: float, radius_m: float, period_m: float, n_revs: int) -> tuple[int, float, float] | None:
    """``(m, o_m, tolerance)`` when ``order`` lies on harmonic ``m`` (order ``o_m``) of the period, else ``None``.

    The tolerance is :data:`TOLERANCE_BINS` bins of an ``n_revs`` record and
    :data:`PERIOD_RESOLUTION` of ``o_m``, in quadrature.

    Examples
    --------
    >>> m, o_m, tol = comb_harmonic(4.03, 0.46, 6.45, 60)
    >>> m, round(o_m, 3)
    (9, 4.033)
    >>> comb_harmonic(4.25, 0.46, 6.45, 60) is None
    True
    """
    m, o_m = nearest_harmonic(order, radius_m, period_m)
    if m < 1:
        return None
    tol = math.hypot(TOLERANCE_BINS / max(n_revs, 1), PERIOD_RESOLUTION * o_m)
    return (m, o_m, tol) if abs(order - o_m) <= tol else None
