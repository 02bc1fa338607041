"""The geometry and speed an analysis uses, resolved once per recording.

Order of the steps (:func:`resolve_geometry`):

1. the record's common track lines (:func:`polywheel.detect.geometry.track_lines`)
   at the given speed, less a supply's hum families
   (:func:`~polywheel.detect.geometry.common_lines.supply_family`);
2. the speed cross-check (:func:`polywheel.detect.speed_check.check_speed`): a
   known unit slip is corrected (exact factor) and said;
3. the fastener spacing: a given one (config, recording metadata) is used and a
   clear disagreement with the record warned; else the record's support line
   (a family; without one, the fundamental alone in phase and alike on both
   boxes of every axle: :func:`~polywheel.detect.geometry.common_lines.lone_support_line`)
   when it lies outside ``speed_ratio_window`` of the default (inside it the
   default stands: within that window a spacing and a speed error cannot be told
   apart, and the speed stage corrects the speed from the line only when the
   wheels' own lines agree, one speed for the car: :mod:`polywheel.detect.car_speed`;
   the fastener rule reads the line where it lies, ``"measured"``). On one or two boxes a
   family on a recorded wheel's integer order, beside a line at the spacing in force, is kept
   aside the same way (a polygon with its harmonic: :func:`_wheel_order`). No support line:
   ``"measured": None``, and :func:`unmeasured_spacing_warning` names a stated
   order that may be the fastener line;
4. the track's long period (:func:`polywheel.detect.geometry.period.track_period`):
   slab length or rail-joint spacing from the comb of lines the channels share
   (outside the fastener line's), beside a given one (config, metadata), which
   is used; ``geometry["track_period_m"]`` only when one is given or found;
5. the axle positions (:func:`polywheel.detect.geometry.axles.measure_axle_positions`):
   around the given geometry, or, when none was given, around the default and
   then over every plausible vehicle; read into wheelbase, bogie-centre
   distance and leading axle.

The result's ``geometry`` is ``Findings.geometry``: per quantity ``{"value",
"source": "measured" | "config" | "metadata" | "default", "uncertainty"?,
"measured"?}`` (the fastener spacing's ``"measured"`` is ``None`` when the record showed no support
line, ``"harmonic": False`` when it was read without its harmonic); ``speed_check`` is added when
the speed was corrected or doubted.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from polywheel._renamed import renamed_attribute, renamed_parameter
from polywheel.detect.geometry.axles import measure_axle_positions
from polywheel.detect.geometry.common_lines import (
    FASTENER_RANGE_M,
    LONE_LINE_MIN_AXLES,
    TrackLine,
    fastener_line,
    geometry_entry,
    line_stands_near,
    lone_support_line,
    spatial_spectra,
    supply_family,
    track_lines,
    vehicle_geometry,
)
from polywheel.detect.geometry.period import (
    PERIOD_RANGE_M,
    TrackPeriod,
    on_comb,
    period_kind,
    track_period,
    wheel_circumference,
)
from polywheel.detect.grouping import radius_of
from polywheel.detect.speed import FASTENER_RATIO_WINDOW, MIN_SPEED_MPS
from polywheel.detect.speed_check import check_speed

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig
    from polywheel.io.recording import Recording

__all__ = ["ResolvedGeometry", "resolve_geometry", "unmeasured_spacing_warning", "SOURCE_NAMES"]

#: ``with_geometry``'s source names -> those of ``Findings.geometry``.
SOURCE_NAMES = {"config": "config", "recording": "metadata", "polywheel.params": "default"}
#: A given value and the record disagree "clearly" beyond this many of the measurement's uncertainty ...
_DISAGREE_SIGMAS = 3.0
#: ... and beyond this (m) for the axle geometry.
_DISAGREE_MIN_M = 0.05
#: A line family common to this many axle boxes is the track's; on fewer, one wheel's polygon with its
#: harmonic makes the same family.
TRACK_FAMILY_MIN_BOXES = 3
_DEAD_RMS_MS2 = 1e-3


@dataclass
class ResolvedGeometry:
    """What :func:`resolve_geometry` decided.

    Attributes
    ----------
    config : AnalysisConfig
        The config with the fastener spacing in force.
    speed_mps : 1-D array
        Speed per sample to analyse with (the given one, or corrected for a unit slip).
    axle_positions : dict
        Channel -> measured along-track axle position (m).
    wheelbase_m : float
        Wheelbase for the two-axle track rule (measured when it differs from the one in force).
    axle_position_uncertainty_m : float
        How far a measured axle position may be off (m): the larger spread of the measured
        wheelbases and bogie-centre distances (``vehicle_geometry``, before the speed's share,
        which scales the positions and the orders alike); 0 when no positions were measured.
    geometry : dict
        ``Findings.geometry``.
    warnings : list of str
        Record-level warnings (also carried by every channel).
    """

    config: AnalysisConfig
    speed_mps: np.ndarray
    speed_ms = renamed_attribute("speed_ms", "speed_mps")  # its name until 0.2 (m/s, not ms)
    axle_positions: dict[str, float] = field(default_factory=dict)
    wheelbase_m: float = 0.0
    axle_position_uncertainty_m: float = 0.0
    geometry: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


@renamed_parameter("speed_ms", "speed_mps")
def resolve_geometry(
    recording: Recording, speed_mps: np.ndarray, cfg: AnalysisConfig, sources: dict[str, str]
) -> ResolvedGeometry:
    """Speed, fastener spacing and axle positions for the analysis of ``recording``.

    Parameters
    ----------
    recording : Recording
        The recording (channels, wheel positions).
    speed_mps : 1-D array
        The given speed per sample (m/s).
    cfg : AnalysisConfig
        With every geometry field set (:meth:`AnalysisConfig.with_geometry`).
    sources : dict
        ``with_geometry``'s sources of those fields.

    Returns
    -------
    ResolvedGeometry
    """
    src = {k: SOURCE_NAMES.get(v, v) for k, v in sources.items()}
    out = ResolvedGeometry(config=cfg, speed_mps=speed_mps, wheelbase_m=cfg.geometry.wheelbase_m)
    running = float(speed_mps.min()) >= MIN_SPEED_MPS
    live_names = [n for n, x in recording.channels.items() if x.size and float(np.std(x)) > _DEAD_RMS_MS2]
    live = [np.asarray(recording.channels[n]) for n in live_names]
    spectra = spatial_spectra(live, float(recording.fs), speed_mps) if running and live else None
    lines = track_lines(live, float(recording.fs), speed_mps, spectra=spectra) if spectra is not None else []
    spread = 0.5 * float(np.ptp(speed_mps)) / max(float(np.mean(speed_mps)), 1e-9)
    if spectra is not None:  # a supply's hum family is no track line (nor a slipped support line)
        lines = [t for t in lines if not supply_family(t, spectra, spread)]
    # on one or two boxes, a line at the spacing in force at the given speed: the support line where it was expected
    # (a family elsewhere may be a wheel's polygon with its harmonic: the speed check and the spacing below)
    support_seen = len(live) < TRACK_FAMILY_MIN_BOXES and _line_at(spectra, cfg.geometry.fastener_spacing_m)
    radii = tuple(sorted({float(radius_of(recording, n)) for n in live_names}))

    def track_comb(exclude_spacings_m: tuple[float, ...], factor: float = 1.0) -> TrackPeriod | None:
        """The track period's comb at the given speed (searched over ``PERIOD_RANGE_M`` at the speed in force,
        ``factor`` times the given one); ``None`` also when it is a recorded wheel's circumference."""
        if spectra is None:
            return None
        found = track_period(spectra[0], spectra[1], exclude_spacings_m=exclude_spacings_m,
                             range_m=(PERIOD_RANGE_M[0] / factor, PERIOD_RANGE_M[1] / factor))
        if found is not None and wheel_circumference(found.period_m * factor, found.resolution, radii,
                                                     cfg.radius_uncertainty) is not None:
            return None  # the wheel's own polygon lines on its integer orders
        return found

    comb = None
    searched: tuple[float, ...] | None = None  # the spacings the comb search excluded, once it ran
    if spectra is not None and lines:
        # a slab or joint comb's harmonics pair up into families too (harmonic 8 of 4.93 m at 0.616 m, with
        # harmonic 16): found first against the nominal fastener spacing, they are not taken for the support line
        searched = _fastener_families(lines, (cfg.geometry.fastener_spacing_m,))
        comb = track_comb(searched)
        if comb is not None:
            kept = [t for t in lines if not on_comb(1.0 / t.spacing_m, t.snr, comb, spectra[0], spectra[1])]
            # no support family left: it is inside the comb (a slab of a whole number of fastener bays, e.g.
            # 10 x 0.645 m, or within a bin of a harmonic); its harmonic families alone (0.325 m, 0.217 m)
            # must not read as a speed slip
            lines = kept if fastener_line(kept) is not None else []

    # speed cross-check
    support: TrackLine | None = fastener_line(lines)
    lone: TrackLine | None = None  # the support line found without its harmonic
    factor = 1.0
    if cfg.speed_from_fastener and lines:
        given_kmh = 3.6 * float(np.mean(speed_mps))
        check = check_speed(lines, given_kmh, spread, radii, cfg.radius_uncertainty,
                            cfg.geometry.fastener_spacing_m, support_seen=support_seen)
        if check.warning is not None:
            out.warnings.append(check.warning)
            out.geometry["speed_check"] = {
                "given_kmh": round(given_kmh, 3),
                "used_kmh": round(given_kmh * check.factor, 3),
                "factor": check.factor,
                "slip": check.slip,
            }
        if check.factor != 1.0:
            out.speed_mps = speed_mps * check.factor
            factor = check.factor
        support = check.fastener
    if support is None and factor == 1.0 and spectra is not None:
        # no family: the support line may stand without its harmonic (a slab, stiff pads), told by the two rails;
        # its candidates on the long period's comb are skipped, the comb searched against the nominal spacing.
        # Where the search above excluded that spacing alone (no line at 2 or 3 times it) its answer stands:
        # the same search. Where it also excluded such lines (a feature every second or third bay), this one
        # may build a comb of them, the support line among its harmonics (1 / l is 2 or 3 times their
        # frequency): those lines are the fasteners', not a slab's or a joint's, so the search above is the
        # sounder one. This search is kept there as it was, the change not shown right: no recording of the
        # findings digest or of the worn-radii families reaches that case (benchmarks/history/2026-12-24-debt7.md).
        if comb is None and searched != (cfg.geometry.fastener_spacing_m,):
            comb = track_comb((cfg.geometry.fastener_spacing_m,))
        k, ratio, _ = spectra
        long_period = comb

        def harmonic_of_comb(k1: float, snr: float) -> bool:
            return long_period is not None and on_comb(k1, snr, long_period, k, ratio)

        support = lone = lone_support_line(
            live, _axle_pairs(recording, live_names), float(recording.fs), speed_mps, spectra, skip=harmonic_of_comb
        )

    # fastener spacing
    spacing = cfg.geometry.fastener_spacing_m
    fast_src = src.get("fastener_spacing_m", "default")
    if support is not None:
        measured = round(support.spacing_m, 4)
        unc = round(support.spacing_m * float(np.hypot(cfg.speed_uncertainty, support.resolution)), 4)
        off = abs(measured / spacing - 1.0)
        if fast_src != "default":
            entry = geometry_entry(spacing, fast_src, measured=measured)
            if off > FASTENER_RATIO_WINDOW and abs(measured - spacing) > _DISAGREE_SIGMAS * unc:
                out.warnings.append(
                    f"geometry: the given fastener spacing {spacing:g} m ({fast_src}) disagrees with the record's "
                    f"support line, {measured:.3f} m at the given speed (or the speed is off by "
                    f"{100 * (spacing / measured - 1):+.0f} %); the given spacing is used"
                )
        # a polygon's family, judged on the spectra of the given speed (with a slip corrected, the support
        # line is the slipped one and stands)
        elif off > FASTENER_RATIO_WINDOW and support_seen and factor == 1.0 and (
                order := _wheel_order(support, radii, cfg.radius_uncertainty)):
            entry = geometry_entry(spacing, fast_src, measured=measured)
            out.warnings.append(
                f"geometry: the line family every {measured:.3f} m is read as a wheel's polygon of order {order} "
                f"with its harmonic, not as the fastener spacing: the record shows the support line at "
                f"{spacing:g} m too; give fastener_spacing_m if the track's is {measured:.3f} m"
            )
        elif off > FASTENER_RATIO_WINDOW:
            spacing = measured
            entry = geometry_entry(measured, "measured", unc)
            out.config = cfg.replace(fastener_spacing_m=measured)
        else:
            entry = geometry_entry(spacing, fast_src, measured=measured)
        if lone is not None:
            entry["harmonic"] = False  # the fundamental alone, in phase on both rails
    else:
        entry = geometry_entry(spacing, fast_src)
        if fast_src == "default" and running:
            entry["measured"] = None  # the record shows no support line: the default stands unchecked
    out.geometry["fastener_spacing_m"] = entry
    _track_period(out, track_comb, lines, support, spacing, src, cfg, factor)

    # axle positions
    given = any(src.get(k) in ("config", "metadata") for k in ("wheelbase_m", "bogie_distance_m"))
    if running:
        out.axle_positions = {
            k: float(v)
            for k, v in measure_axle_positions(recording, out.speed_mps, out.config, search_vehicles=not given).items()
        }
    axles = {
        n: (p.axle, p.side) for n, p in recording.positions.items() if p is not None and n in out.axle_positions
    }
    found = vehicle_geometry(out.axle_positions, axles, min_uncertainty_m=0.01)
    spreads = [float(found[k]["uncertainty"]) for k in ("wheelbase_m", "bogie_distance_m") if k in found]
    out.axle_position_uncertainty_m = max(spreads, default=0.0)
    for key in ("wheelbase_m", "bogie_distance_m"):
        nominal = getattr(out.config.geometry, key)
        source = src.get(key, "default")
        if key not in found:
            out.geometry[key] = geometry_entry(nominal, source)
            continue
        value, unc = float(found[key]["value"]), float(found[key]["uncertainty"])
        unc = max(unc, cfg.speed_uncertainty * value)
        if source in ("config", "metadata"):
            out.geometry[key] = geometry_entry(nominal, source, measured=value)
            if abs(value - nominal) > max(_DISAGREE_MIN_M, _DISAGREE_SIGMAS * unc):
                out.warnings.append(
                    f"geometry: the given {key.removesuffix('_m').replace('_', ' ')} {nominal:g} m ({source}) "
                    f"disagrees with the record's axle delays, {value:.2f} m; the measured delays are used"
                )
        else:
            out.geometry[key] = geometry_entry(round(value, 3), "measured", round(unc, 3))
        if key == "wheelbase_m" and abs(value - nominal) > unc:
            out.wheelbase_m = value
    if "leading_axle" in found:
        out.geometry["leading_axle"] = geometry_entry(int(found["leading_axle"]["value"]), "measured")
    return out


