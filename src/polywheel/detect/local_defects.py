"""The local-defect stage: once-per-revolution impacts (flats, spalls) found, told from polygons, sized, graded.

A flat hits the rail once per wheel revolution. In the order spectrum that
is a *comb*: dozens of orders, whose phases line up at one angle of the
wheel. A polygon is a few lines. Read as polygon orders, a 50 mm flat
becomes ~37 phantom orders; this stage finds the impact first and takes its
comb out of the polygon orders (rule code ``local_defect``).

Per channel (:func:`find_local_defect`), on the angle-domain record the
lines were read from:

1. **synchronous average** over the whole revolutions (angle domain, this
   wheel's radius): what repeats at one wheel angle stays, the rest falls as
   ``1 / sqrt(revolutions)``; the average's noise per order follows from
   the spread of the revolutions about it;
2. **comb**: the orders significantly above that noise
   (:data:`COMB_SNR`), less those that stand out of their neighbours by
   :data:`POLYGON_STANDOUT` (a polygon line on the same wheel);
3. **impulse**: the comb's orders summed back into one revolution must make
   one sharp peak (crest factor :data:`MIN_CREST`, kurtosis), the *phases
   lining up at one angle*, and the impact must be there in most single
   revolutions (:data:`MIN_REPEAT`) -- a rail joint or a single bump hits once,
   not every revolution;
4. **size**: the impact's spectral centroid (Hz, noise power removed, below
   :data:`CENTROID_MAX_HZ`) falls with the flat's length at a given speed,
   about as ``v / L``, nearly the same for a rounded and a new flat; the
   length is read by :func:`polywheel.detect.flat_sizing.size_flat` at the
   record's speed (a linear contact-and-rail model of the vehicle, or past
   loss of contact the coupled simulator's table
   :data:`polywheel.detect.flat_sizing.SIZING_TABLE_FILE`
   moved to the vehicle); the range covers both flat shapes and a scatter. The
   depth lies between ``L² / 16R`` (rounded) and ``L² / 8R`` (new). The
   impact force is estimated as ``P0 + m_u · a_peak`` (static wheel load
   plus the unsprung mass of one wheel times the peak axle-box
   acceleration; within ~15 % of the simulated contact force);
5. **grade** against :class:`LocalDefectLimits` (49 CFR 215.103 by default).

When the speed check corrected the given speed, the record is also
averaged at the given speed and the sharper impact wins (a flat's comb can
pull the fastener-line check off; a warning says so).

Across channels (:func:`attribute_local_defects`): one impact is heard on
the other wheel of its axle (through the axle) and on the neighbouring
axle's box (through the rail), at about the same wheel angle (within
:data:`SAME_IMPACT_DEG`; a much fainter one, :data:`FAINT_RATIO`, within
:data:`FAINT_IMPACT_DEG`: far along the rail the waves arrive later); the
channel with the strongest impact keeps the finding, the others list
nothing and the finding names them in ``possible_wheels`` when they come
close (:data:`POSSIBLE_WHEEL_RATIO`). On the other channels, polygon orders
of the kept comb that are weaker there than on the flat's wheel are its
cross-talk and are excluded (rule ``local_defect``).

Not told: the kind beyond "flat" (a spall is bridged by its chord and looks
like a new flat of its length; ``kind`` is ``"local"`` when no length can be
read), the depth itself (only its range ``L²/16R .. L²/8R``). A second flat on
one wheel (:func:`second_impact` locates it) is sized from its own arc of the
revolution average (:mod:`polywheel.detect.flat_pair`, the entry's ``second_flat``)
and graded with the first (the two-spot rule of 49 CFR 215.103); where the two
impacts ring into each other it is said seen and not sized.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from polywheel._median import median
from polywheel._renamed import renamed_parameter
from polywheel.detect.flat_comb import comb_polygon_lines
from polywheel.detect.flat_limits import (  # re-exported: the stage grades with them
    DEFAULT_LIMITS,
    LIMIT_PRESETS,
    LocalDefectLimits,
    grade_local_defect,
    load_limits,
)
from polywheel.detect.flat_pair import (
    SecondFlat,
    resize_second,
    second_flat_of,
    second_grade,
    size_pair,
)
from polywheel.detect.flat_sizing import (
    DEFAULT_VEHICLE,
    FlatVehicle,
    depth_range_mm,
    impact_force_kn,
    size_flat,
)

__all__ = [
    "LIMIT_PRESETS",
    "SIZING_NOTE",
    "LocalDefectFinding",
    "LocalDefectLimits",
    "RevolutionAverage",
    "attribute_channels",
    "attribute_local_defects",
    "comb_polygon_lines",
    "find_local_defect",
    "grade_local_defect",
    "impact_centroid_hz",
    "load_limits",
    "local_defect_stage",
    "regrade",
    "resize_flats",
    "revolution_average",
]

#: An order is in the comb when its average amplitude is this many times its noise.
COMB_SNR = 4.0
#: At least this many comb orders make a local defect (a polygon is a few lines).
MIN_COMB_ORDERS = 12
#: A line this many times the median of its 8 neighbouring orders and each of the next two is a polygon line.
POLYGON_STANDOUT = 2.5
#: The comb summed back into one revolution: peak / rms at least this.
MIN_CREST = 6.0
#: The impact must be seen (above this many times the revolution's median |x|) in this fraction of revolutions.
MIN_REPEAT = 0.7
REPEAT_RATIO = 3.0
#: At least this many whole revolutions are needed for the average.
MIN_REVS = 4
#: The spectral centroid used for sizing is taken below this frequency (Hz).
CENTROID_MAX_HZ = 2000.0
#: Channels whose impacts lie this close (deg of wheel angle) are one impact heard on several boxes.
SAME_IMPACT_DEG = 20.0
#: A much fainter impact (this ratio) within this angle is the same impact, heard far away (the rail's
#: waves arrive later there, with their group delay).
FAINT_RATIO = 0.15
FAINT_IMPACT_DEG = 90.0
#: A cross-talk channel within this ratio of the strongest is named in ``possible_wheels``.
POSSIBLE_WHEEL_RATIO = 0.6
#: Said once under the flats on the terminal: what the length and force estimates rest on.
SIZING_NOTE = ("flat lengths are read from the impact's spectral centroid for the project's default vehicle and "
               "track unless --flat-vehicle FILE gives yours (a linear contact-and-rail model, or past loss of "
               "contact the coupled simulator's table moved to that vehicle); the range spans a new and a rounded "
               "flat; the impact force assumes that vehicle's wheel load and unsprung mass")
#: Points of the revolution average kept with a finding (for the report's plot).
REVOLUTION_POINTS = 720


def revolution_trace(mean: np.ndarray, n_points: int = REVOLUTION_POINTS) -> tuple[float, ...]:
    """One revolution's average at ``n_points`` angles; each block keeps its sample of largest ``|x|`` (peaks survive)."""
    x = np.asarray(mean, dtype=np.float64)
    if x.size <= n_points:
        return tuple(round(float(v), 4) for v in x)
    edges = np.linspace(0, x.size, n_points + 1).astype(np.int64)
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        block = x[a:max(b, a + 1)]
        out.append(round(float(block[int(np.argmax(np.abs(block)))]), 4))
    return tuple(out)


