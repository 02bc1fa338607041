"""The axle positions of a car, measured from its record: where each wheel of a rail rolls.

Every wheel of a rail rolls over the same track profile, the trailing ones later by their
distance from the leading axle. On a grid of distance run, the long waves (orders 0.3-2) of
the axle boxes of one rail are cross-correlated: the lag that aligns them is that axle's
position. The nominal positions (``wheelbase_m``, ``bogie_distance_m``; axle 1 leading,
else the car running the other way) are refined within ``track_delay_search_m``; when no
geometry was given, every plausible vehicle (:data:`VEHICLE_RANGES`) is searched; the two
rails are then searched jointly when one alone is not conclusive.

The correlation is band-limited in the spatial-frequency domain; its few bins of a long
record come from :func:`polywheel.detect.transforms.partial_dft`, a chirp-z
transform written for polywheel rather than :func:`scipy.signal.czt` because its chirp phases
are reduced modulo ``2 n`` in integers (exact for any record length, where a floating-point chirp ``w ** (k**2 / 2)`` loses
accuracy as ``n k^2`` grows; ``tests/detect/test_memory_bounds.py`` compares both with
:func:`numpy.fft.fft`) and because the kernel spectrum is shared by the two records of a pair.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import numpy as np

from polywheel._renamed import renamed_parameter
from polywheel.detect.analysis_cache import current_cache, keep, kept
from polywheel.detect.grouping import radius_of
from polywheel.detect.transforms import keeps_chirp_factors, partial_dft, real_partial_dft

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig
    from polywheel.io.recording import Recording

__all__ = ["measure_axle_positions", "axle_positions", "rails_of", "distance_run", "MIN_AXLES", "VEHICLE_RANGES"]

log = logging.getLogger(__name__)

#: Axle boxes of one rail needed: with three, two still agree on the track when one carries a polygon.
MIN_AXLES = 3


#: Half-width (bins of the record) of the notches at the wheels' integer orders in that band.
_NOTCH_BINS = 3


#: A channel this quiet (m/s² rms) is a dead sensor, not a reference.
_DEAD_CHANNEL_RMS_MS2 = 1e-3


#: Cross-correlation band for the delay measurement (orders): the long waves.
_DELAY_BAND_ORDERS = (0.3, 2.0)


#: A delay is accepted with this normalised correlation at the peak ...
_MIN_DELAY_CORRELATION = 0.8


#: ... and a peak this many times any other local peak of the search window.
_MIN_PEAK_TO_RIVAL = 1.5


def axle_positions(wheelbase_m: float, bogie_distance_m: float) -> dict[int, float]:
    """Along-track position (m, ahead of the car centre) of axles 1-4."""
    half_b, half_l = 0.5 * wheelbase_m, 0.5 * bogie_distance_m
    return {1: half_l + half_b, 2: half_l - half_b, 3: -half_l + half_b, 4: -half_l - half_b}


def rails_of(recording: Recording) -> dict[str, list[str]]:
    """Live channels with a wheel position per rail (``"L"``, ``"R"``), in axle order."""
    out: dict[str, list[str]] = {}
    for side in ("L", "R"):
        rail = {
            pos.axle: name
            for name, pos in recording.positions.items()
            if pos is not None and pos.side == side and name in recording.channels
            and float(np.std(recording.channels[name])) > _DEAD_CHANNEL_RMS_MS2
        }
        if len(rail) >= MIN_AXLES:
            out[side] = [rail[a] for a in sorted(rail)]
    return out


#: The analysis's last :func:`distance_run` (fs, speed, distance; up to this many samples): the spatial
#: spectra, the axle search and the track cancellation of a record read the same one.
_DISTANCE_KEPT_MAX = 1 << 20
_DISTANCE_SLOT = "axles.distance_run"


@renamed_parameter("speed_ms", "speed_mps")
def distance_run(speed_mps: np.ndarray, fs: float) -> np.ndarray | None:
    """Distance run (m) at each sample, the trapezoid of the speed from 0 (read-only); ``None`` for
    fewer than 16 samples or a speed not finite and > 0 throughout. Within an analysis the last one is
    kept for the next reader of the same speed and rate (:mod:`polywheel.detect.analysis_cache`)."""
    v = np.asarray(speed_mps, dtype=np.float64)
    got = kept(_DISTANCE_SLOT, lambda e: e[0] == float(fs) and e[1].shape == v.shape and np.array_equal(e[1], v))
    if got is not None:
        return got[2]
    if v.size < 16 or not np.all(np.isfinite(v)) or float(v.min()) <= 0.0:
        return None
    distance = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / fs)))
    distance.flags.writeable = False
    if v.size <= _DISTANCE_KEPT_MAX and current_cache() is not None:
        keep(_DISTANCE_SLOT, (float(fs), v.copy(), distance))
    return distance


@renamed_parameter("speed_ms", "speed_mps")
@keeps_chirp_factors  # the pairs of both rails and both directions share their chirp-z factors
def measure_axle_positions(
    recording: Recording, speed_mps: np.ndarray, cfg: AnalysisConfig, *, search_vehicles: bool = False
) -> dict[str, float]:
    """Along-track position (m) of each channel's axle, measured from the track both axles see.

    Per rail with at least ``MIN_AXLES`` live axle boxes: the nominal
    positions (``wheelbase_m``, ``bogie_distance_m``; axle 1 leading, else the
    car running the other way round) corrected by cross-correlating the long
    waves within ``track_delay_search_m``. Positions are relative (the first
    axle of the rail keeps its nominal value); a rail whose delays cannot be
    confirmed is absent.

    With ``search_vehicles`` (the geometry was not given), a rail the
    nominal positions do not confirm is searched over every plausible
    vehicle (:data:`VEHICLE_RANGES`: bogie centres 5-25 m, wheelbases
    1.8-3.2 m, either axle leading; :func:`_search_positions`); the rails
    that search does not place either are searched together in the
    wheel-order band :data:`_FALLBACK_DELAY_BAND_ORDERS`
    (:func:`_search_rails_jointly`).

    Parameters
    ----------
    recording : Recording
        With wheel positions.
    speed_mps : 1-D array
        Speed per sample (m/s).
    cfg : AnalysisConfig
        ``wheelbase_m``, ``bogie_distance_m``, ``track_delay_search_m``,
        ``fastener_spacing_m``.
    search_vehicles : bool
        Search every plausible vehicle when the nominal one is not confirmed.

    Returns
    -------
    dict
        Channel name -> position (m).
    """
    fs = float(recording.fs)
    rails = rails_of(recording)
    if not rails:  # no rail with enough axle boxes: no whole-record distance to build
        return {}
    distance = distance_run(speed_mps, fs)
    if distance is None:
        return {}
    step = float(np.mean(speed_mps)) / fs
    nominal = axle_positions(cfg.geometry.wheelbase_m, cfg.geometry.bogie_distance_m)
    out: dict[str, float] = {}
    # rails the long waves did not place, by their axles: searched together in the fallback band
    unfound: dict[tuple[int, ...], list[tuple[list[str], list[np.ndarray], list[float]]]] = {}
    for names in rails.values():
        records = [np.asarray(recording.channels[n], dtype=np.float64) for n in names]
        radii = [radius_of(recording, n) for n in names]
        radius = float(np.median(radii))
        forwards = [nominal[recording.positions[n].axle] for n in names]
        axles = [recording.positions[n].axle for n in names]
        for guess in (forwards, [-p for p in forwards]):
            refined = _refine_positions(
                records, guess, distance, step, radius, radii, cfg.track_delay_search_m, cfg.geometry.fastener_spacing_m
            )
            if refined is not None and (cfg.track_delay_search_m == 0 or _plausible(axles, refined)):
                out.update(zip(names, refined, strict=True))
                break
        else:
            found = (
                _search_positions(records, axles, distance, step, radius, radii, cfg.geometry.fastener_spacing_m)
                if search_vehicles and cfg.track_delay_search_m > 0
                else None
            )
            if found is not None and _plausible(axles, found):
                out.update(zip(names, found, strict=True))
            elif search_vehicles and cfg.track_delay_search_m > 0:
                unfound.setdefault(tuple(axles), []).append((names, records, radii))
            else:
                log.debug("axle positions of %s not confirmed by the track", names)
    for axles_t, group in unfound.items():
        joint = _search_rails_jointly(
            [(rec, rad) for _, rec, rad in group], list(axles_t), distance, step, cfg.geometry.fastener_spacing_m
        )
        for names, _, _ in group:
            if joint is None:
                log.debug("axle positions of %s not confirmed by the track", names)
            else:
                out.update(zip(names, joint, strict=True))
    return out


#: Up to this FFT length the delay correlation is one rfft / irfft; above, only the kept band is
#: computed (an rfft of a length with a large prime factor takes ~18x its input in work space).
_DIRECT_CORRELATION_MAX = 1 << 19


def _band_spectrum(a: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """The spectrum :func:`_band_correlation` reads of ``a`` (zero-padded to ``2 a.size``) through ``keep``.

    The whole ``rfft`` times ``keep`` on the one-piece path, else the bins from the first to the
    last kept one (:func:`~polywheel.detect.transforms.partial_dft`) times ``keep`` there: computed once, a record correlated with
    several others (the first axle of a rail) is transformed once.
    """
    n = 2 * a.size
    if _one_piece(n, keep):
        return np.fft.rfft(a, n) * keep
    kept = np.flatnonzero(keep)
    if kept.size == 0:
        return np.zeros(0, dtype=np.complex128)
    k0, k1 = int(kept[0]), int(kept[-1])
    return partial_dft(a, n, k0, k1 - k0 + 1) * keep[k0 : k1 + 1]


def _pair_band_spectra(a: np.ndarray, b: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``_band_spectrum`` of the real ``a`` and ``b`` (same length) from one transform of ``a + i b``
    (:func:`polywheel.detect.transforms.real_partial_dft`: equal to rounding to the two transforms
    apart, at half their FFT work)."""
    kept = np.flatnonzero(keep)
    k0, k1 = int(kept[0]), int(kept[-1])
    fa, fb = real_partial_dft(np.stack((a, b)), 2 * a.size, k0, k1 - k0 + 1)
    band = keep[k0 : k1 + 1]
    return fa * band, fb * band


