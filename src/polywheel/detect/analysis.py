"""From a :class:`~polywheel.io.Recording` to :class:`~polywheel.detect.Findings`, stage by stage.

Per channel (:func:`analyze_channel`), top to bottom:

1. **check** the samples (saturation, dead sensor) and keep the stretch at speed;
2. **preprocess** (``preprocess="anc"``: adaptive noise cancellation against a
   reference channel, :mod:`polywheel.detect.pictures`);
3. **speed** (:mod:`polywheel.detect.speed`): the given speed, checked and if
   need be corrected or replaced from the fastener passing line;
4. **lines** (:mod:`polywheel.detect.lines`): the extractor registered as
   ``method`` (default the order spectrum) gives the candidate lines near
   integer orders, the other significant lines and the noise floor; the
   lowest orders are read from the track-cancelled record
   (:mod:`polywheel.detect.track_cancel`) where there is one;
5. **rules** (:mod:`polywheel.detect.rules`): each candidate goes through the
   per-line rules of the registry (first reason wins), is sized
   (:mod:`polywheel.detect.sizing`) and goes through the rules that judge by
   size; the lines away from integer orders through ``non_integer``;
6. **severity** (:mod:`polywheel.detect.severity`): amplitude (mm) -> roughness
   level (dB re 1 µm) -> class, critical at loss of contact;
7. **pictures** (optional, never used by the decision).

Then, across channels (:func:`analyze`), the record rules of the registry
(track lines, common mode, cross-talk) on the findings of all channels with
the typed :class:`~polywheel.detect.evidence.RecordEvidence`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from polywheel import __version__
from polywheel._names import shown_name, shown_names
from polywheel._parallel import ordered_map
from polywheel._renamed import renamed_parameter
from polywheel.calibration.model import Calibration, default_calibration, load_calibration
from polywheel.calibration.reading import (
    calibration_extrapolation,
    calibration_order,
    line_acceleration,
)
from polywheel.detect.analysis_cache import current_cache, in_cache, with_analysis_cache
from polywheel.detect.attribution import attribute, evidence_channels, planned_reads
from polywheel.detect.car_scale import analyze_at_car_scale
from polywheel.detect.car_speed import CarSpeedHook, analyze_at_car_speed
from polywheel.detect.config import AnalysisConfig
from polywheel.detect.evidence import ChannelContext, ChannelEvidence, RecordEvidence
from polywheel.detect.extractors import extract_lines
from polywheel.detect.findings import (
    ChannelAnalysis,
    ChannelFindings,
    ExcludedLine,
    Findings,
    OrderFinding,
)
from polywheel.detect.flat_speed import speed_checked_for_flat
from polywheel.detect.geometry.record import (
    TRACK_FAMILY_MIN_BOXES,
    resolve_geometry,
    unmeasured_spacing_warning,
)
from polywheel.detect.grouping import radius_of
from polywheel.detect.lines import (
    LineCandidate,
    LineTable,
    low_order_record_warning,
)
from polywheel.detect.local_defects import attribute_channels, local_defect_stage
from polywheel.detect.method_band import limit_order_range
from polywheel.detect.orders import (
    fastener_order,
    harmonic_frequencies,
)
from polywheel.detect.pictures import anc, pictures
from polywheel.detect.rebuilt_records import REBUILDABLE_SIGNAL, rebuild_samples, rebuild_signal
from polywheel.detect.roughness import (
    PendingRoughness,
    finish_roughness,
    limit_curve_for,
    roughness_lines,
    roughness_spectrum,
)
from polywheel.detect.rules import RULES, Rule, unmet_requirements
from polywheel.detect.rules.non_integer import radius_hints
from polywheel.detect.severity import roughness_level_db, severity_class
from polywheel.detect.signal_reads import read_planned
from polywheel.detect.sizing import amplitude_uncertainty, size_line
from polywheel.detect.speed import (
    MAX_PLAUSIBLE_SPEED_KMH,
    MIN_SPEED_MPS,
    OBSERVABLE_FRACTION_OF_FS,
    _extremes,
    distance_scale,
    estimate_speed,
    running_stretch,
)
from polywheel.detect.track_cancel import TrackCancelled, cancel_track
from polywheel.io.recording import Recording, WheelPosition
from polywheel.io.validate import clipping_fraction

__all__ = ["analyze", "analyze_channel", "LineCandidate", "MAX_PLAUSIBLE_SPEED_KMH", "DEFAULT_METHOD"]

log = logging.getLogger(__name__)

#: The line extractor used unless another ``method`` is named.
DEFAULT_METHOD = "order-spectrum"
#: At most this many excluded lines are kept per channel (strongest first).
MAX_EXCLUDED_LINES = 20
#: Excluded lines closer than this (orders) to a stronger one are its leakage (dropped).
EXCLUDED_MIN_SEPARATION = 0.25
#: A channel whose rms (mean removed) is below this (m/s²) is a dead or disconnected sensor.
DEAD_CHANNEL_RMS_MS2 = 1e-3
#: A record with this many samples (and this fraction of it) flat at its extreme is clipped
#: (:func:`polywheel.io.validate.clipping_fraction`).
SATURATED_MIN_SAMPLES = 5
SATURATED_MIN_FRACTION = 1e-4
#: A wheel radius this far (relative) from the calibration's gets a warning.
CALIBRATION_RADIUS_WARNING = 0.03


@with_analysis_cache  # the work the channels and stages share, kept for this call only
def analyze(
    recording: Recording,
    *,
    config: AnalysisConfig | None = None,
    channels: Sequence[str] | None = None,
    pictures: bool = False,
    method: str | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    calibration: Calibration | None = None,
    workers: int = 1,
) -> Findings:
    """Find polygon orders and their severity on every channel of a recording.

    Parameters
    ----------
    recording : Recording
        Axle-box accelerations (m/s²) with a speed (constant or per sample)
        and rolling radii.
    config : AnalysisConfig, optional
        Detector settings; default ``AnalysisConfig()``.
    channels : sequence of str, optional
        Channels to analyse (default all; an ANC reference channel is not
        analysed itself unless named).
    pictures : bool
        Also compute the per-channel pictures (:class:`ChannelAnalysis`),
        carried on the result as ``findings.pictures`` (not in ``to_dict``).
    method : str, optional
        Line extractor (:data:`polywheel.detect.extractors.EXTRACTORS`); default
        ``config.line_method``.
    progress : callable, optional
        Called as ``progress(done, total, channel)`` after each channel.
    calibration : Calibration, optional
        Overrides ``config.calibration`` and the shipped default.
    workers : int
        Channels analysed at once, in threads (the FFTs and array work release
        the GIL). The findings are the same for any value; the memory of the
        per-channel stage grows with it. ANC preprocessing and the pictures
        (numba kernels) always run one channel at a time.

    Returns
    -------
    Findings

    Raises
    ------
    ValueError
        If the recording has no speed, a channel is unknown, the speed is
        too low for the angle domain, the record is shorter than a few
        wheel revolutions (the message names the channel), the method unknown
        or ``workers`` not a positive integer.

    Examples
    --------
    >>> from polywheel.detect import analyze
    >>> findings = analyze(recording)            # doctest: +SKIP
    >>> findings.channel("axlebox_1L").orders     # doctest: +SKIP
    """
    cfg = config if config is not None else AnalysisConfig()
    if not isinstance(cfg, AnalysisConfig):
        raise ValueError(f"config must be an AnalysisConfig, got {type(cfg).__name__}")
    cfg, geometry_sources = cfg.with_geometry(recording.metadata)
    method = method if method is not None else cfg.line_method
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, was {workers!r}")
    if recording.speed is None:
        raise ValueError(
            "recording has no speed: give one (e.g. --speed-kmh) or a speed channel"
        )
    if calibration is None:
        calibration = load_calibration(cfg.calibration) if cfg.calibration else default_calibration()
    report = _channels_to_analyse(recording, channels, cfg)
    limit_curve_for(cfg.limit_curve)  # a bad limit curve is refused before any work
    # every axle box of the file informs the decision about the ones asked for (--channel selects
    # what is reported, not the evidence used)
    names = evidence_channels(recording, report, cfg.reference_channel if cfg.preprocess == "anc" else None)
    reference = None
    if cfg.preprocess == "anc" and cfg.reference_channel is not None:
        reference = recording.channels[cfg.reference_channel]

    # a constant speed stays one number (a read-only view of it per sample, the same values)
    speed = (np.broadcast_to(np.float64(recording.speed), (recording.n_samples,))
             if np.ndim(recording.speed) == 0 else np.asarray(recording.speed_series(), dtype=np.float64))
    tracks: dict[str, TrackCancelled] = {}
    # the record's speed cross-check, fastener spacing and axle positions (polywheel.detect.geometry.record)
    resolved = resolve_geometry(recording, speed, cfg, geometry_sources)
    cfg, speed, axle_positions = resolved.config, resolved.speed_mps, resolved.axle_positions
    tracks_at_speed = float(speed.min()) >= MIN_SPEED_MPS and cfg.track_cancellation and cfg.preprocess != "anc"
    if tracks_at_speed:
        tracks = cancel_track(recording, speed, cfg, axle_positions)

    results: list[ChannelFindings] = []
    details: dict[str, ChannelAnalysis] = {}
    evidence: dict[str, ChannelEvidence] = {}

    spacing_given = resolved.geometry["fastener_spacing_m"]["source"] in ("config", "metadata")
    # the support line read inside the default's window (the default stands for the speed stage): where it lies,
    # when common to 3 or more boxes (on one or two, a polygon with its harmonic reads the same)
    common = not spacing_given and len(recording.channels) >= TRACK_FAMILY_MIN_BOXES
    line_spacing = resolved.geometry["fastener_spacing_m"].get("measured") if common else None
    votes = None if spacing_given or not cfg.speed_from_fastener else CarSpeedHook()

    def one_channel(name: str, factor: float = 1.0, hook: CarSpeedHook | None = votes,
                    ) -> tuple[ChannelFindings, ChannelAnalysis, ChannelEvidence | None]:
        pos = recording.positions.get(name)
        return _analyze_channel(
            recording.channels[name],
            fs=recording.fs,
            speed_mps=speed if factor == 1.0 else speed * factor,
            radius_m=radius_of(recording, name),
            cfg=cfg,
            cal=calibration,
            channel=name,
            wheel_position=None if pos is None else str(pos),
            reference=reference,
            track=tracks.pop(name, None),  # not needed after its channel
            # an axle box analysed only as evidence for the reported ones: its lines, rules and
            # flats inform them; its pictures and roughness spectrum are never shown
            want_pictures=pictures and name in report,
            method=method,
            spacing_known=spacing_given,
            support_spacing_m=None if line_spacing is None else line_spacing * factor,
            want_roughness=name in report, roughness_after_record=True,  # finish_roughness builds it below
            car_speed=hook,
        )

    numba_stages = cfg.preprocess == "anc" or (pictures and cfg.tf_picture)

    def each(fn: Callable[[str], Any], boxes: Sequence[str]) -> Iterable[Any]:
        """``fn`` of each box, in order: lazily one at a time or in threads, each with this analysis's cache."""
        return ordered_map(in_cache(current_cache(), fn), boxes, 1 if numba_stages else workers, pool="thread")

    def again(boxes: Sequence[str], factor: float, hook: CarSpeedHook) -> list[Any]:
        """``boxes`` analysed at the car's speed (their track-cancelled records made at it)."""
        if tracks_at_speed:
            tracks.update(cancel_track(recording, speed * factor, cfg, axle_positions and {
                k: p * factor for k, p in axle_positions.items()}))
        return list(each(lambda n: one_channel(n, factor, hook), boxes))

    channel_results = each(one_channel, names)
    if votes is not None:  # one car, one speed: the boxes its decision puts elsewhere analysed again
        channel_results = analyze_at_car_speed(names, list(channel_results), votes, again)
    channel_results, scale_warnings = analyze_at_car_scale(list(channel_results), lambda n: radius_of(recording, n), again)
    for i, (name, (cf, ca, ev)) in enumerate(zip(names, channel_results, strict=True)):
        if resolved.warnings:
            cf = replace(cf, warnings=(*resolved.warnings, *cf.warnings))
        results.append(cf)
        if pictures:
            details[name] = ca
        if ev is not None:
            evidence[name] = ev
        if progress is not None:
            progress(i + 1, len(names), name)

    record = RecordEvidence(
        channels=evidence,
        positions=dict(recording.positions),
        radii={n: radius_of(recording, n) for n in recording.channels},
        axle_positions=axle_positions,
        calibration=calibration,
        wheelbase_m=resolved.wheelbase_m,
        axle_position_uncertainty_m=resolved.axle_position_uncertainty_m,
    )
    record_rules = _rules("record", cfg)
    # what the record rules and the attribution read off the boxes' signals: one build of each
    read_planned(results, record, [r.reads for r in record_rules if r.reads is not None and not r.reads_ride_under(cfg)],
                 [planned_reads, *(r.reads for r in record_rules if r.reads is not None and r.reads_ride_under(cfg))])
    for rule in record_rules:
        results = rule.apply(results, record, config=cfg)
    results = attribute_channels(results, record.radii, ExcludedLine)  # one impact heard on several boxes: its wheel keeps it
    attributed = attribute(results, record, cfg)
    # the spectrum without the lines the record rules and the attribution took out
    results = [finish_roughness(r) for r in attributed.channels if r.channel in report]
    unmeasured = unmeasured_spacing_warning(recording, resolved.geometry, {r.channel: tuple(
        int(o.order) for o in r.orders) for r in results})

    settings = cfg.to_dict()
    settings["calibration_source"] = calibration.metadata.get("source", cfg.calibration or "default")
    settings["lines"]["method"] = method
    settings["geometry_sources"] = geometry_sources
    source = recording.provenance.get("source")
    return Findings(
        channels=tuple(results),
        settings=settings,
        source=str(source) if source else None,
        version=__version__,
        warnings=(*resolved.warnings, *scale_warnings, *attributed.warnings, *_evidence_note(report, names), *filter(None, [unmeasured])),
        skipped_rules=_skipped_rules(names, recording.positions, cfg),
        pictures={k: v for k, v in details.items() if k in report},
        attribution_features={k: v for k, v in attributed.features.items() if k[0] in report},
        calibration=calibration.provenance,
        geometry=resolved.geometry,
    )


