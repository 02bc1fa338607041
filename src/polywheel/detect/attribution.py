"""Attribution: whose polygon is each stated order line, and how sure.

After the exclusion rules (:mod:`polywheel.detect.rules`) every order still
stated on an axle box is weighed against its alternatives with the evidence
of every axle box in the file (:class:`~polywheel.detect.evidence.RecordEvidence`):

- **this wheel's polygon** against **a recorded neighbour's** (the same line,
  at the same frequency, stronger on another axle box: a low-order polygon
  travels through the frame and the rail to the other wheels of the car; a copy
  keeps the path's phase, which a mass-like path puts in or against phase,
  while a polygon of this wheel has a phase of its own: :func:`phase_lock`);
- **an unrecorded wheel's** (a neighbour on the same bogie that is not in the
  file could put this line on this axle box through the wheelset or the rail
  with a polygon of plausible size: the calibration's cross-talk ratio, never
  below :attr:`AttributionModel.min_crosstalk_ratio`);
- **noise** or a line **at the threshold** (its margin over the detection and
  size thresholds) and **a hump or the track** (a line off its integer order,
  one present over part of the record only);
- **the rail's** (a line alike on every recorded axle box of one rail, three or
  more of them: corrugation the exclusion rules leave because the other rail
  shows it too, as the wheelsets' cross-talk): stated ``unresolved`` even on the
  strongest box, naming the rail's wheels (:func:`on_its_rail`); a box analysed
  at another speed looked at other frequencies and is no witness
  (:func:`rail_witnesses`; a warning names the boxes and their speeds);
- **both rails'** (a line alike on every recorded axle box of both rails, three or more a rail:
  corrugation of both rails or the fastener line on an integer order where the axle positions are
  not known; or one order on all eight wheels, which no box can tell apart): stated ``unresolved``
  naming every wheel, its confidence at most one over their number (:func:`on_both_rails`);
- **a hump's** (a line whose peak lies more than :data:`~polywheel.detect.order_precision.OFF_ORDER_SIGMAS`
  of its read-out precision off its integer order: a mode excited by the track's long waves in a
  short record, not a polygon, whose line sits at its order): stated ``unresolved``, naming this
  wheel and those showing it (:func:`~polywheel.detect.order_precision.off_order_sigmas`);
- **the axle partner's** (a line at most :attr:`AttributionModel.copy_ratio_at`
  of the same order on the other wheel of its wheelset: the two wheels are one
  rigid body, so a polygon always shows on the partner's box, and near the
  wheelset and frame resonances at 0.2-0.7x its size): stated ``unresolved``
  whatever its probability, naming the partner (:func:`copy_of_partner`); so is a line whose
  ratio to the partner's (complex) is repeated on a wheelset of the other bogie, within
  :attr:`AttributionModel.path_match_at`: the wheelsets of a car are alike, so one path carries a
  polygon to its partner's box on each, and one ratio on two wheelsets is a polygon and its copy
  twice (:func:`shared_partner_path`);
- **not probable enough**: a line that a recorded axle box shows stronger and that is less
  probable than :attr:`AttributionModel.resolve_at`, or that none shows stronger and that is less
  probable than :attr:`AttributionModel.wheel_at` (one half: "wheel" would contradict its own
  confidence), is stated ``unresolved`` (:func:`is_improbable`).

The track's and the resonances' lines stay exclusions (their rules keep their
codes); what they leave becomes the features :data:`FEATURES` of a logistic
map to a probability (:attr:`OrderFinding.confidence`): the probability that
the line is this wheel's polygon. The map's weights and the thresholds below
were chosen on two generator families and scored on the third, in every
rotation (``benchmarks/attribution_families.py``;
``benchmarks/history/2026-12-23-attrib.md``).

Each stated order gets:

- ``attribution``: ``"wheel"``, or ``"unresolved"`` when an unrecorded wheel
  (or a channel with no wheel position) could be its source, or a recorded
  axle box shows it stronger and it is less probable than
  :attr:`AttributionModel.resolve_at` (none does: :attr:`AttributionModel.wheel_at`),
  or by the rail's and the axle partner's rules above, with ``possible_wheels``
  naming the candidates (this wheel first);
- ``confidence``: the probability above (fitted), at most ``1 / k`` for a line both
  rails', the rail's, the axle partner's or the shared path's rule states unresolved among ``k``
  named wheels (:func:`~polywheel.detect.confidence.stated_confidence`; the decisions
  use the probability). Its reliability on families it was not fitted on is in the
  benchmark history (``benchmarks/history/2026-12-24-calib6.md``);
- ``state``: ``"confirmed"``, or ``"tentative"`` for a line near a threshold
  or of middling confidence (a decision that could flip from file to file).

A line whose probability is below :attr:`AttributionModel.drop_below` is moved
to the excluded lines under the code ``attribution`` with the strongest other
axle box named; an unresolved one only when a recorded axle box shows it stronger
(an unrecorded wheel could otherwise be its source). The shipped model drops
nothing (``drop_below`` 0): by amplitudes alone a polygon travelling to a
neighbour cannot be told from the same order on that neighbour.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from polywheel.calibration.reading import calibration_order
from polywheel.detect.confidence import stated_confidence
from polywheel.detect.evidence import RecordEvidence
from polywheel.detect.findings import ChannelFindings, ExcludedLine, OrderFinding
from polywheel.detect.geometry.axles import MIN_AXLES
from polywheel.detect.grouping import RADIUS_TOLERANCE, bogie_of
from polywheel.detect.line_witnesses import (
    rail_line_boxes,
    read_witness_lines,
    wheels_by_line,
    witness_lines,
    witness_orders,
)
from polywheel.detect.order_precision import OFF_ORDER_SIGMAS, off_order_sigmas
from polywheel.detect.rules.crosstalk import crosstalk_table
from polywheel.detect.unresolved import unresolved_reasons
from polywheel.io.recording import Recording, WheelPosition

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig

__all__ = [
    "CODE",
    "FEATURES",
    "AttributionModel",
    "DEFAULT_MODEL",
    "Attributed",
    "attribute",
    "evidence_channels",
    "is_ambiguous",
    "is_alone_noise",
    "is_dropped",
    "is_improbable",
    "on_both_rails",
    "on_its_rail",
    "rail_witnesses",
    "shared_partner_path",
    "on_shared_path",
    "copy_of_partner",
    "partner_dominance",
    "line_features",
    "probability",
    "witness_boxes",
]

CODE = "attribution"
#: The evidence of one line, in the order of :attr:`AttributionModel.weights`:
#: ``size_margin`` ln(amplitude / min_amplitude_mm); ``snr_margin`` ln(line / (detection_snr x floor));
#: ``dominance`` ln(line / strongest line of the same frequency on another recorded axle box), 0 when
#: none is comparable, clipped to +-3; ``copies`` the fraction of the other comparable axle boxes
#: showing the line above detection; ``persistence`` the fraction of the record's frames holding it;
#: ``off_integer`` |refined order - order|; ``rail_alike`` the fraction of the other recorded axle boxes
#: of the same rail showing the line above detection within a factor 2 of this one (a rail's
#: corrugation); ``beside`` ln(line / the larger line one order either side on this axle box), clipped
#: to +-3 (a line beside a true polygon of the same wheel).
#: ``phase_locked`` cos(2 arg(line / the strongest stronger line of the same order on another
#: comparable axle box)), times the phase's reliability 1 - 1/SNR^2, 0 when no recorded box shows it
#: stronger: +1 when this line is in phase or in anti-phase with the stronger one (a copy through the
#: wheelset or the frame: both wheels turn together, and at these frequencies the path is
#: mass-like: bounce in phase, roll in anti-phase), -1 in quadrature, 0 on average for a polygon of
#: this wheel whose phase is its own (:func:`phase_lock`).
#: ``unrecorded`` 1 when a wheel not in the file (or, for a channel without a position, any wheel)
#: could be the line's source, else 0.
FEATURES: tuple[str, ...] = ("size_margin", "snr_margin", "dominance", "copies", "persistence", "off_integer",
                             "rail_alike", "beside", "phase_locked", "unrecorded")
_WHEELS = tuple(f"{a}{s}" for a in (1, 2, 3, 4) for s in ("L", "R"))


@dataclass(frozen=True)
class AttributionModel:
    """Weights and thresholds of the attribution (chosen by the cross-family protocol).

    Attributes
    ----------
    intercept : float
        Logistic intercept.
    weights : tuple of float
        One per :data:`FEATURES`.
    drop_below : float
        A line less probable than this is excluded (code ``attribution``).
    alone_drop_below : float
        A line that no other recorded axle box can witness (:func:`witness_boxes`: a file of one
        axle box, or boxes of other wheel sizes) is excluded (code ``attribution``) when it is less
        probable than this as this wheel's polygon (every candidate source taken as recorded): with
        nothing to compare, only its size, its margin over the noise and its shape speak, and a line
        that improbable is noise or a hump, not a polygon of any wheel (:func:`is_alone_noise`);
        0 never.
    resolve_at : float
        A kept line that a recorded axle box shows stronger is stated ``unresolved`` (with
        that wheel among ``possible_wheels``) below this probability.
    confirm_at : float
        A line at least this probable (and clear of the thresholds) is ``confirmed``.
    tentative_margin : float
        A line within this factor of the size or detection threshold is ``tentative``.
    max_polygon_mm : float
        The largest polygon an unrecorded neighbour is supposed to carry.
    min_crosstalk_ratio : float
        The cross-talk ratio to an unrecorded neighbour is taken as at least this
        (the calibration's ratios are one vehicle's; other cars carry more).
    unresolved_intercept, unresolved_scale : float
        The rescaling of the score of a line an unrecorded wheel could be the source of
        (:func:`probability`).
    rail_alike_at : float
        A line whose ``rail_alike`` is at least this (the fraction of the other recorded axle boxes of
        its rail showing it within a factor 2) is stated ``unresolved`` with those wheels named, when
        the rail has at least ``rail_min_boxes`` recorded axle boxes (:func:`on_its_rail`); above 1
        it never applies.
    rail_min_boxes : int
        Recorded axle boxes of one rail (this one included) the rail's pattern needs.
    copy_ratio_at : float
        A line at most this fraction of the same order on the recorded axle partner (the other wheel
        of its wheelset, one wheel size) is stated ``unresolved`` with the partner named
        (:func:`copy_of_partner`); 0 never.
    path_match_at : float
        A line on the weaker box of its wheelset is stated ``unresolved`` with the partner named when
        its ratio to the partner's line is within this relative distance of the same ratio on a
        wheelset of the other bogie (:func:`shared_partner_path`); 0 never.
    path_source_at : float
        That other wheelset's stronger line is at least this fraction of the partner's: a source of
        its own, not a copy from this bogie (those reach at most 0.05x in the simulator and
        independent families, 0.12x in the modal one).
    strongest_up_to_order : int
        A line of this order or lower that a recorded axle box shows stronger is stated
        ``unresolved`` whatever its probability (0: never; :func:`is_improbable`).
    wheel_at : float
        A line that no recorded axle box shows stronger is stated ``unresolved`` below this
        probability (:func:`is_improbable`). Not fitted: 1/2 is where the probability says the line
        is more likely not this wheel's polygon than it is, so "wheel" would contradict its own
        ``confidence``.
    """

    intercept: float = -2.468
    weights: tuple[float, ...] = (1.792, 0.641, 0.632, -1.273, -0.022, 0.218, -2.640, -0.126, -0.124, 0.0)
    drop_below: float = 0.0
    alone_drop_below: float = 0.4
    resolve_at: float = 0.35
    confirm_at: float = 0.8
    tentative_margin: float = 1.5
    max_polygon_mm: float = 0.3
    min_crosstalk_ratio: float = 1.0
    unresolved_intercept: float = -3.533
    unresolved_scale: float = 1.415
    rail_alike_at: float = 1.0
    rail_min_boxes: int = MIN_AXLES
    copy_ratio_at: float = 0.4
    path_match_at: float = 0.2
    path_source_at: float = 0.25
    strongest_up_to_order: int = 1
    wheel_at: float = 0.5

    def __post_init__(self) -> None:
        if len(self.weights) != len(FEATURES):
            raise ValueError(f"AttributionModel.weights needs {len(FEATURES)} values, got {len(self.weights)}")
        if not (0.0 <= self.drop_below <= self.confirm_at <= 1.0 and self.drop_below <= self.resolve_at <= 1.0):
            raise ValueError("AttributionModel needs 0 <= drop_below <= confirm_at <= 1 and drop_below <= resolve_at")
        if not 0.0 <= self.alone_drop_below <= 1.0:
            raise ValueError(f"AttributionModel: alone_drop_below must be in [0, 1], got {self.alone_drop_below}")
        if not (self.tentative_margin >= 1.0 and self.max_polygon_mm > 0 and self.min_crosstalk_ratio >= 0):
            raise ValueError("AttributionModel: tentative_margin >= 1, max_polygon_mm > 0, min_crosstalk_ratio >= 0")
        if not (self.rail_alike_at > 0.0 and self.rail_min_boxes >= 2):
            raise ValueError("AttributionModel: rail_alike_at > 0 and rail_min_boxes >= 2")
        if not 0.0 <= self.copy_ratio_at < 1.0:
            raise ValueError(f"AttributionModel: copy_ratio_at must be in [0, 1), got {self.copy_ratio_at}")
        if not (self.path_match_at >= 0.0 and self.path_source_at > 0.0):
            raise ValueError("AttributionModel: path_match_at >= 0 and path_source_at > 0")
        if self.strongest_up_to_order < 0:
            raise ValueError(f"AttributionModel: strongest_up_to_order must be >= 0, got {self.strongest_up_to_order}")
        if not 0.0 <= self.wheel_at <= 1.0:
            raise ValueError(f"AttributionModel: wheel_at must be in [0, 1], got {self.wheel_at}")


#: The shipped model: chosen by ``benchmarks/attribution_families.py rotate`` (:func:`choose` there) on
#: the pool of three collects at the default ``radius_uncertainty``: 90 cars of each of four
#: generator families (the simulator, ``tests/validation/independent_car.py``,
#: ``tests/validation/modal_car.py``, ``simvar``) at equal radii, and of the first three with wheels
#: 5 mm apart in radius, each radius given and one nominal radius given. The weights are the logistic
#: fit of the whole cars' lines, rescaled by the cross-family Platt scaling; ``resolve_at``,
#: ``rail_alike_at`` and ``copy_ratio_at`` were chosen first by the round cars with a line stated
#: "wheel" (none), then by the worst family's F1 of the lines stated "wheel". Nothing is dropped
#: (``drop_below`` 0): on these families the amplitudes cannot tell a travelling copy from the same
#: order on a neighbour, so such a line is stated ``unresolved`` with the stronger wheels named. The
#: same procedure fitted on three families and scored on the fourth, in every rotation, and the
#: weights before this refit, are in ``benchmarks/history/2026-12-24-pool9.md``.
#: ``alone_drop_below`` was chosen by ``benchmarks/single_channel_families.py rotate`` on one-channel
#: files of one wheel from three families (the simulator's wheelset, ``tests/validation/independent.py``,
#: ``tests/validation/chain4.py``): on two, scored on the third, among the values that drop no true
#: line of the car families' one-box and one-wheelset files (the collects above: the partial-car
#: recall); 0.4 in every rotation (0.5 without that bound); ``benchmarks/history/2026-12-25-single10.md``.
DEFAULT_MODEL = AttributionModel()


@dataclass(frozen=True)
class Attributed:
    """The findings after attribution, the record-level warnings, and each line's features."""

    channels: list[ChannelFindings]
    warnings: tuple[str, ...] = ()
    #: (channel, order) -> feature vector (:data:`FEATURES`) of every line weighed, dropped or not.
    features: dict[tuple[str, int], tuple[float, ...]] = field(default_factory=dict)


