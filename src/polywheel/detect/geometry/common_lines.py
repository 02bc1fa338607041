"""Track and vehicle geometry measured from the record: the track's own lines and the axle positions.

Two things every recording of a running car carries, whatever the vehicle:

- **the track lines**: the discrete rail supports (fasteners, sleepers) excite
  every wheel at ``v / l_s`` and its harmonics. On a grid of distance run
  (:func:`spatial_spectra`) that line sits at the spatial frequency ``1 / l_s``
  on *every* axle box, with harmonics at ``2 / l_s``, ``3 / l_s``; a polygon
  sits at ``n / (2 pi R)`` on its own wheel. :func:`track_lines` finds these
  families on the median (over the channels) of the per-channel
  signal-to-floor spectra, so that a line on one wheel (a polygon and its
  cross-talk) does not count; with one channel that channel's spectrum is used
  and the harmonic is what tells the support line from a polygon line.
- **the axle positions** (:mod:`polywheel.detect.track_cancel`): read into the
  wheelbase, the bogie-centre distance and the leading axle by
  :func:`vehicle_geometry`.

The spatial period of a family is read at the *given* speed: a speed scaled by
a factor scales it by the same factor. :mod:`polywheel.detect.speed_check`
uses that to find a speed typed in the wrong unit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from polywheel._median import median
from polywheel._renamed import renamed_parameter
from polywheel.detect.evidence import in_phase_and_alike
from polywheel.detect.geometry.axles import distance_run
from polywheel.detect.orders import hann

__all__ = [
    "FASTENER_RANGE_M",
    "TrackLine",
    "spatial_spectra",
    "track_lines",
    "fastener_line",
    "lone_support_line",
    "at_mains",
    "supply_family",
    "line_stands_near",
    "higher_supply_multiples",
    "vehicle_geometry",
    "geometry_entry",
]

#: Plausible fastener / sleeper spacings (m): metro to high-speed slab and ballasted track.
FASTENER_RANGE_M = (0.5, 0.8)
#: Spatial frequencies (cycles/m) searched for track-line fundamentals: the plausible spacings
#: under every known unit slip (x3.6, x1.609 either way), i.e. 0.5 / 3.6 ... 0.8 x 3.6 m.
SEARCH_BAND_PER_M = (1.0 / (0.8 * 3.6), 3.6 / 0.5)
#: A fundamental this far above its floor (median of the channels' signal-to-floor ratios) ...
LINE_SNR = 10.0
#: ... with its second harmonic this far above its floor, at twice its spatial frequency.
HARMONIC_SNR = 4.0
#: A family whose fundamental is under the floor too is taken when this many of its harmonics off
#: the strong family's comb stand :data:`HARMONIC_SNR` over theirs (:func:`_subharmonic_families`).
SUBHARMONIC_WITNESSES = 2
#: The harmonic may sit this far (relative) from twice the fundamental, or 2 bins, whichever is more.
HARMONIC_TOLERANCE = 0.003
#: A support line without its second harmonic is taken only with both boxes of this many axles recorded ...
LONE_LINE_MIN_AXLES = 2
#: ... the two boxes of every such axle in phase within this (degrees) ...
LONE_LINE_PHASE_DEG = 30.0
#: ... and alike within this factor (chosen on the simvar family: 0-3 degrees and 1.1 there).
LONE_LINE_AMPLITUDE_RATIO = 1.5
#: Interference lines: multiples of these (Hz) within this relative tolerance.
MAINS_HZ = (50.0 / 3.0, 50.0, 60.0)
MAINS_TOLERANCE = 0.003
#: Floor: running median over this many bins of the zero-padded spectrum.
_FLOOR_BINS = 201
#: At most this many samples per channel are read (ample for a line that recurs every metre).
_MAX_SAMPLES = 1 << 19
_PAD = 2


@dataclass(frozen=True)
class TrackLine:
    """A line family every axle box shares: fundamental at ``1 / spacing_m`` cycles per metre.

    Attributes
    ----------
    spacing_m : float
        Spatial period (m) at the speed the spectra were computed with.
    frequency_hz : float
        The fundamental's mean frequency in the record (Hz).
    snr : float
        Fundamental over its floor (median over channels).
    harmonic_snr : float
        Second harmonic over its floor.
    resolution : float
        Relative uncertainty of ``spacing_m`` from the spectrum's bin width.
    """

    spacing_m: float
    frequency_hz: float
    snr: float
    harmonic_snr: float
    resolution: float


@renamed_parameter("speed_ms", "speed_mps")
def spatial_spectra(
    records: list[np.ndarray], fs: float, speed_mps: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Signal-to-floor spectra of the records on a grid of distance run.

    Returns ``(k, ratio, step)``: spatial frequencies (cycles/m), the median
    over the channels of each channel's amplitude over its running-median
    floor (the minimum for two channels), and the distance step (m); ``None``
    when the speed is not positive throughout or the record is short.
    """
    from scipy.ndimage import median_filter

    v = np.asarray(speed_mps, dtype=np.float64)
    n = min(min(r.size for r in records), v.size, _MAX_SAMPLES)
    v = v[:n]
    if n < 1024 or not np.all(np.isfinite(v)) or float(v.min()) <= 0:
        return None
    s = distance_run(v, fs)  # the distance the axle search and the track cancellation read too
    if s is None:  # not reached: the speed is finite and > 0, the record long
        return None
    step = float(s[-1]) / (n - 1)
    grid = step * np.arange(n)
    nfft = _PAD * (1 << int(math.ceil(math.log2(n))))
    k = np.fft.rfftfreq(nfft, step)
    top = int(np.searchsorted(k, 3.2 * SEARCH_BAND_PER_M[1]))
    w = hann(n)  # np.hanning(n), kept for the next record of this length
    ratios = []
    for r in records:
        x = np.interp(grid, s, np.asarray(r[:n], dtype=np.float64))
        a = np.abs(np.fft.rfft((x - x.mean()) * w, nfft)[:top])
        floor = median_filter(a, size=_FLOOR_BINS, mode="nearest")
        ratios.append(a / np.maximum(floor, 1e-300))
    stack = np.array(ratios)
    ratio = stack[0] if len(ratios) == 1 else stack.min(axis=0) if len(ratios) == 2 else median(stack, axis=0)
    return k[:top], ratio, step