def _one_piece(n: int, keep: np.ndarray) -> bool:
    """Whether :func:`_band_correlation` takes the one-piece ``rfft`` / ``irfft`` for length ``n``."""
    kept = np.flatnonzero(keep)
    in_band = kept.size > 0 and kept[0] > 0 and kept[-1] < n // 2
    # a length with a large prime factor makes the one-piece rfft ~30x slower than the band's chirp-z
    return n <= _DIRECT_CORRELATION_MAX and (not in_band or _fast_length(n))


def _band_correlation(
    a: np.ndarray, b: np.ndarray, keep: np.ndarray, lags: int, *, spectrum_a: np.ndarray | None = None,
    band_lags: bool = False,
) -> tuple[np.ndarray, float]:
    """Circular cross-correlation at lags ``-lags..lags`` of ``a`` and ``b`` zero-padded to ``2 a.size``,
    through the spectral bins ``keep``, and its normaliser ``sqrt(E_a E_b)`` (as ``irfft`` scales).

    For long records, and lengths with a large prime factor, only the bins
    between the first and last kept one are computed (:func:`~polywheel.detect.transforms.partial_dft`), and
    the lags from them by one more chirp-z transform: the values agree with
    the one-piece ``irfft`` to rounding. ``spectrum_a``: ``_band_spectrum(a, keep)``
    when already computed. ``band_lags``: on the one-piece path too, the lags from the kept bins
    alone (the same chirp-z transform: a few hundred bins to ``2 lags + 1`` lags instead of an
    ``irfft`` of the whole spectrum).
    """
    n = 2 * a.size
    kept = np.flatnonzero(keep)
    one_piece = _one_piece(n, keep)
    if spectrum_a is None and not one_piece and kept.size and 0 < kept[0] and kept[-1] < n // 2:
        fa, fb = _pair_band_spectra(a, b, keep)  # both records in one transform
    else:
        fa = _band_spectrum(a, keep) if spectrum_a is None else spectrum_a
        fb = None
    in_band = kept.size > 0 and 0 < kept[0] and kept[-1] < n // 2
    if one_piece:
        fb = np.fft.rfft(b, n) * keep
        norm = math.sqrt(float(np.sum(np.abs(fa) ** 2) * np.sum(np.abs(fb) ** 2))) / n
        if not (band_lags and in_band):
            corr = np.fft.irfft(fa * fb.conj(), n)
            return np.concatenate((corr[-lags:], corr[: lags + 1])), norm
        fa, fb = fa[kept[0] : kept[-1] + 1], fb[kept[0] : kept[-1] + 1]
    if kept.size == 0:
        return np.zeros(2 * lags + 1), 0.0
    if kept[0] == 0 or kept[-1] >= n // 2:
        raise ValueError("the correlation band must exclude the DC and Nyquist bins")
    k0, k1 = int(kept[0]), int(kept[-1])
    if fb is None:
        fb = _band_spectrum(b, keep)
    if not one_piece:
        norm = math.sqrt(float(np.sum(np.abs(fa) ** 2) * np.sum(np.abs(fb) ** 2))) / n
    cross = fa * fb.conj()
    # irfft: (1/n) (X_0 + 2 Re sum_{0<k<n/2} X_k e^{2 pi i k t / n}); only kept bins are non-zero.
    # With t = u - lags (u = 0 .. 2 lags) and k = k0 + j the sum is
    # e^{2 pi i k0 u / n} conj(DFT_n(conj(X_k e^{-2 pi i k lags / n}))[u]): one more chirp-z transform
    k = np.arange(k0, k1 + 1, dtype=np.int64)
    shifted = np.conj(cross * np.exp(-2j * math.pi * ((k * lags) % n) / n))
    u = np.arange(2 * lags + 1, dtype=np.int64)
    sums = np.exp(2j * math.pi * ((k0 * u) % n) / n) * np.conj(partial_dft(shifted, n, 0, u.size))
    return 2.0 * sums.real / n, norm