def evidence_channels(recording: Recording, report: Sequence[str], reference: str | None = None) -> list[str]:
    """The channels analysed to decide about ``report``: those, then every other channel of the file.

    Every channel but an ANC ``reference`` is evidence, with a wheel position or without:
    the findings of a reported channel are those a whole-file analysis gives it.
    """
    extra = [n for n in recording.channel_names if n not in report and n != reference]
    return [*report, *extra]


def probability(x: Sequence[float], model: AttributionModel = DEFAULT_MODEL) -> float:
    """The logistic map of a feature vector to the probability that the line is this wheel's polygon.

    The score ``intercept + weights . x`` of a line an unrecorded wheel could have put there
    (``unrecorded`` = 1) is rescaled, ``unresolved_intercept + unresolved_scale x score``: the
    same evidence is worth less when a candidate source was not recorded (fitted on partial cars).
    """
    s = model.intercept + float(np.dot(model.weights, x))
    if x[-1] > 0.5:
        s = model.unresolved_intercept + model.unresolved_scale * s
    return 1.0 / (1.0 + math.exp(-max(-40.0, min(40.0, s))))


def _comparable(m: str, evidence: RecordEvidence, same_rate: bool = False) -> list[str]:
    """Other recorded channels of ``m``'s wheel size; with ``same_rate``, also analysed at ``m``'s
    revolution rate: only then do their integer orders sit at ``m``'s frequencies.

    Order ``n`` of a channel is read at ``n`` times its revolution rate, the speed it was analysed at
    over its wheel's radius; two channels' order-``n`` lines are one frequency only when those rates
    agree (within :data:`~polywheel.detect.grouping.RADIUS_TOLERANCE`, the tolerance of one wheel size
    at one speed). A channel whose speed alone was corrected (the fastener-line check reading a sleeper
    spacing off its nominal one) reads every order a few per cent away from the others' frequencies:
    its "nothing at order ``n``" says nothing about the line they see there. The features
    (:func:`line_features`) compare by wheel size, as the shipped weights were fitted; the rail's
    rule (:func:`rail_witnesses`) asks only the boxes that looked at the line's frequency.
    """
    r = float(evidence.radii[m])
    ev = evidence.channels.get(m)
    rate = ev.rev_rate_hz if ev is not None and same_rate else None
    return [k for k in evidence.channels if k != m and abs(float(evidence.radii[k]) - r) <= RADIUS_TOLERANCE * r
            and (rate is None or abs(evidence.channels[k].rev_rate_hz - rate) <= RADIUS_TOLERANCE * rate)]


