"""``fastener``: the fastener (sleeper) passing line and its harmonics.

Why a round wheel makes it: the rail's support stiffness varies with the
fastener spacing ``l_s``, so every wheel is excited at ``v / l_s``, order
``2 pi R / l_s`` (4.45 for R = 0.46 m, l_s = 0.65 m) and its harmonics; these
are not integers.

Triggers: a line at order 8.89 (harmonic 2) nearer the harmonic than order 9.
Does not: a line at order 9.00 (nearer the integer), or a line on a harmonic that stands more
than :data:`STANDS_OUT` times over the fundamental (a polygon on the harmonic: the fastener's
own harmonics fall off, or rise a few times near a resonance); nor, where the channel shows no
line of the comb but this one away from integer orders (a track whose supports barely modulate the
rail, or a spacing other than the one in force), a line :data:`UNSEEN_MARGIN_DB` over the mean of
the comb's harmonics beside it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from polywheel._settings import at_least, part_settings, setting
from polywheel.detect.candidates import LineCandidate
from polywheel.detect.lines import NON_INTEGER_MIN_TOLERANCE_BINS
from polywheel.detect.orders import order_tolerance
from polywheel.detect.rules._rule import Rule
from polywheel.detect.rules.track_period import comb_neighbours

if TYPE_CHECKING:
    from polywheel.detect.evidence import ChannelContext

CODE = "fastener"


@part_settings("rules.fastener")
class Settings:
    """``[analysis.rules.fastener]``."""

    harmonics: int = setting(8, flat="fastener_harmonics", check=at_least(0),
                             doc="How many harmonics of the fastener passing order to exclude.")


def fastener_harmonic(
    order: float, fast_orders: np.ndarray, tolerance: float, integer_offset: float = math.inf
) -> int | None:
    """Index of the fastener harmonic ``order`` is, or ``None``.

    The nearest harmonic must lie within ``tolerance`` and nearer than the
    integer order the line could otherwise be (``integer_offset`` away; a
    line away from integer orders has none to compete with).
    """
    d_fast = np.abs(fast_orders - order) if fast_orders.size else np.array([np.inf])
    k = int(np.argmin(d_fast))
    if d_fast[k] <= tolerance and d_fast[k] < integer_offset:
        return k
    return None


def reason(k: int, fast_orders: np.ndarray) -> str:
    return f"fastener passing (harmonic {k + 1} of order {fast_orders[0]:.2f})"


def matching_tolerance(line: LineCandidate, ctx: ChannelContext, *, radius_uncertainty: float,
                       speed_uncertainty: float, order_tolerance_bins: float, max_order_tolerance: float) -> float:
    """The window ``line`` is matched to a fastener harmonic in: its tolerance, less the part the
    radius uncertainty adds.

    The fastener line's frequency is the speed over the spacing, whatever the wheel's size, so on the
    order axis of the radius given it sits at ``k 2 pi R / l_s`` to the speed's uncertainty, while a
    worn wheel's polygon moves off its order by the radius error: order 22 of a 0.45 m wheel read
    with 0.46 m lies at 22.49, inside a window widened by a radius uncertainty of 0.6 % around the
    fifth fastener harmonic at 22.23, and outside the speed's.
    """
    if radius_uncertainty <= 0:
        return line.tolerance
    resolution = ctx.table.spectrum.resolution
    as_given = order_tolerance(line.order, order_resolution=resolution, speed_uncertainty=speed_uncertainty,
                               resolution_bins=order_tolerance_bins, max_tolerance=max_order_tolerance)
    return min(line.tolerance, max(as_given, NON_INTEGER_MIN_TOLERANCE_BINS * resolution))


#: The analysis settings :func:`matching_tolerance` reads (``needs`` of this rule and of ``non_integer``).
TOLERANCE_NEEDS = ("radius_uncertainty", "speed_uncertainty", "order_tolerance_bins", "max_order_tolerance")


#: A line on a fastener harmonic (the 2nd or higher) more than this many times the fastener line's
#: fundamental in the same channel stands out of the comb: it is not the fastener's. On one-wheel
#: files of the simulator and the independent generator the fastener's own harmonics reached 4.9x
#: the fundamental, and polygons that sat on a harmonic 1.5-83x
#: (``benchmarks/history/2026-12-25-single10.md``).
STANDS_OUT = 10.0
#: Where the channel shows no line of the comb but this one (no fundamental, no other harmonic away
#: from integer orders), a line on the 2nd or a higher harmonic this far (dB) over the mean of the
#: harmonics beside it (read outside its main lobe) is no fastener line. Chosen on the one-wheel
#: files (``benchmarks/history/2026-12-25-hum12.md``): of the lines the rule took
#: there with no fundamental seen, the fastener's own stood at most 9.0 dB over their neighbours
#: (indep), the polygons 20.6-35.1 dB (chain4, whose track shows no fastener line); chosen on two
#: families and scored on the third, each rotation keeps every fastener line and frees every
#: polygon, and 14 dB (5x) is the middle of the interval that does on all three.
UNSEEN_MARGIN_DB = 14.0


def fundamental_amplitude(ctx: ChannelContext) -> float | None:
    """The amplitude (m/s²) of this channel's line at the fastener order, or ``None`` when none is seen."""
    if not ctx.fast_orders.size:
        return None
    f0 = float(ctx.fast_orders[0])
    near = [c.amplitude for c in (*ctx.table.candidates, *ctx.table.others) if abs(c.order - f0) <= c.tolerance]
    return max(near) if near else None