def _fast_length(n: int, largest_factor: int = 128) -> bool:
    """Whether ``n`` has no prime factor above ``largest_factor`` (its FFT needs no Bluestein step)."""
    for p in range(2, largest_factor + 1):
        while n % p == 0:
            n //= p
        if n == 1:
            return True
    return n == 1


def _fast_size(m: int) -> int:
    """The least ``m' >= m`` without a prime factor above 5 (its ``2 m'``-point rfft is one fast transform)."""
    import scipy.fft

    return int(scipy.fft.next_fast_len(m, real=True))


def _zero_padded(x: np.ndarray, size: int) -> np.ndarray:
    """``x`` followed by zeros to ``size`` samples."""
    out = np.zeros(size)
    out[: x.size] = x
    return out



def _refine_positions(
    records: list[np.ndarray],
    positions: list[float],
    distance: np.ndarray,
    step: float,
    radius: float,
    radii: list[float],
    search_m: float,
    fastener_spacing_m: float,
) -> list[float] | None:
    """Axle positions with each delay to the first axle measured by cross-correlation.

    The long-wave band (orders 0.3-2: wavelengths ~1.5-10 m on a 0.46 m
    wheel) of the two records is compared over the stretch both axles saw,
    with the wheels' integer orders (their polygons and cross-talk) and the
    fastener lines (periodic, ambiguous by ``l_s``) notched out. The peak must
    lie inside ``search_m`` of the nominal delay (not on its edge), reach a
    normalised correlation of ``_MIN_DELAY_CORRELATION`` and stand
    ``_MIN_PEAK_TO_RIVAL`` times above any other peak of the window. On the
    simulator's car at 200-350 km/h (3 s, four vehicle geometries) the delays
    come out within 9 mm (median 1.5 mm). Whitened (phase-transform or
    coherence-weighted) correlations were tried and were less precise: the
    noise-dominated bins get the same weight as the track.
    """
    if search_m == 0:
        return list(positions)
    out = [positions[0]]
    for x, p in zip(records[1:], positions[1:], strict=True):
        lo = max(distance[0] + positions[0], distance[0] + p) + search_m
        hi = min(distance[-1] + positions[0], distance[-1] + p) - search_m
        m = int((hi - lo) / step)
        if m < 256:
            return None
        grid = lo + step * np.arange(m)
        a = np.interp(grid, distance + positions[0], records[0])
        b = np.interp(grid, distance + p, x)
        keep = _delay_band(m, step, radius, radii, fastener_spacing_m)
        lags = int(math.ceil(search_m / step))
        corr, norm = _band_correlation(a - a.mean(), b - b.mean(), keep, lags)
        if norm <= 0:
            return None
        window = corr / norm
        i = int(np.argmax(window))
        inner = window[1:-1]
        peaks = np.flatnonzero((inner > window[:-2]) & (inner >= window[2:])) + 1
        rivals = window[peaks[peaks != i]]
        if (
            not 0 < i < window.size - 1
            or window[i] < _MIN_DELAY_CORRELATION
            or (rivals.size and rivals.max() > window[i] / _MIN_PEAK_TO_RIVAL)
        ):
            return None
        den = window[i - 1] - 2 * window[i] + window[i + 1]
        delta = 0.5 * (window[i - 1] - window[i + 1]) / den if den < 0 else 0.0
        # b(X) = a(X + lag): the axle sits ``lag`` further ahead than assumed
        lag_m = (i - lags + delta) * step
        out.append(p + lag_m)
    return out