def _wheel_order(support: TrackLine, radii: tuple[float, ...], radius_uncertainty: float) -> int | None:
    """The order ``n`` of a recorded wheel the support family's fundamental sits on
    (:func:`wheel_circumference` of ``n`` times its spacing), else ``None``.

    On one or two axle boxes the family is no evidence of a track feature: a polygon of order ``n``
    with its harmonic ``2n`` makes the same family, every ``2 pi R / n`` metres. Taken as the support
    line, the spacing would move onto the polygon and the fastener rule remove it; so where the record
    also shows a line at the spacing in force (the support line where it was expected), a family on a
    wheel's order is not taken.
    """
    for r in radii:
        n = round(2.0 * math.pi * r / support.spacing_m)
        if n >= 1 and wheel_circumference(n * support.spacing_m, support.resolution, radii, radius_uncertainty):
            return n
    return None


def _line_at(spectra: tuple[np.ndarray, np.ndarray, float] | None, spacing_m: float) -> bool:
    """Whether the spatial spectra show a line within two bins of ``1 / spacing_m``
    (:func:`~polywheel.detect.geometry.common_lines.line_stands_near`)."""
    if spectra is None:
        return False
    return line_stands_near(spectra, 1.0 / spacing_m, 2.0 * float(spectra[0][1] - spectra[0][0]))