@with_analysis_cache
@renamed_parameter("speed_ms", "speed_mps")
def analyze_channel(
    x: np.ndarray,
    *,
    fs: float,
    speed_mps: float | np.ndarray,
    radius_m: float,
    config: AnalysisConfig | None = None,
    calibration: Calibration | None = None,
    channel: str = "channel",
    wheel_position: str | None = None,
    reference: np.ndarray | None = None,
    track: TrackCancelled | None = None,
    want_pictures: bool = True,
    method: str | None = None,
) -> tuple[ChannelFindings, ChannelAnalysis]:
    """Analyse one channel (the per-line and per-channel rules; see the module docstring).

    Parameters
    ----------
    x : 1-D array
        Axle-box acceleration, m/s².
    fs : float
        Sampling rate, Hz.
    speed_mps : float or 1-D array
        Speed, m/s (constant or one value per sample).
    radius_m : float
        Rolling radius, m.
    config, calibration, method
        As for :func:`analyze`.
    channel, wheel_position : str
        Names carried into the findings.
    reference : 1-D array, optional
        ANC reference signal (used when ``config.preprocess == "anc"``).
    track : TrackCancelled, optional
        This channel's record with the rail's common track component removed
        (:func:`polywheel.detect.track_cancel.cancel_track`); the orders it
        covers are read from it.
    want_pictures : bool
        Compute the WVD / EEMD-WVD pictures (if ``config.tf_picture``).

    Returns
    -------
    (ChannelFindings, ChannelAnalysis)

    Raises
    ------
    ValueError
        On a too-low speed or a too-short record (naming ``channel``).
    """
    cfg, sources = (config if config is not None else AnalysisConfig()).with_geometry()
    cf, ca, _ = _analyze_channel(
        x, fs=fs, speed_mps=speed_mps, radius_m=radius_m, cfg=cfg,
        cal=calibration if calibration is not None else default_calibration(),
        channel=channel, wheel_position=wheel_position, reference=reference, track=track,
        want_pictures=want_pictures, method=method if method is not None else cfg.line_method,
        spacing_known=sources.get("fastener_spacing_m") != "polywheel.params",
    )
    return cf, ca