def _delay_band(
    m: int,
    step: float,
    radius: float,
    radii: list[float],
    fastener_spacing_m: float,
    band: tuple[float, float] = _DELAY_BAND_ORDERS,
    *,
    padded: int | None = None,
) -> np.ndarray:
    """Bins of the ``2 m``-point spectrum (``2 padded`` when given: the record zero-padded) the delays
    are measured in: ``band`` (orders; default the long waves), the wheels' integer orders and the
    fastener lines notched out (widths in bins of the ``m``-point record)."""
    per_order = 2 * math.pi * radius
    orders = np.fft.rfftfreq(2 * (m if padded is None else padded), step) * per_order
    notch = _NOTCH_BINS * per_order / (m * step)  # _NOTCH_BINS bins of the unpadded record
    keep = (orders >= band[0]) & (orders <= band[1])
    inside = np.flatnonzero(keep)
    if inside.size == 0:
        return keep
    # the notches only where the band keeps bins (the same mask, on a few hundred bins)
    part, kept = orders[inside[0] : inside[-1] + 1], keep[inside[0] : inside[-1] + 1]
    for n in range(1, int(band[1] * max(radius / r for r in radii)) + 2):
        for r in radii:
            kept &= np.abs(part - n * radius / r) > notch
    o_fast = per_order / fastener_spacing_m
    for h in range(1, int(band[1] / o_fast) + 2):
        kept &= np.abs(part - h * o_fast) > 2 * notch
    return keep


