"""``rail_common``: one order on every axle box of one rail, alike, and on the other only as cross-talk.

Why a round wheel makes it: rail corrugation (or any periodic feature of one
rail) at wavelength ``lambda`` is at the order ``2 pi R / lambda`` of every
wheel of that rail, with nearly the same size on each (they all roll over it),
and on the other rail only as cross-talk through the wheelsets. ``track_fixed``
proves it by the phases once the axle delays are removed; this rule judges
every line that test left: on a rail whose delays were not measured (short
records at low speed, where the long waves do not correlate between axles),
where they were measured too coarsely for the order's phases, and where they
were measured but the phases missed by less than the widest tolerance the
phase test means something at (``hypot(0.6, MAX_POSITION_PHASE_RAD)``, 1.17
rad; beyond it the phases are the wheels' own, and the line is kept: polygons
of one order on every wheel of a rail, fleet-wide polygonisation, are told
from the track there). Measured positions carry a bias their
spread does not show: on the independent intercity car (2.56 m wheelbase,
19 m bogie centres) both wheelbases read 3 cm long, so the spread of the four
lengths says 1 cm while the inner axles are 4 cm off, 0.9 rad at order 10,
beyond the phase test's tolerance; the track's line was then stated on every
wheel of the rail.

Why polygons do not make that pattern: the two wheels of a wheelset are turned
together on the lathe and turn together on the track at one speed, so what
polygonises one (the lathe's chuck, a wheelset resonance at a fixed frequency,
the same braking) acts on both. An order on every wheel of one side of the car
and on no wheel of the other side needs a cause of one side on every wheelset
at once. The rule asks for that pattern in full: at least ``MIN_AXLES`` live
axle boxes on the rail, the order reported on every one of them, their sizes
within ``track_line_amplitude_ratio`` of each other (the leading and trailing
axles of a bogie respond differently to one input: ``track_fixed``'s bound),
every wheelset's other wheel analysed, none of them reporting the order
beyond cross-talk (over the rail's smallest by less than that same ratio: the
other rail's line sits beneath the rail's own spread), and wheels whose sizes
read one track wavelength at that one whole order (``2 pi R_k / L`` within half
an order of it on every wheel, ``track_fixed.same_wavelength_orders``: worn
wheels a few mm apart, not two wheel sizes). The other rail's lines of that
order go with it, as its cross-talk.

Risk: a real polygon of one order on every wheel of one side only (say, a
side-specific wear mechanism acting on every wheelset) is excluded as the
rail's; the excluded line keeps its reason, and a fleet sees such a wheel
again on another track where the corrugation is absent.

Triggers: order 14 at 0.008 mm on 1L, 2L, 3L and 4L, nothing at 14 on the R
wheels (or at most 0.003 mm there), with no measured axle positions or with
phases that miss the track's by under 1.17 rad.
Does not: phases 1.2 rad or more off the track's on measured positions, order
14 on all eight wheels (both rails, alike: the attribution states it
``unresolved``, :func:`polywheel.detect.attribution.on_both_rails`), order 14 on three
L wheels with the fourth without it, 0.03 mm on 1L beside 0.005 mm on 2L-4L,
or the R wheels at 0.006 mm beside 0.008 mm on the L wheels.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

import numpy as np

from polywheel.detect.evidence import RecordEvidence, exclude_order
from polywheel.detect.findings import ChannelFindings
from polywheel.detect.geometry.axles import MIN_AXLES
from polywheel.detect.grouping import group_channels
from polywheel.detect.rules import track_fixed
from polywheel.detect.rules._rule import Rule
from polywheel.detect.signal_reads import add_reads

__all__ = ["CODE", "apply"]

CODE = "rail_common"
_OTHER = {"L": "R", "R": "L"}


def _rails(results: list[ChannelFindings], evidence: RecordEvidence) -> Iterator[tuple[str, list[str], list[str]]]:
    """``(side, its axle boxes, the other rail's)`` of each rail with ``MIN_AXLES`` live boxes, one an axle,
    whose every wheelset's other wheel is analysed."""
    live = [c.channel for c in results if c.channel in evidence.channels]
    rails = group_channels(live, evidence.positions, "rail")
    for side, names in rails.items():
        axles = {p.axle for n in names if (p := evidence.positions[n]) is not None}
        if len(names) < MIN_AXLES or len(axles) != len(names):
            continue
        partners = rails.get(_OTHER.get(str(side), ""), [])
        partner_axles = {p.axle for n in partners if (p := evidence.positions[n]) is not None}
        if axles <= partner_axles:  # else a wheelset whose other wheel is not seen: "absent there" is not known
            yield str(side), names, partners


def _one_wavelength_orders(names: list[str], by_name: Mapping[str, ChannelFindings],
                           evidence: RecordEvidence) -> list[int]:
    """The orders every box of ``names`` reports whose one track wavelength reads at that whole order on
    every wheel of the rail."""
    radii = [float(evidence.radii[n]) for n in names]
    common = set.intersection(*({o.order for o in by_name[n].orders} for n in names))
    return [order for order in sorted(common)
            if float(np.max(np.abs(track_fixed.same_wavelength_orders(order, radii) - order))) <= 0.5]


def reads(results: list[ChannelFindings], evidence: RecordEvidence) -> dict[str, set[float]]:
    """Channel -> the orders :func:`apply` may read its angle signal at on ``results`` (the rule's
    ``reads``: the phases of ``track_fixed.own_phases``, :mod:`polywheel.detect.signal_reads`)."""
    by_name = {c.channel: c for c in results}
    wanted: dict[str, set[float]] = {}
    for _, names, _ in _rails(results, evidence):
        add_reads(wanted, track_fixed.phase_reads(names, evidence, _one_wavelength_orders(names, by_name, evidence)))
    return wanted


def apply(results: list[ChannelFindings], evidence: RecordEvidence, cfg: track_fixed.Settings) -> list[ChannelFindings]:
    """Exclude, on every axle box of a rail, each order its wheels report alike and the other rail only as cross-talk.

    Parameters
    ----------
    results : list of ChannelFindings
        Per-channel findings so far.
    evidence : RecordEvidence
        Wheel positions and radii; a channel is live when it left evidence.
    cfg : track_fixed.Settings
        ``amplitude_ratio``: the largest size over the smallest on the rail, and the least factor by
        which the other rail's line must be under the rail's smallest.

    Returns
    -------
    list of ChannelFindings
        ``results`` with those orders moved to the excluded lines (rule ``rail_common``).
    """
    by_name = {c.channel: c for c in results}
    for side, names, partners in _rails(results, evidence):
        for order in _one_wavelength_orders(names, by_name, evidence):
            sizes = [next(o.amplitude_mm for o in by_name[n].orders if o.order == order) for n in names]
            if min(sizes) <= 0 or max(sizes) > cfg.amplitude_ratio * min(sizes):
                continue
            other = [o.amplitude_mm for n in partners for o in by_name[n].orders if o.order == order]
            if other and max(other) * cfg.amplitude_ratio > min(sizes):
                continue  # the other rail carries it beyond cross-talk: a polygon there, or both rails'
            if track_fixed.own_phases(names, evidence, order, cfg.phase_tolerance):
                continue  # measured delays, and the phases are the wheels' own, not the track's
            wheels = ", ".join(str(evidence.positions[n]) for n in names)
            elsewhere = "on none of the other rail" if not other else (
                f"on the other rail at most {max(other):.3f} mm, its cross-talk through the wheelsets")
            reason = (
                f"the {side} rail's (corrugation or another feature of that rail): order {order} on every "
                f"axle box of the rail ({wheels}, {min(sizes):.3f}-{max(sizes):.3f} mm) and {elsewhere}; "
                f"the two wheels of a wheelset do not polygonise apart on every axle"
            )
            exclude_order(by_name, names, order, reason, rule=CODE, order_estimate=float(order))
            if other:
                exclude_order(by_name, partners, order,
                              f"cross-talk of the {side} rail's line at order {order} (every axle box of that rail, "
                              f"{min(sizes):.3f}-{max(sizes):.3f} mm) through the wheelsets",
                              rule=CODE, order_estimate=float(order))
    return [by_name[c.channel] for c in results]


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "record", apply, "one order on every axle box of one rail, alike, and on the other only as cross-talk",
    order=150,
    settings=track_fixed.Settings, reads=reads,
)