def _analyze_channel(
    x: np.ndarray,
    *,
    fs: float,
    speed_mps: float | np.ndarray,
    radius_m: float,
    cfg: AnalysisConfig,
    cal: Calibration,
    channel: str,
    wheel_position: str | None,
    reference: np.ndarray | None,
    track: TrackCancelled | None,
    want_pictures: bool,
    method: str,
    spacing_known: bool,
    want_roughness: bool = True,
    roughness_after_record: bool = False,
    car_speed: CarSpeedHook | None = None,
    support_spacing_m: float | None = None,
) -> tuple[ChannelFindings, ChannelAnalysis, ChannelEvidence | None]:
    explicit_range = cfg.max_order is not None
    cfg = cfg.for_radius(radius_m)  # this wheel's order range (from the shortest wavelength searched)
    # 1. check the samples, keep the stretch at speed
    given = x
    x = np.asarray(x, dtype=np.float64)
    v = np.broadcast_to(np.asarray(speed_mps, dtype=np.float64), x.shape)
    if not (np.ndim(speed_mps) == 0 or v.strides == (0,)):
        v = v.copy()  # a constant speed stays a view of one number (no whole-record array)
    warnings: list[str] = []
    clipped = clipping_fraction(x) * x.size
    if clipped >= max(SATURATED_MIN_SAMPLES, SATURATED_MIN_FRACTION * x.size):
        warnings.append(
            f"sensor saturated: {clipped:.0f} samples ({100 * clipped / x.size:.2g}% of the record) sit flat at "
            f"the extreme {float(np.max(np.abs(x))):.4g} m/s^2; line amplitudes (and amplitude_mm) are lower bounds"
        )
    start, stop, trimmed = running_stretch(v, fs, channel)
    if trimmed is not None:
        x, v = x[start:stop], v[start:stop]
        track = None  # its samples refer to the whole record
        if reference is not None:
            reference = np.asarray(reference)[start:stop]
        warnings.append(trimmed)
    x = x - x.mean()

    # 2. preprocess
    preprocessed = cfg.preprocess == "anc" and reference is not None
    if preprocessed:
        x = anc(x, np.asarray(reference, dtype=np.float64), cfg)

    # 3. speed
    # a long record's samples are not held beside its angle signal: the angle resampling, the
    # rules, the pictures and the record rules rebuild them from the recording (the same
    # operations, the same values)
    rebuilt = None if preprocessed else rebuild_samples(given, start, stop, trimmed is not None)
    n_x = x.size
    on_demand = rebuilt is not None and n_x > _SAMPLES_ON_DEMAND_MIN
    x_rms = _rms(x)
    samples: np.ndarray | Callable[[], np.ndarray] = x
    decided = None if car_speed is None else car_speed.decided  # the car's word on the second pass
    if rebuilt is not None and on_demand:
        samples = rebuilt
        del x
        estimate = estimate_speed(rebuilt(), fs, v, radius_m, cfg, channel, samples=rebuilt,
                                  spacing_known=spacing_known, fastener_decision=decided)
    else:
        estimate = estimate_speed(x, fs, v, radius_m, cfg, channel, spacing_known=spacing_known,
                                  fastener_decision=decided)
    if car_speed is not None:
        estimate = car_speed.said(channel, estimate)
    given_speed_mean = float(np.mean(v))  # a flat's comb can pull the check off: then the given speed is kept
    v, speed_warnings, flat_checked = speed_checked_for_flat(samples, fs, v, estimate.speed_mps, radius_m,
                                                             estimate.warnings)
    warnings.extend(speed_warnings)
    f_rev = (v / (2.0 * np.pi * radius_m) if v.strides != (0,) or v.size < 2
             else np.broadcast_to(v[0] / (2.0 * np.pi * radius_m), v.shape))
    f_rev_mean, v_mean, (f_rev_max, f_rev_min) = float(np.mean(f_rev)), float(np.mean(v)), _extremes(f_rev)
    mean_speed_kmh, speed_spread = v_mean * 3.6, (f_rev_max - f_rev_min) / f_rev_mean
    not_judged_reason = _dead_sensor(x_rms, warnings)
    _calibration_warnings(cal, mean_speed_kmh, radius_m, warnings)

    # 4. lines (the orders this method resolves at this rate and speed)
    cfg, cut = limit_order_range(method, cfg, explicit=explicit_range, fs=fs, f_rev_max=f_rev_max, radius_m=radius_m)
    if cut is not None:
        warnings.append(cut)
    # a lazy-samples extractor builds the record again only if it resamples (after a speed correction)
    table = extract_lines(method, samples, fs, v, radius_m, cfg, track=track, angle=estimate.angle)
    f_obs = OBSERVABLE_FRACTION_OF_FS * fs
    n_obs = int(f_obs // f_rev_max)
    n_max = cfg.max_order_for(radius_m)
    short = low_order_record_warning(table.signal.n_revs, v_mean, radius_m)
    if short is not None:
        warnings.append(short)
    if n_obs < n_max:
        warnings.append(
            f"orders above {n_obs} are not observable: order {n_max} lies at "
            f"{n_max * f_rev_max:.1f} Hz at {3.6 * float(v.max()):.0f} km/h, above "
            f"{OBSERVABLE_FRACTION_OF_FS:g} fs = {f_obs:.0f} Hz (fs = {fs:g} Hz); they are not judged"
        )
    # 5. local defects (flats) first: their comb is not polygon orders (rule code local_defect), nor a reference
    # the rules read the distance scale from (track_wavelength's fastener line)
    local, local_warnings = ((), ()) if not_judged_reason else local_defect_stage(
        table.signal, table.candidates, fs=fs, speed_mps=v_mean, radius_m=radius_m,
        samples=samples, given_speed_mps=None if flat_checked else given_speed_mean)
    warnings.extend(local_warnings)
    ctx = ChannelContext(
        samples=samples,
        n_samples=n_x,
        fs=fs,
        speed_mps=v,
        radius_m=radius_m,
        table=table,
        # the record's support line (spacing read at the speed given here) at the speed in force, else the spacing's
        fast_orders=fastener_order(radius_m, cfg.geometry.fastener_spacing_m if support_spacing_m is None else
                                   support_spacing_m * v_mean / given_speed_mean) * np.arange(1, cfg.fastener_harmonics + 1),
        observable_order=n_obs,
        observable_hz=f_obs,
        calibration=cal,
        comb_orders=frozenset(local[0].comb_orders) if local else frozenset(),
        # the given speed is a distance scale too, unless the wheel lines showed it off (corrected on their word)
        given_speed_ratio=None if spacing_known or (estimate.vote and estimate.vote.factor != 1.0)
        else given_speed_mean / v_mean,
    )

    # 5b. rules on each line (not the comb's), sizing between those that need no size and those that do
    line_rules, sized_rules = _rules("line", cfg), _rules("sized_line", cfg)
    for c in table.candidates:
        if c.rule == "local_defect" or _first_exclusion(c, line_rules, ctx, cfg):
            continue
        size_line(c, table.signal, cfg, cal, speed_spread, radius_m)
        _first_exclusion(c, sized_rules, ctx, cfg)

    # 6. severity of the kept lines; the excluded ones with their codes
    orders: list[OrderFinding] = []
    excluded: list[ExcludedLine] = []
    for c in table.candidates:
        if c.reason is None:
            orders.append(_graded(c, cfg, cal, radius_m, mean_speed_kmh, f_rev_mean, warnings))
            warnings.extend(c.notes)
        else:
            excluded.append(
                ExcludedLine(
                    frequency_hz=round(c.order * f_rev_mean, 3),
                    acceleration_ms2=round(c.amplitude, 4),
                    reason=c.reason,
                    order_estimate=round(c.order, 3),
                    rule=c.rule or "",
                )
            )
    for rule in _rules("channel", cfg):
        excluded.extend(rule.apply(ctx, config=cfg))
    excluded = _dedupe(excluded)[:MAX_EXCLUDED_LINES]
    warnings.extend(radius_hints(excluded, table.spectrum, table.floor, radius_m))

    kept_orders = () if not_judged_reason else tuple(sorted(orders, key=lambda o: o.order))
    rough = None if not_judged_reason or not want_roughness else roughness_lines(table, cal, radius_m, mean_speed_kmh, n_obs, cfg)
    findings = ChannelFindings(
        channel=channel,
        speed_kmh=round(mean_speed_kmh, 3),
        wheel_radius_m=float(radius_m),
        orders=kept_orders,
        excluded=tuple(excluded),
        wheel_position=wheel_position,
        warnings=tuple(warnings),
        status="not_judged" if not_judged_reason else "judged",
        status_reason=not_judged_reason,
        roughness_spectrum=None if rough is None else PendingRoughness(rough, limit_curve_for(cfg.limit_curve))
        if roughness_after_record else roughness_spectrum(rough, limit_curve_for(cfg.limit_curve), kept=kept_orders, excluded=excluded),
        local_defects=local,
    )

    # 7. pictures
    findings, analysis = _channel_analysis(findings, table, samples, fs, v, radius_m, cfg, want_pictures)
    return findings, analysis, _evidence(
        table, samples if rebuilt is None else rebuilt, n_x, fs, speed_mps, v, radius_m, method, mean_speed_kmh,
        f_rev_mean, cfg
    )


# -- helpers of the stages ------------------------------------------------------
def _channels_to_analyse(recording: Recording, channels: Sequence[str] | None, cfg: AnalysisConfig) -> list[str]:
    names = list(channels) if channels is not None else list(recording.channel_names)
    if channels is None and cfg.reference_channel in names and cfg.preprocess == "anc":
        names.remove(cfg.reference_channel)
    if not names:
        raise ValueError("no channel to analyse")
    for n in names:
        if n not in recording.channels:
            raise ValueError(
                f"no channel {shown_name(n)} (channels: {shown_names(recording.channel_names)})"
            )
    if cfg.preprocess == "anc" and cfg.reference_channel not in recording.channels:
        raise ValueError(
            f"reference_channel {cfg.reference_channel!r} is not a channel of the recording"
        )
    return names


def _evidence_note(report: Sequence[str], names: Sequence[str]) -> tuple[str, ...]:
    extra = [n for n in names if n not in report]
    if not extra:
        return ()
    return (f"{len(extra)} other axle box(es) of the file ({', '.join(extra)}) were analysed as evidence for "
            f"the {len(report)} channel(s) reported",)


def _skipped_rules(names: Sequence[str], positions: Mapping[str, WheelPosition | None], cfg: AnalysisConfig) -> dict[str, str]:
    """Rule code -> why a cross-channel rule could not run, or not for every wheel, with these channels.

    Each record rule declares what it compares a wheel with (``Rule.requires``: the axle boxes
    of its rail, its bogie, enough channels); only the lack of channels counts here. A rule
    that runs but finds nothing is not listed.
    """
    return {u.part: u.reason for u in unmet_requirements(_rules("record", cfg), names, positions)}


def _rules(scope: str, cfg: AnalysisConfig) -> list[Rule]:
    return [r for r in RULES if r.scope == scope and r.enabled(cfg)]


def _first_exclusion(c: LineCandidate, rules: list[Rule], ctx: ChannelContext, cfg: AnalysisConfig) -> bool:
    """Run ``rules`` on ``c`` in order; the first reason excludes it (True). Warning-only rules add notes."""
    for rule in rules:
        if rule.warning_only:
            c.notes.extend(rule.apply(c, ctx, config=cfg))
            continue
        reason = rule.apply(c, ctx, config=cfg)
        if reason is not None:
            c.reason, c.rule = reason, rule.code
            return True
    return False


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(_mean_square(x))) if x.size else 0.0


