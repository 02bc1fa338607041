"""``non_integer``: a significant line away from every integer order.

Why a round wheel makes it: a polygon is periodic in the wheel's angle, so
its lines sit at integer orders; any other line comes from elsewhere
(fastener passing, a harmonic of the track period and the sidebands are
named by those rules, with their codes). A strong one gets a hint listing
the radii that would make it an integer (a worn wheel read with the nominal
radius); a line named by another rule (the track's) gets none.

Triggers: a tone at order 12.5. Does not: a polygon at order 12.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from polywheel.detect.findings import ExcludedLine
from polywheel.detect.orders import OrderSpectrum
from polywheel.detect.rules import fastener, sideband, track_period
from polywheel.detect.rules._rule import Rule

if TYPE_CHECKING:
    from polywheel.detect.evidence import ChannelContext

CODE = "non_integer"


def apply(ctx: ChannelContext, *, track_period_m: float | None = None, **tolerance_settings: float) -> list[ExcludedLine]:
    """Every line away from integer orders, named fastener passing, track period, sideband or non-integer
    (the fastener's within :func:`~polywheel.detect.rules.fastener.matching_tolerance`;
    ``tolerance_settings``: :data:`~polywheel.detect.rules.fastener.TOLERANCE_NEEDS`)."""
    out = []
    f_rev_mean = ctx.rev_rate_mean_hz
    for line in ctx.table.others:
        o = line.order
        k = fastener.fastener_harmonic(o, ctx.fast_orders, fastener.matching_tolerance(line, ctx, **tolerance_settings))
        side = sideband.check_other(line, ctx)
        period = None if k is not None else track_period.comb_reason(o, line.amplitude, ctx, track_period_m)
        if k is not None:
            reason, code = fastener.reason(k, ctx.fast_orders), fastener.CODE
        elif period is not None:
            reason, code = period, track_period.CODE
        elif side is not None:
            reason, code = side, sideband.CODE
        else:
            reason, code = f"non-integer order ({o:.2f})", CODE
        out.append(
            ExcludedLine(
                frequency_hz=round(o * f_rev_mean, 3),
                acceleration_ms2=round(line.amplitude, 4),
                reason=reason,
                order_estimate=round(o, 3),
                rule=code,
            )
        )
    return out


#: A non-integer line this many times over the floor gets the radius hint.
HINT_SNR = 20.0
#: Realistic rolling radii (m) of a worn to a new wheel, for the hint.
HINT_RADIUS_RANGE = (0.40, 0.47)
#: At most this many hints per channel.
MAX_HINTS = 3


def radius_hints(
    excluded: list[ExcludedLine],
    spec: OrderSpectrum,
    floor: np.ndarray,
    radius_m: float,
    radius_range: tuple[float, float] = HINT_RADIUS_RANGE,
) -> list[str]:
    """Warn about strong non-integer lines that another rolling radius would make integer.

    A worn wheel's radius is smaller than nominal; with the wrong radius, order
    ``n`` reads ``n R_given / R_true``. The line is *not* reported (one line can
    always be made integer by some radius); every (order, radius) pair with the
    radius in the realistic wear range ``radius_range`` is named, since one line
    cannot tell which of them is the wheel's.
    """
    out = []
    common = common_radius(excluded, spec, floor, radius_m)
    if common is not None:
        out.append(common)
    lo_r, hi_r = radius_range
    for e in excluded:
        if e.rule != CODE or e.order_estimate is None:
            continue
        o = e.order_estimate
        k = int(round(o / spec.resolution))
        if o < 1.5 or k >= floor.size or e.acceleration_ms2 < HINT_SNR * floor[k]:
            continue
        # R_true = R_given n / o within [lo_r, hi_r]  <=>  n within [o lo_r / R, o hi_r / R]
        ns = [n for n in range(max(2, math.ceil(o * lo_r / radius_m)), math.floor(o * hi_r / radius_m) + 1)]
        if not ns:
            continue
        pairs = ", ".join(f"order {n} at R = {radius_m * n / o:.3f} m" for n in ns)
        n0 = int(round(o))
        head = (
            f"it would be order {n0} if the rolling radius were {radius_m * n0 / o:.3f} m "
            f"instead of {radius_m:.3f} m (worn wheel?); "
            if n0 >= 2 and abs(o / n0 - 1.0) <= 0.05
            else ""
        )
        out.append(
            f"strong line at order {o:.2f} ({e.frequency_hz:.1f} Hz): {head}radii in {lo_r:g}-{hi_r:g} m "
            f"that make it an integer order: {pairs} - check --wheel-radius"
        )
    return out[:MAX_HINTS]


#: Radii (m) searched for one that makes every strong line integer (metro to high-speed wheels, worn to new).
COMMON_RADIUS_RANGE = (0.35, 0.55)
#: A line is "integer" at a radius when within this many orders of one (or 0.2 % of its order): about
#: the order resolution of a few-second record.
COMMON_RADIUS_TOLERANCE = 0.02


def common_radius(
    excluded: list[ExcludedLine], spec: OrderSpectrum, floor: np.ndarray, radius_m: float
) -> str | None:
    """A warning when every strong non-integer line (two or more) would be integer at one other radius.

    A wrong rolling radius moves every polygon line off its integer order by
    the same factor ``R_given / R_true``; two lines whose orders share that
    factor point to one radius. Lines that are harmonics of one another (one
    family, e.g. an unnamed support line) are counted once: any radius making
    the first integer makes its harmonics integer too. ``None`` when fewer than
    two independent strong lines or no radius in :data:`COMMON_RADIUS_RANGE` fits.
    """
    strong = []
    for e in excluded:
        if e.rule != CODE or e.order_estimate is None or e.order_estimate < 1.5:
            continue
        k = int(round(e.order_estimate / spec.resolution))
        if k < floor.size and e.acceleration_ms2 >= HINT_SNR * floor[k]:
            strong.append(e.order_estimate)
    independent = [o for i, o in enumerate(strong) if not any(abs(o / p - round(o / p)) < 0.01 for p in strong[:i])]
    if len(independent) < 2:
        return None
    lo, hi = COMMON_RADIUS_RANGE
    o1 = strong[0]
    fits = []
    for n in range(max(1, math.ceil(o1 * lo / radius_m)), math.floor(o1 * hi / radius_m) + 1):
        r = radius_m * n / o1
        at_r = [o * r / radius_m for o in strong]
        if all(abs(x - round(x)) <= max(COMMON_RADIUS_TOLERANCE, 0.002 * x) for x in at_r):
            fits.append((abs(r - radius_m), r, [int(round(x)) for x in at_r]))
    if not fits:
        return None
    _, r, ns = min(fits)
    listed = ", ".join(f"{o:.2f}" for o in strong)
    integers = ", ".join(str(n) for n in ns)
    return (
        f"radius: every strong line (orders {listed}) is off integer orders at the given rolling radius "
        f"{radius_m:.3f} m; at R = {r:.3f} m they are orders {integers} - check --wheel-radius"
    )


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "channel", apply, "a significant line away from integer orders", order=100,
    needs=("track_period_m", *fastener.TOLERANCE_NEEDS),
)
