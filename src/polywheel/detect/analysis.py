"""From a :class:`~polywheel.io.Recording` to :class:`~polywheel.detect.Findings`.

Per channel (one axle box, one wheel):

1. **Preprocess** (optional): adaptive noise cancellation against a reference
   channel (``preprocess="anc"``), or an adaptive line enhancer for the
   pictures (``"line_enhancer"``), from :mod:`polywheel.signal`.
2. **Angle domain**: resample onto a uniform grid of the wheel's rotation
   angle ``theta = integral v / R dt`` (a whole number of revolutions) and
   take the Hann-windowed order spectrum. A polygon is a line at an integer
   order whatever the speed does; this is the decision and the amplitude.
   The speed is checked first: above 450 km/h it is taken for a unit error
   (warning); when one constant speed is given but the fastener passing line
   (``v / l_s``, confirmed by its 2nd harmonic) moves between record
   segments, or the strongest line smears over the record, a warning says
   so (``speed_profile_from_fastener`` analyses with the line's profile);
   a clear fastener line off its nominal order corrects a constant speed.
   Only orders below ``0.4 fs`` at the top speed are judged (warning).
   **Lowest orders**: with wheel positions on three or more axles of a rail,
   the track irregularity those axle boxes share (the same profile, passed
   later by each axle) is removed first
   (:mod:`polywheel.detect.track_cancel`); the orders it covers (order 1,
   2.9 m of track on a 0.46 m wheel, and more on rough track) are read from
   that residual, the others from the whole record.
3. **Lines and noise floor**: the floor is a running median of the order
   spectrum over ``floor_window_orders``; a candidate is the largest local
   maximum within the order tolerance of an integer order ``n = 1..max_order``
   whose amplitude is ``detection_snr`` times the floor.
   The tolerance (:func:`polywheel.detect.orders.order_tolerance`) is
   ``hypot(1.5 bins, n * hypot(speed_unc, radius_unc))``, at most 0.3 order.
4. **Lines a round wheel also makes** (the seed's f2) become
   :class:`~polywheel.detect.ExcludedLine`:

   - *fastener passing*: at the order ``k 2 pi R / l_s`` (4.45 for 0.46 m,
     0.65 m) and its harmonics, not integers;
   - *fixed-frequency resonance*: where the speed varies enough within the
     record, a line that is sharper in the time-domain spectrum than in the
     order spectrum does not move with speed; at constant speed a line near a
     configured ``resonances_hz`` entry only gets a warning (cannot be told);
   - *rail corrugation*: fixed to the track, so present over a stretch only;
     the line's amplitude in consecutive segments of the record (the time
     axis) must be present in ``persistence_threshold`` of them; a polygon,
     fixed to the wheel, is present all the time;
   - *fastener sideband*: a line at a stronger order ± the fastener order
     (support modulation; next to integers on worn wheels);
   - *non-integer order*: any other significant line (strong ones get a hint
     listing the (order, radius) pairs within 0.40-0.47 m);
   - *below reporting threshold*: polygons under ``min_amplitude_mm``.
5. **Lines of several channels**: with the axle positions measured from the
   track, a line in phase on every axle of a rail once the delays are removed
   is fixed to the track (whole-record corrugation); a line in phase *in time*
   on all of four or more channels is interference, not a wheel.
   **Cross-talk** (several channels with wheel positions): track lines
   common to both axles of a rail; the calibration's complex ratios
   separate each bogie (each axle alone where the radii differ, read at the
   same frequency); what is left under ``crosstalk_neighbour_ratio`` of a
   line at the same frequency on the same axle or rail of the bogie, or under
   ``crosstalk_floor_ratio`` elsewhere, is cross-talk. A dead or constant
   channel is warned as not judged.
6. **Severity** (:mod:`polywheel.detect.severity`): line amplitude (m/s²) ->
   OOR amplitude (mm) via the calibration at the line's order and the
   speed (segment by segment when the speed varies) -> roughness level (dB re
   1 µm) -> class.
7. **Pictures** (``tf_picture``): WVD and EEMD-WVD (seed Eq. 14) of a centred
   excerpt, decimated to ``2 * tf_max_frequency_hz``: for the report (seed
   Fig. 8) and as a visual check of persistence. The decision does not use
   them: the order spectrum integrates the whole record coherently, is
   cheap, and reads amplitudes without cross-terms or EEMD mode mixing;
   EEMD over a whole 10 kHz record would also be far slower than real time.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy import signal as sps
from scipy.ndimage import median_filter

from polywheel import __version__
from polywheel.detect.config import AnalysisConfig
from polywheel.detect.findings import (
    SEVERITY_CLASSES,
    ChannelAnalysis,
    ChannelFindings,
    ExcludedLine,
    Findings,
    OrderFinding,
)
from polywheel.detect.orders import (
    AngleSignal,
    OrderSpectrum,
    angle_resample,
    fastener_order,
    harmonic_frequencies,
    order_spectrum,
    order_tolerance,
    segment_amplitudes,
)
from polywheel.detect.severity import (
    Calibration,
    default_calibration,
    load_calibration,
    roughness_level_db,
    severity_class,
)
from polywheel.detect.track_cancel import (
    MIN_AXLES,
    TrackCancelled,
    cancel_track,
    measure_axle_positions,
)
from polywheel.io.validate import clipping_fraction

__all__ = ["analyze", "analyze_channel", "LineCandidate"]

log = logging.getLogger(__name__)

SEVERITY_ORDER = SEVERITY_CLASSES.index

#: E[|noise amplitude|^2] / median(|noise amplitude|)^2 for a Rayleigh variable (1 / ln 2).
_RAYLEIGH_POWER_PER_MEDIAN2 = 1.0 / math.log(2.0)
_MIN_SPEED_MS = 2.0
_MAX_EXCLUDED_LINES = 20
#: Above this speed (km/h) a recording's speed is taken for a unit error (km/h read as m/s).
MAX_PLAUSIBLE_SPEED_KMH = 450.0
#: A channel whose rms (mean removed) is below this (m/s²) is a dead or disconnected sensor.
_DEAD_CHANNEL_RMS_MS2 = 1e-3
#: Relative half-width of a known resonance (``resonances_hz``) for the constant-speed warning.
_RESONANCE_BAND = 0.01
#: Channels needed before a line common to all of them in time is judged not a wheel's.
_COMMON_MODE_MIN_CHANNELS = 4
#: A record with this many samples (and this fraction of it) flat at its extreme is clipped
#: (:func:`polywheel.io.validate.clipping_fraction`).
_SATURATED_MIN_SAMPLES = 5
_SATURATED_MIN_FRACTION = 1e-4
#: Orders are judged only below this fraction of the sampling rate (anti-alias roll-off).
_OBSERVABLE_FRACTION_OF_FS = 0.4


@dataclass
class LineCandidate:
    """A significant line of the order spectrum (internal, exposed for inspection)."""

    order: float  # refined peak position, orders
    amplitude: float  # m/s², peak amplitude (Hann DFT at the refined order)
    floor: float  # m/s², local noise floor
    nearest: int  # nearest integer order
    tolerance: float
    reason: str | None = None  # None: polygon; else why excluded
    persistence: float = 1.0
    amplitude_mm: float = 0.0
    notes: list[str] = field(default_factory=list)
    # read from the track-cancelled record (low orders): its angle signal and samples
    signal: AngleSignal | None = field(default=None, repr=False)
    samples: np.ndarray | None = field(default=None, repr=False)

    @property
    def snr(self) -> float:
        return self.amplitude / self.floor if self.floor > 0 else math.inf


def analyze(
    recording: Any,
    *,
    config: AnalysisConfig | None = None,
    channels: Sequence[str] | None = None,
    return_details: bool = False,
    progress: Callable[[int, int, str], None] | None = None,
    calibration: Calibration | None = None,
) -> Findings | tuple[Findings, dict[str, ChannelAnalysis]]:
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
    return_details : bool
        Also return the per-channel pictures (:class:`ChannelAnalysis`).
    progress : callable, optional
        Called as ``progress(done, total, channel)`` after each channel.
    calibration : Calibration, optional
        Overrides ``config.calibration`` and the shipped default.

    Returns
    -------
    Findings, or (Findings, dict of channel -> ChannelAnalysis)

    Raises
    ------
    ValueError
        If the recording has no speed, a channel is unknown, the speed is
        too low for the angle domain, or the record is shorter than a few
        wheel revolutions (the message names the channel).

    Examples
    --------
    >>> from polywheel.detect import analyze
    >>> findings = analyze(recording)            # doctest: +SKIP
    >>> findings.channel("axlebox_1L").orders     # doctest: +SKIP
    """
    cfg = config if config is not None else AnalysisConfig()
    if not isinstance(cfg, AnalysisConfig):
        raise ValueError(f"config must be an AnalysisConfig, got {type(cfg).__name__}")
    if recording.speed is None:
        raise ValueError(
            "recording has no speed: give one (e.g. --speed-kmh) or a speed channel"
        )
    if calibration is None:
        calibration = load_calibration(cfg.calibration) if cfg.calibration else default_calibration()
    if cfg.max_order > int(calibration.orders[-1]):
        raise ValueError(
            f"max_order {cfg.max_order} exceeds the calibration's orders "
            f"({calibration.orders[0]}-{calibration.orders[-1]}); rebuild it with polywheel calibrate --max-order"
        )
    names = list(channels) if channels is not None else list(recording.channel_names)
    if channels is None and cfg.reference_channel in names and cfg.preprocess == "anc":
        names.remove(cfg.reference_channel)
    if not names:
        raise ValueError("no channel to analyse")
    for n in names:
        if n not in recording.channels:
            raise ValueError(
                f"no channel {n!r} (channels: {', '.join(recording.channel_names)})"
            )
    reference = None
    if cfg.preprocess == "anc":
        if cfg.reference_channel not in recording.channels:
            raise ValueError(
                f"reference_channel {cfg.reference_channel!r} is not a channel of the recording"
            )
        reference = recording.channels[cfg.reference_channel]

    speed = np.asarray(recording.speed_series(), dtype=np.float64)
    tracks: dict[str, TrackCancelled] = {}
    axle_positions: dict[str, float] = {}
    if float(speed.min()) >= _MIN_SPEED_MS:
        axle_positions = measure_axle_positions(recording, speed, cfg)
        if cfg.track_cancellation and cfg.preprocess != "anc":
            tracks = cancel_track(recording, speed, cfg, axle_positions)
    results: list[ChannelFindings] = []
    details: dict[str, ChannelAnalysis] = {}
    extras: dict[str, dict[str, Any]] = {}
    for i, name in enumerate(names):
        pos = recording.positions.get(name)
        extras[name] = {}
        cf, ca = analyze_channel(
            recording.channels[name],
            fs=recording.fs,
            speed_ms=speed,
            radius_m=float(recording.wheel_radius[name]),
            config=cfg,
            calibration=calibration,
            channel=name,
            wheel_position=None if pos is None else str(pos),
            reference=reference,
            track=tracks.get(name),
            want_pictures=return_details,
            _extras=extras[name],
        )
        results.append(cf)
        details[name] = ca
        if progress is not None:
            progress(i + 1, len(names), name)

    if axle_positions:
        results = _track_fixed_lines(results, extras, recording, axle_positions, cfg)
    results = _common_mode_lines(results, extras, cfg)
    if cfg.crosstalk_correction:
        results = _track_common_lines(results, extras, recording, cfg)
        results = _crosstalk_correction(results, extras, recording, calibration, cfg)
        results = _weak_crosstalk(results, recording, cfg)

    settings = cfg.to_dict()
    settings["calibration_source"] = calibration.metadata.get("source", cfg.calibration or "default")
    findings = Findings(
        channels=tuple(results),
        settings=settings,
        source=str(recording.provenance.get("source")) if recording.provenance.get("source") else None,
        version=__version__,
    )
    if return_details:
        return findings, details
    return findings