#: Plausible vehicles searched when the geometry is not given (m): wheelbase and bogie-centre distance.
VEHICLE_RANGES = {"wheelbase_m": (1.8, 3.2), "bogie_distance_m": (5.0, 25.0)}


#: The wide search reads at most this many samples (the long waves need tens of metres, not hours).
_SEARCH_MAX_SAMPLES = 1 << 18


#: A peak of the wide search is then confirmed by :func:`_refine_positions` within this window (m).
_SEARCH_CONFIRM_M = 0.5


# axle a sits at (_SIGN_L[a] L + _SIGN_B[a] b) / 2 ahead of the car centre, axle 1 leading
_SIGN_L = {1: 1, 2: 1, 3: -1, 4: -1}


_SIGN_B = {1: 1, 2: -1, 3: 1, 4: -1}


def _delay_window(first: int, axle: int) -> tuple[float, float]:
    """Smallest and largest distance (m) axle ``first`` runs ahead of ``axle`` over :data:`VEHICLE_RANGES`."""
    d_l = 0.5 * (_SIGN_L[first] - _SIGN_L[axle])
    d_b = 0.5 * (_SIGN_B[first] - _SIGN_B[axle])
    corners = [
        d_l * big + d_b * small
        for big in VEHICLE_RANGES["bogie_distance_m"]
        for small in VEHICLE_RANGES["wheelbase_m"]
    ]
    return min(corners), max(corners)