@renamed_parameter("speed_ms", "speed_mps")
def track_lines(
    records: list[np.ndarray],
    fs: float,
    speed_mps: np.ndarray,
    *,
    band_per_m: tuple[float, float] = SEARCH_BAND_PER_M,
    spectra: tuple[np.ndarray, np.ndarray, float] | None = None,
) -> list[TrackLine]:
    """Line families (fundamental and second harmonic) common to the records, strongest first.

    Parameters
    ----------
    records : list of 1-D array
        Axle-box accelerations of one recording (m/s²), one per channel.
    fs : float
        Sampling rate (Hz).
    speed_mps : 1-D array
        Speed per sample (m/s) the distances are computed from.
    band_per_m : (float, float)
        Spatial frequencies (cycles/m) where a fundamental is looked for.
    spectra : (k, ratio, step), optional
        :func:`spatial_spectra` of the same arguments, when already computed.

    Returns
    -------
    list of TrackLine
        Each fundamental at least :data:`LINE_SNR` over its floor with its
        second harmonic :data:`HARMONIC_SNR` over its own, at twice its spatial
        frequency within :data:`HARMONIC_TOLERANCE` (or 2 bins).
    """
    if spectra is None:
        spectra = spatial_spectra(records, fs, speed_mps)
    if spectra is None:
        return []
    k, ratio, step = spectra
    dk = float(k[1])
    n_samples = min(min(r.size for r in records), _MAX_SAMPLES)
    v_mean = float(np.mean(np.asarray(speed_mps, dtype=np.float64)[:n_samples]))
    out: list[TrackLine] = []
    for p in _strong_peaks(k, ratio, band_per_m):
        k1 = _refined(ratio, int(p), dk)
        j = _harmonic_peak_near(ratio, k, 2 * k1, dk)
        if j is None or _known(k1, out, dk):
            continue
        out.append(_track_line(k1, v_mean, float(ratio[p]), float(ratio[j]), dk))
        out.extend(_subharmonic_families(ratio, k, k1, float(ratio[p]), dk, v_mean, out))
    return out


