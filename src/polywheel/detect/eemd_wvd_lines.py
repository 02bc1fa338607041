r"""The seed paper's detector as a line extractor: ridge lines of the summed EEMD-WVD.

Seed Sec. 3.2 / 4.2-4.3: adaptive noise cancellation -> EEMD -> false-IMF elimination by the
correlation criterion -> WVD of each kept IMF -> their sum (Eq. 14) -> horizontal ridge lines ->
each ridge frequency matched against ``f_n = n v / (2 pi R)``. The severity is left to the
caller (:mod:`polywheel.detect.severity`): the line amplitudes come out in m/s² on the scale of
the order spectrum, the peak amplitude ``A`` of a sinusoid ``A cos(2 pi f t)``.

Steps and choices
-----------------
1. **ANC** (when a `reference` is given): NLMS (:func:`polywheel.signal.nlms`) removes what is
   linearly predictable from the reference, at the full sampling rate.
2. **Decimation**: the WVD of a whole 10 kHz record (``N x N``) is out of reach, and most of its
   band is empty. The record is decimated by the largest integer ``q`` that keeps the highest
   analysed frequency, ``(max_order + 1) x`` the highest rotation rate, below
   ``max_frequency_fraction x`` the new rate (a 300 km/h record at 10 kHz: ``q = 2``, 5 kHz; EEMD
   needs about 5 samples per period, at 3.6 it makes artefact lines of 10 % of a strong tone).
   :func:`scipy.signal.resample_poly` is used (Kaiser FIR, flat to about 0.85 of the new
   Nyquist frequency).
3. **Segments**: the decimated record is cut into equal segments of at least
   ``segment_seconds`` (the whole record when shorter than two; at most ``max_segments``,
   spread over the record); each is EEMD'd on its own (cost grows about linearly with the
   length, so segments bound memory, not time) with its own seed from
   ``SeedSequence(seed).spawn``. **IMF selection**: the seed's correlation criterion
   (:func:`polywheel.signal.select_imfs`), plus every IMF that reaches into the searched band
   (the criterion drops an IMF that carries little of the record's power: a weak low-order line).
4. **WVD per IMF, summed (Eq. 14)**: a *pseudo*-WVD with a Hann lag window spanning the
   longer of ``window_seconds`` (0.4 s) and ``window_revolutions`` (12) wheel revolutions, at
   most half a segment: ``n_fbins = window fs_d`` (a multiple of 32) bins of
   ``1 / (2 window)`` Hz (1.25 Hz, 0.043 orders at 300 km/h). A longer window narrows
   the band (lower floor) and costs only FFT length: the WVD keeps a linear chirp (a speed
   ramp) on its instantaneous frequency, so it does not smear a ramp's line. The lag
   window is what makes the amplitude readable: the plain WVD of a tone between two bins is a
   Dirichlet kernel with slowly decaying alternating side lobes, the Hann lag window's is
   confined to about 4 bins. Frames are every ``hop_seconds`` (20 ms), each the mean of the
   distribution over its block of samples (a smoothed pseudo-WVD with a boxcar time window):
   a frame taken every few ms instead would sample the cross-terms, which oscillate at the
   spacing of two lines (500 Hz for orders 4 and 22 at 300 km/h), and alias them into the
   time mean (a 3 m/s² line at order 13, their midpoint, read 6 % high). Frames lie only
   where the whole lag window is inside the segment (no end effects). Cost: ``samples x lags``
   per kept IMF (the lag products; the FFTs are minor); an IMF that holds only low
   frequencies is decimated first (:func:`polywheel.detect.eemd_wvd_rows.summed_pwvd_rows`, ``1 / q^2`` of the cost).
5. **Band energy and the order domain**: the WVD's frequency marginal is ``|z|^2``, so the sum of
   a frame's distribution over the ``2 band_bins + 1`` bins around a ridge is the ridge's power
   ``A^2`` (the analytic signal of ``A cos`` has ``|z|^2 = A^2``). Each frame's band energy is
   read on an order grid with that frame's speed (``f = o v_j / (2 pi R)``), so a line at a
   constant *order* is a line in the order domain even when the speed varies in the record.
   The mean over the frames is the order profile; its running median over
   ``floor_window_orders`` is the noise floor, kept at least ``dynamic_range_db`` under the
   strongest line (what EEMD artefacts and side lobes of that line may reach).
6. **Ridge lines**: peaks of the unsmoothed (no band sum) Eq. 14 profile, at most one per band,
   above the Eq. 14 floor (``eq14_snr``) and whose band energy in the kept IMFs' sum (where the
   amplitude is read) is at least ``detection_snr**2`` times its floor (an amplitude ratio of
   ``detection_snr``). The floor is a mean over many
   frames, so a ratio of 3 is far above its fluctuation. The order is refined by a parabola through the peak; the nearest integer order is the harmonic match; the
   presence is the fraction of frames whose band energy there reaches ``presence_ratio`` of
   the line's mean.
7. **Amplitude**: Eq. 14 drops the product of the parts of one component that EEMD split over
   two IMFs (mode splitting): a 300 Hz tone at 2.5 kHz split 88 % / 12 % reads 11 % low, an
   order-3 tone (86 Hz) at 5 kHz 28 % low. The
   amplitude is therefore read, at the ridge found in Eq. 14, from the pseudo-WVD of the *sum*
   of the kept IMFs (the split parts' product lies at the same frequency; cross-terms of
   different components lie between them and average out over frames), with the floor's energy
   subtracted: ``A = sqrt(max(P - F, 0))``. ``amplitude_eq14`` is the reading from the Eq. 14
   sum itself.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.signal
from scipy.ndimage import median_filter

from polywheel._renamed import REMOVED_IN, renamed_attribute, renamed_parameter
from polywheel.detect.eemd_wvd_rows import kept_imfs, summed_pwvd_rows
from polywheel.detect.method_band import EEMD_WVD_BAND_FRACTION, method_max_order
from polywheel.detect.orders import order_tolerance
from polywheel.detect.speed import MIN_SPEED_MPS

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig
    from polywheel.detect.lines import LineTable
    from polywheel.detect.orders import AngleSpectrum
    from polywheel.detect.track_cancel import TrackCancelled

__all__ = [
    "EemdWvdLineConfig",
    "EemdWvdLine",
    "EemdWvdLines",
    "EemdWvdCandidate",
    "eemd_wvd_lines",
    "eemd_wvd_candidates",
    "eemd_wvd_line_table",
]


@dataclass(frozen=True)
class EemdWvdLineConfig:
    """Settings of :func:`eemd_wvd_lines`.

    Attributes
    ----------
    max_frequency_fraction : float
        The highest analysed frequency is at most this fraction of the decimated rate (EEMD
        needs about 5 samples per period: at 3.6, a 692 Hz tone's IMF carries a 10 % artefact).
    window_seconds, window_revolutions : float
        Span of the Hann lag window: the longer of ``window_seconds`` and ``window_revolutions``
        wheel revolutions at the mean speed, at most half a segment (never below
        ``window_seconds``); the WVD has
        ``n_fbins = window x fs_d`` (a multiple of 32) bins of ``1 / (2 window)`` Hz. A window of a
        fixed number of revolutions has bins of a fixed width in orders (``1 / (2 x 12)``);
        0.4 s at 62 km/h spans 2.4 revolutions (bins of 0.21 orders, a band of 1.5 orders whose
        broadband floor hid 0.06 mm polygons of orders 9-17), and at 160 km/h the 8.75 Hz band
        round order 2 let the track's low-frequency floor bury it (issue 22 item 5).
    hop_seconds : float
        Frame step; each frame is the mean of the distribution over its block of samples, so
        every sample counts once (cross-terms oscillating at a line spacing do not alias).
    segment_seconds : float
        Segments decomposed by one EEMD are at least this long (a record shorter than two is
        one segment; cost grows about linearly with the length, memory too).
    max_segments : int
        At most this many segments (spread evenly over a longer record).
    ensemble_size, noise_width : int, float
        EEMD ensemble (complementary noise pairs) and noise std relative to the segment's.
    n_sifts : int
        Sifts per IMF, a fixed number for every member (as Wu & Huang recommend for EEMD; the
        seed names the IMF conditions, not a count). Their 10 shape each IMF closer to one
        octave; Eq. 14 sums the kept IMFs, so where one kept IMF ends and the next begins
        matters less, and the EEMD's cost is proportional to the count. Chosen on the ``sim``
        and ``indep`` families of ``benchmarks/eemd_wvd_recall.py``: sim F1 1.0 for 10, 6 and 5
        on 40 records, 0.984 for 4 (an order 1 missed); 0.990 for 10 and 6, 0.995 for 5 on 120
        more; indep 1.0 for all. 6 keeps a step from 4.
    imf_threshold : float
        Correlation fraction of :func:`polywheel.signal.select_imfs` (seed: false-IMF elimination).
    band_bins : int
        Half-width (bins) of the band whose energy is a ridge's power.
    order_step : float
        Step of the order grid.
    detection_snr : float
        Amplitude ratio of a line to the floor (power ratio ``detection_snr**2``) in the kept
        IMFs' sum (where the amplitude is read).
    eq14_snr : float
        The same ratio in the Eq. 14 sum, where the ridge is found. Eq. 14 reads a line that
        EEMD split over two IMFs low (an order-3 line 28 % low) and its floor holds every IMF's
        noise, so a 3 here missed low orders that the kept IMFs' sum shows at 4-6 x its floor;
        chosen on the ``sim`` and ``indep`` families of ``benchmarks/eemd_wvd_recall.py``
        (worst-family F1 0.949 at 3, 0.967 at 2, 0.984 at 1, no false alarm at any).
    floor_window_orders : float
        Running-median window of the floor, orders.
    presence_ratio : float
        A line is present in a frame whose band energy reaches this fraction of its mean.
    dynamic_range_db : float
        The floor is at least this far below the strongest line (EEMD artefacts and WVD side
        lobes of a strong line reach about -40 dB).
    speed_uncertainty, radius_uncertainty, tolerance_bins, max_tolerance : float
        Order tolerance (:func:`polywheel.detect.orders.order_tolerance`), with the WVD bin as
        the resolution.
    anc_order, anc_mu : int, float
        NLMS filter of the adaptive noise cancellation.
    seed : int
        Seed of the EEMD noise.
    """

    max_frequency_fraction: float = EEMD_WVD_BAND_FRACTION
    window_seconds: float = 0.4
    window_revolutions: float = 12.0
    hop_seconds: float = 0.02
    segment_seconds: float = 4.0
    max_segments: int = 8
    ensemble_size: int = 20
    noise_width: float = 0.2
    n_sifts: int = 6
    imf_threshold: float = 0.1
    band_bins: int = 3
    order_step: float = 0.01
    detection_snr: float = 3.0
    eq14_snr: float = 1.0
    floor_window_orders: float = 3.0
    presence_ratio: float = 0.5
    dynamic_range_db: float = 40.0
    speed_uncertainty: float = 0.01
    radius_uncertainty: float = 0.0
    tolerance_bins: float = 1.5
    max_tolerance: float = 0.3
    anc_order: int = 32
    anc_mu: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        if not 0.0 < self.max_frequency_fraction <= 0.5:
            raise ValueError(f"max_frequency_fraction must be in (0, 0.5], was {self.max_frequency_fraction!r}")
        for name in ("max_segments", "ensemble_size", "anc_order", "n_sifts"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, was {getattr(self, name)!r}")
        if self.ensemble_size % 2:
            raise ValueError(f"ensemble_size must be even (complementary noise pairs), was {self.ensemble_size!r}")
        if not 0 <= self.band_bins <= 16:
            raise ValueError(f"band_bins must be in [0, 16], was {self.band_bins!r}")
        for name in ("window_seconds", "window_revolutions", "hop_seconds", "segment_seconds", "order_step",
                     "detection_snr", "eq14_snr", "floor_window_orders", "dynamic_range_db"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"{name} must be > 0, was {getattr(self, name)!r}")
        if not 0.0 < self.presence_ratio <= 1.0:
            raise ValueError(f"presence_ratio must be in (0, 1], was {self.presence_ratio!r}")


@dataclass(frozen=True)
class EemdWvdLine:
    """One ridge line of the summed EEMD-WVD.

    Attributes
    ----------
    frequency_hz : float
        Mean frequency over the frames where the line is present.
    order : float
        Order estimate ``n_hat = f 2 pi R / v``, with each frame's speed.
    nearest : int
        Nearest integer order.
    amplitude : float
        Peak amplitude (m/s²) of the equivalent sinusoid, from the kept IMFs' sum (noise power
        subtracted): the order spectrum's scale.
    amplitude_eq14 : float
        The same reading from the Eq. 14 sum of the per-IMF WVDs.
    floor : float
        Noise floor on the same scale (m/s²): the amplitude of a sinusoid with the band's noise
        power.
    presence : float
        Fraction of the time frames where the ridge is present.
    tolerance : float
        Half-width (orders) within which the line matches ``nearest``.
    """

    frequency_hz: float
    order: float
    nearest: int
    amplitude: float
    amplitude_eq14: float
    floor: float
    presence: float
    tolerance: float

    @property
    def is_harmonic(self) -> bool:
        """True when the line lies within its tolerance of a positive integer order."""
        return self.nearest >= 1 and abs(self.order - self.nearest) <= self.tolerance

    @property
    def snr(self) -> float:
        """Amplitude over floor."""
        return self.amplitude / self.floor if self.floor > 0 else math.inf


@dataclass(frozen=True)
class EemdWvdLines:
    """What :func:`eemd_wvd_lines` found, with the grid it used.

    Attributes
    ----------
    lines : tuple of EemdWvdLine
        Ridge lines by ascending order (integer or not).
    orders : ndarray
        Order grid of the profiles.
    max_order : int
        Highest harmonic order analysed (``max_order`` of :func:`eemd_wvd_lines`).
    profile : ndarray
        Mean band amplitude (m/s², ``sqrt`` of the band energy) of the Eq. 14 sum per order.
    floor : ndarray
        Its noise floor (m/s²).
    kept_imfs : tuple of tuple of int
        Kept IMF indices, per segment.
    fs_analysed : float
        Decimated sampling rate (Hz).
    decimation : int
        Decimation factor.
    frequency_resolution_hz : float
        WVD bin width.
    seconds_analysed : float
        Duration covered by the frames.
    n_frames : int
        Number of time frames.
    mean_speed_mps : float
        Mean speed over the frames.
    config : EemdWvdLineConfig
    """

    lines: tuple[EemdWvdLine, ...]
    orders: np.ndarray = field(repr=False)
    max_order: int
    profile: np.ndarray = field(repr=False)
    floor: np.ndarray = field(repr=False)
    kept_imfs: tuple[tuple[int, ...], ...]
    fs_analysed: float
    decimation: int
    frequency_resolution_hz: float
    seconds_analysed: float
    n_frames: int
    mean_speed_mps: float
    mean_speed_ms = renamed_attribute("mean_speed_ms", "mean_speed_mps")  # its name until 0.2 (m/s, not ms)
    config: EemdWvdLineConfig

    def harmonic(self, max_order: int | None = None) -> tuple[EemdWvdLine, ...]:
        """The lines within tolerance of an integer order 1 .. `max_order` (all when None)."""
        top = math.inf if max_order is None else max_order
        return tuple(ln for ln in self.lines if ln.is_harmonic and ln.nearest <= top)

    def candidates(self) -> list[EemdWvdCandidate]:
        """The harmonic lines as candidates for the detector's rules, by ascending order.

        One candidate per integer order 1 .. :attr:`max_order` that has a ridge line within its
        tolerance (the strongest when several), with the fields of the order-spectrum
        ``LineCandidate`` (``order``, ``nearest``, ``amplitude``, ``floor``, ``tolerance``) plus
        ``persistence`` (the ridge's presence) and ``frequency_hz`` (see the example of
        :func:`eemd_wvd_lines`).
        """
        return [
            EemdWvdCandidate(
                order=ln.order,
                nearest=ln.nearest,
                amplitude=ln.amplitude,
                floor=ln.floor,
                tolerance=ln.tolerance,
                persistence=ln.presence,
                frequency_hz=ln.frequency_hz,
            )
            for ln in _strongest_per_order(self.lines, self.max_order)
        ]


@dataclass(frozen=True)
class EemdWvdCandidate:
    """A line as the detector's rules take it (the fields of ``LineCandidate``).

    Attributes
    ----------
    order : float
        Refined order.
    nearest : int
        Nearest integer order.
    amplitude : float
        Peak amplitude, m/s².
    floor : float
        Noise floor, m/s².
    tolerance : float
        Order tolerance.
    persistence : float
        Fraction of the time frames where the ridge is present.
    frequency_hz : float
        Line frequency.
    """

    order: float
    nearest: int
    amplitude: float
    floor: float
    tolerance: float
    persistence: float = 1.0
    frequency_hz: float = 0.0

    @property
    def snr(self) -> float:
        """Amplitude over floor."""
        return self.amplitude / self.floor if self.floor > 0 else math.inf


# --------------------------------------------------------------------------- helpers


def _speed(speed_mps: float | np.ndarray, n: int) -> np.ndarray:
    v = np.asarray(speed_mps, dtype=np.float64)
    if v.ndim == 0:
        v = np.full(n, float(v))
    elif v.shape != (n,):
        raise ValueError(f"speed_mps must be a number or one value per sample ({n}), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("speed_mps contains NaN or infinite values")
    if float(v.min()) < MIN_SPEED_MPS:
        raise ValueError(
            f"speed_mps must be >= {MIN_SPEED_MPS} m/s throughout (min {float(v.min()):.3g} m/s): "
            "the EEMD-WVD lines need a running train"
        )
    return v


def _segments(n: int, fs_d: float, cfg: EemdWvdLineConfig) -> list[tuple[int, int]]:
    """Equal segments [a, b) of at least segment_seconds (the whole record when shorter), at most
    max_segments spread evenly."""
    n_seg = max(1, int(n // max(1.0, cfg.segment_seconds * fs_d)))
    length = n // n_seg
    starts = [k * length for k in range(n_seg)]
    if n_seg > cfg.max_segments:
        pick = np.round(np.linspace(0, n_seg - 1, cfg.max_segments)).astype(int)
        starts = [starts[i] for i in pick]
    return [(a, a + length) for a in starts]


def _band(w: np.ndarray, m: int) -> np.ndarray:
    """Sum of each frame's distribution over bins k-m .. k+m (zero outside the axis)."""
    if m == 0:
        return w
    c = np.cumsum(np.pad(w, ((m + 1, m), (0, 0))), axis=0)
    return c[2 * m + 1 :] - c[: -2 * m - 1]