def rail_witnesses(o: OrderFinding, m: str, evidence: RecordEvidence, cfg: AnalysisConfig) -> tuple[float, int]:
    """``(rail_alike, boxes)`` of line ``o`` on ``m`` over the other axle boxes of ``m``'s rail that read
    its frequency (:func:`~polywheel.detect.line_witnesses.rail_line_boxes`): the fraction of those
    that show it above detection within a factor 2 of ``m``'s, and how many such boxes the rail has.
    The ``rail_alike`` feature of :func:`line_features` counts every box of the wheel size.
    """
    n = int(o.order)
    ev = evidence.channels.get(m)
    rail = rail_line_boxes(m, n, evidence)
    if ev is None or n not in ev.lines or not rail:
        return 0.0, len(rail)
    own = max(abs(ev.lines[n][0]), 1e-12)
    alike = [abs(z) > cfg.detection_snr * fl and 0.5 <= abs(z) / own <= 2.0 for z, fl in rail.values()]
    return float(np.mean(alike)), len(rail)


def line_features(o: OrderFinding, m: str, evidence: RecordEvidence, cfg: AnalysisConfig) -> tuple[float, ...]:
    """The :data:`FEATURES` of order ``o`` stated on channel ``m`` (``unrecorded`` left 0)."""
    n = int(o.order)
    size_margin = math.log(max(o.amplitude_mm, 1e-9) / cfg.min_amplitude_mm)
    ev = evidence.channels.get(m)
    if ev is None or n not in ev.lines:
        return (size_margin, 0.0, 0.0, 0.0, float(o.persistence), 0.0, 0.0, 0.0, 0.0, 0.0)
    z, floor = ev.lines[n]
    own = max(abs(z), 1e-12)
    snr_margin = math.log(own / max(cfg.detection_snr * floor, 1e-12))
    others = witness_boxes(n, m, evidence)
    dominance, copies, rail_alike, locked = 0.0, 0.0, 0.0, 0.0
    if others:
        amps = {k: abs(evidence.channels[k].lines[n][0]) for k in others}
        dominance = _clip(math.log(own / max(max(amps.values()), 1e-12)))
        seen = {k: amps[k] > cfg.detection_snr * evidence.channels[k].lines[n][1] for k in others}
        copies = float(np.mean(list(seen.values())))
        rail = [k for k in _rail_boxes(m, evidence) if k in others]
        if rail:  # a rail's line (corrugation) is alike on every axle box of that rail
            rail_alike = float(np.mean([seen[k] and 0.5 <= amps[k] / own <= 2.0 for k in rail]))
        source = max(others, key=lambda k: amps[k])
        if amps[source] > own:
            locked = phase_lock(z, evidence.channels[source].lines[n][0], own / max(floor, 1e-12))
    off = abs(float(ev.refined_orders.get(n, n)) - n)
    side = [abs(ev.lines[j][0]) for j in (n - 1, n + 1) if j in ev.lines and j >= 1]
    beside = _clip(math.log(own / max(max(side), 1e-12))) if side else 0.0
    return (size_margin, snr_margin, dominance, copies, float(o.persistence), min(off, 0.5), rail_alike, beside,
            locked, 0.0)