def _strong_peaks(k: np.ndarray, ratio: np.ndarray, band_per_m: tuple[float, float]) -> list[int]:
    """Indices of the local maxima of ``ratio`` at spatial frequencies ``band_per_m`` (1/m) that stand
    :data:`LINE_SNR` over the floor, the strongest first."""
    lo, hi = int(np.searchsorted(k, band_per_m[0])), min(int(np.searchsorted(k, band_per_m[1])), k.size - 2)
    inner = ratio[lo:hi]
    peaks = lo + np.flatnonzero((inner >= ratio[lo - 1 : hi - 1]) & (inner > ratio[lo + 1 : hi + 1]) & (inner >= LINE_SNR))
    return sorted((int(j) for j in peaks), key=lambda j: -ratio[j])


def _subharmonic_families(
    ratio: np.ndarray, k: np.ndarray, k1: float, snr: float, dk: float, v_mean: float, found: list[TrackLine]
) -> list[TrackLine]:
    """Families whose fundamental is a weak line at ``k1 / m`` (m = 2, 3) under a strong one at ``k1``.

    Over a slab or soft pads the support line's second harmonic can be stronger than its
    fundamental (the fundamental falls below the P2 resonance), so the strong family found
    at ``k1`` may be the support line's harmonics; its fundamental then stands only
    :data:`HARMONIC_SNR` over its floor. It may stay under the floor too (an acceleration falls as
    the frequency squared below the resonance): then :data:`SUBHARMONIC_WITNESSES` of its other
    harmonics off the strong family's comb (``q k1 / m``, ``q`` no multiple of ``m``) tell it.
    """
    extra: list[TrackLine] = []
    for m in (2, 3):
        km = k1 / m
        j = _harmonic_peak_near(ratio, k, km, dk)
        if j is not None:
            k0, fundamental_snr = _refined(ratio, j, dk), float(ratio[j])
        else:
            seen = [(q, i) for q in range(2, 3 * m) if q % m
                    for i in [_harmonic_peak_near(ratio, k, q * km, dk)] if i is not None]
            if len(seen) < SUBHARMONIC_WITNESSES:
                continue
            q, i = max(seen, key=lambda t: ratio[t[1]])
            k0 = _refined(ratio, i, dk) / q
            fundamental_snr = float(ratio[min(int(round(k0 / dk)), k.size - 1)])
        if _known(k0, [*found, *extra], dk):
            continue
        extra.append(_track_line(k0, v_mean, fundamental_snr, snr, dk))
    return extra


def _harmonic_peak_near(ratio: np.ndarray, k: np.ndarray, k_at: float, dk: float) -> int | None:
    """:func:`_harmonic_peak` within :data:`HARMONIC_TOLERANCE` (or 2 bins) of ``k_at`` cycles per metre."""
    width = max(2 * dk, HARMONIC_TOLERANCE * k_at)
    near = np.flatnonzero(np.abs(k - k_at) <= width)
    if near.size == 0 or near[0] < 1 or near[-1] >= k.size - 1:
        return None
    return _harmonic_peak(ratio, near)


def _harmonic_peak(ratio: np.ndarray, near: np.ndarray) -> int | None:
    """The strongest bin of ``near`` when it is a local maximum at least :data:`HARMONIC_SNR`, else ``None``."""
    j = int(near[np.argmax(ratio[near])])
    if ratio[j] < HARMONIC_SNR or ratio[j] < ratio[j - 1] or ratio[j] < ratio[j + 1]:
        return None
    return j


def _known(k1: float, lines: list[TrackLine], dk: float) -> bool:
    """Whether a family of ``lines`` has its fundamental within two bins of ``k1`` (cycles per metre)."""
    return any(abs(1.0 / t.spacing_m - k1) <= 2 * dk for t in lines)