def check(line: LineCandidate, ctx: ChannelContext, cfg: Settings, **tolerance_settings: float) -> str | None:
    """The reason when ``line`` is nearer a fastener harmonic than its integer order, else ``None``.

    ``cfg.harmonics`` is already in ``ctx.fast_orders`` (the harmonics searched); the line is matched
    within :func:`matching_tolerance` (``tolerance_settings``: :data:`TOLERANCE_NEEDS`). A line on the
    2nd or a higher harmonic more than :data:`STANDS_OUT` times the fundamental seen in the channel
    is no fastener line.
    """
    tolerance = matching_tolerance(line, ctx, **tolerance_settings)
    k = fastener_harmonic(line.order, ctx.fast_orders, tolerance, abs(line.order - line.nearest))
    if k is None:
        return None
    if k >= 1:
        a0 = fundamental_amplitude(ctx)
        if a0 is not None and line.amplitude > STANDS_OUT * a0:
            return None
        alone = a0 is None and not _comb_seen_elsewhere(ctx, k)
        if alone and _over_its_neighbours_db(line, ctx, k, tolerance) > UNSEEN_MARGIN_DB:
            return None
    return reason(k, ctx.fast_orders)


def _comb_seen_elsewhere(ctx: ChannelContext, k: int) -> bool:
    """Whether the channel shows a line away from integer orders on another harmonic of the fastener comb than
    ``k + 1`` (a comb whose fundamental is under the floor, e.g. at metro speeds under the P2 resonance, still
    shows its harmonics; a line on an integer order there may be the wheel's own, its polygon's harmonic)."""
    return any(abs(c.order - float(h)) <= c.tolerance
               for j, h in enumerate(ctx.fast_orders) if j != k for c in ctx.table.others)


def _over_its_neighbours_db(line: LineCandidate, ctx: ChannelContext, k: int, tolerance: float) -> float:
    """How far (dB) ``line``, on fastener harmonic ``k + 1``, stands over the mean of harmonics ``k`` and ``k + 2``
    in its channel's order spectrum (``-inf`` when neither can be read beside it)."""
    around = comb_neighbours(ctx.table.spectrum, float(ctx.fast_orders[0]), k + 1, tolerance, line.order)
    if around is None or not around > 0:
        return -math.inf
    return 20.0 * math.log10(max(line.amplitude, 1e-300) / around)


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "line", check, "fastener passing line and its harmonics", order=30,
    settings=Settings, needs=TOLERANCE_NEEDS,
)