def unmeasured_spacing_warning(
    recording: Recording, geometry: dict[str, Any], stated: dict[str, tuple[int, ...]]
) -> str | None:
    """The warning when a stated order may be the fastener passing line of a spacing nobody gave or measured.

    The default spacing stands unchecked when the record shows no support line
    (``geometry["fastener_spacing_m"]["measured"]`` is ``None``). With both boxes of fewer than
    :data:`~polywheel.detect.geometry.common_lines.LONE_LINE_MIN_AXLES` axles recorded, a support
    line without its harmonic cannot be told from a polygon: a stated order ``n`` of a wheel of
    radius ``R`` at a plausible spacing ``2 pi R / n`` (:data:`FASTENER_RANGE_M`) may be it.
    ``stated``: channel -> its stated orders.
    """
    entry = geometry.get("fastener_spacing_m", {})
    if entry.get("source") != "default" or entry.get("measured", 0.0) is not None:
        return None
    if len(_axle_pairs(recording, list(recording.channels))) >= LONE_LINE_MIN_AXLES:
        return None
    lo, hi = FASTENER_RANGE_M
    maybe = []
    for name, orders in stated.items():
        radius = radius_of(recording, name)
        maybe += [f"order {n} on {name} ({2 * np.pi * radius / n:.3f} m)" for n in orders
                  if lo <= 2 * np.pi * radius / n <= hi]
    if not maybe:
        return None
    return (
        f"geometry: the fastener spacing was not given and the record shows no support line to measure it from (too "
        f"few axle boxes to tell a support line without its harmonic from a polygon): {', '.join(maybe)} may be the "
        f"fastener passing line at that spacing rather than a polygon - give fastener_spacing_m"
    )