def witness_boxes(n: int, m: str, evidence: RecordEvidence) -> list[str]:
    """The other recorded axle boxes of ``m``'s wheel size that read order ``n``: the boxes whose
    line at that order the features (:func:`line_features`) weigh channel ``m``'s against."""
    return [k for k in _comparable(m, evidence) if n in evidence.channels[k].lines]


def phase_lock(line: complex, source: complex, snr: float) -> float:
    """How a line's phase sits against a stronger line of the same order on another axle box.

    ``cos(2 arg(line / source))`` times ``1 - 1/snr^2`` (the line's phase is known to about
    ``1/snr`` rad): +1 in phase or anti-phase (what a copy through a mass-like path gives: the
    wheels of a wheelset turn together, their bounce moves both boxes alike, their roll oppositely),
    -1 in quadrature; a polygon of this wheel has a phase of its own (0 on average).
    The angle-domain lines keep their phase per wheel revolution, so boxes of one wheel size
    compare directly.

    Examples
    --------
    >>> round(phase_lock(-0.6 + 0j, 1.0 + 0j, 1e9), 3)
    1.0
    >>> round(phase_lock(0.6j, 1.0 + 0j, 1e9), 3)
    -1.0
    """
    if abs(line) == 0.0 or abs(source) == 0.0:
        return 0.0
    return math.cos(2.0 * float(np.angle(line / source))) * max(0.0, 1.0 - 1.0 / max(snr, 1.0) ** 2)


def _clip(v: float, lim: float = 3.0) -> float:
    return max(-lim, min(lim, v))


def _relation(src: WheelPosition, dst: WheelPosition) -> str:
    return {(False, True): "side", (True, False): "axle", (True, True): "diagonal"}[
        (src.axle != dst.axle, src.side != dst.side)
    ]


def _crosstalk_ratio(table: Any, src: WheelPosition, dst: WheelPosition, n: int, radius: float,
                     speed_kmh: float, evidence: RecordEvidence) -> float:
    """|line on ``dst`` / polygon line on ``src``| from the calibration (0 without a table)."""
    if table is None:
        return 0.0
    cal = evidence.calibration
    tab = table[((src.axle - 1) % 2, _relation(src, dst))]
    n_cal = calibration_order(n, radius, cal)
    rows = np.arange(1.0, tab.shape[0] + 1.0)
    col = np.array([abs(complex(np.interp(n_cal, rows, tab[:, q].real), np.interp(n_cal, rows, tab[:, q].imag)))
                    for q in range(tab.shape[1])])
    return float(np.interp(speed_kmh, cal.speeds_kmh, col))


def unrecorded_sources(o: OrderFinding, m: str, evidence: RecordEvidence, recorded: Sequence[str],
                       model: AttributionModel, speed_kmh: float) -> list[str]:
    """Wheels of ``m``'s bogie not in the file that could put line ``o`` on ``m`` with a plausible polygon."""
    pos = evidence.positions.get(m)
    if pos is None:
        return []
    have = {str(p) for k in recorded if (p := evidence.positions.get(k)) is not None}
    table = crosstalk_table(evidence.calibration)
    radius = float(evidence.radii[m])
    found: list[tuple[float, str]] = []
    for label in _WHEELS:
        src = WheelPosition(int(label[0]), label[1])
        if label in have or src == pos or bogie_of(src) != bogie_of(pos):
            continue
        tabulated = _crosstalk_ratio(table, src, pos, int(o.order), radius, speed_kmh, evidence)
        if o.amplitude_mm <= max(tabulated, model.min_crosstalk_ratio) * model.max_polygon_mm:
            found.append((tabulated, label))
    return [label for _, label in sorted(found, key=lambda t: -t[0])]  # the likeliest source first


