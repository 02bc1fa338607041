"""``track_fixed``: a line fixed to the track, seen by the axles of one rail one after the other.

Why a round wheel makes it: rail corrugation over the whole record or any
periodic track feature at spatial wavenumber ``k = o / R`` reaches the axle at
along-track position ``p_j`` with the phase ``k p_j``; every wheel of the rail
sees it, with (nearly) the same amplitude. A polygon's phase is its own on each wheel.

Two cases, one signature:

- **measured positions** (three or more axle boxes of a rail, positions
  measured from the data, :func:`polywheel.detect.geometry.axles.measure_axle_positions`):
  the line amplitudes ``Y_j exp(-i o p_j / R)`` agree in phase, the largest
  within ``track_line_amplitude_ratio`` of the smallest and the phases within
  ``track_line_phase_tolerance`` of their mean. The leading and trailing axles
  of a bogie respond a little differently and the delays carry a few mm of
  error (0.3 rad at order 25 for 5 mm): on the simulator's car, corrugation at
  orders 6-25, 200-350 km/h and two vehicle geometries gave amplitude ratios up
  to 1.9 and phases within 0.45 rad of the mean, hence the defaults 2.5 and
  0.6 rad. Orders read from the track-cancelled record are left out (the
  common track is already removed there).

  The measured positions carry their own error: an axle placed ``dx`` off
  moves the predicted phase of order ``n`` by ``n dx / R`` (17 mm at order 17
  on a 0.44 m wheel: 0.65 rad, beyond the 0.6 rad alone). The record states
  that error as ``RecordEvidence.axle_position_uncertainty_m`` ``U``: the
  spread of the wheelbases and bogie-centre distances the positions give
  (each a difference of two positions, four of one length on a car), a bound
  on a position's error rather than its standard deviation, so it is used
  once (no extra factor): the tolerance is ``hypot(0.6, n U / R)``, the two
  independent shares added in quadrature. Past ``MAX_POSITION_PHASE_RAD``
  (1 rad: a tolerance of 1.17 rad, about a third of the circle each side of
  the mean) four independent polygon phases would pass too often for the test
  to tell them from a track line; there the positions are "not known at this
  order" (:func:`positions_known`). ``rail_common``'s criteria then judge
  every line this test did not place on the track.
- **two axles of a bogie** (nominal wheelbase ``b``): the trailing axle sees
  the profile ``b`` later, ``Y_rear = Y_front exp(-i n b / R)``, matched within
  ``track_line_tolerance``, unless another axle box of that rail in the
  record (same radius) carries the line under ``1 / track_line_amplitude_ratio``
  of the pair's weaker one: the track reaches every wheel of the rail, and two
  polygons of one order pass the pair test by chance (equal amplitudes: about
  one pair in nine).

Wheels worn to unequal radii (within :func:`~polywheel.detect.grouping.same_radius`) read one track
wavelength ``L`` at unequal orders ``2 pi R_j / L``; both cases read each wheel's line at its own order
of that wavelength (:func:`same_wavelength_orders`), not at one order number on every wheel (whose
phases drift apart over the record: issue 22, worn radii).

Triggers: the same order-12 line with those phases on both axles of a rail.
Does not: order-12 polygons of independent phases on the two wheels.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from polywheel._settings import Unmet, part_settings, positive_number, setting
from polywheel.detect.evidence import RecordEvidence, exclude_order, in_phase_and_alike
from polywheel.detect.findings import ChannelFindings
from polywheel.detect.geometry.axles import MIN_AXLES
from polywheel.detect.grouping import group_channels, same_radius
from polywheel.detect.rules._rule import Rule
from polywheel.detect.signal_reads import add_reads, lines_at
from polywheel.io.recording import WheelPosition

CODE = "track_fixed"



def _amplitude_ratio(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 1.0:
        raise ValueError(f"{name} must be >= 1, was {value!r}")
    return float(value)


@part_settings("rules.track_fixed")
class Settings:
    """``[analysis.rules.track_fixed]``: also read by ``common_mode`` and ``rail_common``."""

    pair_tolerance: float = setting(
        0.35, flat="track_line_tolerance", check=positive_number,
        doc="How close (|Y_rear / Y_front - exp(-i n b / R)|) a pair of one rail must be to the track signature.",
    )
    phase_tolerance: float = setting(
        0.6, flat="track_line_phase_tolerance", check=positive_number,
        doc="A line on >= 3 axle boxes of a rail whose phases, the axle delays removed, lie within this many "
        "radians of their mean is fixed to the track (rail corrugation); also the in-phase test of common_mode.",
    )
    amplitude_ratio: float = setting(
        2.5, flat="track_line_amplitude_ratio", check=_amplitude_ratio,
        doc="... provided its largest amplitude is within this factor of its smallest (a polygon towers "
        "over its cross-talk on the other wheels).",
    )
#: Distance scales of the channels of a rail must agree within this (absolute) to compare phases.
_SCALE_TOLERANCE = 1e-6
#: The phase test means something while the positions' error moves a line's phase by at most this (rad).
MAX_POSITION_PHASE_RAD = 1.0


def position_phase_error(order: float, radius_m: float, scale: float, uncertainty_m: float) -> float:
    """Phase error (rad) of order ``order``'s line predicted from axle positions off by ``uncertainty_m``.

    Parameters
    ----------
    order : float
        The line's order (per wheel revolution).
    radius_m : float
        Rolling radius (m).
    scale : float
        Used / given distance scale of the channels (1 when the speed was not corrected).
    uncertainty_m : float
        ``RecordEvidence.axle_position_uncertainty_m``.

    Returns
    -------
    float
        ``|order scale| uncertainty_m / radius_m``.
    """
    return abs(order * scale) * uncertainty_m / radius_m


def phase_tolerance(base_rad: float, position_error_rad: float) -> float:
    """The phase test's tolerance (rad): the lines' own spread and the positions' error in quadrature."""
    return float(np.hypot(base_rad, position_error_rad))