def _search_positions(
    records: list[np.ndarray],
    axles: list[int],
    distance: np.ndarray,
    step: float,
    radius: float,
    radii: list[float],
    fastener_spacing_m: float,
) -> list[float] | None:
    """Axle positions of one rail searched over every plausible vehicle, either axle leading.

    Each axle's long waves are cross-correlated with the first axle's at
    every lag a vehicle of :data:`VEHICLE_RANGES` allows, in both directions
    (the correlation at each lag normalised by the stretch both records
    share). The direction whose best peaks sum highest is taken; its peaks
    must stand :data:`_MIN_PEAK_TO_RIVAL` times above every other peak of
    both directions, and are then confirmed, with the acceptance rules of
    :func:`_refine_positions`, within :data:`_SEARCH_CONFIRM_M`. Positions
    come back centred on their mean; ``None`` when any axle is not found.
    """
    n = min(min(r.size for r in records), distance.size, _SEARCH_MAX_SAMPLES)
    m = int((distance[n - 1] - distance[0]) / step)
    if m < 1024:
        return None
    grid = distance[0] + step * np.arange(m)
    a = np.interp(grid, distance[:n], records[0][:n])
    # zero-padded to a length with small factors (``2 m`` often has a large prime factor): the same
    # correlation, its band read on a slightly finer grid of spatial frequency; the peaks found here
    # are whole lags, then measured again by _refine_positions on the record's own grid
    padded = _fast_size(m)
    keep = _delay_band(m, step, radius, radii, fastener_spacing_m, padded=padded)
    windows = [_delay_window(axles[0], ax) for ax in axles[1:]]
    lags = int(math.ceil(max(w[1] for w in windows) / step)) + 2
    if lags >= m // 2:
        return None
    scores = {1: 0.0, -1: 0.0}
    best: dict[int, list[tuple[float, int]]] = {1: [], -1: []}
    peaks_all = []
    a = _zero_padded(a - a.mean(), padded)
    spectrum_a = _band_spectrum(a, keep)  # the first axle's, read against each other axle's
    for x, (d_lo, d_hi) in zip(records[1:], windows, strict=True):
        b = np.interp(grid, distance[:n], x[:n])
        corr, norm = _band_correlation(a, _zero_padded(b - b.mean(), padded), keep, lags, spectrum_a=spectrum_a,
                                       band_lags=True)  # its peaks are measured again by _refine_positions
        if norm <= 0:
            return None
        lag_m = (np.arange(-lags, lags + 1)) * step
        window = corr / norm / np.maximum(1.0 - np.abs(lag_m) / (m * step), 0.5)
        inner = window[1:-1]
        peaks = np.flatnonzero((inner > window[:-2]) & (inner >= window[2:])) + 1
        peaks_all.append((window, peaks))
        for sign in (1, -1):  # 1: axle 1 leading, the other axle behind (negative lag)
            inside = peaks[(-sign * lag_m[peaks] >= d_lo - step) & (-sign * lag_m[peaks] <= d_hi + step)]
            if inside.size == 0:
                best[sign].append((-math.inf, 0))
                continue
            i = int(inside[np.argmax(window[inside])])
            best[sign].append((float(window[i]), i))
            scores[sign] += float(window[i])
    sign = 1 if scores[1] >= scores[-1] else -1
    guess = [0.0]
    for (value, i), (window, peaks) in zip(best[sign], peaks_all, strict=True):
        rivals = window[peaks[np.abs(peaks - i) * step > _SEARCH_CONFIRM_M]]
        if value < _MIN_DELAY_CORRELATION or (rivals.size and rivals.max() > value / _MIN_PEAK_TO_RIVAL):
            return None
        guess.append((i - lags) * step)
    refined = _refine_positions(records, guess, distance, step, radius, radii, _SEARCH_CONFIRM_M, fastener_spacing_m)
    if refined is None:
        return None
    centre = float(np.mean(refined))
    return [p - centre for p in refined]


