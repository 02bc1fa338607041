"""A candidate line's size: its persistence over the record, amplitude (mm) and acceleration (m/s²).

Run on every line that survived the rules that need no size
(observable band, sideband, fastener, fixed frequency), before the rules that
judge by size (corrugation stretch, threshold).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from polywheel._moved import moved_names
from polywheel.calibration.model import Calibration
from polywheel.calibration.reading import calibration_order as _calibration_order
from polywheel.detect.candidates import LineCandidate
from polywheel.detect.findings import SEVERITY_CLASSES
from polywheel.detect.orders import AngleSignal, segment_amplitudes
from polywheel.detect.severity import roughness_level_db, severity_class

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig

__all__ = [
    "persistence_and_size",
    "segment_revolutions",
    "size_line",
    "amplitude_uncertainty",
    "uncertainty_range",
    "AmplitudeUncertainty",
    "RAYLEIGH_POWER_PER_MEDIAN2",
]

#: Reading the calibration moved to :mod:`polywheel.calibration.reading` (old paths warn until 0.3).
MOVED = {
    name: "polywheel.calibration.reading"
    for name in ("calibration_order", "calibration_extrapolation", "line_acceleration")
}
__getattr__, __dir__ = moved_names(__name__, MOVED, removal="0.3", own=__all__)

#: E[|noise amplitude|^2] / median(|noise amplitude|)^2 for a Rayleigh variable (1 / ln 2).
RAYLEIGH_POWER_PER_MEDIAN2 = 1.0 / math.log(2.0)
#: A persistence segment is made long enough for this expected SNR (a steady weak line must
#: not look intermittent).
SEGMENT_TARGET_SNR = 4.0
#: Fewer segments than this: persistence cannot be judged (reported as 1).
MIN_SEGMENTS = 4
#: A segment holds the line when its amplitude (mm) is at least this fraction of the 90th percentile.
PRESENT_FRACTION_OF_P90 = 0.5
#: Below this relative spread of the rotation rate the speed counts as constant (one calibration read).
CONSTANT_SPEED_SPREAD = 0.01


def segment_revolutions(n_revs: int, snr: float, minimum: int) -> int:
    """A persistence segment's length (revolutions) for a line of this ``snr`` in a record of ``n_revs``
    revolutions: at least ``minimum``, longer for a weak line so that a segment's expected SNR is
    :data:`SEGMENT_TARGET_SNR`."""
    return max(minimum, int(math.ceil(n_revs * (SEGMENT_TARGET_SNR / max(snr, 1e-6)) ** 2)))


def persistence_and_size(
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
    m = segment_revolutions(sig.n_revs, c.snr, cfg.segment_revolutions)
    n_seg = sig.n_revs // m
    speed_kmh_mean = float(np.mean(sig.speed)) * 3.6
    if n_seg < MIN_SEGMENTS:
        return 1.0, cal.amplitude_mm(c.amplitude, n_cal, speed_kmh_mean), c.amplitude
    amp, floor, _, v_seg = segment_amplitudes(sig, c.order, segment_revs=m)
    reads: dict[float, float] = {}  # one table read per segment speed (at a constant speed, one in all)
    sens = np.array([reads[vv] if vv in reads else reads.setdefault(vv, cal.sensitivity_at(n_cal, vv * 3.6))
                     for vv in v_seg.tolist()])
    amp_mm = amp / sens
    ref = float(np.percentile(amp_mm, 90))
    present = (amp_mm >= PRESENT_FRACTION_OF_P90 * ref) & (amp >= cfg.segment_snr * floor)
    persistence = float(np.mean(present))
    if speed_spread < CONSTANT_SPEED_SPREAD:
        return persistence, cal.amplitude_mm(c.amplitude, n_cal, speed_kmh_mean), c.amplitude
    # variable speed: each bias-corrected segment amplitude inverted at its own speed, averaged
    # with the weights sens^2 (in the linear range, the least squares of a_corr on sens)
    power = np.maximum(amp**2 - RAYLEIGH_POWER_PER_MEDIAN2 * floor**2, 0.0)
    a_corr = np.sqrt(power)
    per_segment = np.array([cal.amplitude_mm(float(a), n_cal, vv * 3.6) for a, vv in zip(a_corr, v_seg, strict=True)])
    a_mm = float(np.dot(per_segment, sens**2) / np.dot(sens, sens))
    acc = float(np.sqrt(np.mean(power)))
    return persistence, a_mm, acc


def size_line(c: LineCandidate, signal: AngleSignal, cfg: AnalysisConfig, cal: Calibration,
              speed_spread: float, radius_m: float) -> None:
    """Set ``c.persistence``, ``c.amplitude_mm`` and ``c.amplitude`` (read on ``c.signal`` when it has one)."""
    persistence, amp_mm, acc = persistence_and_size(
        signal if c.signal is None else c.signal, c, cfg, cal, speed_spread,
        _calibration_order(c.nearest, radius_m, cal),
    )
    c.persistence = persistence
    c.amplitude_mm = amp_mm
    c.amplitude = acc


class AmplitudeUncertainty(NamedTuple):
    """How far an amplitude can be off: RMS dB, the mm range within it, the classes that range touches."""

    uncertainty_db: float
    range_mm: tuple[float, float]
    possible_severities: tuple[str, ...]


def amplitude_uncertainty(
    amplitude_mm: float,
    severity: str,
    order: int,
    radius_m: float,
    speed_kmh: float,
    cal: Calibration,
    thresholds_db: tuple[float, float, float],
    separation_db: float | None = None,
) -> AmplitudeUncertainty:
    """The uncertainty of an amplitude read with ``cal`` (see :meth:`Calibration.uncertainty_db`).

    The calibration is read at the order of the same frequency on its own
    wheel (``order R_cal / R``, not clipped: beyond the table widens it).
    ``range_mm`` is ``amplitude_mm`` times ``10^(-+u/20)``;
    ``possible_severities`` the classes of the levels in that range, in class
    order, always holding ``severity`` (a ``critical`` from loss of contact
    stays whatever the level). ``separation_db``, the cross-talk separation's part (the
    finding's ``separation_uncertainty_db``), adds in quadrature.
    """
    u = cal.uncertainty_db(order * cal.wheel_radius_m / radius_m, speed_kmh)
    if separation_db is not None:
        u = math.hypot(u, separation_db)
    return uncertainty_range(amplitude_mm, severity, u, thresholds_db)


def uncertainty_range(
    amplitude_mm: float, severity: str, uncertainty_db: float, thresholds_db: tuple[float, float, float]
) -> AmplitudeUncertainty:
    """``amplitude_mm`` within ``uncertainty_db`` either side, and the classes that range touches.

    The classes are in class order and always hold ``severity`` (a ``critical`` from loss of
    contact stays whatever the level).
    """
    u = float(uncertainty_db)
    factor = 10.0 ** (u / 20.0)
    lo, hi = amplitude_mm / factor, amplitude_mm * factor
    if amplitude_mm > 0:
        level = roughness_level_db(amplitude_mm)
        first = SEVERITY_CLASSES.index(severity_class(level - u, thresholds_db))
        last = SEVERITY_CLASSES.index(severity_class(level + u, thresholds_db))
        classes = set(SEVERITY_CLASSES[first:last + 1]) | {severity}
    else:
        classes = {severity}
    possible = tuple(s for s in SEVERITY_CLASSES if s in classes)
    return AmplitudeUncertainty(round(u, 2), (round(lo, 5), round(hi, 5)), possible)

