"""``track_wavelength``: a steady line at a fixed wavelength along the track, not at an integer order.

Why a round wheel makes it: rail corrugation (or any periodic track feature)
of wavelength ``lambda`` is at the order ``2 pi R / lambda`` of every wheel
running over it, and that order is an integer only by chance; its phase is
locked to the distance run, so in the wheel's angle it drifts by
``2 pi (o - n)`` per revolution. A polygon is periodic in the wheel angle:
its line is at the integer order ``n`` up to the error of the angle scale,
which is the radius's (``R`` given vs true) and the distance's (speed).

The rule measures both on the channel itself: the line's order to a fraction
of a bin (the peak of the Hann-windowed DFT, i.e. the slope of its phase
across the record), and the distance scale from the fastener passing line
(``v / l_s``: fixed to the track like the line in question), whose measured
order over its nominal ``2 pi R / l_s`` is the scale ``1 + e`` every polygon
order shares. A polygon of order ``n`` is then at ``n (1 + e)`` within
``n * hypot(radius uncertainty, spacing uncertainty)`` and the estimation
error of the two orders (``SIGMA_K`` standard deviations); a line further
off is the track's. When the spacing was not given (the default, or measured
from the record at the given speed), the line's scale is that spacing's, not the track's (real
spacings are 0.55-0.70 m): a polygon may then lie anywhere between ``n (1 + e)``
and ``n`` times the given speed over the one used (the given speed's scale),
and only a line off both is judged. Without a clear fastener line the speed's own
uncertainty (``speed_uncertainty``) is the scale's, which the candidate
tolerance already allows: the rule then does not run; nor when the line's
second harmonic gives another scale (a tone fixed in frequency, mains or
traction hum, within a bin or two of the support line pulls the fundamental's
peak). On a wheel with a flat, the lines of its comb (every integer order) are
never taken for the fastener line or its harmonic. Nor on lines read from
the track-cancelled record (three or more axle boxes of a rail): the rail's
common track is removed there, and the fastener line with it.

What it cannot tell apart (one channel or one wheelset): a track line within
that allowance of an integer order (``|2 pi R / lambda - n| < n *
RADIUS_UNCERTAINTY``, about 0.04 orders at order 20) is a polygon to it; a
fleet can still tell by the line's wavelength (in the reason) recurring at
one place of the route on different wheels.

Triggers: a full-record corrugation at order 19.80. Does not: a polygon at
order 20 (its line at 20.00 with the fastener line at its nominal order).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from polywheel.detect.candidates import LineCandidate
from polywheel.detect.geometry.period import nearest_harmonic
from polywheel.detect.orders import AngleSignal, dft_complex_grid
from polywheel.detect.rules._rule import Rule

if TYPE_CHECKING:
    from polywheel.detect.evidence import ChannelContext

__all__ = ["CODE", "check", "precise_order", "order_sigma", "distance_scale_from_fastener"]

CODE = "track_wavelength"
#: Relative uncertainty of a given rolling radius (a wheel measured to about 1 mm on 460 mm).
RADIUS_UNCERTAINTY = 0.002
#: Relative uncertainty of the nominal fastener spacing the scale is read against.
SPACING_UNCERTAINTY = 0.001
#: A line must sit this many standard deviations of its order estimate off the polygon's order.
SIGMA_K = 4.0
#: Lines weaker than this over the floor are not judged (their order is not measured well enough).
MIN_SNR = 8.0
#: The fastener line is used as the distance reference at this SNR or more, within this window.
FASTENER_MIN_SNR = 10.0
FASTENER_WINDOW = 0.05
#: ... with its second harmonic at this SNR or more.
FASTENER_HARMONIC_SNR = 4.0
#: A model floor (bins) under the order estimate's spread (speed-profile and resampling errors).
BIN_FLOOR = 0.25
#: With a track period, the fastener reference must lie more than this many bins from every comb harmonic.
_COMB_CLEAR_BINS = 3.0
#: Points of the fine search for the DFT peak (over +- one bin).
_SEARCH_POINTS = 21


def precise_order(sig: AngleSignal, order: float) -> float:
    """The order (fraction of a bin) where the Hann DFT of ``sig`` peaks, searched within a bin of ``order``.

    Equivalent to the slope of the line's phase across the record: a line
    at ``n + d`` turns its phase in the wheel angle by ``2 pi d`` per revolution.
    """
    return _precise_orders(sig, (order,))[0]


def _precise_orders(sig: AngleSignal, orders: tuple[float, ...]) -> list[float]:
    """:func:`precise_order` of each of ``orders``, their fine searches in one DFT call (each order's bins alone)."""
    res = 1.0 / sig.n_revs
    grids = [order + np.linspace(-res, res, _SEARCH_POINTS) for order in orders]
    amps = np.abs(dft_complex_grid(sig, np.concatenate(grids)))
    return [_peak(grid, amps[i * _SEARCH_POINTS : (i + 1) * _SEARCH_POINTS]) for i, grid in enumerate(grids)]


def _search_reach(n_revs: int) -> float:
    """How far (orders) :func:`precise_order` can move from the order it searches around: the grid's bin
    either side and half a grid step beyond (:func:`_peak`), with a margin far above the rounding."""
    res = 1.0 / n_revs
    return res * (1.0 + 1.0 / (_SEARCH_POINTS - 1)) + 1e-9


def _peak(grid: np.ndarray, amp: np.ndarray) -> float:
    """The order of :func:`precise_order`'s peak of ``amp`` over ``grid`` (log-parabolic between grid points)."""
    k = int(np.argmax(amp))
    if 0 < k < grid.size - 1 and min(amp[k - 1], amp[k], amp[k + 1]) > 0:
        a, b, c = np.log(amp[k - 1 : k + 2])
        den = a - 2 * b + c
        delta = 0.5 * (a - c) / den if den < 0 else 0.0
        return float(grid[k] + np.clip(delta, -0.5, 0.5) * (grid[1] - grid[0]))
    return float(grid[k])


def order_sigma(snr: float, n_revs: int) -> float:
    """Standard deviation (orders) of a line's peak order: ``~1 / (n_revs snr)``, floored at ``BIN_FLOOR`` bins / ``SIGMA_K``.

    The Cramér-Rao bound of a sinusoid's frequency is ``sqrt(6) / (pi snr)``
    bins for a rectangular window; the Hann window widens it by about 1.3.
    """
    return max(1.0 / (n_revs * max(snr, 1e-6)), BIN_FLOOR / (SIGMA_K * n_revs))


def distance_scale_from_fastener(
    ctx: ChannelContext, sig: AngleSignal, judged: float | None = None, track_period_m: float | None = None
) -> tuple[float, float] | None:
    """``(e, sigma_e)``: the relative error of the angle scale read from the fastener line, or ``None``.

    The fastener passing line is at ``2 pi R / l_s`` of the nominal spacing
    when the distance run is right; its measured order over that is ``1 + e``.
    ``judged``: the order of the line under judgement, never its own reference
    (a polygon near the fastener order, e.g. order 4 beside 4.16, outgrows the fastener line).
    ``sig`` is the channel's angle signal (``ctx.table.signal``): the reference lines and the
    scale each gives are read once per channel (:meth:`ChannelContext.memo`), whatever the line judged.
    ``track_period_m``: a line on a harmonic of the track period is not taken for the fastener line
    (on CRTS II slab track harmonic 10 of 6.45 m lies 0.8 % from 0.65 m fasteners: the two merge).
    """
    nominal = ctx.fastener_order
    if not math.isfinite(nominal) or nominal <= 0:
        return None
    n_revs = sig.n_revs

    def kept(order: float) -> bool:
        return judged is None or abs(order - judged) * n_revs > 1.0

    # the strongest reference line whose second harmonic is there too, both other than the judged line
    for k, (ln, harmonics) in enumerate(ctx.memo(_REFERENCES, lambda: _reference_lines(ctx, track_period_m))):
        seconds = [h for h in harmonics if kept(h[0])]
        if not kept(ln.order) or not seconds:
            continue
        h_order, h_snr = max(seconds, key=lambda h: h[1])
        scales = ctx.memo(_SCALES, dict[tuple[int, float], tuple[float, float] | None])
        if (k, h_order) not in scales:  # the fine peak searches: once per channel, reference and harmonic
            o1, o2 = _precise_orders(sig, (ln.order, h_order))
            e = o1 / nominal - 1.0
            sigma_e = order_sigma(ln.snr, n_revs) / nominal
            # A tone fixed in frequency (mains or traction hum) within a bin or two of the support line
            # pulls its peak but not its second harmonic's: the two scales must agree, else neither is
            # the distance's.
            e2 = o2 / (2.0 * nominal) - 1.0
            sigma_2 = order_sigma(h_snr, n_revs) / (2.0 * nominal)
            agree = abs(e - e2) <= SIGMA_K * math.hypot(sigma_e, sigma_2)
            scales[(k, h_order)] = (e, sigma_e) if agree else None
        return scales[(k, h_order)]
    return None


#: :meth:`ChannelContext.memo` keys: the channel's reference lines, and the scale read from each.
_REFERENCES = "track_wavelength.fastener_references"
_SCALES = "track_wavelength.fastener_scales"


def _reference_lines(
    ctx: ChannelContext, track_period_m: float | None = None
) -> list[tuple[LineCandidate, list[tuple[float, float]]]]:
    """The channel's possible fastener references, strongest first, each with the (order, SNR) of its second-harmonic lines.

    A reference is a line within :data:`FASTENER_WINDOW` of the nominal fastener
    order at :data:`FASTENER_MIN_SNR` or more; the harmonic orders are those of
    the lines at twice its order (within 1 %) at :data:`FASTENER_HARMONIC_SNR`
    or more. The same for every judged line of the channel: a line is left out
    of both when it is the judged one (:func:`distance_scale_from_fastener`), or
    when it is a line of a flat's comb (``ctx.comb_orders``, within a bin of its
    integer order).
    """
    nominal = ctx.fastener_order
    n_bins = ctx.table.signal.n_revs
    # on a wheel with a flat every integer order of its comb is a line: orders 4 and 8 pass for a fastener
    # line at 3.95 and its second harmonic, and the scale read from them (+1.3 %) moves every polygon off
    lines = [ln for ln in (*ctx.table.others, *ctx.table.candidates)
             if not (round(ln.order) in ctx.comb_orders and abs(ln.order - round(ln.order)) * n_bins <= 1.0)]
    near = [ln for ln in lines if abs(ln.order / nominal - 1.0) <= FASTENER_WINDOW and ln.snr >= FASTENER_MIN_SNR]
    refs = [
        (ln, [(h.order, h.snr) for h in lines
              if abs(h.order / (2.0 * ln.order) - 1.0) <= 0.01 and h.snr >= FASTENER_HARMONIC_SNR])
        for ln in near
    ]
    if track_period_m is not None:  # a comb line, or one within a few bins of it (their peaks pull each other)
        refs = [r for r in refs
                if abs(r[0].order - nearest_harmonic(r[0].order, ctx.radius_m, track_period_m)[1]) * n_bins
                > _COMB_CLEAR_BINS]
    return sorted((r for r in refs if r[1]), key=lambda r: -r[0].snr)  # stable: the first of equals, as max()


def check(
    line: LineCandidate, ctx: ChannelContext, *, radius_uncertainty: float, track_period_m: float | None = None
) -> str | None:
    """The reason when the kept line is off its integer order by more than a polygon can be."""
    if line.snr < MIN_SNR or line.signal is not None:
        return None  # read from the track-cancelled record: the rail's common track is removed there
    sig = ctx.table.signal
    if sig.n_revs < 2:
        return None
    scale = distance_scale_from_fastener(ctx, sig, judged=line.order, track_period_m=track_period_m)
    if scale is None:
        return None  # the speed's own uncertainty: already the candidate tolerance
    e, sigma_e = scale
    n = line.nearest
    expected = n * (1.0 + e)
    rel = math.hypot(max(radius_uncertainty, RADIUS_UNCERTAINTY), SPACING_UNCERTAINTY)
    allowance = n * rel + SIGMA_K * math.hypot(order_sigma(line.snr, sig.n_revs), n * sigma_e)
    lo = hi = expected
    where = f"{expected:.3f} with the distance scale of the fastener line"
    if ctx.given_speed_ratio is not None:
        # the spacing was not given: the fastener line's scale holds if the track has that spacing,
        # the given speed's if the speed is right; a polygon lies at either, or between (both a little off)
        at_given = n * ctx.given_speed_ratio
        lo, hi = min(expected, at_given), max(expected, at_given)
        if hi - lo >= 0.0005:  # the two scales apart at the precision shown
            where = (f"{lo:.3f}-{hi:.3f} between the distance scales of the fastener line at a "
                     "spacing not given and of the given speed")
    if max(lo - line.order, line.order - hi, 0.0) + _search_reach(sig.n_revs) <= allowance:
        return None  # wherever the fine search puts the peak, it lies within the allowance: no search
    o = precise_order(sig, line.order)
    off = max(lo - o, o - hi, 0.0)
    if off <= allowance:
        return None
    wavelength_mm = 1e3 * 2.0 * math.pi * ctx.radius_m / (o / (1.0 + e))
    drift = 360.0 * (o - min(max(o, lo), hi))  # against the nearest place a polygon may lie
    return (
        f"fixed to the track, not to the wheel: a steady line at order {o:.3f}, {off:.3f} from "
        f"where a polygon of order {n} lies ({where}; a "
        f"polygon may be {allowance:.3f} off); its phase drifts {drift:+.0f} deg per wheel revolution, i.e. it "
        f"is locked to the distance run: a wavelength of {wavelength_mm:.2f} mm along the track (rail "
        "corrugation?); to confirm across recordings, the same wavelength at the same place of the route on "
        "other wheels"
    )


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "sized_line", check, "a steady line off its integer order by more than the radius allows (a wavelength on the track)", order=90,
    needs=("radius_uncertainty", "track_period_m"),
)