def _to_orders(
    e: np.ndarray, df: float, rev_rate: np.ndarray, orders: np.ndarray
) -> np.ndarray:
    """Frame by frame, ``e`` (n_freq, n_frames) read at the orders' frequencies -> (n_frames, n_orders)."""
    k = np.arange(e.shape[0])
    out = np.empty((e.shape[1], orders.size))
    for j in range(e.shape[1]):
        out[j] = np.interp(orders * rev_rate[j] / df, k, e[:, j], right=0.0)
    return out


def _refine(p: np.ndarray, i: int, step: float, orders: np.ndarray) -> float:
    """Parabolic vertex through p[i-1], p[i], p[i+1] -> order."""
    if 0 < i < p.size - 1:
        a, b, c = p[i - 1], p[i], p[i + 1]
        den = a - 2 * b + c
        if den < 0:
            return float(orders[i] + step * float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)))
    return float(orders[i])


def _strongest_per_order(lines: tuple[EemdWvdLine, ...], max_order: int) -> list[EemdWvdLine]:
    """The strongest harmonic line of each integer order 1 .. max_order, by ascending order."""
    best: dict[int, EemdWvdLine] = {}
    for ln in lines:
        if ln.is_harmonic and ln.nearest <= max_order and (
            ln.nearest not in best or ln.amplitude > best[ln.nearest].amplitude
        ):
            best[ln.nearest] = ln
    return [best[n] for n in sorted(best)]