def _track_line(k1: float, v_mean: float, snr: float, harmonic_snr: float, dk: float) -> TrackLine:
    """The family with its fundamental at ``k1`` cycles per metre (``dk``: the spectrum's bin)."""
    return TrackLine(
        spacing_m=1.0 / k1,
        frequency_hz=k1 * v_mean,
        snr=snr,
        harmonic_snr=harmonic_snr,
        resolution=0.25 * dk * _PAD / k1,
    )


def _refined(a: np.ndarray, i: int, dk: float) -> float:
    den = a[i - 1] - 2 * a[i] + a[i + 1]
    delta = 0.5 * (a[i - 1] - a[i + 1]) / den if den < 0 else 0.0
    return (i + float(np.clip(delta, -0.5, 0.5))) * dk


def fastener_line(lines: list[TrackLine], scale: float = 1.0) -> TrackLine | None:
    """The strongest family whose spacing (times ``scale``) is a plausible fastener spacing."""
    lo, hi = FASTENER_RANGE_M
    for t in lines:
        if lo <= t.spacing_m * scale <= hi:
            return t
    return None


def at_mains(frequency_hz: float, speed_spread: float = 0.0) -> bool:
    """Whether ``frequency_hz`` is a multiple of a mains or traction-supply frequency (:data:`MAINS_HZ`).

    ``speed_spread`` (half the speed's range over its mean) widens the tolerance: a fixed tone in a
    record whose speed changes is smeared on the distance axis, and its family's frequency (the
    peak's spatial frequency times the mean speed) lies anywhere within that fraction of the tone's.
    """
    tolerance = MAINS_TOLERANCE + max(speed_spread, 0.0)
    for base in MAINS_HZ:
        n = round(frequency_hz / base)
        if n >= 1 and abs(frequency_hz - n * base) <= tolerance * frequency_hz:
            return True
    return False


def supply_family(line: TrackLine, spectra: tuple[np.ndarray, np.ndarray, float], speed_spread: float = 0.0) -> bool:
    """Whether the family ``line`` is mains or traction-supply hum: its fundamental is harmonic
    ``q >= 2`` of a base within :data:`MAINS_TOLERANCE` of a supply frequency (:data:`MAINS_HZ`), and
    another harmonic ``j < 2q`` of that base, off the family's own comb (``j`` no multiple of ``q``) and
    no harmonic of a higher supply (50 Hz is 3 x 16.7 Hz: 50 Hz hum is no evidence of 16.7 Hz), stands
    as a line (:data:`LINE_SNR` over its floor) within two bins, or the tolerance, of ``j f0``.

    A hum family is no track feature: taken as the support line, 50 Hz hum with a polygon's line at
    100.5 Hz as its "harmonic" moved the fastener spacing onto 0.583 m (the 16.7 Hz railway supply's
    16.7 and 33.3 Hz lines in the record said what it was). Judged at a steady speed only (the
    distance axis smears a fixed tone once the speed changes by more than the tolerance); ``spectra``
    are :func:`spatial_spectra`'s.
    """
    k = spectra[0]
    if speed_spread > MAINS_TOLERANCE or line.frequency_hz <= 0:
        return False
    v_mean = line.frequency_hz * line.spacing_m
    dk = float(k[1] - k[0])
    for base in MAINS_HZ:
        q = round(line.frequency_hz / base)
        f0 = line.frequency_hz / max(q, 1)
        if q < 2 or abs(f0 / base - 1.0) > MAINS_TOLERANCE:
            continue
        higher = higher_supply_multiples(base, MAINS_HZ, MAINS_TOLERANCE)
        for j in range(1, 2 * q):
            if j % q == 0 or any(j % r == 0 for r in higher):
                continue
            k_j = j * f0 / v_mean
            if line_stands_near(spectra, k_j, max(2.0 * dk, MAINS_TOLERANCE * k_j)):
                return True
    return False