def _dead_sensor(x_rms: float, warnings: list[str]) -> str | None:
    """The reason (and a warning) when the record's rms ``x_rms`` is a dead sensor's, else ``None``."""
    if x_rms >= DEAD_CHANNEL_RMS_MS2:
        return None
    warnings.append(
        f"dead or constant sensor: rms {x_rms:.3g} m/s^2 after removing the mean (a running axle box "
        "shows far more); the wheel could not be judged (no verdict either way)"
    )
    return f"dead sensor (rms {x_rms:.3g} m/s^2)"


#: Above this many samples a channel's analysed record is rebuilt on demand once its lines are read.
_SAMPLES_ON_DEMAND_MIN = 1 << 22

#: Up to this many samples a channel's evidence keeps its angle signal itself (the record rules read
#: it without resampling the record again); above, a function that rebuilds it (the memory of the
#: record rules then does not grow with the channel count: 8 channels of this size keep ~67 MB).
_KEEP_SIGNAL_MAX = 1 << 18

#: Above this many samples the mean square is summed a block at a time (no whole-record ``x**2``).
_MEAN_SQUARE_BLOCK = 1 << 22


def _mean_square(x: np.ndarray) -> float:
    if x.size <= _MEAN_SQUARE_BLOCK:
        return float(np.mean(x**2))
    total = sum(float(np.sum(x[a : a + _MEAN_SQUARE_BLOCK] ** 2)) for a in range(0, x.size, _MEAN_SQUARE_BLOCK))
    return total / x.size