def planned_reads(results: Sequence[ChannelFindings], evidence: RecordEvidence) -> dict[str, set[float]]:
    """Box -> the orders :func:`attribute` will read its angle signal at for ``results``' lines (the
    witnesses of each line off their bins, :func:`~polywheel.detect.line_witnesses.witness_orders`)."""
    return witness_orders(evidence, [(c.channel, int(o.order)) for c in results for o in c.orders])


def attribute(results: list[ChannelFindings], evidence: RecordEvidence, cfg: AnalysisConfig,
              model: AttributionModel = DEFAULT_MODEL) -> Attributed:
    """Attribute every stated order of ``results`` (see the module docstring)."""
    recorded = [c.channel for c in results]
    unplaced = [c.channel for c in results if evidence.positions.get(c.channel) is None]
    warnings: list[str] = []
    by_wheel: dict[WheelPosition, list[str]] = {}
    for c in results:
        if (pos := evidence.positions.get(c.channel)) is not None:
            by_wheel.setdefault(pos, []).append(c.channel)
    for pos, names in by_wheel.items():
        if len(names) > 1:  # two axle boxes named one wheel: which wheel a line is on cannot be said
            warnings.append(f"channels {', '.join(names)} all sit on wheel {pos}: their findings are unresolved")
            unplaced += names
    if unplaced and any(c.orders for c in results if c.channel in unplaced):
        warnings.append(f"channel(s) {', '.join(unplaced)} have no wheel position: their findings are "
                        "unresolved (any wheel of the car could be the source)")
    warnings += _rate_mismatch_warnings(recorded, evidence)
    read_witness_lines(evidence, [(c.channel, int(o.order)) for c in results for o in c.orders])
    feats: dict[tuple[str, int], tuple[float, ...]] = {}
    out: list[ChannelFindings] = []
    for cf in results:
        m = cf.channel
        kept: list[OrderFinding] = []
        dropped: list[ExcludedLine] = []
        for o in cf.orders:
            own = str(cf.wheel_position) if cf.wheel_position else m.removeprefix("axlebox_")
            sources = [] if m in unplaced else unrecorded_sources(o, m, evidence, recorded, model, cf.speed_kmh)
            unresolved = m in unplaced or bool(sources)
            x = (*line_features(o, m, evidence, cfg)[:-1], 1.0 if unresolved else 0.0)
            feats[(m, int(o.order))] = x
            p = probability(x, model)
            alone = is_alone_noise(x, model, bool(witness_boxes(int(o.order), m, evidence)))
            if alone or is_dropped(x, model):
                dropped.append(_dropped(o, m, probability((*x[:-1], 0.0), model), evidence, alone=alone))
                continue
            partner = partner_dominance(o, m, evidence)
            alike, n_rail = rail_witnesses(o, m, evidence, cfg)
            path = shared_partner_path(o, m, evidence, cfg, model)
            car_wide = on_both_rails(o, m, evidence, cfg)
            off_order = m in evidence.channels and \
                off_order_sigmas(int(o.order), evidence.channels[m], cfg) > OFF_ORDER_SIGMAS
            ambiguous = bool(car_wide) or off_order or is_ambiguous(x, model, rail_boxes=n_rail, partner=partner,
                                                       rail_alike=alike, path=path, order=int(o.order))
            on_rail, shared, improbable = on_its_rail(x, model, n_rail, rail_alike=alike), on_shared_path(path, model), \
                is_improbable(x, model, int(o.order))  # each of is_ambiguous's rules makes the line ambiguous: who to name, and why
            stronger = [*car_wide[1:], *_stronger_wheels(o, m, evidence)] if ambiguous else []
            if shared:  # the partner's polygon: named first
                mate = _partner(m, evidence, same_rate=True)
                stronger = [str(evidence.positions.get(mate)), *stronger] if mate else stronger
            weak_own = off_order or x[2] >= 0.0 and improbable
            if weak_own:  # no box shows it stronger: name this wheel and those showing it at all
                stronger += _showing_wheels(o, m, evidence, cfg)
            if on_rail:
                stronger += _alike_wheels(o, m, rail_line_boxes(m, int(o.order), evidence), evidence)
            near = min(x[0], x[1]) < math.log(model.tentative_margin)
            state = "confirmed" if p >= model.confirm_at and not near and not ambiguous else "tentative"
            # a channel without a position names no wheel: its stronger boxes are channels, not wheels
            candidates = [] if m in unplaced else [w for w in (*stronger, *sources) if w != own]
            possible = (own, *dict.fromkeys(candidates)) if candidates or (weak_own and m not in unplaced) else ()
            because = unresolved_reasons(
                no_position=m in unplaced, both_rails=bool(car_wide), off_order=off_order, unrecorded_wheel=bool(sources),
                rail=on_rail, partner_copy=copy_of_partner(partner, model), partner_path=shared,
                improbable=improbable, stronger_elsewhere=x[2] < 0.0)
            by_rule = bool({"both_rails", "rail", "partner_copy", "partner_path"} & set(because))
            stated = stated_confidence(p, len(possible)) if by_rule and possible else p
            kept.append(replace(o, confidence=round(stated, 3), state=state,
                                attribution="unresolved" if unresolved or ambiguous else "wheel",
                                possible_wheels=possible, unresolved_because=because))
        out.append(replace(cf, orders=tuple(kept), excluded=(*dropped, *cf.excluded)) if dropped or kept
                   else cf)
    return Attributed(channels=out, warnings=tuple(warnings), features=feats)


