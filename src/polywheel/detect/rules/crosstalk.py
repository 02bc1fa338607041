"""``crosstalk``: a line that another wheel of the bogie puts on this axle box.

Why a round wheel makes it: a polygon on one wheel also shows, weaker, on the
other axle box of its axle (through the wheelset) and on the other axle of its
bogie (through the rail). The calibration records the complex ratio of those
lines to the source's (``metadata["crosstalk"]``); with the line's complex
amplitude ``Y`` on every axle box of a bogie, ``Y = M S`` is solved for the
sources ``S``. A channel whose own source is then below the detection
threshold (or ``min_amplitude_mm``, or under ``crosstalk_margin`` of what it
receives) gets the line excluded; a kept line is resized to its own part, and its
amplitude's uncertainty widened by what the ratios' own uncertainty
(:data:`RATIO_UNCERTAINTY`) does to that part (``separation_uncertainty_db``).
Needs wheel positions. Where the radii differ within the bogie, each axle (one
wheelset, one radius) is separated on its own; the ratios are read at the
calibration order of the same frequency (order ``n R_cal / R``).

Triggers: a polygon on 1L with its tabulated cross-talk on 1R. Does not:
polygons of independent size on both wheels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from polywheel._settings import Unmet, non_negative_number, part_settings, setting
from polywheel.calibration.model import Calibration
from polywheel.calibration.reading import calibration_order
from polywheel.detect.evidence import ChannelEvidence, RecordEvidence
from polywheel.detect.findings import SEVERITY_CLASSES, ChannelFindings, ExcludedLine, OrderFinding
from polywheel.detect.grouping import group_channels, same_radius
from polywheel.detect.line_witnesses import SAME_LINE_BINS
from polywheel.detect.order_precision import OFF_ORDER_SIGMAS, order_sigma
from polywheel.detect.rules._rule import Rule
from polywheel.detect.rules.track_fixed import layout_unmet
from polywheel.detect.severity import roughness_level_db, severity_class
from polywheel.detect.signal_reads import add_reads, lines_at
from polywheel.detect.sizing import uncertainty_range
from polywheel.io.recording import WheelPosition

CODE = "crosstalk"



def _flag(value: Any, name: str) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be true or false, was {value!r}")
    return value


@part_settings("rules.crosstalk")
class Settings:
    """``[analysis.rules.crosstalk]``: also read by ``crosstalk_residue``."""

    enabled: bool = setting(
        True, flat="crosstalk_correction", check=_flag,
        doc="Attribute lines seen on several axle boxes of a bogie to their source wheel with the "
        "calibration's cross-talk ratios (needs wheel positions).",
    )
    margin: float = setting(
        0.5, flat="crosstalk_margin", check=non_negative_number,
        doc="After the separation, a wheel's own part of a line must be at least this fraction of the "
        "cross-talk it receives from the other wheels (the ratios are known to ~30 %).",
    )
    floor_ratio: float = setting(
        0.05, flat="crosstalk_floor_ratio", check=non_negative_number,
        doc="A line weaker than this fraction of the same order's line on another channel of the "
        "recording is cross-talk (also across bogies).",
    )
    neighbour_ratio: float = setting(
        0.2, flat="crosstalk_neighbour_ratio", check=non_negative_number,
        doc="The same for a line on the other wheel of the axle or the other axle of the rail in the "
        "bogie: on another vehicle the separation leaves residues of 5-20 % of the source.",
    )
#: A kept line is resized when its own part differs from the measured line by more than this (relative).
RESIZE_TOLERANCE = 0.005
#: RMS error of a tabulated cross-talk ratio (absolute, the source's line = 1) on a vehicle the
#: calibration's model is not: single-source lines of the modal car model (3 vehicles) and the
#: independent car model (4 presets), orders 3-21 at 65-300 km/h, against the shipped table (tables
#: fitted to 12 measured runs of the modal vehicles did no better), pooled. Per vehicle: side
#: 0.13-0.23 (the independent model's wheels share no axle, the modal model's share its bounce: in
#: phase under 60 Hz where ours are in antiphase), axle 0.04-0.25, diagonal 0.02-0.07. On vehicles of
#: the project's own simulator with parameters drawn (``simvar``) they are 0.02, 0.05 and 0.01.
RATIO_UNCERTAINTY = {"side": 0.18, "axle": 0.16, "diagonal": 0.04}
#: A separation uncertainty under this (dB) is neither stated nor added. A lone source gets 0.2-0.5 dB
#: from the ratios of its own copies, taken off the other boxes (second order: a ratio times a ratio's
#: error), which would be stated on nearly every line of a car; in quadrature, 1 dB moves a
#: calibration's 2 dB by 0.24 dB and its 0.9 dB (a simulated one) by 0.45 dB.
SEPARATION_STATED_DB = 1.0
#: ... and one over this is stated as this (an own part all but unknown: 40 dB is 100 times either way).
SEPARATION_MAX_DB = 40.0
_SEVERITY_RANK = SEVERITY_CLASSES.index


#: The calibration's ``metadata["crosstalk"]`` layout: per source (1L leading, 2L trailing), the box
#: in each relation.
TABLE_BOXES = {"1L": {"side": "axlebox_1R", "axle": "axlebox_2L", "diagonal": "axlebox_2R"},
               "2L": {"side": "axlebox_2R", "axle": "axlebox_1L", "diagonal": "axlebox_1R"}}


def relation(box: WheelPosition, source: WheelPosition) -> str:
    """The relation of ``box`` to ``source`` on one bogie: ``"side"``, ``"axle"`` or ``"diagonal"``
    (two different wheels)."""
    return {(False, True): "side", (True, False): "axle", (True, True): "diagonal"}[
        (box.axle != source.axle, box.side != source.side)
    ]


def table_at(tab: np.ndarray, n_cal: float, speed_kmh: float, speeds_kmh: np.ndarray) -> complex:
    """A (n_orders, n_speeds) table read at calibration order ``n_cal`` and ``speed_kmh``: linear in the
    order (rows are orders 1, 2, ...), then in the speed, the real and imaginary parts apart."""
    rows = np.arange(1.0, tab.shape[0] + 1.0)
    re = np.array([np.interp(n_cal, rows, tab[:, q].real) for q in range(tab.shape[1])])
    im = np.array([np.interp(n_cal, rows, tab[:, q].imag) for q in range(tab.shape[1])])
    return complex(np.interp(speed_kmh, speeds_kmh, re) + 1j * np.interp(speed_kmh, speeds_kmh, im))


def crosstalk_table(cal: Calibration) -> dict[tuple[int, str], np.ndarray] | None:
    """Complex cross-talk ratios keyed by (source's place in its bogie 0=leading/1=trailing, relation).

    Relations: ``"side"`` (other wheel of the same axle), ``"axle"`` (same side, other
    axle of the bogie), ``"diagonal"``; each array has shape (n_orders, n_speeds).
    """
    ct = cal.metadata.get("crosstalk")
    if not ct or "1L" not in ct:
        return None
    out = {}
    for place, (src, names) in enumerate(TABLE_BOXES.items()):
        table = ct.get(src)
        if table is None:
            return None
        for rel, name in names.items():
            if name not in table:
                return None
            out[(place, rel)] = np.asarray(table[name]["re"], dtype=float) + 1j * np.asarray(
                table[name]["im"], dtype=float
            )
    return out


def separation_groups(names: list[str], evidence: RecordEvidence) -> list[list[str]]:
    """The channels separated together: a bogie of one radius, else each axle of one radius."""
    groups: list[list[str]] = []
    radii = evidence.radii
    for members in group_channels(names, evidence.positions, "bogie").values():
        if same_radius(radii[m] for m in members):
            groups.append(members)
            continue
        # radii differ within the bogie: the two wheels of one axle still share a radius
        # (one wheelset), so separate each axle on its own ("side" ratios only)
        for am in group_channels(members, evidence.positions, "axle").values():
            if same_radius(radii[m] for m in am):
                groups.append(am)
    return groups


def apply(
    results: list[ChannelFindings],
    evidence: RecordEvidence,
    cfg: Settings,
    *,
    detection_snr: float,
    min_amplitude_mm: float,
    severity_thresholds_db: tuple[float, float, float],
    radius_uncertainty: float,
) -> list[ChannelFindings]:
    """Attribute each order line to the wheel(s) it comes from, within each bogie."""
    cal = evidence.calibration
    table = crosstalk_table(cal)
    if table is None:
        return results
    by_name = {c.channel: c for c in results}
    pos = evidence.positions
    ev = evidence.channels
    for members in separation_groups([c.channel for c in results], evidence):
        if len(members) < 2:
            continue
        radius = float(np.mean([float(evidence.radii[m]) for m in members]))
        speed_kmh = float(np.mean([ev[m].mean_speed_kmh for m in members]))
        found = sorted({o.order for m in members for o in by_name[m].orders})
        for n in found:
            if n > cal.orders[-1]:
                continue
            n_cal = calibration_order(n, radius, cal)  # same frequency on the calibration's wheel
            k = len(members)
            mat = np.eye(k, dtype=complex)
            ratio_sd = np.zeros((k, k))
            entries: dict[tuple[int, str], complex] = {}  # the table's value, read once per entry
            sds: dict[str, float] = {}  # and its uncertainty, once per relation
            for i, mi in enumerate(members):
                for j, mj in enumerate(members):
                    if i == j:
                        continue
                    pi, pj = pos[mi], pos[mj]  # line seen at mi from a source at mj
                    assert pi is not None and pj is not None
                    rel = relation(pi, pj)
                    key = ((pj.axle - 1) % 2, rel)
                    if key not in entries:
                        entries[key] = table_at(table[key], n_cal, speed_kmh, cal.speeds_kmh)
                    mat[i, j] = entries[key]
                    if rel not in sds:
                        sds[rel] = ratio_uncertainty(cal, rel, n_cal, speed_kmh)
                    ratio_sd[i, j] = sds[rel]
            try:
                unmix = np.linalg.inv(mat)  # for the separation's spread; one matrix for every group of the order
            except np.linalg.LinAlgError:
                continue  # singular: no group of this order can be separated (solve would fail as well)
            for judged, lines in frequency_groups(members, n, by_name, evidence, radius_uncertainty):
                y = np.array(lines)
                src = np.linalg.solve(mat, y)
                src_sd = separation_sd(unmix, ratio_sd, src)
                strongest = members[int(np.argmax(np.abs(src)))]
                for i, m in enumerate(members):
                    cf = by_name[m]
                    hit = [o for o in cf.orders if o.order == n]
                    if not hit or m not in judged:
                        continue
                    o = hit[0]
                    floor = ev[m].lines[n][1]
                    own = float(abs(src[i]))
                    received = float(abs(y[i] - src[i]))  # what the other wheels put on this box
                    # own and y are whole-record coherent DFT lines: scale by the same measure (the
                    # finding's acceleration is a segment RMS under varying speed)
                    y_abs = float(abs(y[i]))
                    scale = own / y_abs if y_abs > 0 else 0.0
                    amp_mm = o.amplitude_mm * scale
                    if (
                        own < detection_snr * floor
                        or amp_mm < min_amplitude_mm
                        or own < cfg.margin * received
                    ):
                        reason = (
                            f"cross-talk from wheel {pos[strongest]} (own part {own:.3g} m/s²)"
                            if strongest != m
                            else f"below detection threshold after cross-talk separation ({own:.3g} m/s²)"
                        )
                        ex = ExcludedLine(
                            frequency_hz=o.frequency_hz,
                            acceleration_ms2=o.acceleration_ms2,
                            reason=reason,
                            order_estimate=float(n),
                            rule=CODE,
                        )
                        cf = replace(cf, orders=tuple(x for x in cf.orders if x is not o),
                                     excluded=(ex, *cf.excluded))
                    else:
                        sep_db = separation_db(own, float(src_sd[i]))
                        new = _kept(o, own, scale, sep_db, severity_thresholds_db)
                        if new is not o:
                            cf = replace(cf, orders=tuple(new if x is o else x for x in cf.orders))
                    by_name[m] = cf
    return [by_name[c.channel] for c in results]


def ratio_uncertainty(cal: Calibration, relation: str, n_cal: float, speed_kmh: float) -> float:
    """The RMS error of the calibration's ratio in ``relation`` at (``n_cal``, ``speed_kmh``): its own
    table's where it measured its ratios on the runs it was fitted to
    (:func:`polywheel.calibration.measured_ratios.with_measured_ratios`), else :data:`RATIO_UNCERTAINTY`."""
    table = (cal.metadata.get("crosstalk_measured") or {}).get("uncertainty", {}).get(relation)
    if table is None:
        return RATIO_UNCERTAINTY[relation]
    return table_at(np.asarray(table, dtype=float), n_cal, speed_kmh, cal.speeds_kmh).real


def separation_sd(unmix: np.ndarray, ratio_sd: np.ndarray, src: np.ndarray) -> np.ndarray:
    """Standard deviation of each separated source from the ratios' uncertainty (first order).

    ``src = M^-1 y``; an error ``dM`` of the ratios moves it by ``-M^-1 dM src``. With each
    off-diagonal ratio's error independent, of random phase and RMS ``ratio_sd[i, j]``, source
    ``i``'s variance is ``sum_j |M^-1_ij|^2 sum_k ratio_sd[j, k]^2 |src_k|^2``.
    """
    received = (ratio_sd ** 2) @ (np.abs(src) ** 2)  # per box: the variance of what it is told it receives
    return np.sqrt((np.abs(unmix) ** 2) @ received)


def separation_db(own: float, sd: float) -> float:
    """The uncertainty (dB) of an own part ``own`` known to ``sd`` (same units): ``20 log10(1 + sd / own)``."""
    if own <= 0:
        return math.inf
    return 20.0 * math.log10(1.0 + sd / own)


def _kept(o: OrderFinding, own: float, scale: float, sep_db: float,
          thresholds_db: tuple[float, float, float]) -> OrderFinding:
    """A kept line resized to its own part (when it differs by more than :data:`RESIZE_TOLERANCE`),
    its uncertainty widened by the separation's (when that reaches :data:`SEPARATION_STATED_DB`);
    ``o`` itself when neither."""
    resize = abs(scale - 1.0) > RESIZE_TOLERANCE
    widen = sep_db >= SEPARATION_STATED_DB
    if not (resize or widen):
        return o
    amp_mm, sev = o.amplitude_mm, o.severity
    changes: dict[str, Any] = {}
    if resize:
        amp_mm = o.amplitude_mm * scale
        level = roughness_level_db(amp_mm)
        sev = severity_class(level, thresholds_db)
        if o.severity == "critical" and _SEVERITY_RANK(o.severity) > _SEVERITY_RANK(sev):
            sev = o.severity  # kept critical for contact loss
        changes = {"amplitude_mm": round(amp_mm, 5), "roughness_db": round(level, 2),
                   "acceleration_ms2": round(own, 4), "severity": sev,
                   "line_acceleration_ms2": None if o.line_acceleration_ms2 is None
                   else round(o.line_acceleration_ms2 * scale, 6)}
    sep = round(min(sep_db, SEPARATION_MAX_DB), 2) if widen else None
    if o.amplitude_uncertainty_db is not None:
        # the calibration's part is the finding's own until now (no earlier rule widens it)
        u = o.amplitude_uncertainty_db if sep is None else math.hypot(o.amplitude_uncertainty_db, sep)
        unc = uncertainty_range(changes.get("amplitude_mm", amp_mm), sev, u, thresholds_db)
        changes |= {"amplitude_uncertainty_db": unc.uncertainty_db, "amplitude_range_mm": unc.range_mm,
                    "possible_severities": unc.possible_severities}
    return replace(o, separation_uncertainty_db=sep, **changes)


def frequency_groups(members: Sequence[str], n: int, by_name: Mapping[str, ChannelFindings],
                     evidence: RecordEvidence, radius_uncertainty: float) -> list[tuple[set[str], list[complex]]]:
    """The order-``n`` lines of ``members`` (one wheel size) as separated together: for each frequency
    they are stated at, the boxes stated there and every member's complex line read at it.

    A polygon of a wheel of the given radius peaks at the whole order ``n``, where each box's line is
    its DFT at ``n``; the copies of a source sit at the source's frequency on every box. A worn wheel
    given the nominal radius peaks at ``n R_given / R_true``, more than half a bin off ``n``: the DFT
    at ``n`` holds little of its line and a phase of no use, and the separation would take the
    source's polygon for noise. So the stated lines are grouped by where they peak (within a bin of
    the strongest of a group), and each group is separated at its own frequency, every box read
    there. Lines that all peak within half a bin of ``n`` are one group read at ``n`` (as before);
    so is a group whose peak lies further off ``n`` than a polygon's can: more than
    :data:`~polywheel.detect.order_precision.OFF_ORDER_SIGMAS` of
    :func:`~polywheel.detect.order_precision.order_sigma` with the radius uncertainty alone (the
    speed's error is the car's, moves every wheel's lines alike and is taken out by the car's one
    speed, :mod:`polywheel.detect.car_speed`): a hump, or a track line off the whole order, which
    the separation judges at ``n``. With ``radius_uncertainty`` 0 (radii as given, the default) a
    line is read at ``n``; a user who gives the radii with an uncertainty (worn wheels given one
    nominal radius) has the worn wheels' polygons separated where they peak.
    """
    ev = evidence.channels
    groups = peak_groups(members, n, by_name, evidence)
    off_peak = {g.peak for g in groups if g.off_bin and g.snr > 0 and abs(g.peak - n) <= OFF_ORDER_SIGMAS * order_sigma(
        n, g.snr, g.n_revs, 0.0, radius_uncertainty)}
    read = lines_at(evidence, {m: off_peak for m in members}) if off_peak else {}
    return [(g.boxes, [read[m][g.peak] if g.peak in off_peak else ev[m].lines[n][0] for m in members])
            for g in groups]


@dataclass(frozen=True)
class PeakGroup:
    """Stated lines of one order on boxes of one wheel size that peak within a bin of the strongest's."""

    peak: float  #: the strongest's peak (order)
    n_revs: float  #: its record's revolutions (a bin is 1 / n_revs of an order)
    snr: float  #: its line's peak over the floor
    off_bin: bool  #: the peak is more than half a bin off the whole order
    boxes: set[str]