#: Measured positions are kept only for a vehicle this much (relative) beyond :data:`VEHICLE_RANGES`.
_PLAUSIBLE_SLACK = 0.1


def _plausible(axles: list[int], positions: list[float]) -> bool:
    """Whether positions of one rail's ``axles`` (in axle order) are those of a plausible car.

    The axles must run in order (all ahead of the next, or all behind: one
    direction) and every distance they give, wheelbase or bogie centres,
    lie within :data:`VEHICLE_RANGES` widened by :data:`_PLAUSIBLE_SLACK`: a
    false correlation peak gives a car with axles out of order or apart by
    what no car has.
    """
    steps = np.diff(positions)
    if not (np.all(steps < 0) or np.all(steps > 0)):
        return False
    at = dict(zip(axles, positions, strict=True))
    wb_lo, wb_hi = VEHICLE_RANGES["wheelbase_m"]
    l_lo, l_hi = VEHICLE_RANGES["bogie_distance_m"]
    lo, hi = 1.0 - _PLAUSIBLE_SLACK, 1.0 + _PLAUSIBLE_SLACK
    for a, b, (d_lo, d_hi) in ((1, 2, (wb_lo, wb_hi)), (3, 4, (wb_lo, wb_hi)), (1, 3, (l_lo, l_hi)), (2, 4, (l_lo, l_hi))):
        if a in at and b in at and not lo * d_lo <= abs(at[a] - at[b]) <= hi * d_hi:
            return False
    return True


#: The band (orders) of the second, joint search when the long waves place no axle. On other
#: vehicles and tracks the long waves (orders 0.3-2, under ~20 Hz at 160 km/h) can sit below the
#: sensor noise and the primary suspension's coupling: on the whole-car independent generator
#: (intercity, hidden, metro cars) they correlate at ~0.2 between axles, while orders 2-10, with
#: the integer orders and the fastener lines notched out, peak at the true delays.
_FALLBACK_DELAY_BAND_ORDERS = (2.0, 10.0)


#: The joint search accepts a delay with this (rail-averaged) normalised correlation at its peak ...
_MIN_JOINT_CORRELATION = 0.5


#: ... and, with four axles on a rail, bogies whose wheelbases agree within this (m): the two bogies
#: of one car are of one design, and a false peak on one axle breaks the agreement.
_WHEELBASE_AGREEMENT_M = 0.05