def _rate_mismatch_warnings(recorded: Sequence[str], evidence: RecordEvidence) -> list[str]:
    """One warning when recorded channels of one wheel size were analysed at revolution rates that
    differ (:func:`_comparable`): each group and its speed are named, and lines are weighed only
    within a group."""
    groups: list[list[str]] = []
    for m in recorded:
        if m not in evidence.channels:
            continue
        near = set(_comparable(m, evidence, same_rate=True))
        for g in groups:
            if g[0] in near:
                g.append(m)
                break
        else:
            groups.append([m])
    mixed = [g for g in groups if any(abs(float(evidence.radii[g[0]]) - float(evidence.radii[h[0]]))
                                      <= RADIUS_TOLERANCE * float(evidence.radii[g[0]]) for h in groups if h is not g)]
    if not mixed:
        return []
    text = "; ".join(f"{', '.join(g)} at {evidence.channels[g[0]].mean_speed_kmh:.1f} km/h" for g in mixed)
    return [f"axle boxes of one wheel size were analysed at different speeds ({text}): their orders are not "
            "the same frequencies, so a line is weighed only against the boxes analysed at its speed; "
            "one car runs at one speed, so some of these speeds are wrong"]


def is_dropped(x: Sequence[float], model: AttributionModel) -> bool:
    """A recorded neighbour's line: improbable as this wheel's (as if every candidate was recorded)
    and, when an unrecorded wheel could be the source too, stronger on a recorded axle box."""
    unresolved = x[-1] > 0.5
    return probability((*x[:-1], 0.0), model) < model.drop_below and (not unresolved or x[2] < 0.0)


def is_alone_noise(x: Sequence[float], model: AttributionModel, witnessed: bool) -> bool:
    """A line no other recorded axle box witnesses (``witnessed`` False) and less probable than
    :attr:`AttributionModel.alone_drop_below` as this wheel's polygon, as if every candidate source
    was recorded: noise or a hump (its size and margin over the noise are all the evidence there is).

    Examples
    --------
    >>> m = AttributionModel(alone_drop_below=0.5)
    >>> weak = (0.3, -0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)  # near both thresholds: p = 0.09
    >>> is_alone_noise(weak, m, witnessed=False), is_alone_noise(weak, m, witnessed=True)
    (True, False)
    >>> is_alone_noise((2.5, 2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 3.0, 0.0, 1.0), m, witnessed=False)  # a clear line: 0.95
    False
    """
    return not witnessed and probability((*x[:-1], 0.0), model) < model.alone_drop_below


def is_ambiguous(x: Sequence[float], model: AttributionModel, rail_boxes: int = 0,
                 partner: float | None = None, rail_alike: float | None = None, path: float | None = None,
                 order: int | None = None) -> bool:
    """Kept, but it could be a recorded neighbour's (stronger there, not probable enough as this
    wheel's: one order on several wheels of a rail looks so too), the rail's
    (:func:`on_its_rail`) or the axle partner's (:func:`copy_of_partner`, or its ratio to the
    partner's line repeated on a wheelset of the other bogie: :func:`shared_partner_path`): stated
    ``unresolved``.

    ``rail_boxes`` is the number of the other recorded axle boxes of this box's rail (one wheel size);
    ``partner`` the line's :func:`partner_dominance` (None without a recorded partner);
    ``rail_alike`` the rail's pattern over the boxes analysed at this box's speed
    (:func:`rail_witnesses`; None: the feature ``x[6]``); ``path`` the line's
    :func:`shared_partner_path` (None: no such wheelset); ``order`` the line's order
    (:func:`is_improbable`; None: any).
    """
    return (on_its_rail(x, model, rail_boxes, rail_alike) or copy_of_partner(partner, model)
            or on_shared_path(path, model) or is_improbable(x, model, order))


def on_shared_path(path: float | None, model: AttributionModel) -> bool:
    """``path`` (:func:`shared_partner_path`) is within ``model.path_match_at`` (0: never).

    Examples
    --------
    >>> on_shared_path(0.09, AttributionModel()), on_shared_path(0.5, AttributionModel())
    (True, False)
    >>> on_shared_path(None, AttributionModel()), on_shared_path(0.0, AttributionModel(path_match_at=0.0))
    (False, False)
    """
    return path is not None and model.path_match_at > 0.0 and path <= model.path_match_at


def is_improbable(x: Sequence[float], model: AttributionModel, order: int | None = None) -> bool:
    """Not probable enough to be stated this wheel's polygon (as if every candidate was recorded):
    below ``model.resolve_at`` when a recorded axle box shows the line stronger, below
    ``model.wheel_at`` when none does; a line of ``order`` up to ``model.strongest_up_to_order``
    that a recorded box shows stronger, whatever its probability.

    The strongest line of its order is no neighbour's copy, but its size, margins and width may
    still say it is more likely noise, a hump or a resonance than a polygon: stated "wheel" it
    would contradict its own confidence. At order 1 (one wavelength a revolution, 2.6-3 m) the
    track's long waves and the bogie's rigid-body modes put a line on every axle box of the car, up
    to 0.03 mm in size on a round car at 380 km/h, while a wheel's eccentricity is strongest on its
    own box: over the four generator families, at equal and worn radii, no true order-1 polygon was
    stated "wheel" from a box that another box outshone, and one round wheel's line was
    (``benchmarks/history/2026-12-24-pool9.md``).

    Examples
    --------
    >>> m = AttributionModel()
    >>> is_improbable((0.5, 0.2, 0.5, 0.0, 1.0, 0.0, 0.0, 0.2, 0.0, 0.0), m)  # strongest, weak
    True
    >>> is_improbable((2.0, 2.0, 0.5, 0.0, 1.0, 0.0, 0.0, 3.0, 0.0, 0.0), m)  # strongest, clear
    False
    """
    if x[2] < 0.0 and order is not None and order <= model.strongest_up_to_order:
        return True
    p = probability((*x[:-1], 0.0), model)
    return p < (model.resolve_at if x[2] < 0.0 else model.wheel_at)