def positions_known(evidence: RecordEvidence, names: Sequence[str], order: float) -> bool:
    """Whether the phases of order ``order`` on the axle boxes ``names`` can be predicted from measured positions.

    Every one of ``names`` has a measured position and those positions' error
    moves the line's phase by at most :data:`MAX_POSITION_PHASE_RAD`.
    """
    if not names or any(n not in evidence.axle_positions for n in names):
        return False
    scales = [s for n in names if n in evidence.channels and (s := evidence.channels[n].distance_scale) is not None]
    scale = float(scales[0]) if scales else 1.0
    radius = max(float(evidence.radii[n]) for n in names)
    error = position_phase_error(order, radius, scale, evidence.axle_position_uncertainty_m)
    return error <= MAX_POSITION_PHASE_RAD


def _rail_scale(names: Sequence[str], evidence: RecordEvidence) -> float | None:
    """The one distance scale of the rail's channels, or None when their orders or scales differ."""
    radii = [float(evidence.radii[n]) for n in names]
    given = [evidence.channels[n].distance_scale for n in names]
    scales = [s for s in given if s is not None]
    if not same_radius(radii) or len(scales) < len(given) or np.ptp(scales) > _SCALE_TOLERANCE:
        return None  # orders differ from wheel to wheel, or the distances are not one scale of the measured ones
    return float(scales[0])


def _measured_orders(names: Sequence[str], evidence: RecordEvidence, orders: Sequence[int]) -> dict[int, float]:
    """Of ``orders``, those the phases can judge on the rail ``names``, each with the mean refined order
    its line is read at (not read from the track-cancelled record; positions known at that order)."""
    ev = evidence.channels
    judged: dict[int, float] = {}
    for n_ord in orders:
        if any(n_ord <= ev[n].cancelled_max_order for n in names):
            continue
        refined = [ev[n].refined_orders[n_ord] for n in names if n_ord in ev[n].refined_orders]
        if refined and positions_known(evidence, names, n_ord):
            judged[n_ord] = float(np.mean(refined))
    return judged


