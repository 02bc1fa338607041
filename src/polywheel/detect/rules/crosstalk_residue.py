"""``crosstalk_residue``: a line far weaker than a line at the same frequency on another channel.

Why a round wheel makes it: what the bogie separation (``crosstalk``) does not
tabulate or leaves as residue (through the rail from the other bogie, under
loss of contact, on another vehicle or track than the calibration's) is still
cross-talk: a line under ``crosstalk_floor_ratio`` of the strongest line at
the same frequency elsewhere, or under ``crosstalk_neighbour_ratio`` of it
when that line is on the same axle or the same rail of the same bogie (the
paths whose cross-talk is strong; along the rail at least
:data:`ALONG_RAIL_RATIO`). Lines are compared by frequency, not by
order, so that a wheel of another radius is compared at its own order; where
the radii differ and both boxes were read at one speed, by the frequency each
line's peak was measured at (:func:`measured_match`): a copy sits at its
source's frequency, a polygon of this wheel at its own order.

Triggers: 0.1 m/s² at order 20 on 1R beside 5 m/s² on 1L. Does not: 2 m/s² beside 5.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

from polywheel._settings import Unmet
from polywheel.detect.evidence import RecordEvidence
from polywheel.detect.findings import ChannelFindings, ExcludedLine, OrderFinding
from polywheel.detect.grouping import bogie_of
from polywheel.detect.order_precision import OFF_ORDER_SIGMAS, order_sigma
from polywheel.detect.rules import crosstalk
from polywheel.detect.rules._rule import Rule
from polywheel.io.recording import WheelPosition

CODE = "crosstalk_residue"
#: Lines of two channels are at the same frequency within the order tolerance, at least this (orders).
MIN_MATCH_ORDERS = 0.05
#: The ratio used instead of ``neighbour_ratio`` (when larger) for the other axle of the same rail in
#: the bogie: the wheels of one rail load one beam, and that cross-talk is large near the track's
#: resonances - the shipped calibration's own along-rail ratios reach 31 % at order 24, the
#: independent whole-car generator's 17-26 % (four vehicles and tracks, wheelbases 2.0-2.8 m). On a
#: vehicle or track the calibration is not for, the separation cannot take it off, so a line under
#: 35 % of the same line on the other axle of its rail is not told from it.
ALONG_RAIL_RATIO = 0.35


def apply(
    results: list[ChannelFindings],
    evidence: RecordEvidence,
    cfg: crosstalk.Settings,
    *,
    speed_uncertainty: float,
    radius_uncertainty: float,
    max_order_tolerance: float,
) -> list[ChannelFindings]:
    """Drop lines far weaker than a line at the same frequency on another channel of the recording."""
    pos = {c.channel: evidence.positions.get(c.channel) for c in results}
    rel = math.hypot(speed_uncertainty, radius_uncertainty)

    def near(m: str, a: OrderFinding, k: str, b: OrderFinding) -> bool:
        measured = measured_match(m, a, k, b, evidence, radius_uncertainty)
        if measured is not None:
            return measured
        f_rev = a.frequency_hz / a.order
        tol = min(max_order_tolerance, max(MIN_MATCH_ORDERS, a.order * rel)) * f_rev
        return abs(a.frequency_hz - b.frequency_hz) <= tol

    def neighbour_ratio(m: str, k: str) -> float:
        """The ratio for a line on ``m`` beside the line on ``k``."""
        pm, pk = pos[m], pos[k]
        if pm is None or pk is None or bogie_of(pm) != bogie_of(pk):
            return cfg.floor_ratio
        if pm.axle == pk.axle:
            return cfg.neighbour_ratio
        if pm.side == pk.side:
            return max(cfg.neighbour_ratio, ALONG_RAIL_RATIO)
        return cfg.floor_ratio

    out = []
    for cf in results:
        weak: list[tuple[OrderFinding, str, float]] = []
        for o in cf.orders:
            for other in results:
                if other.channel == cf.channel:
                    continue
                ratio = neighbour_ratio(cf.channel, other.channel)
                src = [p for p in other.orders
                       if near(cf.channel, o, other.channel, p) and o.acceleration_ms2 < ratio * p.acceleration_ms2]
                if src:
                    weak.append((o, other.channel, ratio))
                    break
        if weak:
            ex = tuple(
                ExcludedLine(
                    frequency_hz=o.frequency_hz,
                    acceleration_ms2=o.acceleration_ms2,
                    reason=(
                        f"cross-talk from wheel {pos.get(src_name) or src_name} "
                        f"(under {100 * ratio:.0f} % of its line)"
                    ),
                    order_estimate=float(o.order),
                    rule=CODE,
                )
                for o, src_name, ratio in weak
            )
            dropped = {id(o) for o, _, _ in weak}
            cf = replace(cf, orders=tuple(o for o in cf.orders if id(o) not in dropped), excluded=(*ex, *cf.excluded))
        out.append(cf)
    return out


def measured_match(m: str, a: OrderFinding, k: str, b: OrderFinding, evidence: RecordEvidence,
                   radius_uncertainty: float) -> bool | None:
    """Whether line ``a`` of ``m`` and ``b`` of ``k`` are at one measured frequency, where wheels of
    two sizes were read at one speed; None where that does not apply (the tolerant test decides).

    A copy of ``k``'s polygon on ``m``'s box is at ``k``'s frequency, read on ``m`` off its integer
    order (``n R_m / R_k``); a polygon of ``m`` sits on ``m``'s own order. Each line's frequency is
    its peak (the refined order) times its wheel's revolution rate: the speed is one for both and
    scales both alike, so only the peak readings' spread and the radii's uncertainty part them
    (:func:`~polywheel.detect.order_precision.order_sigma`, three sigmas). At one wheel size (the
    same revolution rate) the two lines share their integer order's frequency and the tolerant
    test stands; so does it for boxes read at different speeds (the speed then parts them too).
    """
    ea, eb = evidence.channels.get(m), evidence.channels.get(k)
    if ea is None or eb is None or float(evidence.radii[m]) == float(evidence.radii[k]):
        return None
    if not math.isclose(ea.mean_speed_kmh, eb.mean_speed_kmh, rel_tol=1e-9):
        return None
    hz = []
    for ev, o in ((ea, a), (eb, b)):
        n = int(o.order)
        refined, line = ev.refined_orders.get(n), ev.lines.get(n)
        n_revs = ev.n_revolutions
        if refined is None or line is None or line[1] <= 0 or o.acceleration_ms2 <= 0 or n_revs <= 0:
            return None
        # the peak's SNR (the line's stated acceleration over the floor): off its whole order, the
        # DFT at the order holds less of it
        sigma = order_sigma(n, o.acceleration_ms2 / line[1], n_revs, 0.0, radius_uncertainty)
        hz.append((float(refined) * ev.rev_rate_hz, sigma * ev.rev_rate_hz))
    (fa, sa), (fb, sb) = hz
    return abs(fa - fb) <= OFF_ORDER_SIGMAS * math.hypot(sa, sb)


def _requires(names: Sequence[str], positions: Mapping[str, WheelPosition | None]) -> list[Unmet]:
    """As :func:`polywheel.detect.rules.crosstalk.requires`: the other axle boxes of the bogie."""
    return crosstalk.requires(names, positions, code=CODE)


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "record", apply, "a line far weaker than the same frequency on another channel", order=140,
    settings=crosstalk.Settings, requires=_requires,
    enabled_when=crosstalk.is_enabled, needs=("speed_uncertainty", "radius_uncertainty", "max_order_tolerance"),
)