def peak_groups(members: Sequence[str], n: int, by_name: Mapping[str, ChannelFindings],
                evidence: RecordEvidence) -> list[PeakGroup]:
    """The stated order-``n`` lines of ``members`` grouped by where they peak, strongest first."""
    ev = evidence.channels
    groups: list[PeakGroup] = []
    stated = sorted(((o.acceleration_ms2, m) for m in members for o in by_name[m].orders if o.order == n),
                    reverse=True)
    for acceleration, m in stated:
        e = ev[m]
        peak = float(e.refined_orders.get(n, n))
        near = [g for g in groups if g.n_revs > 0 and abs(peak - g.peak) * g.n_revs <= 1.0]
        if near:
            near[0].boxes.add(m)
            continue
        floor = e.lines[n][1]
        groups.append(PeakGroup(peak, e.n_revolutions, acceleration / floor if floor > 0 else 0.0,
                                _off_bin(peak, n, e), {m}))
    return groups


def _off_bin(peak: float, n: int, e: ChannelEvidence) -> bool:
    """A peak at order ``peak`` is not in box ``e``'s order-``n`` bin (more than
    :data:`~polywheel.detect.line_witnesses.SAME_LINE_BINS` of a bin off ``n``)."""
    n_revs = e.n_revolutions
    return n_revs > 0 and abs(peak - n) * n_revs > SAME_LINE_BINS