def same_wavelength_orders(order: float, radii: Sequence[float] | np.ndarray) -> np.ndarray:
    """The order on each wheel of ``radii`` of one track wavelength, ``order`` its mean over them.

    A line fixed to the track (wavelength ``L``) is at order ``2 pi R_j / L`` on wheel ``j``: wheels
    of worn, unequal radii read it at unequal orders, and a line read at one order on each drifts in
    phase by ``2 pi dn N`` over a record of ``N`` revolutions (``dn = n dR / R``: 1.7 rad at order 24
    and ``dR`` 1.7 mm over 17 revolutions). At equal radii every wheel reads ``order`` itself.
    """
    r = np.asarray(radii, dtype=float)
    if float(np.ptp(r)) == 0.0:
        return np.full(r.size, float(order))
    return float(order) * r / float(np.mean(r))


def _wavelength_orders(names: Sequence[str], evidence: RecordEvidence,
                       judged: Mapping[int, float]) -> dict[int, np.ndarray]:
    """Order -> the order each wheel of ``names`` reads its track wavelength at (:func:`same_wavelength_orders`)."""
    radii = np.array([float(evidence.radii[n]) for n in names])
    return {n_ord: same_wavelength_orders(o, radii) for n_ord, o in judged.items()}


def _box_reads(names: Sequence[str], at: Mapping[int, np.ndarray]) -> dict[str, list[float]]:
    """Channel -> the orders it is read at, order ``n`` on ``names[j]`` at ``at[n][j]`` (no order: none)."""
    return {n: [float(orders[j]) for orders in at.values()] for j, n in enumerate(names)} if at else {}


def _read_lines(
    evidence: RecordEvidence, names: Sequence[str], at: Mapping[int, np.ndarray]
) -> dict[str, dict[int, complex]]:
    """Channel -> order -> its complex line, order ``n`` read on channel ``names[j]`` at ``at[n][j]``
    (:func:`polywheel.detect.signal_reads.lines_at`: read before the rules where :func:`reads` planned it)."""
    read = lines_at(evidence, _box_reads(names, at))
    return {n: {n_ord: read[n][float(orders[j])] for n_ord, orders in at.items()} for j, n in enumerate(names)}


def phase_reads(names: Sequence[str], evidence: RecordEvidence, orders: Sequence[int]) -> dict[str, list[float]]:
    """Channel -> the orders :func:`delay_removed_lines` reads it at to judge ``orders`` on the rail ``names``
    by the phases (as :func:`own_phases` and :func:`apply_measured` do; none where they cannot judge)."""
    if not names or any(n not in evidence.axle_positions for n in names) or _rail_scale(names, evidence) is None:
        return {}
    return _box_reads(names, _wavelength_orders(names, evidence, _measured_orders(names, evidence, orders)))


def delay_removed_lines(
    names: Sequence[str], evidence: RecordEvidence, judged: Mapping[int, float], scale: float, base_rad: float
) -> dict[int, tuple[np.ndarray, float]]:
    """Order -> (the line amplitudes ``Y_j exp(-i o_j p_j / R_j)`` of the rail ``names``, the phase test's tolerance).

    A track line's are in phase; ``judged`` is :func:`_measured_orders`' map, ``scale`` the rail's
    distance scale, ``base_rad`` the lines' own phase spread (``phase_tolerance`` of the settings).
    Each wheel's line is read at the order of one track wavelength on that wheel
    (:func:`same_wavelength_orders`: the judged order itself where the radii are equal).
    """
    positions = evidence.axle_positions
    radii = np.array([float(evidence.radii[n]) for n in names])
    at = _wavelength_orders(names, evidence, judged)
    lines = _read_lines(evidence, names, at)
    out = {}
    for n_ord, o in judged.items():
        z = np.array([lines[n][n_ord] * np.exp(-1j * o_j * scale * positions[n] / r)
                      for n, r, o_j in zip(names, radii, at[n_ord], strict=True)])
        error = position_phase_error(o, float(radii.max()), scale, evidence.axle_position_uncertainty_m)
        out[n_ord] = (z, phase_tolerance(base_rad, error))
    return out