# --------------------------------------------------------------------------- public


@renamed_parameter("speed_ms", "speed_mps")
@renamed_parameter("seed", "rng")
def eemd_wvd_lines(
    x,
    *,
    fs: float,
    speed_mps: float | np.ndarray,
    radius_m: float,
    max_order: int = 25,
    config: EemdWvdLineConfig | None = None,
    reference=None,
    rng: int | np.random.SeedSequence | np.random.Generator | None = None,
) -> EemdWvdLines:
    """Ridge lines of the summed EEMD-WVD (seed Sec. 3.2, Eq. 14), matched to harmonic orders.

    Parameters
    ----------
    x : array_like, shape (N,)
        Axle-box acceleration, m/s².
    fs : float
        Sampling rate, Hz.
    speed_mps : float or array_like, shape (N,)
        Train speed, m/s (constant, or one value per sample).
    radius_m : float
        Rolling radius, m.
    max_order : int
        Highest harmonic order analysed (the band reaches ``(max_order + 1)`` x the top rotation
        rate).
    config : EemdWvdLineConfig or None
        Settings (see the module docstring for what each step does).
    reference : array_like, shape (N,), optional
        ANC reference channel; None: no noise cancellation.
    rng : int, numpy.random.SeedSequence, numpy.random.Generator or None
        Source of the EEMD noise, as scipy's ``rng``: a seed, a seed sequence or a generator
        (advanced by one draw); ``None``: ``config.seed``. Each segment gets its own stream,
        spawned from it. ``seed=`` is its old name (deprecated, removed in polywheel 0.3).

    Returns
    -------
    EemdWvdLines

    Raises
    ------
    ValueError
        Non-finite or non 1-D input, ``fs`` or ``radius_m`` not positive, a speed below 2 m/s, a
        band above the Nyquist frequency, a record shorter than one lag window, or a
        `reference` of another length.

    Examples
    --------
    >>> import numpy as np
    >>> fs, v, r = 10_000.0, 300 / 3.6, 0.46
    >>> t = np.arange(10_000) / fs
    >>> x = 30.0 * np.cos(2 * np.pi * 24 * v / (2 * np.pi * r) * t)
    >>> res = eemd_wvd_lines(x, fs=fs, speed_mps=v, radius_m=r)
    >>> [(ln.nearest, round(ln.frequency_hz)) for ln in res.harmonic()]
    [(24, 692)]
    >>> [(c.nearest, round(c.persistence, 2)) for c in res.candidates()]
    [(24, 1.0)]
    """
    from polywheel import signal as pws
    from polywheel.signal._checks import as_seed_sequence

    cfg = config if config is not None else EemdWvdLineConfig()
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"x must be a non-empty 1-D array, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("x contains NaN or infinite values")
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be > 0, was {fs!r}")
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise ValueError(f"radius_m must be > 0, was {radius_m!r}")
    if int(max_order) < 1:
        raise ValueError(f"max_order must be >= 1, was {max_order!r}")
    v = _speed(speed_mps, x.size)
    x = x - x.mean()
    if reference is not None:
        ref = np.asarray(reference, dtype=np.float64)
        if ref.shape != x.shape:
            raise ValueError(f"reference has shape {ref.shape}, the channel {x.shape}")
        x, _ = pws.nlms(x, ref - ref.mean(), order=cfg.anc_order, mu=cfg.anc_mu)
        x = np.asarray(x, dtype=np.float64)

    rev = v / (2.0 * math.pi * radius_m)
    f_top = (max_order + 1) * float(rev.max())
    if f_top > cfg.max_frequency_fraction * fs:
        raise ValueError(
            f"order {max_order + 1} reaches {f_top:.0f} Hz, above {cfg.max_frequency_fraction:g} fs "
            f"= {cfg.max_frequency_fraction * fs:.0f} Hz (fs = {fs:g} Hz): lower max_order"
        )
    q = max(1, int(fs * cfg.max_frequency_fraction // f_top))
    xd = scipy.signal.resample_poly(x, 1, q) if q > 1 else x
    rev_d = rev[::q][: xd.size]
    fs_d = fs / q
    segments = _segments(xd.size, fs_d, cfg)
    seg_s = (segments[0][1] - segments[0][0]) / fs_d
    # never shorter than window_seconds (a record shorter than that is refused below)
    window = min(max(cfg.window_seconds, cfg.window_revolutions / float(rev.mean())),
                 max(cfg.window_seconds, 0.5 * seg_s))
    # a multiple of 32: a row's pseudo-WVD at fs_d / q (q <= 16) keeps bins of the same width
    nfft = max(32, 32 * int(round(window * fs_d / 32)))
    half = nfft // 2  # the lag window reaches +-(half - 1) samples
    hop = max(1, int(round(cfg.hop_seconds * fs_d))) | 1  # odd: a block centred on each frame
    if xd.size < nfft + 1:
        raise ValueError(
            f"record too short: {x.size / fs:.3g} s, the lag window needs {(nfft + 1) / fs_d:.3g} s "
            "(lower window_seconds)"
        )
    df = fs_d / (2.0 * nfft)
    orders = np.arange(0.5, max_order + 0.5 + cfg.order_step / 2, cfg.order_step)
    seeds = (np.random.SeedSequence(cfg.seed) if rng is None else as_seed_sequence(rng)).spawn(len(segments))

    raw14, e14, ec, rates, kept_all = [], [], [], [], []
    for (a, b), ss in zip(segments, seeds, strict=True):
        seg = xd[a:b] - xd[a:b].mean()
        if seg.size < nfft + 1:
            continue
        imfs = pws.eemd(
            seg, ensemble_size=cfg.ensemble_size, noise_width=cfg.noise_width, complementary=True, rng=ss,
            n_sifts=cfg.n_sifts,
        )
        kept = kept_imfs(imfs, seg, fs_d, 0.5 * float(rev_d[a:b].min()), cfg.imf_threshold)
        kept_all.append(tuple(int(k) for k in kept))
        # contiguous blocks of `hop` samples, each with all its lags inside the segment
        frames = np.arange(half + hop // 2, seg.size - half - hop // 2, hop, dtype=np.int64)
        if kept.size == 0 or frames.size == 0:
            continue
        w14, wc = summed_pwvd_rows(imfs[kept], fs_d, nfft, frames, hop, f_top + (cfg.band_bins + 1.5) * df)
        r = rev_d[a + frames]
        raw14.append(_to_orders(w14, df, r, orders))
        e14.append(_to_orders(_band(w14, cfg.band_bins), df, r, orders))
        ec.append(_to_orders(_band(wc, cfg.band_bins), df, r, orders))
        rates.append(r)

    if not rates:
        raise ValueError("no segment long enough for one lag window (lower window_seconds)")
    raw = np.concatenate(raw14)
    e_14 = np.concatenate(e14)
    e_c = np.concatenate(ec)
    rate = np.concatenate(rates)
    p14, pc, praw = e_14.mean(axis=0), e_c.mean(axis=0), raw.mean(axis=0)
    win = max(5, int(round(cfg.floor_window_orders / cfg.order_step)) | 1)
    # power floor: at least dynamic_range_db under the strongest line, and never zero
    least = max(float(p14.max()), np.finfo(float).tiny) * 10.0 ** (-cfg.dynamic_range_db / 10.0)
    f14 = np.maximum(median_filter(p14, size=win, mode="nearest"), least)
    fc = np.maximum(median_filter(pc, size=win, mode="nearest"), least)

    order_res = df / float(rate.mean())
    # ridges: peaks of the unsmoothed Eq. 14 profile, one per band, strong enough in band energy
    band_pts = max(1, int(round((2 * cfg.band_bins + 1) * order_res / cfg.order_step)))
    peaks, _ = scipy.signal.find_peaks(praw, distance=band_pts)
    lines = []
    for j in peaks:
        if p14[j] < cfg.eq14_snr**2 * f14[j] or pc[j] < cfg.detection_snr**2 * fc[j]:
            continue
        o = _refine(praw, int(j), cfg.order_step, orders)
        k = int(np.clip(round((o - orders[0]) / cfg.order_step), 0, orders.size - 1))
        present = e_14[:, k] >= cfg.presence_ratio * p14[k]
        n = int(round(o))
        tol = order_tolerance(
            max(n, 1),
            order_resolution=order_res,
            speed_uncertainty=cfg.speed_uncertainty,
            radius_uncertainty=cfg.radius_uncertainty,
            resolution_bins=cfg.tolerance_bins,
            max_tolerance=cfg.max_tolerance,
        )
        f_line = o * float(rate[present].mean() if present.any() else rate.mean())
        lines.append(
            EemdWvdLine(
                frequency_hz=f_line,
                order=o,
                nearest=n,
                amplitude=math.sqrt(max(float(np.interp(o, orders, pc) - fc[k]), 0.0)),
                amplitude_eq14=math.sqrt(max(float(np.interp(o, orders, p14) - f14[k]), 0.0)),
                floor=math.sqrt(float(fc[k])),
                presence=float(present.mean()),
                tolerance=tol,
            )
        )
    return EemdWvdLines(
        lines=tuple(lines),
        orders=orders,
        max_order=int(max_order),
        profile=np.sqrt(np.maximum(p14, 0.0)),
        floor=np.sqrt(f14),
        kept_imfs=tuple(kept_all),
        fs_analysed=fs_d,
        decimation=q,
        frequency_resolution_hz=df,
        seconds_analysed=rate.size * hop / fs_d,
        n_frames=int(rate.size),
        mean_speed_mps=float(rate.mean()) * 2.0 * math.pi * radius_m,
        config=cfg,
    )


@renamed_parameter("speed_ms", "speed_mps")
@renamed_parameter("seed", "rng")
def eemd_wvd_candidates(x, **kwargs: Any) -> list[EemdWvdCandidate]:
    """The old spelling of ``eemd_wvd_lines(x, **kwargs).candidates()`` (deprecated).

    Parameters
    ----------
    x, **kwargs
        As :func:`eemd_wvd_lines` (``seed=`` is ``rng``'s deprecated old name).

    Returns
    -------
    list of EemdWvdCandidate
        :meth:`EemdWvdLines.candidates`.

    Warns
    -----
    DeprecationWarning
        Always: use ``eemd_wvd_lines(...).candidates()`` (removed in polywheel 0.3).
    """
    warnings.warn(
        f"eemd_wvd_candidates(...) is deprecated: use eemd_wvd_lines(...).candidates() "
        f"(removed in polywheel {REMOVED_IN})",
        DeprecationWarning,
        stacklevel=4,  # past the two renamed_parameter wrappers, at the caller
    )
    return eemd_wvd_lines(x, **kwargs).candidates()


def config_from_analysis(config: AnalysisConfig) -> EemdWvdLineConfig:
    """The extractor's settings that the detector's configuration fixes (the rest: defaults).

    The order tolerance (speed and radius uncertainty, bins, cap), the EEMD ensemble and noise
    width, and the seed come from `config`.
    """
    return replace(
        EemdWvdLineConfig(),
        speed_uncertainty=config.speed_uncertainty,
        radius_uncertainty=config.radius_uncertainty,
        tolerance_bins=config.order_tolerance_bins,
        max_tolerance=config.max_order_tolerance,
        ensemble_size=config.ensemble_size + config.ensemble_size % 2,
        noise_width=config.noise_width,
        seed=config.seed,
    )


@renamed_parameter("speed_ms", "speed_mps")
def eemd_wvd_line_table(
    x: np.ndarray,
    fs: float,
    speed_mps: np.ndarray,
    radius_m: float,
    config: AnalysisConfig,
    *,
    track: TrackCancelled | None = None,
    angle: AngleSpectrum | None = None,
) -> LineTable:
    """The ``"eemd-wvd"`` line extractor of :mod:`polywheel.detect.lines` (``analyze(method="eemd-wvd")``).

    Candidates and the other (non-integer) lines come from :func:`eemd_wvd_lines` on the
    preprocessed record (the detector has already done the ANC); the angle-domain record, its
    order spectrum and floor, which the rules and the sizing measure on, are the order-spectrum
    extractor's. `track` is not used: the ridge lines are read from the whole record.

    Parameters
    ----------
    x, fs, speed_mps, radius_m, config, track, angle
        As every extractor (:class:`polywheel.detect.lines.Extractor`).

    Returns
    -------
    LineTable
        ``method="eemd-wvd"``.

    Raises
    ------
    ValueError
        As :func:`eemd_wvd_lines`, or when the record cannot be angle-resampled.
    """
    from polywheel.detect.lines import (
        NON_INTEGER_MIN_TOLERANCE_BINS,
        LineCandidate,
        LineTable,
        angle_spectrum,
    )

    sig, spec, floor = angle if angle is not None else angle_spectrum(x, fs, speed_mps, radius_m, config)
    wvd_config = config_from_analysis(config)
    max_order = config.max_order_for(radius_m)
    if config.max_order is None:  # the default range stops at the band this method analyses
        top = method_max_order("eemd-wvd", fs, float(np.max(speed_mps)) / (2.0 * math.pi * radius_m))
        max_order = max(1, min(max_order, top if top is not None else max_order))
    res = eemd_wvd_lines(
        x, fs=fs, speed_mps=speed_mps, radius_m=radius_m, max_order=max_order, config=wvd_config,
    )
    order_res = res.frequency_resolution_hz * 2.0 * math.pi * radius_m / res.mean_speed_mps
    others = []
    for ln in res.lines:
        if not ln.is_harmonic and ln.amplitude > 0 and 0.5 <= ln.order <= max_order + 0.5:
            others.append(
                LineCandidate(
                    order=ln.order, amplitude=ln.amplitude, floor=ln.floor, nearest=ln.nearest,
                    tolerance=max(ln.tolerance, NON_INTEGER_MIN_TOLERANCE_BINS * order_res),
                )
            )
    candidates = [
        LineCandidate(
            order=ln.order, amplitude=ln.amplitude, floor=ln.floor, nearest=ln.nearest, tolerance=ln.tolerance,
            persistence=ln.presence,
        )
        for ln in _strongest_per_order(res.lines, max_order)
    ]
    return LineTable(
        method="eemd-wvd", candidates=candidates, others=others, signal=sig, spectrum=spec, floor=floor
    )