def _calibration_warnings(cal: Calibration, mean_speed_kmh: float, radius_m: float, warnings: list[str]) -> None:
    if not cal.in_speed_range(mean_speed_kmh):
        warnings.append(
            f"speed {mean_speed_kmh:.0f} km/h outside the calibration "
            f"({cal.speeds_kmh[0]:.0f}-{cal.speeds_kmh[-1]:.0f} km/h): amplitudes read at the table's edge "
            "are extrapolations (marked amplitude_extrapolated)"
        )
    if abs(radius_m - cal.wheel_radius_m) / cal.wheel_radius_m > CALIBRATION_RADIUS_WARNING:
        warnings.append(
            f"wheel radius {radius_m:.3f} m differs from the calibration's "
            f"{cal.wheel_radius_m:.3f} m by more than {100 * CALIBRATION_RADIUS_WARNING:g} %: the calibration "
            "is read at the same frequency (order n x R_cal / R)"
        )


def _graded(
    c: LineCandidate,
    cfg: AnalysisConfig,
    cal: Calibration,
    radius_m: float,
    mean_speed_kmh: float,
    f_rev_mean: float,
    warnings: list[str],
) -> OrderFinding:
    """The severity stage for one kept line: level, class, critical at loss of contact."""
    level = round(roughness_level_db(c.amplitude_mm), 2)  # the class of the level as stored and shown
    sev = severity_class(level, cfg.severity_thresholds_db)
    n_cal = calibration_order(c.nearest, radius_m, cal)
    extrapolated = calibration_extrapolation(c.nearest, radius_m, mean_speed_kmh, cal)
    if extrapolated is not None:
        warnings.append(f"order {c.nearest}: amplitude extrapolated, {extrapolated}")
    limit = cal.contact_loss_at(n_cal, mean_speed_kmh)
    if limit is not None and c.amplitude >= limit:
        sev = "critical"
        if cal.amplitude_is_lower_bound(c.amplitude, n_cal, mean_speed_kmh):
            warnings.append(
                f"order {c.nearest}: {c.amplitude:.1f} m/s² beyond the calibration's range "
                f"(loss of contact at {limit:.1f} m/s²); amplitude_mm is a lower bound"
            )
        else:
            warnings.append(
                f"order {c.nearest}: {c.amplitude:.1f} m/s² beyond loss of contact (from {limit:.1f} m/s²); "
                "amplitude_mm read from the calibration's large-amplitude table"
            )
    unc = amplitude_uncertainty(c.amplitude_mm, sev, c.nearest, radius_m, mean_speed_kmh, cal,
                                cfg.severity_thresholds_db)
    return OrderFinding(
        order=c.nearest,
        frequency_hz=round(c.nearest * f_rev_mean, 3),
        amplitude_mm=round(c.amplitude_mm, 5),
        roughness_db=level,
        acceleration_ms2=round(c.amplitude, 4),
        severity=sev,
        confidence=round(float(min(1.0, 1.0 - 1.0 / max(c.snr, 1.0) ** 2)), 4),
        persistence=round(c.persistence, 3),
        amplitude_uncertainty_db=unc.uncertainty_db,
        amplitude_range_mm=unc.range_mm,
        possible_severities=unc.possible_severities,
        amplitude_extrapolated=extrapolated,
        line_acceleration_ms2=round(line_acceleration(c.amplitude_mm, c.amplitude, n_cal, mean_speed_kmh, cal), 6),
    )