#: A second impact on the same wheel: its comb peak at least this fraction of the first's, at least
#: :data:`SECOND_IMPACT_DEG` away from it, and seen in :data:`MIN_REPEAT` of the revolutions.
SECOND_IMPACT_RATIO = 0.5
SECOND_IMPACT_DEG = 30.0


def second_impact(
    comb_signal: np.ndarray, seen_in: Callable[[np.ndarray], float], mean: np.ndarray, k: int
) -> tuple[float, float] | None:
    """(angle deg, impact m/s²) of a second once-per-revolution impact away from sample ``k``, or None.

    Two flats on one wheel (49 CFR 215.103: "two adjoining spots each longer than
    50.8 mm") make two peaks in the comb summed back into one revolution. Located
    here; the two impacts' combs interfere, so each is sized from its own arc of
    the average (:func:`polywheel.detect.flat_pair.size_pair`). ``seen_in``: a function of a window of angle samples
    giving the fraction of revolutions (less the stand-out polygon lines) whose ``|x|``
    there passes :data:`REPEAT_RATIO` times their median.
    """
    y = np.abs(np.asarray(comb_signal, dtype=np.float64))
    spr = y.size
    d = np.abs((np.arange(spr) - k + spr // 2) % spr - spr // 2)
    away = d > SECOND_IMPACT_DEG / 360.0 * spr
    if not away.any():
        return None
    k2 = int(np.flatnonzero(away)[np.argmax(y[away])])
    if y[k2] < SECOND_IMPACT_RATIO * y[k]:
        return None
    half = max(2, spr // 90)
    win = (k2 + np.arange(-half, half + 1)) % spr
    if seen_in(win) < MIN_REPEAT:
        return None
    return round(360.0 * k2 / spr, 1), round(float(np.max(np.abs(mean[win]))), 2)


# ----------------------------------------------------------------------------- findings
@dataclass(frozen=True)
class LocalDefectFinding:
    """One once-per-revolution impact on a wheel (the ``channels[].local_defects`` entries)."""

    kind: str  # "flat", "spall" or "local"
    length_mm: float | None
    length_range_mm: tuple[float, float] | None
    depth_mm: float | None
    depth_range_mm: tuple[float, float] | None
    angle_deg: float
    impact_ms2: float
    impact_force_kn: float | None
    severity: str  # "ok", "monitor", "condemn"
    exceeded: tuple[str, ...]
    limits: str
    confidence: float
    attribution: str  # "this_wheel" | "ambiguous"
    possible_wheels: tuple[str, ...]
    comb_orders: tuple[int, ...] = field(default=(), repr=False)
    #: |c_n| (m/s²) of the comb's orders (not in the JSON): cross-talk lines on other boxes are weaker
    comb_amplitudes: tuple[float, ...] = field(default=(), repr=False, compare=False)
    crest: float = 0.0
    kurtosis: float = 0.0
    repeat_fraction: float = 0.0
    centroid_hz: float = 0.0
    #: The revolution average (m/s², :data:`REVOLUTION_POINTS` points from wheel angle 0, not in the JSON):
    #: the report's plot of one revolution with the impact marked
    revolution_ms2: tuple[float, ...] = field(default=(), repr=False, compare=False)
    #: A second once-per-revolution impact on the same wheel, seen but not sized: (angle deg, m/s²) or None
    second_impact: tuple[float, float] | None = field(default=None, repr=False, compare=False)
    #: Polygon lines of this wheel hidden in the comb (not in the JSON): (order, m/s² with the comb taken off)
    hidden_polygons: tuple[tuple[int, float], ...] = field(default=(), repr=False, compare=False)
    #: The second impact sized from its own arc of the revolution (:mod:`polywheel.detect.flat_pair`), or None
    second_flat: SecondFlat | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the comb's orders as a count and range, not listed)."""
        d = asdict(self)
        orders = d.pop("comb_orders")
        d.pop("comb_amplitudes")
        d.pop("revolution_ms2")
        d.pop("second_impact")
        d.pop("hidden_polygons")
        d["second_flat"] = None if self.second_flat is None else self.second_flat.to_dict()
        d["comb"] = {"n_orders": len(orders), "first": min(orders) if orders else None,
                     "last": max(orders) if orders else None}
        for k in ("length_range_mm", "depth_range_mm", "exceeded", "possible_wheels"):
            d[k] = None if d[k] is None else list(d[k])
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LocalDefectFinding:
        """Rebuild from :meth:`to_dict` (the comb's orders as its range)."""
        d = dict(d)
        comb = d.pop("comb", None) or {}
        second = d.pop("second_flat", None)
        if second is not None:
            d["second_flat"] = SecondFlat.from_dict(second)
        orders = tuple(range(comb["first"], comb["last"] + 1)) if comb.get("first") is not None else ()
        for k in ("length_range_mm", "depth_range_mm", "exceeded", "possible_wheels"):
            if d.get(k) is not None:
                d[k] = tuple(d[k])
        return cls(comb_orders=orders, **d)

    def line(self, wheel: str) -> str:
        """One terminal line."""
        size = (f"{self.length_mm:.0f} mm long ({self.length_range_mm[0]:.0f}-{self.length_range_mm[1]:.0f} mm)"
                if self.length_mm is not None and self.length_range_mm is not None else "length not told")
        force = f", ~{self.impact_force_kn:.0f} kN" if self.impact_force_kn is not None else ""
        grade = self.severity.upper() + (f" ({'; '.join(self.exceeded)})" if self.exceeded else "")
        also = f"; also possible: {', '.join(self.possible_wheels)}" if self.possible_wheels else ""
        return (f"{wheel}: {self.kind} {size} at {self.angle_deg:.0f} deg, impact {self.impact_ms2:.0f} m/s^2"
                f"{force}: {grade} vs {self.limits}{also}{self.second_line()}")

    def second_line(self) -> str:
        """``""``, or what is said of a second impact on the wheel (sized, or seen and why not sized)."""
        if self.second_flat is not None:
            return self.second_flat.text()
        if self.second_impact is None:
            return ""
        return (f"; A SECOND IMPACT at {self.second_impact[0]:.0f} deg ({self.second_impact[1]:.0f} m/s^2) was seen "
                "on this wheel and NOT sized (a second flat? 49 CFR 215.103 condemns two adjoining spots each "
                "> 50.8 mm): the grade above is the first flat's alone")


# ----------------------------------------------------------------------------- the average
@dataclass(frozen=True)
class RevolutionAverage:
    """Synchronous average of one wheel's angle-domain record.

    ``mean`` is one revolution (``samples_per_rev`` points), ``revs`` the
    revolutions (``n_revs × samples_per_rev``), ``noise`` the rms noise left
    in the average per sample, ``coeffs`` the order amplitudes (complex,
    ``|c_n|`` the order-``n`` amplitude in m/s²), ``noise_order`` the white
    noise amplitude per order and ``noise_by_order`` the noise amplitude of
    each order (from the spread of the single revolutions' coefficients,
    smoothed over 5 orders: the track's long waves are not white).
    """

    mean: np.ndarray
    revs: np.ndarray
    noise: float
    coeffs: np.ndarray
    noise_order: float
    noise_by_order: np.ndarray

    @property
    def samples_per_rev(self) -> int:
        return int(self.mean.size)


#: Above this many angle samples the average works on blocks of revolutions (``_AVERAGE_BLOCK``
#: samples each) instead of the whole record's residual and its spectrum at once.
_AVERAGE_DIRECT_MAX = 1 << 22
_AVERAGE_BLOCK = 1 << 20


def _rows_per_block(spr: int) -> int:
    return max(1, _AVERAGE_BLOCK // max(spr, 1))


def revolution_average(values: np.ndarray, samples_per_rev: int, n_revs: int) -> RevolutionAverage:
    """The synchronous average of an angle-domain record over its whole revolutions.

    A long record (over ``_AVERAGE_DIRECT_MAX`` samples) is read a block of
    revolutions at a time: the residual about the mean and its per-revolution
    spectra exist one block at a time (the sums are then taken in another
    order: equal to rounding, ``tests/detect/test_memory_bounds_defects.py``).

    Raises
    ------
    ValueError
        On fewer than :data:`MIN_REVS` revolutions.
    """
    return _noise_by_order(*_average_and_white_noise(values, samples_per_rev, n_revs))


def _average_and_white_noise(
    values: np.ndarray, samples_per_rev: int, n_revs: int
) -> tuple[RevolutionAverage, np.ndarray | None, np.ndarray | None]:
    """:func:`revolution_average` but for its ``noise_by_order`` (empty), with the residual about the
    mean (the whole record's) or the per-order power sum (a long record's) it is built from."""
    if n_revs < MIN_REVS:
        raise ValueError(f"a revolution average needs >= {MIN_REVS} revolutions, got {n_revs}")
    spr = int(samples_per_rev)
    revs = np.asarray(values[: spr * n_revs], dtype=np.float64).reshape(n_revs, spr)
    mean = revs.mean(axis=0)
    dof = math.sqrt(n_revs / max(n_revs - 1, 1))
    resid = power_sum = None
    if revs.size > _AVERAGE_DIRECT_MAX:
        resid_std, power_sum = _residual_moments(revs, mean)
    else:
        resid = revs - mean
        resid_std = float(resid.std())
    noise = float(resid_std * dof / math.sqrt(n_revs))
    coeffs = np.fft.rfft(mean) * (2.0 / spr)
    # white noise of rms s over spr samples gives order amplitudes of rms s * sqrt(2 / spr)
    noise_order = noise * math.sqrt(2.0 / spr)
    return RevolutionAverage(mean, revs, noise, coeffs, noise_order, np.zeros(0)), resid, power_sum


def _noise_by_order(avg: RevolutionAverage, resid: np.ndarray | None, power_sum: np.ndarray | None) -> RevolutionAverage:
    """``avg`` with its ``noise_by_order``: the spread of the single revolutions' coefficients, per order."""
    spr, n_revs = avg.revs.shape[1], avg.revs.shape[0]
    dof = math.sqrt(n_revs / max(n_revs - 1, 1))
    if power_sum is None:
        assert resid is not None
        per_rev = np.abs(np.fft.rfft(resid, axis=1) * (2.0 / spr)) ** 2
        del resid
        by_order = np.sqrt(per_rev.mean(axis=0)) * dof / math.sqrt(n_revs)
    else:
        by_order = np.sqrt(power_sum / n_revs) * dof / math.sqrt(n_revs)
    padded = np.pad(by_order, 2, mode="edge")
    smooth = median(np.lib.stride_tricks.sliding_window_view(padded, 5), axis=1)
    return replace(avg, noise_by_order=smooth)


def _residual_moments(revs: np.ndarray, mean: np.ndarray) -> tuple[float, np.ndarray]:
    """``(revs - mean).std()`` and the per-order sum over revolutions of ``|rfft(revs - mean) 2 / spr|²``,
    a block of revolutions at a time (two passes: the residual's mean, then its spread and spectra)."""
    n_revs, spr = revs.shape
    rows = _rows_per_block(spr)
    total = 0.0
    for a in range(0, n_revs, rows):
        total += float(np.subtract(revs[a : a + rows], mean).sum())
    centre = total / revs.size
    squares = 0.0
    power = np.zeros(spr // 2 + 1)
    for a in range(0, n_revs, rows):
        r = revs[a : a + rows] - mean
        spec = np.fft.rfft(r, axis=1)
        spec *= 2.0 / spr
        power += (np.abs(spec) ** 2).sum(axis=0)
        del spec
        r -= centre
        squares += float(np.einsum("ij,ij->", r, r))
    return math.sqrt(squares / revs.size), power


def _stand_outs(amp: np.ndarray, orders: np.ndarray, n_max: int) -> np.ndarray:
    """The ``orders`` standing out of their 8 neighbouring orders among 1..n_max (polygon lines, not the comb)."""
    if orders.size == 0 or n_max < 2:
        return np.zeros(0, dtype=np.int64)
    padded = np.full(n_max + 9, np.nan)
    padded[5: n_max + 5] = amp[1: n_max + 1]  # order m at m + 4
    rows = np.lib.stride_tricks.sliding_window_view(padded, 9)[orders].copy()  # orders n-4 .. n+4
    rows[:, 4] = np.nan
    # a comb's resonance peak is smooth across neighbouring orders; a polygon line is alone
    level = np.maximum(np.nanmedian(rows, axis=1), np.nanmax(rows[:, [3, 5]], axis=1))
    return orders[amp[orders] > POLYGON_STANDOUT * level].astype(np.int64)


def _comb(avg: RevolutionAverage, n_max: int) -> tuple[np.ndarray, np.ndarray]:
    """(comb orders, polygon stand-out orders) among the significant orders 1..n_max."""
    amp = np.abs(avg.coeffs[: n_max + 1])
    amp[0] = 0.0
    noise = np.maximum(avg.noise_by_order[: n_max + 1], avg.noise_order)
    sig = np.flatnonzero(amp > COMB_SNR * noise)
    sig = sig[sig >= 1]
    st = _stand_outs(amp, sig, n_max)
    return np.setdiff1d(sig, st), st


def _comb_signal(avg: RevolutionAverage, orders: np.ndarray) -> np.ndarray:
    spec = np.zeros_like(avg.coeffs)
    spec[orders] = avg.coeffs[orders]
    return np.fft.irfft(spec * (avg.samples_per_rev / 2.0), avg.samples_per_rev)


def _repeat_fraction(avg: RevolutionAverage, standout: np.ndarray, win: np.ndarray) -> float:
    """Fraction of single revolutions (less the stand-out polygon lines) whose ``|x|`` within ``win`` passes
    :data:`REPEAT_RATIO` times their median ``|x|`` (a block of revolutions at a time: row by row, the same values)."""
    lines = _comb_signal(avg, standout) if standout.size else None
    rows = _rows_per_block(avg.samples_per_rev)
    hits = np.empty(avg.revs.shape[0], dtype=bool)
    for a in range(0, hits.size, rows):
        block = avg.revs[a : a + rows]
        revs = np.abs(block - lines if lines is not None else block)
        med = median(revs, axis=1)
        hits[a : a + rows] = np.max(revs[:, win], axis=1) > REPEAT_RATIO * med
    return float(np.mean(hits))


def impact_centroid_hz(avg: RevolutionAverage, f_rev: float, fs: float, skip: tuple[int, ...] = ()) -> float:
    """Spectral centroid (Hz) of the average's orders below :data:`CENTROID_MAX_HZ` (and 0.4 fs).

    Each order's noise power is removed, and the orders in ``skip`` (polygon
    lines standing out of the comb) left out.
    """
    f_top = min(CENTROID_MAX_HZ, 0.4 * fs)
    n_top = min(int(f_top // f_rev), avg.coeffs.size - 1)
    if n_top < 2:
        return float("nan")
    n = np.arange(1, n_top + 1)
    noise = np.maximum(avg.noise_by_order[1: n_top + 1], avg.noise_order)
    power = np.clip(np.abs(avg.coeffs[1: n_top + 1]) ** 2 - noise**2, 0.0, None)
    for k in skip:
        if 1 <= k <= n_top:
            power[k - 1] = 0.0
    total = float(power.sum())
    return float((n * f_rev * power).sum() / total) if total > 0 else float("nan")


# ----------------------------------------------------------------------------- sizing
# the length: polywheel.detect.flat_sizing.size_flat (the sizing law that follows the vehicle)


# ----------------------------------------------------------------------------- the stage
@renamed_parameter("speed_ms", "speed_mps")
def find_local_defect(
    values: np.ndarray,
    samples_per_rev: int,
    n_revs: int,
    *,
    fs: float,
    speed_mps: float,
    radius_m: float,
    static_load_n: float | None = None,
    unsprung_mass_kg: float | None = None,
    limits: LocalDefectLimits | None = None,
) -> tuple[LocalDefectFinding | None, tuple[int, ...], tuple[int, ...]]:
    """Look for a once-per-revolution impact on one wheel's angle-domain record.

    Parameters
    ----------
    values, samples_per_rev, n_revs
        The angle-domain record (:class:`~polywheel.detect.orders.AngleSignal`).
    fs : float
        Sampling rate (Hz) of the time record.
    speed_mps : float
        Mean speed (m/s).
    radius_m : float
        Rolling radius (m).
    static_load_n, unsprung_mass_kg : float, optional
        For the impact-force estimate ``P0 + m_u a``; without them no force.
    limits : LocalDefectLimits, optional
        Default :data:`LIMIT_PRESETS` ``["49cfr215"]``.

    Returns
    -------
    (finding or None, comb orders, polygon orders)
        The comb orders are those the polygon stage must not report (empty
        when no defect was found), but for the polygon orders: the polygon
        lines of this wheel, standing out of the comb in amplitude or off the
        comb the impact makes (:func:`comb_polygon_lines`).
    """
    if n_revs < MIN_REVS:
        return None, (), ()
    limits = limits if limits is not None else LIMIT_PRESETS[DEFAULT_LIMITS]
    avg, resid, power_sum = _average_and_white_noise(values, samples_per_rev, n_revs)
    f_rev = speed_mps / (2 * math.pi * radius_m)
    n_max = min(int(0.4 * fs // f_rev), avg.coeffs.size - 1)
    # each order's noise is at least the white noise's: too few orders over that make no comb
    if int(np.count_nonzero(np.abs(avg.coeffs[1 : n_max + 1]) > COMB_SNR * avg.noise_order)) < MIN_COMB_ORDERS:
        return None, (), ()
    avg = _noise_by_order(avg, resid, power_sum)
    del resid
    comb, standout = _comb(avg, n_max)
    if comb.size < MIN_COMB_ORDERS:
        return None, (), ()
    y = _comb_signal(avg, comb)
    rms = float(np.sqrt(np.mean(y * y)))
    if rms <= 0:
        return None, (), ()
    k = int(np.argmax(np.abs(y)))
    crest = float(abs(y[k]) / rms)
    kurt = float(np.mean(y**4) / rms**4)
    # seen in single revolutions? the record (less the stand-out polygon lines) near the impact angle
    spr = avg.samples_per_rev
    half = max(2, spr // 90)  # +- 4 deg
    win = (k + np.arange(-half, half + 1)) % spr
    repeat = _repeat_fraction(avg, standout, win)
    if crest < MIN_CREST or repeat < MIN_REPEAT:
        return None, (), ()
    impact = float(np.max(np.abs(avg.mean[win])))
    second = second_impact(y, lambda w: _repeat_fraction(avg, standout, w), avg.mean, k)
    centroid = impact_centroid_hz(avg, f_rev, fs, tuple(int(n) for n in standout))
    speed_kmh = 3.6 * speed_mps
    # the table's centroids were read up to CENTROID_MAX_HZ: a lower band would read the flat too long
    law = size_flat(centroid, speed_kmh, radius_m, avg.mean) if 0.4 * fs >= CENTROID_MAX_HZ else None
    pair = None
    if second is not None:  # two impacts: each sized from its own arc of the average (polygon lines off)
        clean = avg.mean - _comb_signal(avg, standout) if standout.size else avg.mean
        pair = size_pair(clean, k, int(round(second[0] / 360.0 * spr)) % spr, avg.noise_by_order, avg.noise_order,
                         f_rev=f_rev, fs=fs, speed_kmh=speed_kmh, radius_m=radius_m, f_top_hz=CENTROID_MAX_HZ)
        if pair.first is not None:
            law, centroid = pair.first, pair.centroids_hz[0]
    sized = None if law is None else law[:3]
    if sized is not None:
        length, lo, hi = sized
        length_range: tuple[float, float] | None = (round(lo, 1), round(hi, 1))
        depth_range: tuple[float, float] | None = depth_range_mm(lo, hi, radius_m)
        length_mm: float | None = round(length, 1)
        kind = "flat"
    else:
        length_mm, length_range, depth_range, kind = None, None, None, "local"
    force = None
    if static_load_n is not None and unsprung_mass_kg is not None:
        force = impact_force_kn(static_load_n, unsprung_mass_kg, impact)
    second_flat = None if second is None or pair is None else second_flat_of(
        second, pair, angle_deg=360.0 * k / spr, radius_m=radius_m, static_load_n=static_load_n,
        unsprung_mass_kg=unsprung_mass_kg)
    severity, exceeded = grade_local_defect(length_range, depth_range, force, limits, **second_grade(second_flat))
    # confidence: how far past the thresholds the comb, the crest and the repetition are
    margin = min(comb.size / MIN_COMB_ORDERS, crest / MIN_CREST, repeat / MIN_REPEAT)
    confidence = round(float(1.0 - math.exp(-2.0 * max(margin, 0.0))), 3)
    angle = round(360.0 * k / spr, 1)
    finding = LocalDefectFinding(
        kind=kind, length_mm=length_mm, length_range_mm=length_range, depth_mm=None, depth_range_mm=depth_range,
        angle_deg=angle, impact_ms2=round(impact, 2), impact_force_kn=force, severity=severity, exceeded=exceeded,
        limits=limits.name, confidence=confidence, attribution="this_wheel", possible_wheels=(),
        comb_orders=tuple(int(n) for n in comb), comb_amplitudes=tuple(float(a) for a in np.abs(avg.coeffs[comb])),
        crest=round(crest, 2), kurtosis=round(kurt, 2),
        repeat_fraction=round(repeat, 3), centroid_hz=round(centroid, 1) if math.isfinite(centroid) else 0.0,
        revolution_ms2=revolution_trace(avg.mean), second_impact=second, second_flat=second_flat,
    )
    # polygon lines on this wheel: those standing out of the comb, and those off the comb the impact makes
    hidden, hidden_amp = comb_polygon_lines(avg, comb, k)
    finding = replace(finding, hidden_polygons=tuple((int(n), float(a)) for n, a in zip(hidden, hidden_amp, strict=True)))
    return finding, finding.comb_orders, tuple(sorted({*(int(n) for n in standout), *(int(n) for n in hidden)}))


def attribute_local_defects(
    found: Mapping[str, LocalDefectFinding], radii: Mapping[str, float], positions: Mapping[str, str | None],
) -> dict[str, LocalDefectFinding]:
    """Keep each impact on the channel that hears it strongest; name the close ones in ``possible_wheels``.

    Parameters
    ----------
    found : mapping channel -> finding
        The per-channel findings.
    radii : mapping channel -> radius (m)
        Impacts on channels of different radii (beyond 0.5 %) are not the same impact.
    positions : mapping channel -> wheel label or None

    Returns
    -------
    dict
        channel -> finding, only the channels that keep one.
    """
    names = sorted(found, key=lambda n: -found[n].impact_ms2)
    kept: dict[str, LocalDefectFinding] = {}
    taken: set[str] = set()
    for name in names:
        if name in taken:
            continue
        f = found[name]
        group = []
        for other in names:
            if other == name or other in taken:
                continue
            g = found[other]
            same_radius = abs(radii.get(other, 0.0) - radii.get(name, 0.0)) <= 0.005 * max(radii.get(name, 1.0), 1e-9)
            d = abs((g.angle_deg - f.angle_deg + 180.0) % 360.0 - 180.0)
            faint = g.impact_ms2 <= FAINT_RATIO * f.impact_ms2 and d <= FAINT_IMPACT_DEG
            if same_radius and (d <= SAME_IMPACT_DEG or faint):
                group.append(other)
        taken.update(group)
        taken.add(name)
        close = tuple(positions.get(o) or o for o in group if found[o].impact_ms2 >= POSSIBLE_WHEEL_RATIO * f.impact_ms2)
        kept[name] = replace(f, attribution="ambiguous" if close else "this_wheel", possible_wheels=close)
    return kept


#: The message on a polygon candidate that belongs to a local defect's comb.
COMB_REASON = "order {n} of the once-per-revolution impact comb of a local defect at {angle:.0f} deg (a flat), not a polygon"


@renamed_parameter("speed_ms", "speed_mps")
@renamed_parameter("given_speed_ms", "given_speed_mps")
def local_defect_stage(
    signal: Any, candidates: list[Any], *, fs: float, speed_mps: float, radius_m: float,
    limits: LocalDefectLimits | None = None, samples: Any = None, given_speed_mps: float | None = None,
) -> tuple[tuple[LocalDefectFinding, ...], tuple[str, ...]]:
    """Run :func:`find_local_defect` on a channel's angle signal and exclude its comb from the polygon lines.

    ``candidates`` (:class:`~polywheel.detect.lines.LineCandidate`) still
    kept as polygon lines whose order lies in the comb get rule code
    ``local_defect``; lines standing out of the comb (a polygon on the same
    wheel) stay.

    When the speed was corrected (``given_speed_mps`` differs from
    ``speed_mps`` by more than 0.1 %), the record (``samples``, an array or a
    callable giving it) is also averaged at the given speed: a flat's comb
    can pull the fastener-line speed check off, and a wrong speed smears the
    average. The sharper impact wins; when it is the given speed's, a warning says so.

    Returns
    -------
    (findings, warnings)
    """
    from polywheel.detect.orders import angle_resample

    kw = dict(fs=fs, radius_m=radius_m, static_load_n=DEFAULT_VEHICLE.static_wheel_load,
              unsprung_mass_kg=DEFAULT_VEHICLE.unsprung_mass, limits=limits)
    finding, comb, standout = find_local_defect(signal.values, signal.samples_per_rev, signal.n_revs,
                                                speed_mps=speed_mps, **kw)  # type: ignore[arg-type]
    warnings: tuple[str, ...] = ()
    if given_speed_mps is not None and samples is not None and abs(given_speed_mps / speed_mps - 1.0) > 1e-3:
        x = samples() if callable(samples) else samples
        alt = angle_resample(np.asarray(x, dtype=np.float64), fs, given_speed_mps, radius_m)
        f2, comb2, st2 = find_local_defect(alt.values, alt.samples_per_rev, alt.n_revs, speed_mps=given_speed_mps,
                                           **kw)  # type: ignore[arg-type]
        if f2 is not None and (finding is None or f2.impact_ms2 > finding.impact_ms2):
            finding, comb, standout = f2, comb2, st2
            warnings = (
                f"a once-per-revolution impact (a flat) lines up at the given speed "
                f"{3.6 * given_speed_mps:.1f} km/h, not at the corrected {3.6 * speed_mps:.1f} km/h: the flat's comb "
                "may have pulled the speed check off; the polygon orders were read at the corrected speed",
            )
    if finding is None:
        return (), ()
    # every polygon line up to the comb's last order belongs to it, unless it stands out of it or departs from it;
    # a line hidden in the comb is the departure (the cross-talk rule compares it with the other wheels)
    top, keep, hidden = max(comb), set(standout), dict(finding.hidden_polygons)
    for c in candidates:
        if c.reason is None and c.nearest <= top and c.nearest not in keep:
            c.reason = COMB_REASON.format(n=c.nearest, angle=finding.angle_deg)
            c.rule = "local_defect"
        elif c.reason is None and c.nearest in hidden and abs(c.order - c.nearest) <= c.tolerance:
            c.amplitude = min(c.amplitude, hidden[c.nearest])
    return (finding,), warnings


CROSSTALK_REASON = ("order {n} of the once-per-revolution impact comb of the local defect on {source} (heard here "
                    "through the axle, rail or bogie, weaker than there), not a polygon")


def attribute_channels(results: list[Any], radii: Mapping[str, float], excluded_line: Any) -> list[Any]:
    """:func:`attribute_local_defects` on a record's :class:`~polywheel.detect.findings.ChannelFindings`.

    Then, on the other channels of the same radius, polygon orders of a kept
    defect's comb that are weaker there than at the defect's wheel are its
    cross-talk: they move to the excluded lines (``excluded_line``, the
    :class:`~polywheel.detect.findings.ExcludedLine` class) with rule code ``local_defect``.
    On the defect's own wheel, an order found hidden in its comb that is weaker
    (the comb taken off) than the same order stated on another wheel is that
    wheel's polygon heard here, and moves there too.
    """
    found = {c.channel: c.local_defects[0] for c in results if c.local_defects}
    if not found:
        return results
    positions = {c.channel: c.wheel_position for c in results}
    kept = attribute_local_defects(found, radii, positions)
    out = []
    for c in results:
        if c.local_defects:
            c = replace(c, local_defects=(kept[c.channel],) if c.channel in kept else ())
        moved: list[tuple[Any, str, str]] = []  # (order, the wheel it is heard from, the reason's template)
        for source, f in kept.items():
            if source == c.channel or abs(radii.get(source, 0.0) - radii.get(c.channel, 0.0)) > 0.005 * radii.get(source, 1.0):
                continue
            amp = dict(zip(f.comb_orders, f.comb_amplitudes, strict=True))
            moved += [(o, positions.get(source) or source, CROSSTALK_REASON) for o in c.orders
                      if o.order in amp and o.acceleration_ms2 < amp[o.order] and o not in [m[0] for m in moved]]
        moved += [(o, src, HIDDEN_COPY_REASON) for o, src in _hidden_copies(c, kept.get(c.channel), results, radii,
                                                                            positions)
                  if o not in [m[0] for m in moved]]
        if moved:
            gone = {id(o) for o, _, _ in moved}
            lines = tuple(excluded_line(frequency_hz=o.frequency_hz, acceleration_ms2=o.acceleration_ms2,
                                        reason=why.format(n=o.order, source=src),
                                        order_estimate=float(o.order), rule="local_defect") for o, src, why in moved)
            c = replace(c, orders=tuple(o for o in c.orders if id(o) not in gone), excluded=(*c.excluded, *lines))
        out.append(c)
    return out


HIDDEN_COPY_REASON = ("order {n} departs from the comb of the local defect on this wheel, but less than the "
                      "line of the same order on {source}: that wheel's polygon heard here, not this wheel's")


def _hidden_copies(c: Any, finding: LocalDefectFinding | None, results: list[Any], radii: Mapping[str, float],
                   positions: Mapping[str, str | None]) -> list[tuple[Any, str]]:
    """Polygon orders of a flat's wheel found hidden in its comb, weaker (the comb taken off) than the same
    order stated on another wheel of the same radius: that wheel's polygon, heard through axle, rail or bogie."""
    hidden = dict(finding.hidden_polygons) if finding is not None else {}
    out = []
    for o in c.orders:
        if o.order not in hidden:
            continue
        for other in results:
            if other.channel == c.channel or abs(radii.get(other.channel, 0.0) - radii.get(c.channel, 0.0)) \
                    > 0.005 * radii.get(c.channel, 1.0):
                continue
            if any(p.order == o.order and p.acceleration_ms2 > hidden[o.order] for p in other.orders):
                out.append((o, positions.get(other.channel) or other.channel))
                break
    return out


def regrade(findings: Any, limits: LocalDefectLimits) -> Any:
    """``findings`` (:class:`~polywheel.detect.findings.Findings`) with every local defect graded against ``limits``."""
    channels = []
    for c in findings.channels:
        if c.local_defects:
            graded = []
            for d in c.local_defects:
                severity, exceeded = grade_local_defect(d.length_range_mm, d.depth_range_mm, d.impact_force_kn, limits,
                                                        **second_grade(d.second_flat))
                graded.append(replace(d, severity=severity, exceeded=exceeded, limits=limits.name))
            c = replace(c, local_defects=tuple(graded))
        channels.append(c)
    return replace(findings, channels=tuple(channels))


def resize_flats(findings: Any, vehicle: FlatVehicle, limits: LocalDefectLimits | None = None) -> Any:
    """``findings`` with every flat sized again for ``vehicle`` (a per-vehicle file), its force and grade too.

    Uses what each finding kept (centroid, revolution average, the channel's speed
    and radius); a finding read back from JSON (no average) is sized in the
    regime of its impact alone. The impact force is ``P0 + M a`` of this vehicle.
    """
    channels = []
    for c in findings.channels:
        if c.local_defects:
            out = []
            for d in c.local_defects:
                trace = d.revolution_ms2 or (d.impact_ms2,)
                sized = size_flat(d.centroid_hz, c.speed_kmh, c.wheel_radius_m, trace, vehicle) \
                    if d.centroid_hz > 0 else None
                force = impact_force_kn(vehicle.static_wheel_load, vehicle.unsprung_mass, d.impact_ms2)
                if sized is not None:
                    mid, lo, hi, _ = sized
                    d = replace(d, kind="flat", length_mm=round(mid, 1), length_range_mm=(round(lo, 1), round(hi, 1)),
                                depth_range_mm=depth_range_mm(lo, hi, c.wheel_radius_m))
                lim = limits
                if lim is None:
                    lim = next((p for p in LIMIT_PRESETS.values() if p.name == d.limits), LIMIT_PRESETS[DEFAULT_LIMITS])
                d = replace(d, second_flat=resize_second(d.second_flat, c.speed_kmh, c.wheel_radius_m, vehicle, trace))
                severity, exceeded = grade_local_defect(d.length_range_mm, d.depth_range_mm, force, lim,
                                                        **second_grade(d.second_flat))
                out.append(replace(d, impact_force_kn=force, severity=severity, exceeded=exceeded, limits=lim.name))
            c = replace(c, local_defects=tuple(out))
        channels.append(c)
    return replace(findings, channels=tuple(channels))
