"""Stage ``speed``: the speed the angle domain is built on, and the checks on it.

- the record is trimmed to its longest stretch at speed (:func:`running_stretch`);
- one constant speed is checked against the fastener passing line
  (``v / l_s``, whatever the wheel): when the line moves between record
  segments a speed profile is estimated from it (:func:`fastener_speed_profile`)
  or a warning says so; a clear line off its nominal order corrects the
  speed when the fastener spacing is given (:func:`fastener_speed_ratio`;
  against the default or a measured one only when the record's own wheel lines
  agree, :func:`~polywheel.detect.speed_scale.wheel_lines_scale`, else it is warned);
- an implausible speed (above :data:`MAX_PLAUSIBLE_SPEED_KMH`) is warned.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from polywheel._median import median as _median
from polywheel._names import shown_name
from polywheel._renamed import renamed_attribute
from polywheel.detect.geometry.period import comb_harmonic
from polywheel.detect.lines import angle_spectrum, refine_peak
from polywheel.detect.orders import (
    AngleSpectrum,
    OrderSpectrum,
    decimated_dft,
    fastener_order,
    hann,
)
from polywheel.detect.smear_bounds import (
    LOWER_BOUND_MARGIN,
    SegmentPeaks,
    segment_peak_bounds,
    smear_settled,
)
from polywheel.detect.speed_scale import SpeedVote, decide, wheel_line_votes
from polywheel.detect.transforms import partial_dft
from polywheel.io.validate import MAX_PLAUSIBLE_SPEED_KMH

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig

__all__ = [
    "MIN_SPEED_MPS",
    "MIN_SPEED_MS",
    "MAX_PLAUSIBLE_SPEED_KMH",
    "OBSERVABLE_FRACTION_OF_FS",
    "SpeedEstimate",
    "running_stretch",
    "estimate_speed",
    "fastener_speed_ratio",
    "fastener_speed_profile",
    "smeared_lines",
    "band_peak",
    "distance_scale",
]

#: Below this speed (m/s) the angle domain is not built (a stop).
MIN_SPEED_MPS = 2.0
#: The old name of :data:`MIN_SPEED_MPS` (m/s; removed in polywheel 0.3).
MIN_SPEED_MS = MIN_SPEED_MPS
#: Orders are judged only below this fraction of the sampling rate (anti-alias roll-off).
OBSERVABLE_FRACTION_OF_FS = 0.4
#: A record shorter than this many persistence segments gets the "short record" warning.
SHORT_RECORD_SEGMENTS = 4
#: The fastener line's speed ratio: searched within this relative window of its nominal order ...
FASTENER_RATIO_WINDOW = 0.05
#: ... at this SNR over the floor, confirmed by its 2nd harmonic at this SNR ...
FASTENER_RATIO_SNR = 10.0
FASTENER_HARMONIC_SNR = 4.0
#: ... and only a correction larger than this (relative) is applied (the order tolerance covers less).
FASTENER_MIN_CORRECTION = 0.002


@dataclass(frozen=True)
class SpeedEstimate:
    """The speed per sample the analysis uses, and what was said about it."""

    speed_mps: np.ndarray
    speed_ms = renamed_attribute("speed_ms", "speed_mps")  # its name until 0.2 (m/s, not ms)
    warnings: tuple[str, ...]
    #: ``angle_spectrum(x, fs, speed_mps, radius_m, cfg)`` as this stage computed it, handed to the
    #: line extractor so that the record is not resampled twice; ``None`` after a correction.
    angle: AngleSpectrum | None = None
    #: What the fastener line and the wheel lines said, when the spacing was not given and the line
    #: gave a ratio (:func:`~polywheel.detect.car_speed.car_speed` pools them over a car).
    vote: SpeedVote | None = None


def running_stretch(v: np.ndarray, fs: float, channel: str) -> tuple[int, int, str | None]:
    """``(start, stop, warning)`` of the longest stretch of the record at speed.

    Raises
    ------
    ValueError
        When the record is below :data:`MIN_SPEED_MPS` throughout or in more
        than half of it (naming ``channel``).
    """
    slow = v < MIN_SPEED_MPS
    if not slow.any():
        return 0, v.size, None
    edges = np.flatnonzero(np.diff(np.concatenate(([1], slow.astype(np.int8), [1]))))
    runs = edges.reshape(-1, 2)  # [start, end) of the runs at speed
    if runs.size == 0:
        raise ValueError(
            f"channel {shown_name(channel)}: speed below {MIN_SPEED_MPS} m/s throughout; "
            "the angle domain needs a running train"
        )
    a, b = runs[int(np.argmax(runs[:, 1] - runs[:, 0]))]
    if (b - a) < 0.5 * v.size:
        raise ValueError(
            f"channel {shown_name(channel)}: speed below {MIN_SPEED_MPS} m/s in "
            f"{100 * float(slow.mean()):.0f}% of the record; the angle domain needs a running train"
        )
    warning = f"analysed {(b - a) / fs:.2f} s of {slow.size / fs:.2f} s: the rest is below {MIN_SPEED_MPS} m/s"
    return int(a), int(b), warning


def estimate_speed(
    x: np.ndarray, fs: float, v: np.ndarray, radius_m: float, cfg: AnalysisConfig, channel: str,
    *, samples: Callable[[], np.ndarray] | None = None, spacing_known: bool = True,
    fastener_decision: Literal["given"] | None = None,
) -> SpeedEstimate:
    """The speed the lines are read with (the given one, a fastener profile or a corrected one).

    ``samples``: a function giving ``x`` again (a long record's); ``x`` is then let go before the
    angle spectrum, which rebuilds it, so that the two whole records are not held together.
    ``spacing_known``: the fastener spacing was given (settings or metadata). When it is only the
    default or measured from the record at the given speed, a speed profile from the fastener line
    keeps its shape but is scaled to the given speed (the record's mean): its level would be that
    spacing's, not the track's; and the line alone does not correct a constant speed
    (:func:`fastener_speed_ratio`): within its 5 % window a spacing and a speed error cannot be
    told apart. The record's strong wheel lines decide (:func:`~polywheel.detect.speed_scale.wheel_lines_scale`:
    integer orders at the corrected speed and not at the given one); without them the offset is
    warned beyond ``cfg.speed_uncertainty`` and the given speed used. What they said is the
    result's ``vote``, for the car's decision (:func:`~polywheel.detect.car_speed.car_speed`);
    ``fastener_decision="given"``: the car decided, the line corrects nothing here.

    Raises
    ------
    ValueError
        When the record cannot be angle-resampled (naming ``channel``).
    """
    warnings: list[str] = []
    spacing = cfg.geometry.fastener_spacing_m
    if cfg.speed_from_fastener and x.size and _spread_is_zero(v) and v[0] > 0:
        v_given = float(v[0])
        profile, segment_peaks = _fastener_profile_and_peaks(x, fs, v_given, spacing)
        if profile is not None:
            v_prof, lo_kmh, hi_kmh = profile
            if not spacing_known:
                scale = v_given / float(np.mean(v_prof))
                v_prof, lo_kmh, hi_kmh = v_prof * scale, lo_kmh * scale, hi_kmh * scale
            moves = (
                f"speed not constant: the fastener passing line moves from {lo_kmh:.0f} to {hi_kmh:.0f} km/h "
                f"between record segments, but one speed ({3.6 * v_given:.0f} km/h) was given; "
            )
            if cfg.speed_profile_from_fastener:
                v = v_prof
                warnings.append(
                    f"{moves}used the speed profile estimated from that line "
                    + (f"(v = f x {spacing:g} m)" if spacing_known else
                       "(its shape, at the given mean speed: the fastener spacing is not known)")
                    + " - give a speed channel"
                )
            else:
                warnings.append(
                    f"{moves}order lines are smeared and polygons may be missed or underestimated - give a "
                    "speed channel (or set speed_profile_from_fastener to use the line's speed profile)"
                )
        else:
            # a long record's x is rebuilt for the angle spectrum: the smear check may window it in place
            smear = smeared_lines(x, fs, segment_peaks=segment_peaks, overwrite=samples is not None)
            if smear is not None:
                warnings.append(
                    f"speed probably not constant: the strongest line of the record is {smear:.0f} % weaker "
                    "over the whole record than in its segments (it moves), but one speed was given; "
                    "polygons may be missed or underestimated - give a speed channel"
                )
    source: np.ndarray | Callable[[], np.ndarray] = x if samples is None else samples
    del x
    try:
        sig, spec, floor = angle_spectrum(source, fs, v, radius_m, cfg)
    except ValueError as exc:
        raise ValueError(f"channel {shown_name(channel)}: {exc}") from exc
    angle: AngleSpectrum | None = (sig, spec, floor)
    if sig.n_revs < SHORT_RECORD_SEGMENTS * cfg.segment_revolutions:
        warnings.append(
            f"short record ({sig.n_revs} revolutions): persistence (corrugation) test is weak"
        )
    vote: SpeedVote | None = None
    if cfg.speed_from_fastener:
        o_fast = fastener_order(radius_m, spacing)
        ratio = fastener_speed_ratio(spec, floor, o_fast,
                                     skip=_on_track_period(radius_m, cfg.track_period_m, spec.n_revs))
        # against a spacing nobody gave, the line's offset is the speed's only if the wheel lines agree
        votes = (0.0, 0.0) if ratio is None or spacing_known else wheel_line_votes(spec, floor, ratio, o_fast)
        lines_say = "given" if fastener_decision == "given" else decide(*votes)
        if ratio is not None and not spacing_known:
            vote = SpeedVote(ratio, *votes, factor=ratio if lines_say == "speed" else 1.0)
        if ratio is not None and (spacing_known or lines_say == "speed"):
            v = _constant_view(v[0] * ratio, v.size) if _is_constant_view(v) else v * ratio
            angle = None  # read at the given speed, not the corrected one
            warnings.append(
                f"speed corrected by {100 * (ratio - 1):+.2f}% from the fastener passing line "
                + (f"(v = f x {spacing:g} m)" if spacing_known else
                   f"(v = f x {spacing:g} m, a spacing not given: the record's strongest wheel lines sit on "
                   "integer orders at the corrected speed, not at the given one)")
            )
        elif ratio is not None and abs(ratio - 1.0) > cfg.speed_uncertainty:  # and no wheel line says "speed"
            # v = f l_s: against a spacing nobody gave (the default, or one read from this line at the
            # given speed, which says nothing of the speed), the line's offset is the track's spacing
            # (0.55-0.70 m on real lines) as much as a speed error; correcting the speed would move
            # every polygon line by the same fraction when the spacing is the cause. Said when the
            # offset is beyond the given speed's own uncertainty (within it the two agree)
            warnings.append(
                f"speed not corrected: the fastener passing line is {100 * (ratio - 1):+.2f}% off where the given "
                f"speed puts it with the spacing {spacing:g} m, which was not given (the default, or the record's "
                f"line read at the given speed) - either the speed is off by that much or the track's spacing is "
                f"{spacing / ratio:.3f} m; the given speed is used (give fastener_spacing_m to have the speed "
                "corrected from the line)"
            )
    if float(v.max()) * 3.6 > MAX_PLAUSIBLE_SPEED_KMH:
        warnings.append(
            f"implausible speed {3.6 * float(v.max()):.0f} km/h (above {MAX_PLAUSIBLE_SPEED_KMH:g} km/h): "
            "a km/h column read as m/s? The orders and amplitudes are not trustworthy"
        )
    return SpeedEstimate(speed_mps=v, warnings=tuple(warnings), angle=angle, vote=vote)


def _on_track_period(radius_m: float, period_m: float | None, n_revs: int) -> Callable[[float], bool] | None:
    """Whether an order is a harmonic of the track period (``None`` without one)."""
    if period_m is None:
        return None
    return lambda order: comb_harmonic(order, radius_m, period_m, n_revs) is not None


def fastener_speed_ratio(
    spec: OrderSpectrum,
    floor: np.ndarray,
    o_fast: float,
    window: float = FASTENER_RATIO_WINDOW,
    min_snr: float = FASTENER_RATIO_SNR,
    harmonic_snr: float = FASTENER_HARMONIC_SNR,
    skip: Callable[[float], bool] | None = None,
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
    floor) at the same ratio (within 2 bins) gives the ratio. ``skip(order)``: a line
    not to take (a harmonic of the track period, which has its own harmonics too).
    """
    amp = spec.amplitude
    lo = int(math.ceil(o_fast * (1 - window) / spec.resolution))
    hi = int(math.floor(o_fast * (1 + window) / spec.resolution))
    if hi >= amp.size - 1 or lo < 1 or hi <= lo:
        return None
    ks = [k for k in range(lo + 1, hi) if amp[k] >= amp[k - 1] and amp[k] >= amp[k + 1]
          and amp[k] >= min_snr * floor[k]]
    for k in sorted(ks, key=lambda j: -amp[j]):
        o1 = refine_peak(amp, k, spec.resolution)
        if skip is not None and skip(o1):
            continue
        k2 = int(round(2.0 * o1 / spec.resolution))
        if k2 + 3 >= amp.size:
            continue
        j = k2 - 2 + int(np.argmax(amp[k2 - 2 : k2 + 3]))
        if not (amp[j] >= amp[j - 1] and amp[j] >= amp[j + 1]) or amp[j] < harmonic_snr * floor[j]:
            continue
        o2 = refine_peak(amp, j, spec.resolution)
        if abs(o2 - 2.0 * o1) > 2.0 * spec.resolution:
            continue
        ratio = o1 / o_fast
        if abs(ratio - 1.0) < FASTENER_MIN_CORRECTION:
            return None
        return float(ratio)
    return None


@dataclass(frozen=True)
class _FastenerSearch:
    """The tests of :func:`fastener_speed_profile` (its parameters of the same names), as one value."""

    n_segments: int = 6
    band: float = 0.25
    min_snr: float = 8.0
    harmonic_snr: float = 4.0
    min_spread: float = 0.03
    max_residual: float = 0.01


#: :func:`fastener_speed_profile`'s defaults, which :func:`estimate_speed` uses.
_DEFAULT_SEARCH = _FastenerSearch()


def fastener_speed_profile(
    x: np.ndarray,
    fs: float,
    v0: float,
    spacing_m: float,
    n_segments: int = _DEFAULT_SEARCH.n_segments,
    band: float = _DEFAULT_SEARCH.band,
    min_snr: float = _DEFAULT_SEARCH.min_snr,
    harmonic_snr: float = _DEFAULT_SEARCH.harmonic_snr,
    min_spread: float = _DEFAULT_SEARCH.min_spread,
    max_residual: float = _DEFAULT_SEARCH.max_residual,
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
    search = _FastenerSearch(n_segments, band, min_snr, harmonic_snr, min_spread, max_residual)
    return _fastener_profile_and_peaks(x, fs, v0, spacing_m, search, segment_peaks=False)[0]


#: :func:`smeared_lines`' defaults, which :func:`estimate_speed` reads from the profile's segment spectra.
_SMEAR_F_LO = 20.0
_SMEAR_MIN_SEGMENT = 256


def _fastener_profile_and_peaks(
    x: np.ndarray,
    fs: float,
    v0: float,
    spacing_m: float,
    search: _FastenerSearch = _DEFAULT_SEARCH,
    *,
    segment_peaks: bool = True,
) -> tuple[tuple[np.ndarray, float, float] | None, Callable[[int], tuple[float, float]] | None]:
    """:func:`fastener_speed_profile`, and a function giving a segment's :func:`band_peak` (by its
    index) as :func:`smeared_lines` takes it.

    The profile windows the same segments :func:`band_peak` reads: the function transforms those
    windowed segments (at ``band_peak``'s own length) when :func:`smeared_lines` asks, which it
    does only when the whole record's spectrum does not settle the check alone. It is ``None``
    when not asked for, when the segments are too short for :func:`smeared_lines` or when the
    profile did not window them.
    """
    seg = x.size // search.n_segments
    if seg < 64:
        return None, None
    f0 = v0 / spacing_m
    nfft = 1 << int(math.ceil(math.log2(8 * seg)))
    if nfft > _DIRECT_FFT_MAX:
        return _fastener_profile_banded(x, fs, v0, spacing_m, search), None
    bins = _fastener_bins(nfft, fs, f0, search.band)
    if bins is None:
        return None, None
    k_a, freqs, sel1, sel2_band, val = bins
    n_bins = nfft // 2 + 1
    w = hann(seg)
    # the segments as rows, each transformed as alone (a transform per row: the same values)
    xw = np.empty((search.n_segments, seg))
    for i in range(search.n_segments):
        xs = x[i * seg : (i + 1) * seg]
        np.multiply(xs - xs.mean(), w, out=xw[i])
    peaks = None
    if segment_peaks and seg >= _SMEAR_MIN_SEGMENT and nfft == 2 * _band_peak_nfft(seg):
        peaks = SegmentPeaks(xw, nfft // 2, _smear_band(nfft // 2, fs), float(w.sum()))
    # the bins the fastener test reads (the band to its second harmonic's reach), not the whole spectrum
    band = np.abs(partial_dft(xw, nfft, k_a, freqs.size))
    t_c, v_c = [], []
    for i, a in enumerate(band):
        f_k = _segment_fastener_frequency(a, freqs, sel1, sel2_band, k_a, val, n_bins, search.min_snr,
                                          search.harmonic_snr)
        if f_k is not None:
            t_c.append((i + 0.5) * seg / fs)
            v_c.append(f_k * spacing_m)
    return _profile_fit(t_c, v_c, x.size, fs, search.min_spread, search.max_residual), peaks


@functools.lru_cache(maxsize=16)
def _smear_band(n: int, fs: float) -> tuple[int, int] | None:
    """The first and last bin of an ``n``-point ``rfft`` whose frequency (as ``np.fft.rfftfreq`` gives it)
    lies in the smear check's band (:data:`_SMEAR_F_LO` to the observable limit), ``None`` when none
    does (the channels of a record share it)."""
    f = np.fft.rfftfreq(n, 1.0 / fs)
    kept = np.flatnonzero((f >= _SMEAR_F_LO) & (f <= OBSERVABLE_FRACTION_OF_FS * fs))
    return (int(kept[0]), int(kept[-1])) if kept.size else None


def _fastener_bins(
    nfft: int, fs: float, f0: float, band: float
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, float] | None:
    """The bins of a segment's ``nfft``-point spectrum the fastener test reads, or ``None`` when too few.

    ``(k_a, freqs, sel1, sel2_band, val)``: the first bin, the frequencies of the bins
    ``k_a .. k_b`` (as ``np.fft.rfftfreq`` gives them), the fastener band's and its second
    harmonic band's indices among them, and the bin spacing; from the fastener band's lowest
    bin to the highest the second harmonic's neighbourhood (:data:`_NEAR_HARMONIC`) can reach.
    """
    n_bins = nfft // 2 + 1
    val = 1.0 / (nfft * (1.0 / fs))  # the bin spacing as np.fft.rfftfreq computes it
    k_a = max(0, int(math.floor(f0 * (1 - band) / val)) - 2)
    k_b = min(n_bins - 1, int(math.ceil(2.0 * (1 + _NEAR_HARMONIC) * f0 * (1 + band) / val)) + 2)
    freqs = np.arange(k_a, k_b + 1) * val  # rfftfreq's bins k_a .. k_b
    sel1 = np.flatnonzero((freqs >= f0 * (1 - band)) & (freqs <= f0 * (1 + band)))
    sel2_band = np.flatnonzero((freqs >= 2 * f0 * (1 - band)) & (freqs <= 2 * f0 * (1 + band)))
    if sel1.size < 5 or sel2_band.size < 5 or k_a + sel2_band[-1] >= n_bins - 1:
        return None
    return k_a, freqs, sel1, sel2_band, float(val)


def _segment_fastener_frequency(
    a: np.ndarray,
    freqs: np.ndarray,
    sel1: np.ndarray,
    sel2_band: np.ndarray,
    first_bin: int,
    resolution: float,
    n_bins: int,
    min_snr: float,
    harmonic_snr: float,
) -> float | None:
    """One segment's fastener passing frequency (Hz) as :func:`fastener_speed_profile` tests it, or ``None``.

    ``a`` is the segment's padded spectrum magnitude at the bins ``freqs``
    (Hz): bins ``first_bin .. first_bin + a.size - 1`` of its ``n_bins``,
    ``resolution`` apart (the whole spectrum, or the band the bounded-memory
    path computes). ``sel1`` / ``sel2_band`` index the fastener band and its
    second harmonic's band in ``a``. The strongest line of the band is kept
    when it is ``min_snr`` over the band's median and the largest bin within
    :data:`_NEAR_HARMONIC` of twice its frequency is ``harmonic_snr`` over the
    harmonic band's median; its frequency is then refined
    (:func:`~polywheel.detect.lines.refine_peak`, read at its bin of the whole
    spectrum).
    """
    k = int(sel1[np.argmax(a[sel1])])
    if a[k] < min_snr * float(_median(a[sel1])):
        return None
    near2 = np.flatnonzero(np.abs(freqs - 2.0 * freqs[k]) <= _NEAR_HARMONIC * 2.0 * freqs[k])
    if near2.size == 0 or float(a[near2].max()) < harmonic_snr * float(_median(a[sel2_band])):
        return None
    if 0 < first_bin + k < n_bins - 1:
        return refine_peak(a, k, resolution, first_bin=first_bin)
    return float(freqs[k])


def _profile_fit(
    t_c: list[float], v_c: list[float], n: int, fs: float, min_spread: float, max_residual: float
) -> tuple[np.ndarray, float, float] | None:
    """The quadratic speed profile through the segments' fastener speeds (see :func:`fastener_speed_profile`)."""
    if len(v_c) < 4:
        return None
    tc, vc = np.asarray(t_c), np.asarray(v_c)
    mean = float(vc.mean())
    if (float(vc.max()) - float(vc.min())) / mean <= min_spread:
        return None
    coef = np.polyfit(tc, vc, deg=2 if vc.size >= 5 else 1)
    if float(np.sqrt(np.mean((vc - np.polyval(coef, tc)) ** 2))) > max_residual * mean:
        return None
    v = np.polyval(coef, np.arange(n) / fs)
    v = np.clip(v, 0.5 * float(vc.min()), 1.5 * float(vc.max()))
    return v, 3.6 * float(vc.min()), 3.6 * float(vc.max())


def _fastener_profile_banded(
    x: np.ndarray, fs: float, v0: float, spacing_m: float, search: _FastenerSearch
) -> tuple[np.ndarray, float, float] | None:
    """:func:`fastener_speed_profile` of a long record: only the bins its tests read.

    The same tests on the same bins of each segment's zero-padded spectrum,
    from the fastener band's lowest bin to the highest its second harmonic's
    neighbourhood can reach, computed by decimation in time
    (:func:`polywheel.detect.orders.decimated_dft`: equal to rounding) instead
    of one ``nfft``-point FFT (2**27 points per segment for an hour).
    """
    seg = x.size // search.n_segments
    f0 = v0 / spacing_m
    nfft = 1 << int(math.ceil(math.log2(8 * seg)))
    n_bins = nfft // 2 + 1
    bins = _fastener_bins(nfft, fs, f0, search.band)
    if bins is None:
        return None
    k_a, freqs, sel1, sel2_band, val = bins
    pieces = max(1, nfft // max(_DIRECT_FFT_MAX, nfft // _FASTENER_PIECES))
    ks = np.arange(k_a, k_a + freqs.size)
    w = np.hanning(seg)
    t_c, v_c = [], []
    for i in range(search.n_segments):
        xs = x[i * seg : (i + 1) * seg]
        xw = (xs - xs.mean()) * w
        a = np.abs(decimated_dft(_strided(xw, pieces), nfft, pieces, ks)[0])
        del xw
        f_k = _segment_fastener_frequency(a, freqs, sel1, sel2_band, k_a, float(val), n_bins,
                                          search.min_snr, search.harmonic_snr)
        if f_k is not None:
            t_c.append((i + 0.5) * seg / fs)
            v_c.append(f_k * spacing_m)
    return _profile_fit(t_c, v_c, x.size, fs, search.min_spread, search.max_residual)


#: :func:`fastener_speed_profile` reads the second harmonic within this relative distance of ``2 f``.
_NEAR_HARMONIC = 0.015
#: A long record's padded segment spectrum is computed in this many pieces (at least 2**20 points each).
_FASTENER_PIECES = 16


def _strided(y: np.ndarray, pieces: int) -> Callable[[int], tuple[np.ndarray, float]]:
    """The pieces ``y[n1::pieces]`` of :func:`~polywheel.detect.orders.decimated_dft` (weights unused)."""
    return lambda n1: (y[n1::pieces], 0.0)


def smeared_lines(
    x: np.ndarray,
    fs: float,
    n_segments: int = 6,
    f_lo: float = _SMEAR_F_LO,
    min_snr: float = 10.0,
    max_ratio: float = 0.5,
    *,
    segment_peaks: list[tuple[float, float]] | Callable[[int], tuple[float, float]] | None = None,
    overwrite: bool = False,
) -> float | None:
    """How much (%) the strongest line loses over the whole record against its segments, when it moves.

    A line that stays put (a polygon at constant speed, a fixed tone) has the
    same amplitude in the whole-record spectrum as in each segment's (both
    Hann, zero-padded); a line that moves with a changing speed is smeared
    over many bins of the whole-record spectrum. With a clear line (``min_snr``
    over the band median) in at least 4 of ``n_segments`` segments and a
    whole-record peak under ``max_ratio`` of their median peak, the loss in
    percent is returned; else ``None``. ``segment_peaks``: each segment's
    :func:`band_peak` ``(peak, median)`` when already known, or a function
    giving segment ``i``'s (the speed stage reads them from the fastener
    profile's windowed segments). The segments are read one at a time, and
    only until a lower bound of the whole record's peak reaches ``max_ratio``
    of the largest median peak the segments not yet read could give
    (:func:`~polywheel.detect.smear_bounds.smear_settled`: each segment's peak is at most
    :func:`~polywheel.detect.smear_bounds.segment_peak_bounds`): the same answer.
    ``overwrite``: the whole-record :func:`band_peak` may use ``x`` as its
    work space (``x`` is then destroyed; a long record's caller rebuilds it).
    """
    seg = x.size // n_segments
    if seg < _SMEAR_MIN_SEGMENT:
        return None
    f_hi = OBSERVABLE_FRACTION_OF_FS * fs
    # every fourth or eighth bin of the padded spectrum: when those bins alone reach max_ratio (with a
    # margin far above rounding) of the segments' median peak, so does the whole band's peak
    low = _band_peak_lower_bound(x[: n_segments * seg], fs, f_lo, f_hi)
    bounds = None
    if low is not None and isinstance(segment_peaks, SegmentPeaks) and segment_peaks.xw.shape == (n_segments, seg):
        bounds = segment_peaks.bounds()  # the profile's windowed segments are these (the same values)
    elif low is not None:
        bounds = segment_peak_bounds(x, n_segments, seg)
    peaks: list[tuple[float, float]] = []
    for i in range(n_segments):
        if bounds is not None and smear_settled(peaks, bounds[i:], low, min_snr, max_ratio):
            return None
        if isinstance(segment_peaks, list):
            peaks.append(segment_peaks[i])
        elif segment_peaks is not None:
            peaks.append(segment_peaks(i))
        else:
            peaks.append(band_peak(x[i * seg : (i + 1) * seg], fs, f_lo, f_hi))
    seg_peaks = [p for p, med in peaks if med > 0 and p >= min_snr * med]
    if len(seg_peaks) < 4:
        return None
    reference = float(np.median(seg_peaks))
    if low is not None and low >= max_ratio * reference * (1.0 + LOWER_BOUND_MARGIN):
        return None
    whole, _ = band_peak(x[: n_segments * seg], fs, f_lo, f_hi, median=False, overwrite=overwrite)
    ratio = whole / reference
    return 100.0 * (1.0 - ratio) if ratio < max_ratio else None


def _band_peak_lower_bound(xs: np.ndarray, fs: float, f_lo: float, f_hi: float) -> float | None:
    """A lower bound of :func:`band_peak`'s largest peak from every fourth or eighth bin of its padded spectrum.

    ``band_peak`` pads to ``nfft >= 4 xs.size``; bin ``q j`` of that transform is bin ``j`` of
    the ``nfft / q``-point DFT of the windowed record folded onto ``nfft / q`` points (the sum
    of its stretches of that length: the same phases; for ``q = 4`` no fold, the record
    zero-padded), so the band's largest of those bins is at most its largest peak (to
    rounding), at a ``q``-th of the work. Every eighth bin where those lie at most
    :data:`_COARSE_BIN_SPACING` of the record's own resolution apart (a line between two is
    then read at most ~2.1 dB low: a Hann window at 0.6 bin), else every fourth. ``None`` where ``band_peak`` takes its
    piecewise path or no such bin lies in the band.
    """
    nfft = _band_peak_nfft(xs.size)
    if nfft > _DIRECT_FFT_MAX:
        return None
    q = 8 if 8 * xs.size <= _COARSE_BIN_SPACING * nfft else 4
    # the bins q j that band_peak selects (its band's first and last bin k, as rfftfreq rounds k val)
    k_lo, k_hi = _band_bins(1.0 / (nfft * (1.0 / fs)), nfft // 2, f_lo, f_hi)
    j_lo, j_hi = -(-k_lo // q), k_hi // q
    if j_hi < j_lo:
        return None
    w = hann(xs.size)
    y = (xs - xs.mean()) * w
    size = nfft // q
    if size < y.size:  # folded: sum_n y[n] exp(-2 pi i q j n / nfft) with n taken modulo nfft / q
        folded = y[:size].copy()
        for start in range(size, y.size, size):
            piece = y[start : start + size]
            folded[: piece.size] += piece
        y = folded
    a = np.abs(np.fft.rfft(y, size)[j_lo : j_hi + 1])
    return float(2.0 * a.max() / w.sum())


#: :func:`_band_peak_lower_bound` reads every eighth bin when they lie at most this many of the record's
#: resolution bins (``fs / xs.size``) apart.
_COARSE_BIN_SPACING = 1.2


#: Above this many points the padded spectrum of :func:`band_peak` is computed in pieces of
#: at most ``max(_DIRECT_FFT_MAX, nfft // _MAX_PIECES)`` points (a whole hour's 4x padded
#: record is a 2**29-point FFT: over 15 GB at once).
_DIRECT_FFT_MAX = 1 << 20
_MAX_PIECES = 64


def band_peak(
    xs: np.ndarray, fs: float, f_lo: float, f_hi: float, *, median: bool = True, overwrite: bool = False
) -> tuple[float, float]:
    """Largest and median peak amplitude of ``xs``'s spectrum between ``f_lo`` and ``f_hi`` (Hz).

    The spectrum is Hann-windowed (mean removed, amplitude-corrected:
    ``2 |X| / sum(w)``) and zero-padded to the power of two at or above
    ``4 xs.size``. ``(0, inf)`` when no bin lies in the band; the median is
    ``nan`` when ``median`` is false (not computed).

    Up to :data:`_DIRECT_FFT_MAX` points this is one ``rfft``. Above, the
    same bins come from the four-step decomposition ``nfft = P Q`` (bin
    ``k1 + P k2`` of the padded record is bin ``k2`` of the ``Q``-point FFT of
    ``sum_n1 x[n2 + Q n1] exp(-2 pi i (n1 k1 / P + n2 k1 / nfft))``), one
    ``k1`` at a time: the values agree with the one-piece FFT to rounding,
    and at most a few ``Q``-point arrays exist besides the windowed record.
    With ``overwrite`` (a writeable, contiguous float64 ``xs``, destroyed) the
    windowed record is built in ``xs`` itself and its last, short row is summed
    apart (no zero padding): the same bins to rounding, no second record.
    """
    nfft = _band_peak_nfft(xs.size)
    val = 1.0 / (nfft * (1.0 / fs))  # the bin spacing as np.fft.rfftfreq computes it
    k_lo, k_hi = _band_bins(val, nfft // 2, f_lo, f_hi)  # the bins rfftfreq puts in the band
    if k_hi < k_lo:
        return 0.0, math.inf
    if nfft <= _DIRECT_FFT_MAX:
        w = hann(xs.size)
        a = 2.0 * np.abs(np.fft.rfft((xs - xs.mean()) * w, nfft)[k_lo : k_hi + 1]) / w.sum()
        return float(a.max()), float(_median(a)) if median else math.nan
    q = max(_DIRECT_FFT_MAX, nfft // _MAX_PIECES)
    p = nfft // q
    rows = -(-xs.size // q)  # rows of the record as a (rows, q) matrix; the padding beyond is zero
    if overwrite and xs.dtype == np.float64 and xs.flags.c_contiguous and xs.flags.writeable:
        xs -= xs.mean()
        scale = 2.0 / _times_hanning(xs)
        full = xs.size // q
        matrix = xs[: full * q].reshape(full, q)
        tail = xs[full * q :]  # the last row's samples; the rest of that row is zero
    else:
        xw = np.zeros(rows * q)
        np.subtract(xs, xs.mean(), out=xw[: xs.size])
        scale = 2.0 / _times_hanning(xw[: xs.size])
        full = rows
        matrix = xw.reshape(rows, q)
        tail = xw[:0]
    n2 = np.arange(q)
    n1 = np.arange(rows)
    amp = np.empty(k_hi - k_lo + 1) if median else None
    peak = -math.inf
    z = np.empty(q, dtype=np.complex128)
    for k1 in range(p):
        first = max(0, -(-(k_lo - k1) // p))  # k2 range whose bins k1 + p k2 lie in the band
        last = min(q - 1, (k_hi - k1) // p)
        if last < first:
            continue
        c = np.exp(n1 * (-2j * math.pi * k1 / p))
        z.real = c.real[:full] @ matrix
        z.imag = c.imag[:full] @ matrix
        if tail.size:
            z.real[: tail.size] += c.real[full] * tail
            z.imag[: tail.size] += c.imag[full] * tail
        z *= np.exp(n2 * (-2j * math.pi * k1 / nfft))
        a = np.abs(np.fft.fft(z)[first : last + 1])
        a *= scale
        peak = max(peak, float(a.max()))
        if amp is not None:
            start = k1 + p * first - k_lo
            amp[start : start + p * a.size : p] = a
    return peak, float(_median(amp)) if amp is not None else math.nan


#: :func:`_times_hanning` builds the window this many samples at a time.
_HANNING_BLOCK = 1 << 20


def _times_hanning(y: np.ndarray, block: int | None = None) -> float:
    """Multiply ``y`` in place by ``np.hanning(y.size)`` (the same values, a block at a time); its sum."""
    block = _HANNING_BLOCK if block is None else block
    big_m = float(y.size)
    total = 0.0
    for a in range(0, y.size, block):
        b = min(y.size, a + block)
        n = np.arange(1 - big_m + 2 * a, 1 - big_m + 2 * b - 1, 2.0)  # np.hanning's arange(1 - M, M, 2)
        w = 0.5 + 0.5 * np.cos(np.pi * n / (big_m - 1))
        total += float(w.sum())
        y[a:b] *= w
    return total


def _is_constant_view(v: np.ndarray) -> bool:
    """``v`` is a 1-D view of one number (``np.broadcast_to``: stride 0), i.e. a constant speed kept as such."""
    return isinstance(v, np.ndarray) and v.ndim == 1 and v.size > 1 and v.strides == (0,)


def _spread_is_zero(v: np.ndarray) -> bool:
    """``float(np.ptp(v)) == 0.0`` of a non-empty 1-D ``v``; for a view of one number (stride 0) without the
    scan: its value less itself, zero when it is finite (an infinity or NaN gives NaN)."""
    if _is_constant_view(v):
        return math.isfinite(float(v[0]))
    return float(np.ptp(v)) == 0.0


def _extremes(v: np.ndarray) -> tuple[float, float]:
    """``(float(v.max()), float(v.min()))``; a view of one number (stride 0) read once, not scanned."""
    if _is_constant_view(v):
        return float(v[0]), float(v[0])
    return float(v.max()), float(v.min())


def _constant_view(value: float | np.floating, n: int) -> np.ndarray:
    """``n`` samples of one number, as a read-only view (no whole-record array)."""
    return np.broadcast_to(np.float64(value), (n,))


def _band_peak_nfft(n: int) -> int:
    """The padded length of :func:`band_peak`: the power of two at or above ``4 n``."""
    return 1 << int(math.ceil(math.log2(4 * n)))


def _band_bins(val: float, k_max: int, f_lo: float, f_hi: float) -> tuple[int, int]:
    """First and last bin ``k <= k_max`` with ``f_lo <= k * val <= f_hi`` (as ``rfftfreq`` rounds)."""
    lo = max(0, int(math.ceil(f_lo / val)))
    while lo > 0 and (lo - 1) * val >= f_lo:
        lo -= 1
    while lo * val < f_lo:
        lo += 1
    hi = min(k_max, int(math.floor(f_hi / val)))
    while hi < k_max and (hi + 1) * val <= f_hi:
        hi += 1
    while hi >= 0 and hi * val > f_hi:
        hi -= 1
    return lo, hi


def distance_scale(given: float | np.ndarray, used: np.ndarray) -> float | None:
    """``used / given`` speed when one constant factor relates them (a fastener correction), else ``None``.

    ``None`` also when the record was trimmed (a stop) or the speed replaced by a
    profile: the distances then are not a scale of the recording's.
    """
    g = np.asarray(given, dtype=np.float64)
    if g.ndim and g.size != used.size:
        return None
    if _is_constant_view(used) and (g.ndim == 0 or _is_constant_view(g)):
        ratio = _constant_view(used[0] / g.flat[0], used.size)  # the same values, not a whole-record array
    else:
        ratio = used / g
    mean = float(np.mean(ratio))
    return mean if float(np.ptp(ratio)) <= 1e-9 * mean else None