def _search_rails_jointly(
    rails: list[tuple[list[np.ndarray], list[float]]],
    axles: list[int],
    distance: np.ndarray,
    step: float,
    fastener_spacing_m: float,
    band: tuple[float, float] = _FALLBACK_DELAY_BAND_ORDERS,
) -> list[float] | None:
    """Axle positions shared by ``rails`` (each ``(records, radii)`` of the same ``axles``), searched
    over every plausible vehicle in the wheel-order ``band``.

    The axles of both rails are the same axles: each axle's correlation with
    the first axle (normalised as in :func:`_search_positions`) is averaged over
    the rails, whose roughness is independent. Around the true delay the
    correlation has the shape of the band's own autocorrelation (the track's
    response rings at the wheel-on-track resonance, ``v / f`` apart); that
    shape, scaled to the peak, is taken off before the peak is compared with
    its rivals, and rivals count only at lags a plausible vehicle allows.
    Accepted: the direction (axle 1 or 4 leading) whose peaks sum highest,
    every peak at least :data:`_MIN_JOINT_CORRELATION` and
    :data:`_MIN_PEAK_TO_RIVAL` times any rival, the positions
    :func:`_plausible`, and with axles 1-4 the two wheelbases within
    :data:`_WHEELBASE_AGREEMENT_M`. Positions come back centred on their
    mean; ``None`` when not accepted.
    """
    if not rails or len(axles) < 2:
        return None
    n = min(min(min(r.size for r in records) for records, _ in rails), distance.size, _SEARCH_MAX_SAMPLES)
    m = int((distance[n - 1] - distance[0]) / step)
    if m < 1024:
        return None
    grid = distance[0] + step * np.arange(m)
    windows = [_delay_window(axles[0], ax) for ax in axles[1:]]
    lags = int(math.ceil(max(w[1] for w in windows) * (1.0 + _PLAUSIBLE_SLACK) / step)) + 2
    if lags >= m // 2:
        return None
    lag_m = np.arange(-lags, lags + 1) * step
    overlap = np.maximum(1.0 - np.abs(lag_m) / (m * step), 0.5)
    mean_corr = np.zeros((len(axles) - 1, lag_m.size))
    shapes = np.zeros((len(axles) - 1, lag_m.size))
    for records, radii in rails:
        keep = _delay_band(m, step, float(np.median(radii)), radii, fastener_spacing_m, band)
        fa = np.fft.rfft(np.interp(grid, distance[:n], records[0][:n]) - np.mean(records[0][:n]), 2 * m) * keep
        for k, x in enumerate(records[1:]):
            fb = np.fft.rfft(np.interp(grid, distance[:n], x[:n]) - np.mean(x[:n]), 2 * m) * keep
            norm = math.sqrt(float(np.sum(np.abs(fa) ** 2) * np.sum(np.abs(fb) ** 2))) / (2 * m)
            if norm <= 0:
                return None
            cross = fa * fb.conj()
            corr = np.fft.irfft(cross, 2 * m)
            shape = np.fft.irfft(np.abs(cross), 2 * m)  # the peak a pure delay would give: zero phase
            mean_corr[k] += np.concatenate((corr[-lags:], corr[: lags + 1])) / norm / overlap / len(rails)
            shapes[k] += np.concatenate((shape[-lags:], shape[: lags + 1])) / norm / len(rails)
    best: dict[int, list[int]] = {}
    scores: dict[int, float] = {}
    for sign in (1, -1):  # 1: axle 1 leading, the other axles behind it (negative lags)
        picks, total = [], 0.0
        for window, (d_lo, d_hi) in zip(mean_corr, windows, strict=True):
            inside = np.flatnonzero((-sign * lag_m >= d_lo - step) & (-sign * lag_m <= d_hi + step))
            i = int(inside[np.argmax(window[inside])])
            picks.append(i)
            total += float(window[i])
        best[sign], scores[sign] = picks, total
    sign = 1 if scores[1] >= scores[-1] else -1
    found = [0.0]
    for window, shape, (d_lo, d_hi), i in zip(mean_corr, shapes, windows, best[sign], strict=True):
        value = float(window[i])
        if not 0 < i < window.size - 1 or value < _MIN_JOINT_CORRELATION:
            return None
        peak_shape = value * np.interp(lag_m - lag_m[i], lag_m, shape / shape[lags], left=0.0, right=0.0)
        rest = window - peak_shape
        behind = -sign * lag_m
        allowed = (behind >= (1.0 - _PLAUSIBLE_SLACK) * d_lo) & (behind <= (1.0 + _PLAUSIBLE_SLACK) * d_hi)
        inner = rest[1:-1]
        peaks = np.flatnonzero((inner > rest[:-2]) & (inner >= rest[2:])) + 1
        rivals = rest[peaks[allowed[peaks] & (np.abs(lag_m[peaks] - lag_m[i]) > _SEARCH_CONFIRM_M)]]
        if rivals.size and float(rivals.max()) > value / _MIN_PEAK_TO_RIVAL:
            return None
        den = window[i - 1] - 2 * window[i] + window[i + 1]
        delta = 0.5 * (window[i - 1] - window[i + 1]) / den if den < 0 else 0.0
        found.append(float((i - lags + delta) * step))
    at = dict(zip(axles, found, strict=True))
    if all(a in at for a in (1, 2, 3, 4)) and abs(abs(at[1] - at[2]) - abs(at[3] - at[4])) > _WHEELBASE_AGREEMENT_M:
        return None
    if not _plausible(axles, found):
        return None
    centre = float(np.mean(found))
    return [p - centre for p in found]