def _dedupe(lines: list[ExcludedLine], min_separation: float = EXCLUDED_MIN_SEPARATION) -> list[ExcludedLine]:
    """Strongest first; drop weaker lines within ``min_separation`` order of a kept one (leakage)."""
    kept: list[ExcludedLine] = []
    for e in sorted(lines, key=lambda e: -e.acceleration_ms2):
        o = e.order_estimate if e.order_estimate is not None else 0.0
        if all(abs(o - (k.order_estimate or 0.0)) >= min_separation for k in kept):
            kept.append(e)
    return kept


def _channel_analysis(
    findings: ChannelFindings,
    table: LineTable,
    samples: np.ndarray | Callable[[], np.ndarray],
    fs: float,
    v: np.ndarray,
    radius_m: float,
    cfg: AnalysisConfig,
    want_pictures: bool,
) -> tuple[ChannelFindings, ChannelAnalysis]:
    times, freqs, ew, w = None, None, None, None
    kept: tuple[int, ...] = ()
    if want_pictures and cfg.tf_picture:
        try:
            times, freqs, ew, w, kept = pictures(samples() if callable(samples) else samples, fs, cfg)
        except ImportError as exc:  # signal core not available
            findings = replace(findings, warnings=(*findings.warnings, f"time-frequency pictures unavailable ({exc})"))
    spec, cancelled = table.spectrum, table.cancelled
    analysis = ChannelAnalysis(
        channel=findings.channel,
        times=times if times is not None else np.zeros(0),
        frequencies=freqs if freqs is not None else np.zeros(0),
        eemd_wvd=ew if ew is not None else np.zeros((0, 0)),
        wvd=w,
        order_axis=spec.orders,
        order_spectrum=spec.amplitude if cancelled is None else cancelled.spliced(spec),
        harmonic_frequencies_hz=harmonic_frequencies(float(np.mean(v)), radius_m, cfg.max_order_for(radius_m)),
        kept_imfs=tuple(kept),
        track_cancelled_order=0.0 if cancelled is None else cancelled.max_order + 0.5,
    )
    return findings, analysis