def own_phases(names: Sequence[str], evidence: RecordEvidence, order: int, base_rad: float) -> bool:
    """Whether order ``order``'s lines on the rail ``names`` have phases of their own, not the track's.

    True when the axle positions are measured well enough at this order and, the delays removed, a
    phase lies beyond the widest tolerance the test means something at (``hypot(base_rad,
    MAX_POSITION_PHASE_RAD)``, 1.17 rad at the default 0.6): measured positions can be biased beyond
    their spread, so a line between the test's tolerance and that bound is neither the track's by its
    phases nor shown to be the wheels'.
    """
    if not names or any(n not in evidence.axle_positions for n in names):
        return False
    scale = _rail_scale(names, evidence)
    judged = _measured_orders(names, evidence, [order]) if scale is not None else {}
    if not judged or scale is None:
        return False
    z, _ = delay_removed_lines(names, evidence, judged, scale, base_rad)[order]
    return not in_phase_and_alike(z, math.inf, phase_tolerance(base_rad, MAX_POSITION_PHASE_RAD))


def _measured_rails(results: list[ChannelFindings], evidence: RecordEvidence) -> Iterator[tuple[str, list[str], float]]:
    """The rails the measured-positions case judges: ``(side, its axle boxes, their distance scale)``."""
    positions = evidence.axle_positions
    if not positions:
        return
    reported = {c.channel for c in results}
    names_with = [n for n in positions if n in reported and n in evidence.channels]
    for side, names in group_channels(names_with, evidence.positions, "rail").items():
        if len(names) >= MIN_AXLES and (scale := _rail_scale(names, evidence)) is not None:
            yield str(side), names, scale


def apply_measured(
    results: list[ChannelFindings], evidence: RecordEvidence, cfg: Settings
) -> list[ChannelFindings]:
    """The measured-positions case: every axle box of a rail in phase once the axle delays are removed."""
    by_name = {c.channel: c for c in results}
    for side, names, scale in _measured_rails(results, evidence):
        reported = sorted({o.order for n in names for o in by_name[n].orders})
        judged = _measured_orders(names, evidence, reported)  # the rest: rail_common judges them
        if not judged:
            continue
        for n_ord, (z, tolerance) in delay_removed_lines(names, evidence, judged, scale, cfg.phase_tolerance).items():
            if not in_phase_and_alike(z, cfg.amplitude_ratio, tolerance):
                continue
            axles = ", ".join(str(p.axle) for n in names if (p := evidence.positions[n]) is not None)
            reason = (
                "fixed to the track (rail corrugation or another periodic feature): the same line, "
                f"in phase after the axle delays, on axles {axles} of the {side} rail"
            )
            exclude_order(by_name, names, n_ord, reason, rule=CODE, order_estimate=round(judged[n_ord], 3))
    return [by_name[c.channel] for c in results]


def _missing_on_rail(
    evidence: RecordEvidence, pos: dict[str, Any], pair: tuple[str, str], order: int, weakest: float
) -> bool:
    """Whether another axle box of the pair's rail (same radius) shows order ``order`` under ``weakest`` (m/s²).

    The track is seen by every wheel of the rail with nearly the same amplitude; a line on one bogie's pair
    that the other axles of its rail do not carry is the pair's own (two polygons of one order whose
    phases happen to differ by the wheelbase lag: about one pair in nine at equal amplitudes).
    """
    p0 = pos[pair[0]]
    r0 = float(evidence.radii[pair[0]])
    for m, pm in pos.items():
        if m in pair or pm is None or pm.side != p0.side or m not in evidence.channels:
            continue
        line = evidence.channels[m].lines.get(order)
        if line is not None and same_radius((r0, float(evidence.radii[m]))) and abs(line[0]) < weakest:
            return True
    return False