def analyze_channel(
    x: np.ndarray,
    *,
    fs: float,
    speed_ms: float | np.ndarray,
    radius_m: float,
    config: AnalysisConfig | None = None,
    calibration: Calibration | None = None,
    channel: str = "channel",
    wheel_position: str | None = None,
    reference: np.ndarray | None = None,
    track: TrackCancelled | None = None,
    want_pictures: bool = True,
    _extras: dict[str, Any] | None = None,
) -> tuple[ChannelFindings, ChannelAnalysis]:
    """Analyse one channel (see the module docstring for the steps).

    Parameters
    ----------
    x : 1-D array
        Axle-box acceleration, m/s².
    fs : float
        Sampling rate, Hz.
    speed_ms : float or 1-D array
        Speed, m/s (constant or one value per sample).
    radius_m : float
        Rolling radius, m.
    config, calibration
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
    cfg = config if config is not None else AnalysisConfig()
    cal = calibration if calibration is not None else default_calibration()
    x = np.asarray(x, dtype=np.float64)
    v = np.broadcast_to(np.asarray(speed_ms, dtype=np.float64), x.shape).copy()
    warnings: list[str] = []
    clipped = clipping_fraction(x) * x.size
    if clipped >= max(_SATURATED_MIN_SAMPLES, _SATURATED_MIN_FRACTION * x.size):
        warnings.append(
            f"sensor saturated: {clipped:.0f} samples ({100 * clipped / x.size:.2g}% of the record) sit flat at "
            f"the extreme {float(np.max(np.abs(x))):.4g} m/s^2; line amplitudes (and amplitude_mm) are lower bounds"
        )
    slow = v < _MIN_SPEED_MS
    if slow.any():
        # keep the longest stretch at speed (a stop or a start inside the record)
        edges = np.flatnonzero(np.diff(np.concatenate(([1], slow.astype(np.int8), [1]))))
        runs = edges.reshape(-1, 2)  # [start, end) of the runs at speed
        if runs.size == 0:
            raise ValueError(
                f"channel {channel!r}: speed below {_MIN_SPEED_MS} m/s throughout; "
                "the angle domain needs a running train"
            )
        a, b = runs[int(np.argmax(runs[:, 1] - runs[:, 0]))]
        if (b - a) < 0.5 * v.size:
            raise ValueError(
                f"channel {channel!r}: speed below {_MIN_SPEED_MS} m/s in "
                f"{100 * float(slow.mean()):.0f}% of the record; the angle domain needs a running train"
            )
        x, v = x[a:b], v[a:b]
        track = None  # its samples refer to the whole record
        if reference is not None:
            reference = np.asarray(reference)[a:b]
        warnings.append(
            f"analysed {(b - a) / fs:.2f} s of {slow.size / fs:.2f} s: the rest is below {_MIN_SPEED_MS} m/s"
        )
    x = x - x.mean()
    if cfg.preprocess == "anc" and reference is not None:
        x = _anc(x, np.asarray(reference, dtype=np.float64), cfg)
    if cfg.speed_from_fastener and x.size and float(np.ptp(v)) == 0.0 and v[0] > 0:
        v_given = float(v[0])
        profile = _fastener_speed_profile(x, fs, v_given, cfg.fastener_spacing_m)
        if profile is not None:
            v_prof, lo_kmh, hi_kmh = profile
            moves = (
                f"speed not constant: the fastener passing line moves from {lo_kmh:.0f} to {hi_kmh:.0f} km/h "
                f"between record segments, but one speed ({3.6 * v_given:.0f} km/h) was given; "
            )
            if cfg.speed_profile_from_fastener:
                v = v_prof
                warnings.append(
                    f"{moves}used the speed profile estimated from that line "
                    f"(v = f x {cfg.fastener_spacing_m:g} m) - give a speed channel"
                )
            else:
                warnings.append(
                    f"{moves}order lines are smeared and polygons may be missed or underestimated - give a "
                    "speed channel (or set speed_profile_from_fastener to use the line's speed profile)"
                )
        else:
            smear = _smeared_lines(x, fs)
            if smear is not None:
                warnings.append(
                    f"speed probably not constant: the strongest line of the record is {smear:.0f} % weaker "
                    "over the whole record than in its segments (it moves), but one speed was given; "
                    "polygons may be missed or underestimated - give a speed channel"
                )

    try:
        sig = angle_resample(x, fs, v, radius_m)
    except ValueError as exc:
        raise ValueError(f"channel {channel!r}: {exc}") from exc
    if sig.n_revs < 4 * cfg.segment_revolutions:
        warnings.append(
            f"short record ({sig.n_revs} revolutions): persistence (corrugation) test is weak"
        )
    spec = order_spectrum(sig, max_order=cfg.max_order + 2.0)
    floor = _noise_floor(spec, cfg.floor_window_orders)
    if cfg.speed_from_fastener:
        ratio = _fastener_speed_ratio(spec, floor, fastener_order(radius_m, cfg.fastener_spacing_m))
        if ratio is not None:
            v = v * ratio
            warnings.append(
                f"speed corrected by {100 * (ratio - 1):+.2f}% from the fastener passing line "
                f"(v = f x {cfg.fastener_spacing_m:g} m)"
            )
            sig = angle_resample(x, fs, v, radius_m)
            spec = order_spectrum(sig, max_order=cfg.max_order + 2.0)
            floor = _noise_floor(spec, cfg.floor_window_orders)
    f_rev = v / (2.0 * math.pi * radius_m)
    f_rev_mean = float(np.mean(f_rev))
    if float(v.max()) * 3.6 > MAX_PLAUSIBLE_SPEED_KMH:
        warnings.append(
            f"implausible speed {3.6 * float(v.max()):.0f} km/h (above {MAX_PLAUSIBLE_SPEED_KMH:g} km/h): "
            "a km/h column read as m/s? The orders and amplitudes are not trustworthy"
        )
    x_rms = float(np.sqrt(np.mean(x**2))) if x.size else 0.0
    not_judged_reason = None
    if x_rms < _DEAD_CHANNEL_RMS_MS2:
        not_judged_reason = f"dead sensor (rms {x_rms:.3g} m/s^2)"
        warnings.append(
            f"dead or constant sensor: rms {x_rms:.3g} m/s^2 after removing the mean (a running axle box "
            "shows far more); the wheel could not be judged - no polygon verdict"
        )
    mean_speed_kmh = float(np.mean(v)) * 3.6
    speed_spread = float((f_rev.max() - f_rev.min()) / f_rev_mean)

    if not cal.in_speed_range(mean_speed_kmh):
        warnings.append(
            f"speed {mean_speed_kmh:.0f} km/h outside the calibration "
            f"({cal.speeds_kmh[0]:.0f}-{cal.speeds_kmh[-1]:.0f} km/h): amplitudes extrapolated flat"
        )
    if abs(radius_m - cal.wheel_radius_m) / cal.wheel_radius_m > 0.03:
        warnings.append(
            f"wheel radius {radius_m:.3f} m differs from the calibration's "
            f"{cal.wheel_radius_m:.3f} m by more than 3 %: the calibration is read at the same "
            "frequency (order n x R_cal / R)"
        )

    candidates = _integer_order_candidates(spec, floor, cfg, sig)
    cancelled = _cancelled_view(track, fs, v, radius_m, cfg) if track is not None else None
    if cancelled is not None:
        low = _integer_order_candidates(cancelled.spectrum, cancelled.floor, cfg, cancelled.signal)
        for c in low:
            c.signal, c.samples = cancelled.signal, cancelled.values
        candidates = [c for c in low if c.nearest <= cancelled.max_order] + [
            c for c in candidates if c.nearest > cancelled.max_order
        ]
    # observable band: below ~0.4 fs (anti-alias filters roll off towards Nyquist)
    f_obs = _OBSERVABLE_FRACTION_OF_FS * fs
    n_obs = int(f_obs // float(f_rev.max()))
    if n_obs < cfg.max_order:
        warnings.append(
            f"orders above {n_obs} are not observable: order {cfg.max_order} lies at "
            f"{cfg.max_order * float(f_rev.max()):.1f} Hz at {3.6 * float(v.max()):.0f} km/h, above "
            f"{_OBSERVABLE_FRACTION_OF_FS:g} fs = {f_obs:.0f} Hz (fs = {fs:g} Hz); they are not judged"
        )
        for c in candidates:
            if c.nearest > n_obs:
                c.reason = (
                    f"above the observable band (order {c.nearest} > {n_obs}: over "
                    f"{_OBSERVABLE_FRACTION_OF_FS:g} fs = {f_obs:.0f} Hz)"
                )
    o_fast = fastener_order(radius_m, cfg.fastener_spacing_m)
    fast_orders = o_fast * np.arange(1, cfg.fastener_harmonics + 1)
    # time-domain spectra of the whole record (False) and the track-cancelled one (True)
    time_specs: dict[bool, tuple[np.ndarray, np.ndarray]] = {}
    for c in candidates:
        if c.reason is not None:
            continue
        side = _candidate_sideband(c, candidates, fast_orders)
        if side is not None:
            c.reason = side
            continue
        # fastener passing: nearer a fastener harmonic than the integer
        d_fast = np.abs(fast_orders - c.order) if fast_orders.size else np.array([np.inf])
        k = int(np.argmin(d_fast))
        if d_fast[k] <= c.tolerance and d_fast[k] < abs(c.order - c.nearest):
            c.reason = f"fastener passing (harmonic {k + 1} of order {o_fast:.2f})"
            continue
        # fixed-frequency line: only decidable when the speed moves the line by a few bins
        duration = (x.size if c.samples is None else c.samples.size) / fs
        smear_hz = c.nearest * (f_rev.max() - f_rev.min())
        if smear_hz * duration >= 4.0:
            cancelled_record = c.samples is not None
            if cancelled_record not in time_specs:
                time_specs[cancelled_record] = _time_spectrum(x if c.samples is None else c.samples, fs)
            a_f = _band_max(time_specs[cancelled_record], c.nearest * f_rev.min() - 2.0 / duration,
                            c.nearest * f_rev.max() + 2.0 / duration)
            if a_f >= cfg.fixed_line_ratio * c.amplitude:
                c.reason = (
                    "fixed-frequency resonance (does not move with speed: "
                    f"{a_f:.3g} m/s² in the time spectrum vs {c.amplitude:.3g} in the order spectrum)"
                )
                continue
        else:
            for f0 in cfg.resonances_hz:
                band = max(c.tolerance * f_rev_mean, _RESONANCE_BAND * f0)
                if abs(c.order * f_rev_mean - f0) <= band:
                    c.notes.append(
                        f"order {c.nearest} at {c.order * f_rev_mean:.1f} Hz coincides with the "
                        f"known resonance {f0:g} Hz; constant speed cannot tell them apart"
                    )
        # persistence (corrugation is present over a stretch only)
        persistence, amp_mm, acc = _persistence_and_size(
            sig if c.signal is None else c.signal, c, cfg, cal, speed_spread,
            _calibration_order(c.nearest, radius_m, cal),
        )
        c.persistence = persistence
        c.amplitude_mm = amp_mm
        c.amplitude = acc
        if persistence < cfg.persistence_threshold:
            c.reason = (
                f"rail corrugation (present in {100 * persistence:.0f}% of the record only; "
                "a polygon is present all the time)"
            )
            continue
        if amp_mm < cfg.min_amplitude_mm:
            c.reason = f"below reporting threshold ({amp_mm:.4f} mm < {cfg.min_amplitude_mm} mm)"
            continue

    orders: list[OrderFinding] = []
    excluded: list[ExcludedLine] = []
    for c in candidates:
        freq = c.order * f_rev_mean
        if c.reason is None:
            level = roughness_level_db(c.amplitude_mm)
            sev = severity_class(level, cfg.severity_thresholds_db)
            n_cal = _calibration_order(c.nearest, radius_m, cal)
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
            warnings.extend(c.notes)
            orders.append(
                OrderFinding(
                    order=c.nearest,
                    frequency_hz=round(c.nearest * f_rev_mean, 3),
                    amplitude_mm=round(c.amplitude_mm, 5),
                    roughness_db=round(level, 2),
                    acceleration_ms2=round(c.amplitude, 4),
                    severity=sev,
                    confidence=round(float(min(1.0, 1.0 - 1.0 / max(c.snr, 1.0) ** 2)), 4),
                    persistence=round(c.persistence, 3),
                )
            )
        else:
            excluded.append(
                ExcludedLine(
                    frequency_hz=round(freq, 3),
                    acceleration_ms2=round(c.amplitude, 4),
                    reason=c.reason,
                    order_estimate=round(c.order, 3),
                )
            )
    excluded.extend(_non_integer_lines(spec, floor, cfg, candidates, fast_orders, f_rev_mean))
    excluded = _dedupe(excluded)[:_MAX_EXCLUDED_LINES]
    warnings.extend(_radius_hints(excluded, spec, floor, radius_m))

    findings = ChannelFindings(
        channel=channel,
        speed_kmh=round(mean_speed_kmh, 3),
        wheel_radius_m=float(radius_m),
        orders=() if not_judged_reason else tuple(sorted(orders, key=lambda o: o.order)),
        excluded=tuple(excluded),
        wheel_position=wheel_position,
        warnings=tuple(warnings),
        status="not_judged" if not_judged_reason else "judged",
        status_reason=not_judged_reason,
    )
    times, freqs, ew, w = None, None, None, None
    kept: tuple[int, ...] = ()
    if want_pictures and cfg.tf_picture:
        try:
            times, freqs, ew, w, kept = _pictures(x, fs, cfg)
        except ImportError as exc:  # signal core not available
            findings = _with_warning(findings, f"time-frequency pictures unavailable ({exc})")
    analysis = ChannelAnalysis(
        channel=channel,
        times=times if times is not None else np.zeros(0),
        frequencies=freqs if freqs is not None else np.zeros(0),
        eemd_wvd=ew if ew is not None else np.zeros((0, 0)),
        wvd=w,
        order_axis=spec.orders,
        order_spectrum=spec.amplitude if cancelled is None else cancelled.spliced(spec),
        harmonic_frequencies_hz=harmonic_frequencies(float(np.mean(v)), radius_m, cfg.max_order),
        kept_imfs=tuple(kept),
        track_cancelled_order=0.0 if cancelled is None else cancelled.max_order + 0.5,
    )
    if _extras is not None and spec.complex_amplitude is not None:
        # integer orders sit exactly on bins (whole revolutions): the FFT is the exact DFT there
        _extras["lines"] = {
            n: (complex(spec.complex_amplitude[n * spec.n_revs]), float(floor[n * spec.n_revs]))
            for n in range(1, cfg.max_order + 1)
            if n * spec.n_revs < floor.size
        }
        if cancelled is not None:
            _extras["lines"].update(cancelled.lines())
        _extras["mean_speed_kmh"] = mean_speed_kmh
        _extras["signal"] = sig
        _extras["samples"] = x
        _extras["fs"] = fs
        _extras["rev_rate_hz"] = f_rev_mean
        _extras["refined_orders"] = {c.nearest: c.order for c in candidates}
        _extras["cancelled_max_order"] = cancelled.max_order if cancelled is not None else 0
        _extras["distance_scale"] = _distance_scale(speed_ms, v)
    return findings, analysis


# -- steps --------------------------------------------------------------------
@dataclass(frozen=True)
class _CancelledView:
    """The track-cancelled record of a channel in the angle domain (orders up to ``max_order``)."""

    values: np.ndarray
    signal: AngleSignal
    spectrum: OrderSpectrum
    floor: np.ndarray
    max_order: int
    rev_offset: float  # revolutions from the record's start to the view's first sample

    def spliced(self, whole: OrderSpectrum) -> np.ndarray:
        """``whole``'s amplitudes with this view's below ``max_order + 0.5`` (on ``whole``'s axis)."""
        out = whole.amplitude.copy()
        low = whole.orders <= self.max_order + 0.5
        out[low] = np.interp(whole.orders[low], self.spectrum.orders, self.spectrum.amplitude)
        return out

    def lines(self) -> dict[int, tuple[complex, float]]:
        """Complex integer-order lines, phase referred to the record's start like the whole record's."""
        spec, k = self.spectrum, self.spectrum.n_revs
        assert spec.complex_amplitude is not None
        return {
            n: (
                complex(spec.complex_amplitude[n * k] * np.exp(-2j * math.pi * n * self.rev_offset)),
                float(self.floor[n * k]),
            )
            for n in range(1, self.max_order + 1)
            if n * k < self.floor.size
        }


def _cancelled_view(
    track: TrackCancelled, fs: float, v: np.ndarray, radius_m: float, cfg: AnalysisConfig
) -> _CancelledView | None:
    max_order = int(math.floor(track.max_order - cfg.max_order_tolerance))
    if max_order < 1 or track.stop > v.size:
        return None
    values = track.values - track.values.mean()
    try:
        sig = angle_resample(values, fs, v[track.start : track.stop], radius_m)
    except ValueError:
        return None
    spec = order_spectrum(sig, max_order=cfg.max_order + 2.0)
    rate = v[: track.start + 1] / (2.0 * math.pi * radius_m)
    rev_offset = float(np.sum(0.5 * (rate[1:] + rate[:-1])) / fs)
    return _CancelledView(
        values=values,
        signal=sig,
        spectrum=spec,
        floor=_noise_floor(spec, cfg.floor_window_orders),
        max_order=max_order,
        rev_offset=rev_offset,
    )


def _distance_scale(given: float | np.ndarray, used: np.ndarray) -> float | None:
    """``used / given`` speed when one constant factor relates them (a fastener correction), else ``None``.

    ``None`` also when the record was trimmed (a stop) or the speed replaced by a
    profile: the distances then are not a scale of the recording's.
    """
    g = np.asarray(given, dtype=np.float64)
    if g.ndim and g.size != used.size:
        return None
    ratio = used / g
    mean = float(np.mean(ratio))
    return mean if float(np.ptp(ratio)) <= 1e-9 * mean else None


def _noise_floor(spec: OrderSpectrum, window_orders: float) -> np.ndarray:
    size = max(5, int(round(window_orders / spec.resolution)) | 1)
    floor = median_filter(spec.amplitude, size=size, mode="nearest")
    tiny = np.finfo(float).tiny
    return np.maximum(floor, tiny)


def _refine_peak(amp: np.ndarray, k: int, resolution: float) -> float:
    """Parabolic interpolation of the log amplitude around bin ``k`` -> order."""
    if 0 < k < amp.size - 1 and amp[k - 1] > 0 and amp[k + 1] > 0 and amp[k] > 0:
        a, b, c = np.log(amp[k - 1]), np.log(amp[k]), np.log(amp[k + 1])
        den = a - 2 * b + c
        delta = 0.5 * (a - c) / den if den < 0 else 0.0
        return (k + float(np.clip(delta, -0.5, 0.5))) * resolution
    return k * resolution


def _dft_complex(sig: AngleSignal, order: float) -> complex:
    """Hann-weighted single-order DFT over the whole angle signal (|.| = peak amplitude, no scalloping)."""
    x = sig.values - sig.values.mean()
    w = np.hanning(x.size + 1)[:-1]
    ph = np.exp(-2j * math.pi * order * sig.revs)
    return complex(2.0 * np.dot(x * w, ph) / w.sum())


def _dft_amplitude(sig: AngleSignal, order: float) -> float:
    """Magnitude of :func:`_dft_complex`."""
    return abs(_dft_complex(sig, order))


def _fastener_speed_ratio(
    spec: OrderSpectrum,
    floor: np.ndarray,
    o_fast: float,
    window: float = 0.05,
    min_snr: float = 10.0,
    harmonic_snr: float = 4.0,
) -> float | None:
    """True/given speed ratio from the fastener passing line, or ``None``.

    The line sits at ``v / l_s`` whatever the wheel: in the angle domain of the
    given speed ``v'`` it reads order ``o_fast * v / v'``. Only a clear line
    (``min_snr`` over the floor) within ``window`` (relative) of the nominal
    order is used, and only a correction above 0.2 % (below that, the
    order tolerance covers it). No integer order lies within 5 % of 4.45.

    A polygon's support-modulation sideband ``n - o_fast`` can also fall in the
    window (9 - 4.447 = 4.553) and be stronger than the fastener line; a
    sideband has no second harmonic at twice its order, the passing line has.
    So the local maxima of the window are tried strongest first and the first
    one whose second harmonic is a local maximum (``harmonic_snr`` over the
    floor) at the same ratio (within 2 bins) gives the ratio.
    """
    amp = spec.amplitude
    lo = int(math.ceil(o_fast * (1 - window) / spec.resolution))
    hi = int(math.floor(o_fast * (1 + window) / spec.resolution))
    if hi >= amp.size - 1 or lo < 1 or hi <= lo:
        return None
    ks = [k for k in range(lo + 1, hi) if amp[k] >= amp[k - 1] and amp[k] >= amp[k + 1]
          and amp[k] >= min_snr * floor[k]]
    for k in sorted(ks, key=lambda j: -amp[j]):
        o1 = _refine_peak(amp, k, spec.resolution)
        k2 = int(round(2.0 * o1 / spec.resolution))
        if k2 + 3 >= amp.size:
            continue
        j = k2 - 2 + int(np.argmax(amp[k2 - 2 : k2 + 3]))
        if not (amp[j] >= amp[j - 1] and amp[j] >= amp[j + 1]) or amp[j] < harmonic_snr * floor[j]:
            continue
        o2 = _refine_peak(amp, j, spec.resolution)
        if abs(o2 - 2.0 * o1) > 2.0 * spec.resolution:
            continue
        ratio = o1 / o_fast
        if abs(ratio - 1.0) < 0.002:
            return None
        return float(ratio)
    return None


def _fastener_speed_profile(
    x: np.ndarray,
    fs: float,
    v0: float,
    spacing_m: float,
    n_segments: int = 6,
    band: float = 0.25,
    min_snr: float = 8.0,
    harmonic_snr: float = 4.0,
    min_spread: float = 0.03,
    max_residual: float = 0.01,
) -> tuple[np.ndarray, float, float] | None:
    """Speed per sample from the fastener passing line, when one constant speed was given but the train is not.

    The passing line sits at ``v / l_s`` whatever the wheel. In each of
    ``n_segments`` stretches of the record the strongest line within ``band``
    (relative) of ``v0 / l_s`` is taken when it is ``min_snr`` over the band's
    median and its second harmonic is there too (``harmonic_snr``; a polygon
    line in the band has none). With at least 4 such segments whose speeds
    spread by more than ``min_spread`` and follow a quadratic in time within
    ``max_residual`` (rms, relative), the quadratic is returned with the lowest
    and highest segment speed (km/h); else ``None`` (the given speed is kept).
    """
    seg = x.size // n_segments
    if seg < 64:
        return None
    f0 = v0 / spacing_m
    nfft = 1 << int(math.ceil(math.log2(8 * seg)))
    freqs = np.fft.rfftfreq(nfft, 1.0 / fs)
    sel1 = np.flatnonzero((freqs >= f0 * (1 - band)) & (freqs <= f0 * (1 + band)))
    sel2_band = np.flatnonzero((freqs >= 2 * f0 * (1 - band)) & (freqs <= 2 * f0 * (1 + band)))
    if sel1.size < 5 or sel2_band.size < 5 or sel2_band[-1] >= freqs.size - 1:
        return None
    w = np.hanning(seg)
    t_c, v_c = [], []
    for i in range(n_segments):
        xs = x[i * seg : (i + 1) * seg]
        a = np.abs(np.fft.rfft((xs - xs.mean()) * w, nfft))
        k = int(sel1[np.argmax(a[sel1])])
        if a[k] < min_snr * float(np.median(a[sel1])):
            continue
        near2 = np.flatnonzero(np.abs(freqs - 2.0 * freqs[k]) <= 0.015 * 2.0 * freqs[k])
        if near2.size == 0 or float(a[near2].max()) < harmonic_snr * float(np.median(a[sel2_band])):
            continue
        f_k = _refine_peak(a, k, freqs[1]) if 0 < k < a.size - 1 else float(freqs[k])
        t_c.append((i + 0.5) * seg / fs)
        v_c.append(f_k * spacing_m)
    if len(v_c) < 4:
        return None
    tc, vc = np.asarray(t_c), np.asarray(v_c)
    mean = float(vc.mean())
    if (float(vc.max()) - float(vc.min())) / mean <= min_spread:
        return None
    coef = np.polyfit(tc, vc, deg=2 if vc.size >= 5 else 1)
    if float(np.sqrt(np.mean((vc - np.polyval(coef, tc)) ** 2))) > max_residual * mean:
        return None
    v = np.polyval(coef, np.arange(x.size) / fs)
    v = np.clip(v, 0.5 * float(vc.min()), 1.5 * float(vc.max()))
    return v, 3.6 * float(vc.min()), 3.6 * float(vc.max())


def _smeared_lines(
    x: np.ndarray,
    fs: float,
    n_segments: int = 6,
    f_lo: float = 20.0,
    min_snr: float = 10.0,
    max_ratio: float = 0.5,
) -> float | None:
    """How much (%) the strongest line loses over the whole record against its segments, when it moves.

    A line that stays put (a polygon at constant speed, a fixed tone) has the
    same amplitude in the whole-record spectrum as in each segment's (both
    Hann, zero-padded); a line that moves with a changing speed is smeared
    over many bins of the whole-record spectrum. With a clear line (``min_snr``
    over the band median) in at least 4 of ``n_segments`` segments and a
    whole-record peak under ``max_ratio`` of their median peak, the loss in
    percent is returned; else ``None``.
    """
    seg = x.size // n_segments
    if seg < 256:
        return None
    f_hi = _OBSERVABLE_FRACTION_OF_FS * fs

    def peak(xs: np.ndarray) -> tuple[float, float]:
        nfft = 1 << int(math.ceil(math.log2(4 * xs.size)))
        w = np.hanning(xs.size)
        a = 2.0 * np.abs(np.fft.rfft((xs - xs.mean()) * w, nfft)) / w.sum()
        f = np.fft.rfftfreq(nfft, 1.0 / fs)
        sel = (f >= f_lo) & (f <= f_hi)
        if not sel.any():
            return 0.0, math.inf
        return float(a[sel].max()), float(np.median(a[sel]))

    seg_peaks = []
    for i in range(n_segments):
        p, med = peak(x[i * seg : (i + 1) * seg])
        if med > 0 and p >= min_snr * med:
            seg_peaks.append(p)
    if len(seg_peaks) < 4:
        return None
    whole, _ = peak(x[: n_segments * seg])
    ratio = whole / float(np.median(seg_peaks))
    return 100.0 * (1.0 - ratio) if ratio < max_ratio else None


def _integer_order_candidates(
    spec: OrderSpectrum, floor: np.ndarray, cfg: AnalysisConfig, sig: AngleSignal
) -> list[LineCandidate]:
    out = []
    amp = spec.amplitude
    for n in range(1, cfg.max_order + 1):
        tol = order_tolerance(
            n,
            order_resolution=spec.resolution,
            speed_uncertainty=cfg.speed_uncertainty,
            radius_uncertainty=cfg.radius_uncertainty,
            resolution_bins=cfg.order_tolerance_bins,
            max_tolerance=cfg.max_order_tolerance,
        )
        lo = max(1, int(math.ceil((n - tol) / spec.resolution)))
        hi = min(amp.size - 2, int(math.floor((n + tol) / spec.resolution)))
        if hi < lo:
            continue
        seg = amp[lo : hi + 1]
        k = lo + int(np.argmax(seg))
        if not (amp[k] >= amp[k - 1] and amp[k] >= amp[k + 1]):
            continue  # the window sits on the flank of a line elsewhere
        if amp[k] < cfg.detection_snr * floor[k]:
            continue
        o = _refine_peak(amp, k, spec.resolution)
        if abs(o - n) > tol:
            continue
        a = _dft_amplitude(sig, o)
        out.append(LineCandidate(order=o, amplitude=a, floor=float(floor[k]), nearest=n, tolerance=tol))
    return out


def _time_spectrum(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    w = np.hanning(x.size + 1)[:-1]
    amp = 2.0 * np.abs(np.fft.rfft(x * w)) / w.sum()
    return np.fft.rfftfreq(x.size, 1.0 / fs), amp


def _band_max(spec: tuple[np.ndarray, np.ndarray], f_lo: float, f_hi: float) -> float:
    f, a = spec
    sel = (f >= f_lo) & (f <= f_hi)
    return float(a[sel].max()) if sel.any() else 0.0


def _calibration_order(order: int, radius_m: float, cal: Calibration) -> float:
    """The calibration's (non-integer) order at the same frequency for a wheel of ``radius_m``.

    The axle box responds to the frequency ``n v / (2 pi R)``; a worn wheel's
    order ``n`` excites the frequency that order ``n R_cal / R`` has on the
    calibration's wheel. Clipped to the table.
    """
    eq = order * cal.wheel_radius_m / radius_m
    return float(np.clip(eq, cal.orders[0], cal.orders[-1]))


def _persistence_and_size(
    sig: AngleSignal,
    c: LineCandidate,
    cfg: AnalysisConfig,
    cal: Calibration,
    speed_spread: float,
    cal_order: float | None = None,
) -> tuple[float, float, float]:
    """Fraction of segments where the line is present, its amplitude (mm) and acceleration (m/s²).

    Segment length: at least ``segment_revolutions``, longer for a weak line so
    that a segment's expected SNR is >= 4 (a steady line near the noise must
    not look intermittent). With fewer than 4 segments persistence cannot be
    judged and is reported as 1.
    """
    n_cal = float(c.nearest) if cal_order is None else cal_order
    target = 4.0
    snr = max(c.snr, 1e-6)
    m = max(cfg.segment_revolutions, int(math.ceil(sig.n_revs * (target / snr) ** 2)))
    n_seg = sig.n_revs // m
    speed_kmh_mean = float(np.mean(sig.speed)) * 3.6
    if n_seg < 4:
        return 1.0, cal.amplitude_mm(c.amplitude, n_cal, speed_kmh_mean), c.amplitude
    amp, floor, _, v_seg = segment_amplitudes(sig, c.order, segment_revs=m)
    sens = np.array([cal.sensitivity_at(n_cal, vv * 3.6) for vv in v_seg])
    amp_mm = amp / sens
    ref = float(np.percentile(amp_mm, 90))
    present = (amp_mm >= 0.5 * ref) & (amp >= cfg.segment_snr * floor)
    persistence = float(np.mean(present))
    if speed_spread < 0.01:
        return persistence, cal.amplitude_mm(c.amplitude, n_cal, speed_kmh_mean), c.amplitude
    # variable speed: each bias-corrected segment amplitude inverted at its own speed, averaged
    # with the weights sens^2 (in the linear range, the least squares of a_corr on sens)
    power = np.maximum(amp**2 - _RAYLEIGH_POWER_PER_MEDIAN2 * floor**2, 0.0)
    a_corr = np.sqrt(power)
    per_segment = np.array([cal.amplitude_mm(float(a), n_cal, vv * 3.6) for a, vv in zip(a_corr, v_seg, strict=True)])
    a_mm = float(np.dot(per_segment, sens**2) / np.dot(sens, sens))
    acc = float(np.sqrt(np.mean(power)))
    return persistence, a_mm, acc


def _candidate_sideband(
    c: LineCandidate, candidates: list[LineCandidate], fast_orders: np.ndarray
) -> str | None:
    """An integer-order candidate that is really a stronger line ± a fastener harmonic.

    With a worn wheel the fastener order (``2 pi R / l_s``) moves, and a polygon's
    modulation sidebands ``m ± 4.16`` can land next to integers (20 ± 4.16 -> 15.84, 24.16).
    The candidate is a sideband when it sits nearer the sideband than its integer and
    the parent line is at least 3 times stronger.
    """
    for m in candidates:
        if m is c or m.amplitude < 3.0 * c.amplitude:
            continue
        for k, of in enumerate(fast_orders[:2]):
            for sign in (1.0, -1.0):
                target = m.order + sign * of
                if abs(c.order - target) < abs(c.order - c.nearest):
                    op = "+" if sign > 0 else "-"
                    return f"sideband: order {m.nearest} {op} fastener passing (harmonic {k + 1})"
    return None


def _sideband_of(
    o: float, candidates: list[LineCandidate], fast_orders: np.ndarray, tol: float
) -> str | None:
    """Name a line at ``o`` that is an integer order ± a fastener harmonic (contact modulation)."""
    for c in candidates:
        for k, of in enumerate(fast_orders[:2]):
            for sign in (1.0, -1.0):
                if abs(o - (c.nearest + sign * of)) <= tol:
                    op = "+" if sign > 0 else "-"
                    return f"sideband: order {c.nearest} {op} fastener passing (harmonic {k + 1})"
    return None


def _non_integer_lines(
    spec: OrderSpectrum,
    floor: np.ndarray,
    cfg: AnalysisConfig,
    candidates: list[LineCandidate],
    fast_orders: np.ndarray,
    f_rev_mean: float,
) -> list[ExcludedLine]:
    amp = spec.amplitude
    lo = int(math.ceil(0.5 / spec.resolution))
    hi = min(amp.size - 2, int(math.floor((cfg.max_order + 0.5) / spec.resolution)))
    if hi <= lo:
        return []
    seg = amp[lo : hi + 1]
    # stricter than for integer orders: many more bins are searched (2 ** -25 per bin)
    peaks, _ = sps.find_peaks(seg, height=(cfg.detection_snr + 1.0) * floor[lo : hi + 1])
    out = []
    for p in peaks:
        k = lo + int(p)
        o = _refine_peak(amp, k, spec.resolution)
        n = int(round(o))
        if any(c.nearest == n and abs(c.order - o) <= 2 * spec.resolution for c in candidates):
            continue
        tol = order_tolerance(
            o,
            order_resolution=spec.resolution,
            speed_uncertainty=cfg.speed_uncertainty,
            radius_uncertainty=cfg.radius_uncertainty,
            resolution_bins=cfg.order_tolerance_bins,
            max_tolerance=cfg.max_order_tolerance,
        )
        if n >= 1 and abs(o - n) <= tol:
            continue  # an integer-order line handled (or rejected) as a candidate
        d_fast = np.abs(fast_orders - o) if fast_orders.size else np.array([np.inf])
        j = int(np.argmin(d_fast))
        side = _sideband_of(o, candidates, fast_orders, max(tol, 3 * spec.resolution))
        if d_fast[j] <= max(tol, 3 * spec.resolution):
            reason = f"fastener passing (harmonic {j + 1} of order {fast_orders[0]:.2f})"
        elif side is not None:
            reason = side
        else:
            reason = f"non-integer order ({o:.2f})"
        out.append(
            ExcludedLine(
                frequency_hz=round(o * f_rev_mean, 3),
                acceleration_ms2=round(float(amp[k]), 4),
                reason=reason,
                order_estimate=round(o, 3),
            )
        )
    return out


def _crosstalk_table(cal: Calibration) -> dict[tuple[int, str], np.ndarray] | None:
    """Complex cross-talk ratios keyed by (source's place in its bogie 0=leading/1=trailing, relation).

    Relations: ``"side"`` (other wheel of the same axle), ``"axle"`` (same side, other
    axle of the bogie), ``"diagonal"``; each array has shape (n_orders, n_speeds).
    """
    ct = cal.metadata.get("crosstalk")
    if not ct or "1L" not in ct:
        return None
    out = {}
    for place, src, names in (
        (0, "1L", {"side": "axlebox_1R", "axle": "axlebox_2L", "diagonal": "axlebox_2R"}),
        (1, "2L", {"side": "axlebox_2R", "axle": "axlebox_1L", "diagonal": "axlebox_1R"}),
    ):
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


def _track_common_lines(
    results: list[ChannelFindings],
    extras: dict[str, dict[str, Any]],
    recording: Any,
    cfg: AnalysisConfig,
) -> list[ChannelFindings]:
    """Exclude lines that both axles of one rail in a bogie see as the same profile.

    Track irregularity at a wavelength equal to ``2 pi R / n`` puts a line at
    order ``n`` on every wheel running on that rail; the trailing axle sees the
    profile ``wheelbase_m`` later, so ``Y_rear = Y_front exp(-i n b / R)`` with
    (nearly) equal amplitude. Two wheels with polygons of the same order have
    independent phases and amplitudes, so matching this signature within
    ``track_line_tolerance`` is a round-wheel line.
    """
    by_name = {c.channel: c for c in results}
    pos = {c.channel: recording.positions.get(c.channel) for c in results}
    for front, pf in pos.items():
        if pf is None or pf.axle % 2 == 0:
            continue
        rear = next(
            (m for m, pm in pos.items() if pm is not None and pm.axle == pf.axle + 1 and pm.side == pf.side),
            None,
        )
        if rear is None:
            continue
        r_f, r_r = float(recording.wheel_radius[front]), float(recording.wheel_radius[rear])
        if abs(r_f - r_r) > 0.005 * r_f:
            continue
        common = {o.order for o in by_name[front].orders} & {o.order for o in by_name[rear].orders}
        for n in sorted(common):
            y_f, y_r = extras[front]["lines"][n][0], extras[rear]["lines"][n][0]
            if y_f == 0:
                continue
            expected = complex(np.exp(-1j * n * cfg.wheelbase_m / r_f))
            if abs(y_r / y_f - expected) > cfg.track_line_tolerance:
                continue
            reason = (
                f"track irregularity (same line on axles {pf.axle} and {pf.axle + 1} "
                f"of the {pf.side} rail, {cfg.wheelbase_m:g} m apart)"
            )
            _exclude_order(by_name, (front, rear), n, reason, order_estimate=float(n))
    return [by_name[c.channel] for c in results]


def _exclude_order(
    by_name: dict[str, ChannelFindings],
    names: Sequence[str],
    order: int,
    reason: str,
    *,
    order_estimate: float,
    frequency_hz: float | None = None,
) -> None:
    """Move ``order`` from the orders of the channels ``names`` (where reported) to their excluded lines."""
    for m in names:
        cf = by_name[m]
        found = next((x for x in cf.orders if x.order == order), None)
        if found is None:
            continue
        ex = ExcludedLine(
            frequency_hz=found.frequency_hz if frequency_hz is None else frequency_hz,
            acceleration_ms2=found.acceleration_ms2,
            reason=reason,
            order_estimate=order_estimate,
        )
        by_name[m] = replace(cf, orders=tuple(x for x in cf.orders if x is not found), excluded=(ex, *cf.excluded))


def _in_phase_and_alike(z: np.ndarray, cfg: AnalysisConfig) -> bool:
    """Complex line amplitudes ``z`` that agree: the largest within ``track_line_amplitude_ratio``
    of the smallest (a polygon towers over its cross-talk) and every phase within
    ``track_line_phase_tolerance`` of their mean."""
    amp = np.abs(z)
    if float(amp.min()) <= 0 or float(amp.max()) > cfg.track_line_amplitude_ratio * float(amp.min()):
        return False
    deviation = np.abs(np.angle(z * np.exp(-1j * np.angle(np.sum(z / amp)))))
    return float(deviation.max()) <= cfg.track_line_phase_tolerance


def _track_fixed_lines(
    results: list[ChannelFindings],
    extras: dict[str, dict[str, Any]],
    recording: Any,
    positions: dict[str, float],
    cfg: AnalysisConfig,
) -> list[ChannelFindings]:
    """Exclude lines that every axle box of a rail sees in phase once the axle delays are removed.

    A line fixed to the track (rail corrugation over the whole record, any
    periodic track feature) at spatial wavenumber ``k = o / R`` reaches the
    axle at along-track position ``p_j`` with the phase ``k p_j``: the complex
    line amplitudes ``Y_j exp(-i o p_j / R)`` then agree in phase on every
    axle of the rail. A polygon's phase is its own on each wheel. With the
    positions measured from the data (:func:`measure_axle_positions`, within
    ~1 cm), a line on all of at least three axle boxes of a rail, the largest
    amplitude within ``track_line_amplitude_ratio`` of the smallest and the
    phases within ``track_line_phase_tolerance`` of their mean, is track. The leading and
    trailing axles of a bogie respond a little differently and the delays
    carry a few mm of error (0.3 rad at order 25 for 5 mm): on the
    simulator's car, corrugation at orders 6-25, 200-350 km/h and two vehicle
    geometries gave amplitude ratios up to 1.9 and phases within 0.45 rad of
    the mean, hence the defaults 2.5 and 0.6 rad. Orders read from the track-cancelled record
    are left out (the common track is already removed there).
    """
    by_name = {c.channel: c for c in results}
    rails: dict[str, list[str]] = {}
    for name in positions:
        pos = recording.positions.get(name)
        if pos is not None and name in by_name and "signal" in extras.get(name, {}):
            rails.setdefault(pos.side, []).append(name)
    for side, names in rails.items():
        if len(names) < MIN_AXLES:
            continue
        radii = np.array([float(recording.wheel_radius[n]) for n in names])
        scales = [extras[n]["distance_scale"] for n in names]
        if np.ptp(radii) > 0.005 * radii.min() or any(s is None for s in scales) or np.ptp(scales) > 1e-6:
            continue  # orders differ from wheel to wheel, or the distances are not one scale of the measured ones
        scale = float(scales[0])
        reported = sorted({o.order for n in names for o in by_name[n].orders})
        for n_ord in reported:
            if any(n_ord <= extras[n]["cancelled_max_order"] for n in names):
                continue
            refined = [extras[n]["refined_orders"][n_ord] for n in names if n_ord in extras[n]["refined_orders"]]
            if not refined:
                continue
            o = float(np.mean(refined))
            z = np.array([
                _dft_complex(extras[n]["signal"], o) * np.exp(-1j * o * scale * positions[n] / r)
                for n, r in zip(names, radii, strict=True)
            ])
            if not _in_phase_and_alike(z, cfg):
                continue
            axles = ", ".join(str(recording.positions[n].axle) for n in names)
            reason = (
                "fixed to the track (rail corrugation or another periodic feature): the same line, "
                f"in phase after the axle delays, on axles {axles} of the {side} rail"
            )
            _exclude_order(by_name, names, n_ord, reason, order_estimate=round(o, 3))
    return [by_name[c.channel] for c in results]


def _common_mode_lines(
    results: list[ChannelFindings], extras: dict[str, dict[str, Any]], cfg: AnalysisConfig
) -> list[ChannelFindings]:
    """Exclude lines that every channel shows in phase *in time*: not a wheel's.

    Mains hum, a pickup on the cabling or any source outside the wheels puts
    one line on all channels, sampled together, with one time phase and
    similar amplitudes; at a constant speed it may sit on an order frequency.
    Polygons on several wheels have their own phases, a polygon's cross-talk
    is far weaker than the line itself, and track lines lag from axle to axle.
    With at least ``_COMMON_MODE_MIN_CHANNELS`` channels of one record, a line
    whose time-domain complex amplitudes on all of them lie within
    ``track_line_amplitude_ratio`` and ``track_line_phase_tolerance`` is
    excluded on every channel.
    """
    names = [c.channel for c in results if "samples" in extras.get(c.channel, {})]
    if len(names) < _COMMON_MODE_MIN_CHANNELS:
        return results
    first = extras[names[0]]
    if any(extras[n]["samples"].size != first["samples"].size or extras[n]["fs"] != first["fs"] for n in names):
        return results  # records of different spans or rates: no common time axis
    fs = float(first["fs"])
    size = int(first["samples"].size)
    window = np.hanning(size + 1)[:-1]
    times = np.arange(size) / fs
    by_name = {c.channel: c for c in results}
    done: set[int] = set()
    for c in results:
        for o in c.orders:
            if o.order in done:
                continue
            done.add(o.order)
            refined = float(extras[c.channel]["refined_orders"].get(o.order, o.order))
            freq = refined * float(extras[c.channel]["rev_rate_hz"])
            phasor = np.exp(-2j * math.pi * freq * times) * window
            z = np.array([np.dot(extras[n]["samples"], phasor) for n in names])
            if not _in_phase_and_alike(z, cfg):
                continue
            reason = (
                f"common to all {len(names)} channels, in phase in time (electrical interference or a "
                "source outside the wheels)"
            )
            _exclude_order(by_name, names, o.order, reason, order_estimate=round(refined, 3),
                           frequency_hz=round(freq, 3))
    return [by_name[c.channel] for c in results]


def _weak_crosstalk(
    results: list[ChannelFindings], recording: Any, cfg: AnalysisConfig
) -> list[ChannelFindings]:
    """Drop lines far weaker than a line at the same frequency on another channel of the recording.

    Catches what the bogie separation does not tabulate or leaves as residue
    (e.g. through the rail from the other bogie, under loss of contact, or on
    another vehicle or track than the calibration's): a line under
    ``crosstalk_floor_ratio`` of the strongest line at the same frequency
    elsewhere, or under ``crosstalk_neighbour_ratio`` of it when that line is
    on the same axle or the same rail of the same bogie (the paths whose
    cross-talk is strong). Lines are compared by frequency, not by order, so
    that a wheel of another radius is compared at its own order.
    """
    pos = {c.channel: recording.positions.get(c.channel) for c in results}
    rel = math.hypot(cfg.speed_uncertainty, cfg.radius_uncertainty)

    def near(a: OrderFinding, b: OrderFinding) -> bool:
        f_rev = a.frequency_hz / a.order
        tol = min(cfg.max_order_tolerance, max(0.05, a.order * rel)) * f_rev
        return abs(a.frequency_hz - b.frequency_hz) <= tol

    def neighbours(m: str, k: str) -> bool:
        pm, pk = pos[m], pos[k]
        if pm is None or pk is None or (pm.axle - 1) // 2 != (pk.axle - 1) // 2:
            return False
        return bool(pm.axle == pk.axle or pm.side == pk.side)

    out = []
    for cf in results:
        weak: list[tuple[OrderFinding, str, float]] = []
        for o in cf.orders:
            for other in results:
                if other.channel == cf.channel:
                    continue
                ratio = cfg.crosstalk_neighbour_ratio if neighbours(cf.channel, other.channel) else (
                    cfg.crosstalk_floor_ratio
                )
                src = [p for p in other.orders if near(o, p) and o.acceleration_ms2 < ratio * p.acceleration_ms2]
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
                )
                for o, src_name, ratio in weak
            )
            dropped = {id(o) for o, _, _ in weak}
            cf = replace(cf, orders=tuple(o for o in cf.orders if id(o) not in dropped), excluded=(*ex, *cf.excluded))
        out.append(cf)
    return out