def copy_of_partner(partner: float | None, model: AttributionModel) -> bool:
    """The line is at most ``model.copy_ratio_at`` of the same order on its axle partner.

    The two wheels of a wheelset are one rigid body: a polygon of one drives the wheelset's bounce
    (both boxes alike) and roll (the boxes oppositely), so its line is always on the partner's box
    too, at the ratio of the two modes' responses, which near the wheelset and frame resonances
    reaches 0.2-0.7x and takes any phase. Whose polygon a line that much weaker than its partner's
    is, the amplitudes and phases of one record do not tell; it is stated ``unresolved`` with the
    partner named (its confidence is unchanged). ``partner`` is :func:`partner_dominance`.

    Examples
    --------
    >>> copy_of_partner(math.log(0.2), AttributionModel(copy_ratio_at=1 / 3))
    True
    >>> copy_of_partner(math.log(0.5), AttributionModel(copy_ratio_at=1 / 3))
    False
    >>> copy_of_partner(None, AttributionModel(copy_ratio_at=1 / 3))
    False
    """
    return partner is not None and model.copy_ratio_at > 0.0 and partner <= math.log(model.copy_ratio_at)


def _partner(m: str, evidence: RecordEvidence, same_rate: bool = False, holding: int | None = None) -> str | None:
    """The recorded channel on the other wheel of ``m``'s axle with ``m``'s wheel size (None: none);
    with ``holding``, the first such that left a line of that order."""
    pos = evidence.positions.get(m)
    if pos is None:
        return None
    for k in _comparable(m, evidence, same_rate):
        q = evidence.positions.get(k)
        if (q is not None and q.axle == pos.axle and q.side != pos.side
                and (holding is None or holding in evidence.channels[k].lines)):
            return k
    return None


def shared_partner_path(o: OrderFinding, m: str, evidence: RecordEvidence, cfg: AnalysisConfig,
                        model: AttributionModel = DEFAULT_MODEL) -> float | None:
    """How far line ``o``'s ratio to its stronger axle partner's is from the same ratio on a wheelset
    of the other bogie: ``min |rho - rho_b| / |rho|``, ``rho`` = this line / the partner's (complex),
    ``rho_b`` = the weaker / the stronger line of order ``o`` on wheelset ``b``.

    The wheelsets and bogies of a car are alike, so the path from one wheel of a wheelset to its
    partner's axle box is one transfer at a frequency, whichever wheelset and side (the car is
    symmetric left to right and front to back): a polygon and its copy on the partner stand in that
    ratio on every wheelset that carries one source. Two wheelsets in different bogies showing one
    complex ratio are two such pairs; a polygon of this wheel beside the partner's would match the
    other wheelset's ratio by chance only. The other wheelset's stronger line must be above detection
    and at least ``model.path_source_at`` of this wheelset's (a source, not a copy of this bogie's
    lines; the other wheelset of one bogie is left out: it carries this wheelset's lines at the
    bogie's ratio and would repeat its pattern whatever the sources). Only boxes analysed at this
    box's revolution rate are compared. None when this line is not the weaker of its wheelset or no
    such wheelset is recorded. Where the bogies differ (a motor and a trailer bogie), their paths
    differ and the ratios rarely meet: the rule then says nothing rather than something wrong.

    Notes
    -----
    In the simulator, 8 of 14 pairs of copies at SNR > 10 agree across the bogies within 0.09, and each
    of the others shares a bogie with a second source (``benchmarks/history/2026-12-24-modal5.md``);
    ``model.path_match_at`` is 0.2.
    """
    n = int(o.order)
    pos, ev = evidence.positions.get(m), evidence.channels.get(m)
    mate = _partner(m, evidence, same_rate=True)
    if pos is None or ev is None or mate is None or n not in ev.lines or n not in evidence.channels[mate].lines:
        return None
    own, source = ev.lines[n][0], evidence.channels[mate].lines[n][0]
    if abs(source) <= abs(own) or abs(own) == 0.0:
        return None
    rho = own / source
    axles: dict[int, dict[str, tuple[complex, float]]] = {}
    for k in _comparable(m, evidence, same_rate=True):
        q = evidence.positions.get(k)
        if q is not None and bogie_of(q) != bogie_of(pos) and n in evidence.channels[k].lines:
            axles.setdefault(q.axle, {})[q.side] = evidence.channels[k].lines[n]
    best: float | None = None
    for sides in axles.values():
        if len(sides) != 2:
            continue
        (zs, fs), (zw, _) = sorted(sides.values(), key=lambda t: -abs(t[0]))
        if abs(zs) <= cfg.detection_snr * fs or abs(zs) < model.path_source_at * abs(source):
            continue
        d = abs(rho - zw / zs) / abs(rho)
        best = d if best is None else min(best, d)
    return best


def partner_dominance(o: OrderFinding, m: str, evidence: RecordEvidence) -> float | None:
    """ln(line / the same order on ``m``'s recorded axle partner); None without a partner.

    The partner is the recorded channel on the other wheel of ``m``'s axle with ``m``'s wheel size
    that holds the line. Its integer orders sit at ``m``'s frequencies when the two were analysed at
    one speed: always without a given fastener spacing (one speed a car,
    :mod:`polywheel.detect.car_speed`); with a given one, each box corrects its speed from its own
    fastener line, and boxes read at different speeds are warned (:func:`_rate_mismatch_warnings`).
    """
    ev = evidence.channels.get(m)
    n = int(o.order)
    if ev is None or n not in ev.lines or (k := _partner(m, evidence, holding=n)) is None:
        return None
    own = max(abs(ev.lines[n][0]), 1e-12)
    return math.log(own / max(abs(evidence.channels[k].lines[n][0]), 1e-12))


def on_its_rail(x: Sequence[float], model: AttributionModel, rail_boxes: int,
                rail_alike: float | None = None) -> bool:
    """The line is on (nearly) every recorded axle box of its rail, alike within a factor 2.

    A rail's line (corrugation, or any periodic feature of one rail over the whole record) reaches
    every wheel of that rail with nearly one size; which wheel's polygon it is, if any, the
    amplitudes cannot tell (where the axle positions are measured, ``track_fixed`` excludes it by
    the phases; ``rail_common`` where the other rail shows nothing). A polygon towers over its
    copies on the other wheels of the rail, so one polygon rarely makes that pattern; one order on
    every wheel of a rail is stated ``unresolved`` too, with those wheels named.

    ``rail_alike`` is that fraction over the boxes analysed at this box's speed and ``rail_boxes``
    their number (:func:`rail_witnesses`): a box read at another speed looked at other frequencies,
    and its silence is no evidence against the rail's line. None: the feature ``x[6]``.
    """
    alike = x[6] if rail_alike is None else rail_alike
    return rail_boxes >= model.rail_min_boxes - 1 and alike >= model.rail_alike_at - 1e-9