def _pair_lines(
    evidence: RecordEvidence, front: str, rear: str, orders: Sequence[int], wheelbase: float
) -> dict[int, tuple[complex, complex, complex]]:
    """Order ``n`` -> ``(Y_front, Y_rear, exp(-i k b))`` on an axle pair of one rail, ``k`` the track's wavenumber.

    At equal radii the lines are the evidence's own (``k = n / R``); worn, unequal radii put one track
    wavelength at unequal orders on the two wheels (:func:`same_wavelength_orders`), so each line is
    read off its wheel's angle signal at its own order of that wavelength (:func:`_read_lines`).
    """
    r_f, r_r = float(evidence.radii[front]), float(evidence.radii[rear])
    ev = evidence.channels
    if r_f == r_r:
        return {n: (ev[front].lines[n][0], ev[rear].lines[n][0], complex(np.exp(-1j * n * wheelbase / r_f)))
                for n in orders}
    at = {n: same_wavelength_orders(n, (r_f, r_r)) for n in orders}
    lines = _read_lines(evidence, (front, rear), at)
    return {n: (lines[front][n], lines[rear][n], complex(np.exp(-1j * float(at[n][0]) * wheelbase / r_f)))
            for n in orders}


def _bogie_pairs(results: list[ChannelFindings], evidence: RecordEvidence) -> Iterator[tuple[str, str, WheelPosition]]:
    """The two-axle case's pairs: ``(front box, rear box, front's position)``, both axles of one rail in a
    bogie, of one radius (:func:`~polywheel.detect.grouping.same_radius`)."""
    pos = {c.channel: evidence.positions.get(c.channel) for c in results}
    for front, pf in pos.items():
        if pf is None or pf.axle % 2 == 0:
            continue
        rear = next(
            (m for m, pm in pos.items() if pm is not None and pm.axle == pf.axle + 1 and pm.side == pf.side),
            None,
        )
        if rear is not None and same_radius((float(evidence.radii[front]), float(evidence.radii[rear]))):
            yield front, rear, pf


def _common_orders(by_name: Mapping[str, ChannelFindings], front: str, rear: str) -> list[int]:
    return sorted({o.order for o in by_name[front].orders} & {o.order for o in by_name[rear].orders})


def apply_pairs(
    results: list[ChannelFindings], evidence: RecordEvidence, cfg: Settings
) -> list[ChannelFindings]:
    """The two-axle case: both axles of one rail in a bogie see the same profile ``wheelbase_m`` apart."""
    by_name = {c.channel: c for c in results}
    pos = {c.channel: evidence.positions.get(c.channel) for c in results}
    wheelbase = evidence.wheelbase_m
    for front, rear, pf in _bogie_pairs(results, evidence):
        common = _common_orders(by_name, front, rear)
        for n, (y_f, y_r, expected) in _pair_lines(evidence, front, rear, common, wheelbase).items():
            if y_f == 0:
                continue
            if abs(y_r / y_f - expected) > cfg.pair_tolerance:
                continue
            if _missing_on_rail(evidence, pos, (front, rear), n, min(abs(y_f), abs(y_r)) / cfg.amplitude_ratio):
                continue
            reason = (
                f"track irregularity (same line on axles {pf.axle} and {pf.axle + 1} "
                f"of the {pf.side} rail, {wheelbase:g} m apart)"
            )
            exclude_order(by_name, (front, rear), n, reason, rule=CODE, order_estimate=float(n))
    return [by_name[c.channel] for c in results]