def reads(results: list[ChannelFindings], evidence: RecordEvidence) -> dict[str, set[float]]:
    """Channel -> the orders :func:`apply` may read its angle signal at (the rule's ``reads``,
    :mod:`polywheel.detect.signal_reads`): each stated line's peak more than half a bin off its whole
    order, on every box of its separation group (a superset of what :func:`frequency_groups` reads,
    which reads nothing with the radii taken as exact). With the radii exact they ride on the other
    rules' reads (``reads_ride``): read on the boxes those build anyway, never a build of their own;
    with a radius uncertainty they are planned as the other rules' are (one build of each box for them,
    the attribution's reads of that box with them)."""
    by_name = {c.channel: c for c in results}
    wanted: dict[str, set[float]] = {}
    for members in separation_groups([c.channel for c in results], evidence):
        if len(members) < 2 or any(m not in evidence.channels for m in members):
            continue
        for n in sorted({o.order for m in members for o in by_name[m].orders}):
            # every stated box's own off-bin peak: the rules before this one may take out a group's strongest
            peaks = []
            for m in members:
                e = evidence.channels[m]
                peak = float(e.refined_orders.get(n, n))
                if any(o.order == n for o in by_name[m].orders) and _off_bin(peak, n, e):
                    peaks.append(peak)
            add_reads(wanted, {m: peaks for m in members} if peaks else {})
    return wanted