def _axle_pairs(recording: Recording, names: list[str]) -> list[tuple[int, int]]:
    """Indices into ``names`` of the left and right box of each axle recorded on both rails."""
    sides: dict[int, dict[str, int]] = {}
    for i, n in enumerate(names):
        p = recording.positions.get(n)
        if p is not None:
            sides.setdefault(p.axle, {})[p.side] = i
    return [(s["L"], s["R"]) for _, s in sorted(sides.items()) if "L" in s and "R" in s]


def _fastener_families(lines: list[TrackLine], refs: tuple[float, ...]) -> tuple[float, ...]:
    """The spacings ``refs`` and the families found at 2 and 3 times one of them (its subharmonic families)."""
    sub = [t.spacing_m for t in lines for r in refs if any(abs(t.spacing_m / r - q) < 0.01 for q in (2, 3))]
    return (*refs, *sub)


def _track_period(
    out: ResolvedGeometry,
    track_comb: Callable[[tuple[float, ...], float], TrackPeriod | None],
    lines: list[TrackLine],
    support: TrackLine | None,
    fastener_spacing_m: float,
    src: dict[str, str],
    cfg: AnalysisConfig,
    factor: float,
) -> None:
    """The track period: measured from the common comb, beside a given one (in force when given).

    ``track_comb`` searches the comb on the spectra read at the given speed (``None`` without
    them), where ``lines`` were read too; ``factor`` (the speed check's correction) turns their
    distances into those at the speed in force.
    """
    given = cfg.track_period_m
    source = src.get("track_period_m", "default")
    # the fastener line's comb (the spacing in force, the support line found and its subharmonic
    # families, 2 and 3 times its spacing), at the speed the spectra were read with
    refs = (fastener_spacing_m / factor, *([support.spacing_m] if support is not None else []))
    found = track_comb(_fastener_families(lines, refs), factor)
    if found is None:
        if given is not None:
            out.geometry["track_period_m"] = geometry_entry(given, source, kind=period_kind(given))
        return
    measured = found.period_m * factor
    unc = measured * float(np.hypot(cfg.speed_uncertainty, found.resolution))
    harmonics = len(found.harmonics)
    if given is None:
        out.geometry["track_period_m"] = geometry_entry(
            round(measured, 4), "measured", round(unc, 4), kind=period_kind(measured), harmonics=harmonics
        )
        out.config = out.config.replace(track_period_m=round(measured, 4))
        return
    out.geometry["track_period_m"] = geometry_entry(
        given, source, measured=round(measured, 4), kind=period_kind(given), harmonics=harmonics
    )
    if abs(measured - given) > max(_DISAGREE_SIGMAS * unc, 0.01 * given):
        out.warnings.append(
            f"geometry: the given track period {given:g} m ({source}) disagrees with the record's comb of "
            f"common lines, {measured:.3f} m ({harmonics} harmonics); the given period is used"
        )