def reads(results: list[ChannelFindings], evidence: RecordEvidence) -> dict[str, set[float]]:
    """Channel -> the orders :func:`apply` may read its angle signal at on ``results`` (the rule's
    ``reads``, :mod:`polywheel.detect.signal_reads`): every reported line the measured rails judge, and
    the common lines of each worn pair. A superset where the measured case takes lines out first."""
    by_name = {c.channel: c for c in results}
    wanted: dict[str, set[float]] = {}
    for _, names, _ in _measured_rails(results, evidence):
        add_reads(wanted, phase_reads(names, evidence, sorted({o.order for n in names for o in by_name[n].orders})))
    for front, rear, _ in _bogie_pairs(results, evidence):
        r_f, r_r = float(evidence.radii[front]), float(evidence.radii[rear])
        if r_f != r_r and front in evidence.channels and rear in evidence.channels:
            add_reads(wanted, _box_reads((front, rear), {n: same_wavelength_orders(n, (r_f, r_r))
                                                         for n in _common_orders(by_name, front, rear)}))
    return wanted


def apply(results: list[ChannelFindings], evidence: RecordEvidence, cfg: Settings) -> list[ChannelFindings]:
    """Both cases: measured positions on three or more axles of a rail, then the axle pairs of a bogie."""
    results = apply_measured(results, evidence, cfg)
    return apply_pairs(results, evidence, cfg)



def unplaced_reason(names: Sequence[str], positions: Mapping[str, WheelPosition | None]) -> str:
    """``"channel(s) a, b have no wheel position"`` for the channels without one, else ``""``."""
    unplaced = [n for n in names if positions.get(n) is None]
    return f"channel(s) {', '.join(unplaced)} have no wheel position" if unplaced else ""


def layout_unmet(
    code: str,
    names: Sequence[str],
    positions: Mapping[str, WheelPosition | None],
    gaps_of: Callable[[set[WheelPosition]], tuple[list[str], list[str]]],
    consequence: str,
) -> list[Unmet]:
    """The one :class:`~polywheel._settings.Unmet` of a rule that compares wheels by their places, or ``[]``.

    Parameters
    ----------
    code : str
        The rule's code.
    names, positions
        The channels and their wheel positions.
    gaps_of : callable
        ``gaps_of(placed)``: the gaps in the layout of the placed axle boxes, and the wheels they
        concern.
    consequence : str
        Follows the gaps in the reason.

    Returns
    -------
    list of Unmet
        Empty when there is no gap. A channel without a position is a gap too, named first; it
        concerns every wheel.
    """
    no_position = unplaced_reason(names, positions)
    gaps, wheels = gaps_of({p for n in names if (p := positions.get(n)) is not None})
    if no_position:
        gaps = [no_position, *gaps]
    if not gaps:
        return []
    return [Unmet(code, "; ".join(gaps) + consequence, () if no_position else tuple(wheels))]


def _rail_gaps(placed: set[WheelPosition]) -> tuple[list[str], list[str]]:
    """The rails with fewer than ``MIN_AXLES`` axle boxes and not both axles of a bogie; all their wheels."""
    gaps: list[str] = []
    wheels: list[str] = []
    top_axle = max([4, *(p.axle for p in placed)])
    for side in ("L", "R"):
        axles = sorted(p.axle for p in placed if p.side == side)
        if axles and len(axles) < MIN_AXLES and not all(a + (1 if a % 2 else -1) in axles for a in axles):
            gaps.append(f"{side} rail: only axle box {', '.join(f'{a}{side}' for a in axles)}")
            wheels.extend(f"{a}{side}" for a in range(1, top_axle + 1))
    return gaps, wheels


def requires(names: Sequence[str], positions: Mapping[str, WheelPosition | None]) -> list[Unmet]:
    """The axle boxes of each rail this rule compares (``MIN_AXLES``, or both axles of a bogie).

    One :class:`~polywheel._settings.Unmet` naming every gap, concerning the wheels of the
    rails that lack boxes (every wheel when a channel has no position).
    """
    consequence = f" (needs {MIN_AXLES} axle boxes of a rail or both axles of a bogie)"
    return layout_unmet(CODE, names, positions, _rail_gaps, consequence)


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "record", apply, "a line fixed to the track, seen by the axles of a rail", order=110,
    settings=Settings, requires=requires, reads=reads,
)