def is_enabled(settings: Settings) -> bool:
    """The cross-talk rules run when ``crosstalk_correction`` is on."""
    return bool(settings.enabled)


def _bogie_gaps(placed: set[WheelPosition]) -> tuple[list[str], list[str]]:
    """The bogies that lack some but not all of their four axle boxes; all their wheels."""
    gaps: list[str] = []
    wheels: list[str] = []
    for bogie in (0, 1):
        boxes = [WheelPosition(a, s) for a in (2 * bogie + 1, 2 * bogie + 2) for s in ("L", "R")]
        missing = [str(b) for b in boxes if b not in placed]
        if missing and len(missing) < len(boxes):
            gaps.append(f"bogie {bogie + 1} lacks axle box {', '.join(missing)}")
            wheels.extend(str(b) for b in boxes)
    return gaps, wheels


def requires(names: Sequence[str], positions: Mapping[str, WheelPosition | None], *, code: str = CODE) -> list[Unmet]:
    """The other three axle boxes of each wheel's bogie (a missing one's line cannot be attributed).

    Concerns the wheels of the bogies that lack a box (every wheel when a channel has no position).
    """
    consequence = ": a line of a missing wheel on its neighbours cannot be told apart"
    return layout_unmet(code, names, positions, _bogie_gaps, consequence)


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "record", apply, "another wheel's line through the wheelset or the rail", order=130,
    settings=Settings, requires=requires, enabled_when=is_enabled, reads=reads,
    capabilities=frozenset({"reads_ride"}),  # it reads only with radius_uncertainty > 0: then it plans as a reader
    needs=("detection_snr", "min_amplitude_mm", "severity_thresholds_db", "radius_uncertainty"),
)