def line_stands_near(spectra: tuple[np.ndarray, np.ndarray, float], k_at: float, width: float) -> bool:
    """Whether the spectra (:func:`spatial_spectra`) hold a line, a local maximum :data:`LINE_SNR` over its
    floor, within ``width`` (cycles per metre) of ``k_at``."""
    k, ratio, _ = spectra
    near = np.flatnonzero(np.abs(k - k_at) <= width)
    near = near[(near > 0) & (near < k.size - 1)]
    return any(ratio[i] >= LINE_SNR and ratio[i] >= ratio[i - 1] and ratio[i] >= ratio[i + 1] for i in near)


def higher_supply_multiples(base: float, supplies: tuple[float, ...], tolerance: float) -> tuple[int, ...]:
    """``q >= 2`` for each of the higher ``supplies`` that is ``q`` times ``base`` within ``tolerance``
    (50 Hz: 3 x 16.7 Hz): that supply's harmonics are harmonics ``q j`` of ``base`` too, and no evidence of it.

    Examples
    --------
    >>> higher_supply_multiples(50.0 / 3.0, (50.0 / 3.0, 50.0, 60.0), 0.003)
    (3,)
    >>> higher_supply_multiples(50.0, (50.0 / 3.0, 50.0, 60.0), 0.003)
    ()
    """
    out = []
    for higher in supplies:
        q = round(higher / base)
        if higher > base and q >= 2 and abs(higher / (q * base) - 1.0) <= tolerance:
            out.append(q)
    return tuple(out)


def lone_support_line(
    records: list[np.ndarray],
    axle_pairs: list[tuple[int, int]],
    fs: float,
    speed_mps: np.ndarray,
    spectra: tuple[np.ndarray, np.ndarray, float],
    skip: Callable[[float, float], bool] | None = None,
) -> TrackLine | None:
    """The support line as a fundamental alone, told from a polygon by the two rails, or ``None``.

    Over some tracks (a rigid slab, stiff pads) the support line's second harmonic stays below the
    floor, and :func:`track_lines` finds no family. The sleepers (or paired fasteners) carry both
    rails, so the two boxes of an axle see the line in phase and alike; a polygon is its own
    wheel's (its partner sees it weaker and at its own phase, another wheel's of the same order has its own
    phase), and the median over the boxes leaves out a line on few of them. So the strongest
    local maximum of the median spectrum at a plausible spacing (:data:`FASTENER_RANGE_M`), at
    least :data:`LINE_SNR` over its floor, not ``skip(k1, snr)`` and not hum (a mains frequency
    in phase on every box), is taken when the boxes of every axle in ``axle_pairs`` (at
    least :data:`LONE_LINE_MIN_AXLES`) agree within :data:`LONE_LINE_PHASE_DEG` and
    :data:`LONE_LINE_AMPLITUDE_RATIO`.

    Parameters
    ----------
    records : list of 1-D array
        The axle-box accelerations ``spectra`` was computed from (m/s²).
    axle_pairs : list of (int, int)
        Indices into ``records`` of the left and right box of each axle recorded on both rails.
    fs : float
        Sampling rate (Hz).
    speed_mps : 1-D array
        Speed per sample (m/s) the spectra were computed with.
    spectra : (k, ratio, step)
        :func:`spatial_spectra` of ``records``.
    skip : callable, optional
        ``skip(k1, snr)``: a line not to take (a harmonic of the track's comb).

    Returns
    -------
    TrackLine or None
        Its ``harmonic_snr`` is the largest ratio within 2 bins of twice its spatial frequency.
    """
    if len(axle_pairs) < LONE_LINE_MIN_AXLES:
        return None
    k, ratio, step = spectra
    dk = float(k[1])
    peaks = _strong_peaks(k, ratio, (1.0 / FASTENER_RANGE_M[1], 1.0 / FASTENER_RANGE_M[0]))
    v = np.asarray(speed_mps, dtype=np.float64)
    n = min(min(r.size for r in records), v.size, _MAX_SAMPLES)
    s = distance_run(v[:n], fs)
    if s is None or not peaks:
        return None
    grid = step * np.arange(n)
    w = hann(n)
    boxes = [np.interp(grid, s, np.asarray(r[:n], dtype=np.float64)) for r in records]
    v_mean = float(np.mean(v[:n]))
    for p in peaks:
        k1 = _refined(ratio, int(p), dk)
        if skip is not None and skip(k1, float(ratio[p])):
            continue
        probe = w * np.exp(-2j * np.pi * k1 * grid)
        z = {i: complex(np.dot(boxes[i] - boxes[i].mean(), probe)) for pair in axle_pairs for i in pair}
        first = z[axle_pairs[0][0]]
        # a tone of the supply reaches every box at once; the track's line reaches each axle as it passes
        hum = at_mains(k1 * v_mean) and all(_alike(zi, first, amplitude=False) for zi in z.values())
        if not hum and all(_alike(z[a], z[b]) for a, b in axle_pairs):
            j2 = int(np.argmin(np.abs(k - 2 * k1)))
            harmonic = float(np.max(ratio[max(j2 - 2, 0) : j2 + 3]))
            return _track_line(k1, v_mean, float(ratio[p]), harmonic, dk)
    return None