def _evidence(
    table: LineTable,
    samples: np.ndarray | Callable[[], np.ndarray],
    n_samples: int,
    fs: float,
    given_speed: float | np.ndarray,
    v: np.ndarray,
    radius_m: float,
    method: str,
    mean_speed_kmh: float,
    f_rev_mean: float,
    cfg: AnalysisConfig,
) -> ChannelEvidence | None:
    """What this channel leaves for the record rules (``None`` without a complex spectrum).

    The time record is left as a function that rebuilds it (a trimmed view of
    the recording's samples); the angle signal too when it is longer than
    :data:`_KEEP_SIGNAL_MAX` samples (else it is kept: the record rules read it
    without resampling the record a second time). An ANC output and the
    signal of an extractor not known to resample its input plainly are kept
    as they are.
    """
    spec, floor, cancelled = table.spectrum, table.floor, table.cancelled
    if spec.complex_amplitude is None:
        return None
    # integer orders sit exactly on bins (whole revolutions): the FFT is the exact DFT there
    lines = {
        n: (complex(spec.complex_amplitude[n * spec.n_revs]), float(floor[n * spec.n_revs]))
        for n in range(1, cfg.max_order_for(radius_m) + 1)
        if n * spec.n_revs < floor.size
    }
    if cancelled is not None:
        lines.update(cancelled.lines())
    rebuild = method in REBUILDABLE_SIGNAL and table.signal.values.size > _KEEP_SIGNAL_MAX
    return ChannelEvidence(
        lines=lines,
        mean_speed_kmh=mean_speed_kmh,
        signal=rebuild_signal(samples, fs, v, radius_m) if rebuild else table.signal,
        samples=samples,
        n_samples=n_samples,
        fs=fs,
        rev_rate_hz=f_rev_mean,
        refined_orders={c.nearest: c.order for c in table.candidates},
        cancelled_max_order=cancelled.max_order if cancelled is not None else 0,
        distance_scale=distance_scale(given_speed, v),
    )
