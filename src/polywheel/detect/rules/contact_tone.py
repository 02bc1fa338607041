r"""``contact_tone``: the Hertz contact's sum, difference and third-order tones of two lines of one wheel.

Why a round wheel (at that order) makes it: the contact force ``F = F0 (1 + e)^1.5`` is not
linear in the compression ``e = a / delta0`` (over the static compression ``delta0``). Two
polygons of orders ``n`` and ``m`` that move the contact by ``a_n cos(n theta)`` and
``a_m cos(m theta)`` make, through its quadratic term ``(3/8) e^2``, a force at the orders
``n + m`` and ``|n - m|`` of ``(3/8) e_n e_m F0`` each. A force ``F_k`` added to the contact is
the roughness ``F_k / k_H`` (``k_H = 1.5 F0 / delta0``) added to the wheel's, so the tone drives
the wheel and the track like a polygon of size

``eps_2 = a_n a_m / (4 delta0)``  (orders ``n + m``, ``|n - m|``).

The third-order tones ``2n - m`` and ``2n + m`` come from the cubic term ``-(1/16) e^3``
(``(3/64) e_n^2 e_m F0``) and from the quadratic term acting on the compression of the
second-order tones (``n - m`` with ``n``, ``2n`` with ``m``). A tone's force moves the compression
at its own frequency by at most its own size (by ``-F_k / k_H`` where the wheel and the rail are
soft, by nothing where they are stiff), which adds at most ``(9/64) e_n^2 e_m F0``; together at
most ``(3/16) e_n^2 e_m F0``, a polygon of size

``eps_3 = a_n^2 a_m / (8 delta0^2)``  (orders ``|2n - m|``, ``2n + m``; an upper bound).

The compressions ``a`` are taken as the lines' own sizes in mm, as if the contact carried the whole
polygon: an upper bound, since the wheel and the rail follow part of it (on the simulator most of
it: see the harmonics below), which holds on a vehicle the calibration does not know. Past the
loss of contact (``e > 1``) the series grows without bound while the force is a train of pulses
whose harmonics stay under the static load: no tone is taken larger than ``F0``, the size
``delta0 / 1.5`` (:data:`MAX_TONE_FORCE`). Where several pairs make a tone at one order (orders
28, 29 and 30 make order 1 twice, as ``29 - 28`` and ``30 - 29``), their forces add, each with a
phase of its own: the sum of their sizes bounds the tone (it is reached with the polygons in phase),
and only the pairs whose lines are both stronger than the line judged count. A line is excluded
when it is at most :data:`MARGIN` times that sum. The lines are judged from the strongest
down, each against the stronger lines kept so far, so a tone never makes another: of three lines
``n``, ``m``, ``n + m`` (each one the sum or difference of the other two) the weakest goes.

Harmonics of one line (``2n``, ``3n``) are ``contact_harmonic``'s, on the force read through the
calibration's loss-of-contact line. The same upper bound for them (``a_n^2 / (8 delta0)`` at
``2n``) was tried and left out: on the simulator the contact takes far less than the whole
polygon (at order 15 and 300 km/h the calibrated harmonic is 1/11 of that bound), and a polygon's
own second harmonic, which a polygon that is not a sine carries, was excluded with it.

Why the size alone: the tone's phase is the sum of the two polygons' phases through the
vehicle's response at the tone's frequency, which is not known here (on chain4 the tones' phases
against the parents' combination spread over the whole circle). What it costs: a polygon at a
tone's order of two stronger ones of its wheel, within the margin of that tone: beside two of
0.03 mm, under 3.4 µm at ``n + m`` or ``n - m`` and 0.8 µm at ``2n - m``; beside two of 0.1 mm,
under 38 and 29 µm; never over 44 µm (the default vehicle, ``delta0`` 0.066 mm). It runs after
the cross-channel rules, so another wheel's line removed as cross-talk is not taken for one of
this wheel's.

The margin, 1, is the bound's own value, not fitted. ``benchmarks/single_channel_families.py
rotate`` chooses it on two generator families and scores it on the third, with records of three
adjacent polygons (each the ``2n - m`` of the others) to price it: held out, the simulator and the
independent model get 1, chain4 1.5 (F1 0.913, 0.959 and 0.908 held out; with the largest pair
alone instead of the sum, chain4 got the rule off and 0.830: ``benchmarks/history/2026-12-25-tones11.md``,
``-beats13.md``). The sizes are read through the
calibration, so a vehicle whose response differs from the calibration's reads the lines and their
tones differently. Lines at a tone's order that are no polygon read from 0.07 x the size up on
chain4 (nonlinear Hertz contact, integrated in time; most under 1) and from 0.24 x up on the
simulator's wheelset model (the shipped calibration reads its polygons 0.6-0.7 x, its tones large);
true polygons there read from 1.03 x up on chain4 but one at 0.32 x, 0.58 and 0.70 x and then from
1.9 x up on the independent model (which makes no tones), from 2.2 x up on the simulator.

Static compression ``delta0``: the calibration's vehicle
(:func:`polywheel.detect.rules.contact_harmonic.static_compression`).

Triggers: order 15 at 0.03 mm beside orders 7 (0.15 mm) and 8 (0.5 mm) of the same channel
(the tone 0.044 mm, the largest). Does not: order 15 at 0.03 mm beside 7 and 8 of 0.05 mm each
(``eps_2`` 0.0095 mm), order 15 as strong as order 7, order 14 beside order 7 (a harmonic), or
order 18 at 0.06 mm beside 19 and 20 of 0.17 and 0.3 mm (over the largest tone).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from polywheel.detect.evidence import RecordEvidence, exclude_order
from polywheel.detect.findings import ChannelFindings, OrderFinding
from polywheel.detect.rules._rule import Rule
from polywheel.detect.rules.contact_harmonic import static_compression

__all__ = ["CODE", "MARGIN", "MAX_TONE_FORCE", "apply", "tone_kind", "tone_size_mm", "tones_of"]

CODE = "contact_tone"
#: A line is a tone when at most this many times the tone's predicted size (0: the rule is off).
MARGIN = 1.0
#: The largest tone force over the static load: past the loss of contact the force is a train of
#: pulses, whose harmonics stay under the static load (the expansion would grow without bound).
MAX_TONE_FORCE = 1.0


def tone_kind(order: int, n: OrderFinding, m: OrderFinding) -> int | None:
    """2 when ``order`` is the sum or difference of the lines' orders, 3 when it is ``|2n - m|`` or
    ``2n + m``, else ``None``."""
    if order in (n.order + m.order, abs(n.order - m.order)):
        return 2
    if order in (abs(2 * n.order - m.order), 2 * n.order + m.order):
        return 3
    return None


def tone_size_mm(order: int, n: OrderFinding, m: OrderFinding, delta0_mm: float) -> float | None:
    """The size (mm) of the contact's tone at ``order`` from the lines ``n`` and ``m`` (distinct
    orders), or ``None`` when ``order`` is none of their second- or third-order tones."""
    kind = tone_kind(order, n, m)
    if kind is None:
        return None
    size = _second_order_mm(n, m, delta0_mm) if kind == 2 else _third_order_mm(n, m, delta0_mm)
    return min(size, MAX_TONE_FORCE * delta0_mm / 1.5)


def _second_order_mm(n: OrderFinding, m: OrderFinding, delta0_mm: float) -> float:
    """``eps_2``: the size of the sum or difference tone of ``n`` and ``m`` (mm, uncapped)."""
    return n.amplitude_mm * m.amplitude_mm / (4.0 * delta0_mm)


def _third_order_mm(n: OrderFinding, m: OrderFinding, delta0_mm: float) -> float:
    """``eps_3``: the bound on the tones ``|2n - m|`` and ``2n + m`` (mm, uncapped)."""
    return n.amplitude_mm**2 * m.amplitude_mm / (8.0 * delta0_mm**2)


def _pairs(kept: Sequence[OrderFinding]) -> Iterator[tuple[OrderFinding, OrderFinding]]:
    """Ordered pairs of distinct orders (``2n - m`` is not symmetric in ``n`` and ``m``)."""
    for x in kept:
        for y in kept:
            if x.order != y.order:
                yield x, y


def _contributions(line: OrderFinding, kept: Sequence[OrderFinding],
                   delta0_mm: float) -> list[tuple[float, str, OrderFinding, OrderFinding]]:
    """``(size mm, kind, n, m)`` of every tone at ``line``'s order of two lines of ``kept`` that are
    both stronger than it.

    A pair makes its sum or difference tone once (``n m`` and ``m n`` are one product of the
    contact's quadratic term), a third-order tone ``|2n - m|`` or ``2n + m`` once for each order
    of the two; where one order is both (``n = 2m``), both terms count.
    """
    out = []
    for n, m in _pairs(kept):
        if line.amplitude_mm >= min(n.amplitude_mm, m.amplitude_mm):
            continue
        if n.order > m.order and line.order in (n.order + m.order, n.order - m.order):
            out.append((_second_order_mm(n, m, delta0_mm), "sum or difference", n, m))
        if line.order in (abs(2 * n.order - m.order), 2 * n.order + m.order):
            out.append((_third_order_mm(n, m, delta0_mm), "third-order", n, m))
    return out


def _explained(line: OrderFinding, kept: Sequence[OrderFinding], delta0_mm: float, margin: float) -> str | None:
    """The reason when ``line`` is within ``margin`` of the contact's tone at its order from the
    lines of ``kept`` stronger than it, else ``None``.

    Every pair that makes a tone at the line's order adds to it, each with a phase of its own: the
    sum of their sizes bounds the tone (the triangle inequality), and no tone is taken larger than
    the static load's force (:data:`MAX_TONE_FORCE`).
    """
    parts = _contributions(line, kept, delta0_mm)
    if not parts:
        return None
    size = min(sum(p[0] for p in parts), MAX_TONE_FORCE * delta0_mm / 1.5)
    if line.amplitude_mm > margin * size:
        return None
    _, kind, n, m = max(parts, key=lambda p: p[0])
    more = f" and of {len(parts) - 1} more pair{'s' if len(parts) > 2 else ''} of its lines" if len(parts) > 1 else ""
    return (
        f"contact tone: order {line.order} is the Hertz contact's {kind} tone of orders {n.order} "
        f"({n.amplitude_mm:.3g} mm) and {m.order} ({m.amplitude_mm:.3g} mm) of this wheel{more}, about "
        f"{size:.3g} mm; the line is {line.amplitude_mm:.3g} mm"
    )


def tones_of(orders: Sequence[OrderFinding], delta0_mm: float, margin: float = MARGIN) -> dict[int, str]:
    """Order -> reason for each line of one channel that is the contact's tone of stronger lines
    (the sum of :func:`tone_size_mm` over the pairs that make it, both lines stronger than it).

    The lines are judged from the strongest down, against the stronger lines not judged tones
    (``margin`` 0: none is a tone).
    """
    kept: list[OrderFinding] = []
    out: dict[int, str] = {}
    if not margin > 0:
        return out
    for line in sorted(orders, key=lambda o: -o.amplitude_mm):
        reason = _explained(line, kept, delta0_mm, margin)
        if reason is None:
            kept.append(line)
        else:
            out[line.order] = reason
    return out


def apply(results: list[ChannelFindings], evidence: RecordEvidence) -> list[ChannelFindings]:
    """Exclude, on each channel, every line that is the contact's tone of two stronger lines of it.

    Parameters
    ----------
    results : list of ChannelFindings
        Per-channel findings so far (after the cross-channel rules).
    evidence : RecordEvidence
        Its calibration gives the static compression.

    Returns
    -------
    list of ChannelFindings
        ``results`` with the tones moved to the excluded lines (rule ``contact_tone``).
    """
    delta0_mm = static_compression(evidence.calibration) * 1e3
    by_name = {c.channel: c for c in results}
    for c in results:
        for order, reason in tones_of(c.orders, delta0_mm, MARGIN).items():
            exclude_order(by_name, [c.channel], order, reason, rule=CODE, order_estimate=float(order))
    return [by_name[c.channel] for c in results]


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "record", apply, "the Hertz contact's sum, difference and third-order tones of two stronger lines of one wheel",
    order=160,
)