def _crosstalk_correction(
    results: list[ChannelFindings],
    extras: dict[str, dict[str, Any]],
    recording: Any,
    cal: Calibration,
    cfg: AnalysisConfig,
) -> list[ChannelFindings]:
    """Attribute each order line to the wheel(s) it comes from, within each bogie.

    A polygon on one wheel also shows, weaker, on the other axle box of its
    axle (through the wheelset) and on the other axle of its bogie (through
    the rail). The calibration records the complex ratio of those lines to
    the source's (``metadata["crosstalk"]``); with the line's complex amplitude
    ``Y`` on every axle box of a bogie, ``Y = M S`` is solved for the
    sources ``S``. A channel whose own source is then below the detection
    threshold gets the line as an ``ExcludedLine`` ("cross-talk from ...").
    Needs wheel positions. Where the radii differ within the bogie, each axle
    (one wheelset, one radius) is separated on its own; the ratios are read at
    the calibration order of the same frequency (order ``n R_cal / R``).
    """
    table = _crosstalk_table(cal)
    if table is None:
        return results
    by_name = {c.channel: c for c in results}
    pos = {c.channel: recording.positions.get(c.channel) for c in results}
    bogies: dict[int, list[str]] = {}
    for name, p in pos.items():
        if p is not None:
            bogies.setdefault((p.axle - 1) // 2, []).append(name)
    groups: list[list[str]] = []
    for members in bogies.values():
        radii = [float(recording.wheel_radius[m]) for m in members]
        if max(radii) - min(radii) <= 0.005 * min(radii):
            groups.append(members)
            continue
        # radii differ within the bogie: the two wheels of one axle still share a radius
        # (one wheelset), so separate each axle on its own ("side" ratios only)
        axles: dict[int, list[str]] = {}
        for m in members:
            axles.setdefault(pos[m].axle, []).append(m)
        for am in axles.values():
            ar = [float(recording.wheel_radius[m]) for m in am]
            if max(ar) - min(ar) <= 0.005 * min(ar):
                groups.append(am)
    for members in groups:
        if len(members) < 2:
            continue
        radius = float(np.mean([float(recording.wheel_radius[m]) for m in members]))
        speed_kmh = float(np.mean([extras[m]["mean_speed_kmh"] for m in members]))
        found = sorted({o.order for m in members for o in by_name[m].orders})
        for n in found:
            if n > cal.orders[-1]:
                continue
            n_cal = _calibration_order(n, radius, cal)  # same frequency on the calibration's wheel
            k = len(members)
            mat = np.eye(k, dtype=complex)
            for i, mi in enumerate(members):
                for j, mj in enumerate(members):
                    if i == j:
                        continue
                    pi, pj = pos[mi], pos[mj]  # line seen at mi from a source at mj
                    rel = {(False, True): "side", (True, False): "axle", (True, True): "diagonal"}[
                        (pi.axle != pj.axle, pi.side != pj.side)
                    ]
                    tab = table[((pj.axle - 1) % 2, rel)]
                    rows = np.arange(1.0, tab.shape[0] + 1.0)
                    re = np.array([np.interp(n_cal, rows, tab[:, q].real) for q in range(tab.shape[1])])
                    im = np.array([np.interp(n_cal, rows, tab[:, q].imag) for q in range(tab.shape[1])])
                    mat[i, j] = complex(
                        np.interp(speed_kmh, cal.speeds_kmh, re) + 1j * np.interp(speed_kmh, cal.speeds_kmh, im)
                    )
            y = np.array([extras[m]["lines"][n][0] for m in members])
            try:
                src = np.linalg.solve(mat, y)
            except np.linalg.LinAlgError:
                continue
            strongest = members[int(np.argmax(np.abs(src)))]
            for i, m in enumerate(members):
                cf = by_name[m]
                hit = [o for o in cf.orders if o.order == n]
                if not hit:
                    continue
                o = hit[0]
                floor = extras[m]["lines"][n][1]
                own = float(abs(src[i]))
                received = float(abs(y[i] - src[i]))  # what the other wheels put on this box
                # own and y are whole-record coherent DFT lines: scale by the same measure (the
                # finding's acceleration is a segment RMS under varying speed)
                y_abs = float(abs(y[i]))
                scale = own / y_abs if y_abs > 0 else 0.0
                amp_mm = o.amplitude_mm * scale
                if (
                    own < cfg.detection_snr * floor
                    or amp_mm < cfg.min_amplitude_mm
                    or own < cfg.crosstalk_margin * received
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
                    )
                    cf = replace(cf, orders=tuple(x for x in cf.orders if x is not o),
                                 excluded=(ex, *cf.excluded))
                elif abs(scale - 1.0) > 0.005:
                    level = roughness_level_db(amp_mm)
                    sev = severity_class(level, cfg.severity_thresholds_db)
                    if o.severity == "critical" and SEVERITY_ORDER(o.severity) > SEVERITY_ORDER(sev):
                        sev = o.severity  # kept critical for contact loss
                    new = replace(o, amplitude_mm=round(amp_mm, 5), roughness_db=round(level, 2),
                                  acceleration_ms2=round(own, 4), severity=sev)
                    cf = replace(cf, orders=tuple(new if x is o else x for x in cf.orders))
                by_name[m] = cf
    return [by_name[c.channel] for c in results]


def _radius_hints(
    excluded: list[ExcludedLine],
    spec: OrderSpectrum,
    floor: np.ndarray,
    radius_m: float,
    radius_range: tuple[float, float] = (0.40, 0.47),
) -> list[str]:
    """Warn about strong non-integer lines that another rolling radius would make integer.

    A worn wheel's radius is smaller than nominal; with the wrong radius, order
    ``n`` reads ``n R_given / R_true``. The line is *not* reported (one line can
    always be made integer by some radius); every (order, radius) pair with the
    radius in the realistic wear range ``radius_range`` is named, since one line
    cannot tell which of them is the wheel's.
    """
    out = []
    lo_r, hi_r = radius_range
    for e in excluded:
        if not e.reason.startswith("non-integer order") or e.order_estimate is None:
            continue
        o = e.order_estimate
        k = int(round(o / spec.resolution))
        if o < 1.5 or k >= floor.size or e.acceleration_ms2 < 20.0 * floor[k]:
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
    return out[:3]


def _dedupe(lines: list[ExcludedLine], min_separation: float = 0.25) -> list[ExcludedLine]:
    """Strongest first; drop weaker lines within ``min_separation`` order of a kept one (leakage)."""
    kept: list[ExcludedLine] = []
    for e in sorted(lines, key=lambda e: -e.acceleration_ms2):
        o = e.order_estimate if e.order_estimate is not None else 0.0
        if all(abs(o - (k.order_estimate or 0.0)) >= min_separation for k in kept):
            kept.append(e)
    return kept


def _anc(x: np.ndarray, reference: np.ndarray, cfg: AnalysisConfig) -> np.ndarray:
    """Adaptive noise cancellation (NLMS, :func:`polywheel.signal.nlms`): remove from ``x``
    what is linearly predictable from ``reference`` (the seed's first step)."""
    from polywheel import signal as pws

    if reference.shape != x.shape:
        raise ValueError(
            f"reference_channel has {reference.size} samples, the channel {x.size}"
        )
    cleaned, _ = pws.nlms(x, reference - reference.mean(), order=32, mu=0.1)
    return np.asarray(cleaned, dtype=np.float64)


def _pictures(
    x: np.ndarray, fs: float, cfg: AnalysisConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, tuple[int, ...]]:
    """WVD and EEMD-WVD of a centred excerpt, decimated to ``2 * tf_max_frequency_hz``."""
    from polywheel import signal as pws

    q = max(1, int(fs // (2.0 * cfg.tf_max_frequency_hz)))
    n_ex = min(x.size, int(round(cfg.tf_max_seconds * fs)))
    start = (x.size - n_ex) // 2
    ex = x[start : start + n_ex]
    if cfg.preprocess == "line_enhancer":
        ex = np.asarray(pws.line_enhancer(ex), dtype=np.float64)
    if q > 1:
        ex = sps.decimate(ex, q, ftype="fir", zero_phase=True)
    fs_d = fs / q
    hop = max(1, ex.size // cfg.tf_n_times)
    tf = pws.eemd_wvd(
        ex,
        fs=fs_d,
        ensemble_size=cfg.ensemble_size,
        noise_width=cfg.noise_width,
        rng=cfg.seed,
        n_fbins=cfg.tf_n_freq,
        hop=hop,
        plain=True,
        return_details=True,
    )
    kept = tuple(int(k) for k in tf.selection.kept)
    t = np.asarray(tf.t) + start / fs
    w = None if tf.plain is None else np.asarray(tf.plain)
    return t, np.asarray(tf.f), np.asarray(tf.W), w, kept


def _with_warning(cf: ChannelFindings, text: str) -> ChannelFindings:
    return replace(cf, warnings=(*cf.warnings, text))