def on_both_rails(o: OrderFinding, m: str, evidence: RecordEvidence, cfg: AnalysisConfig) -> list[str]:
    """The wheels of a line alike on every recorded axle box of both rails, the strongest first; else [].

    Corrugation of both rails, or the fastener passing line on an integer order, reaches every wheel
    of the car with nearly one size. So would one polygon order of one size on all eight wheels,
    which no recorded box can tell apart: such a line is stated ``unresolved``, naming those wheels,
    whatever its probability. One polygon (with its copies, 0.2-1x on the other boxes) or one order
    on two to four wheels does not make the pattern: every box of both rails must show the line above
    detection within a factor 2 of this box's (the rail's own test, :func:`rail_witnesses`), with
    ``MIN_AXLES`` or more boxes a rail, each reading the line's frequency at its order
    (:func:`~polywheel.detect.line_witnesses.witness_lines`: worn wheels of other sizes read at it).
    Where the axle positions are known, ``track_fixed`` excludes the track's lines by their phases
    first; this is what is left when they are not (short records at low speed, a vehicle's geometry
    the file does not give).

    It was written after the ``simvar`` family (our simulator on drawn vehicles and tracks) showed
    corrugation of both rails and fastener lines on orders 4-5 stated on all eight wheels; on the
    other families no true polygon makes the pattern (``benchmarks/history/2026-12-24-lead5.md``).
    """
    n = int(o.order)
    ev = evidence.channels.get(m)
    pos = evidence.positions.get(m)
    if ev is None or pos is None or n not in ev.lines:
        return []
    own = abs(ev.lines[n][0])
    lines = {k: line for k, line in witness_lines(m, n, evidence).items() if evidence.positions.get(k) is not None}
    sides = [pos.side, *(q.side for k in lines if (q := evidence.positions.get(k)) is not None)]
    if len(set(sides)) < 2 or min(sides.count(s) for s in set(sides)) < MIN_AXLES:
        return []
    if not all(abs(z) > cfg.detection_snr * fl and 0.5 * own <= abs(z) <= 2.0 * own for z, fl in lines.values()):
        return []
    return [str(pos), *wheels_by_line(lines, evidence, lambda z, _: True)]


def _rail_boxes(m: str, evidence: RecordEvidence) -> list[str]:
    """The other recorded axle boxes of ``m``'s rail with ``m``'s wheel size."""
    pos = evidence.positions.get(m)
    if pos is None:
        return []
    return [k for k in _comparable(m, evidence) if (q := evidence.positions.get(k)) is not None and q.side == pos.side]


def _wheels_showing(o: OrderFinding, boxes: Sequence[str], evidence: RecordEvidence,
                    keep: Callable[[complex, float], bool]) -> list[str]:
    """The wheels (or channels) of ``boxes`` whose line of ``o``'s order, ``(amplitude, floor)``,
    passes ``keep``, the strongest first."""
    n = int(o.order)
    lines = {k: line for k in boxes if (line := evidence.channels[k].lines.get(n)) is not None}
    return wheels_by_line(lines, evidence, keep)


def _own_amplitude(o: OrderFinding, m: str, evidence: RecordEvidence) -> float:
    """|line| of ``o``'s order on ``m`` (0 where ``m`` left no such line)."""
    lines = evidence.channels[m].lines if m in evidence.channels else {}
    n = int(o.order)
    return abs(lines[n][0]) if n in lines else 0.0


def _alike_wheels(o: OrderFinding, m: str, rail: Mapping[str, tuple[complex, float]], evidence: RecordEvidence) -> list[str]:
    """The wheels of ``rail`` (box: its line at ``o``'s frequency) within a factor 2 of ``m``'s, the strongest first."""
    own = _own_amplitude(o, m, evidence)
    return wheels_by_line(rail, evidence, lambda z, _: 0.5 * own <= abs(z) <= 2.0 * own)


def _stronger_wheels(o: OrderFinding, m: str, evidence: RecordEvidence) -> list[str]:
    """The recorded wheels showing line ``o`` stronger than ``m`` does, strongest first."""
    own = _own_amplitude(o, m, evidence)
    return _wheels_showing(o, _comparable(m, evidence), evidence, lambda z, _: abs(z) > own)


def _showing_wheels(o: OrderFinding, m: str, evidence: RecordEvidence, cfg: AnalysisConfig) -> list[str]:
    """The other recorded wheels showing line ``o`` above detection, strongest first."""
    return _wheels_showing(o, _comparable(m, evidence), evidence,
                           lambda z, floor: abs(z) > cfg.detection_snr * floor)


def _dropped(o: OrderFinding, m: str, p: float, evidence: RecordEvidence, alone: bool = False) -> ExcludedLine:
    if alone:
        return ExcludedLine(frequency_hz=o.frequency_hz, acceleration_ms2=o.acceleration_ms2,
                            reason=f"probably not a polygon (p={p:.2f}: noise or a hump; no other axle box "
                                   "of this wheel size recorded to compare)",
                            order_estimate=float(o.order), rule=CODE)
    n = int(o.order)
    best, best_amp = None, abs(evidence.channels[m].lines[n][0]) if m in evidence.channels and \
        n in evidence.channels[m].lines else 0.0
    for k in _comparable(m, evidence):
        lines = evidence.channels[k].lines
        if n in lines and abs(lines[n][0]) > best_amp:
            best, best_amp = k, abs(lines[n][0])
    where = evidence.positions.get(best) if best is not None else None
    why = f"stronger on wheel {where or best}" if best is not None else "weak evidence"
    return ExcludedLine(frequency_hz=o.frequency_hz, acceleration_ms2=o.acceleration_ms2,
                        reason=f"probably not this wheel's polygon (p={p:.2f}, {why})",
                        order_estimate=float(n), rule=CODE)


def features_table(attributed: Mapping[tuple[str, int], tuple[float, ...]]) -> np.ndarray:
    """The features as an (n_lines, len(FEATURES)) array (for fitting the model)."""
    return np.array(list(attributed.values()), dtype=np.float64).reshape(-1, len(FEATURES))