def _alike(a: complex, b: complex, amplitude: bool = True) -> bool:
    """Whether two boxes' complex amplitudes of a line agree in phase (:data:`LONE_LINE_PHASE_DEG` apart:
    each within half of it of their mean) and, with ``amplitude``, in size (:data:`LONE_LINE_AMPLITUDE_RATIO`)."""
    return in_phase_and_alike(np.array([a, b]), LONE_LINE_AMPLITUDE_RATIO if amplitude else math.inf,
                              math.radians(LONE_LINE_PHASE_DEG / 2.0))


def vehicle_geometry(
    positions: dict[str, float], axles: dict[str, tuple[int, str]], min_uncertainty_m: float = 0.01
) -> dict[str, dict[str, float | int]]:
    """Wheelbase, bogie-centre distance and leading axle from measured axle positions.

    Parameters
    ----------
    positions : dict
        Channel -> along-track position (m, larger is further ahead), as
        :func:`polywheel.detect.geometry.axles.measure_axle_positions` gives.
    axles : dict
        Channel -> (axle number 1-4, rail side).
    min_uncertainty_m : float
        Floor of the stated uncertainties (the delays' precision).

    Returns
    -------
    dict
        ``{"wheelbase_m": {"value", "uncertainty"}, "bogie_distance_m": ...,
        "leading_axle": {"value": 1 or 4}}``, each entry only where the
        positions give it.
    """
    per_rail: dict[str, dict[int, float]] = {}
    for name, p in positions.items():
        if name in axles:
            axle, side = axles[name]
            per_rail.setdefault(side, {})[axle] = p
    wheelbases, bogies, ahead = [], [], []
    for rail in per_rail.values():
        for a, b in ((1, 2), (3, 4)):
            if a in rail and b in rail:
                wheelbases.append(abs(rail[a] - rail[b]))
                ahead.append(rail[a] > rail[b])
        for a, b in ((1, 3), (2, 4)):
            if a in rail and b in rail:
                bogies.append(abs(rail[a] - rail[b]))
                ahead.append(rail[a] > rail[b])
    out: dict[str, dict[str, float | int]] = {}
    for key, values in (("wheelbase_m", wheelbases), ("bogie_distance_m", bogies)):
        if values:
            out[key] = {
                "value": round(float(np.median(values)), 4),
                "uncertainty": round(max(min_uncertainty_m, float(np.ptp(values))), 4),
            }
    if ahead:
        out["leading_axle"] = {"value": 1 if sum(ahead) * 2 >= len(ahead) else 4}
    return out


def geometry_entry(value: float | int, source: str, uncertainty: float | None = None, **extra: object) -> dict:
    """One entry of ``Findings.geometry``: ``{"value", "source", "uncertainty", ...}``."""
    entry: dict[str, object] = {"value": value, "source": source}
    if uncertainty is not None:
        entry["uncertainty"] = uncertainty
    entry.update(extra)
    return entry
