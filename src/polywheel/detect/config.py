"""Settings of the detector: :class:`AnalysisConfig`.

One frozen dataclass holds every knob of :func:`polywheel.detect.analyze`.
It is built from defaults, a TOML table (``[analysis]`` of a config file, via
:meth:`AnalysisConfig.from_dict`) or keyword arguments, and it is written into
every :class:`~polywheel.detect.Findings` (``settings``) so a result always
says how it was obtained.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

__all__ = ["AnalysisConfig", "DEFAULT_SEVERITY_THRESHOLDS_DB", "DEFAULT_RESONANCES_HZ"]

#: Default roughness-level thresholds (dB re 1 µm) between the severity classes
#: low | medium | high | critical. See :mod:`polywheel.detect.severity` for why.
DEFAULT_SEVERITY_THRESHOLDS_DB: tuple[float, float, float] = (20.0, 27.0, 30.9)
#: Known fixed-frequency lines of this vehicle type (Hz): P2 (unsprung mass on the track),
#: rail pinned-pinned, wheel-rail contact resonance.
DEFAULT_RESONANCES_HZ: tuple[float, ...] = (58.0, 945.0, 1100.0)


@dataclass(frozen=True)
class AnalysisConfig:
    """Every setting of the polygon detector.

    Parameters
    ----------
    max_order : int
        Highest harmonic order searched (the seed: the first 25).
    line_method : str
        Line extractor (:data:`polywheel.detect.lines.EXTRACTORS`):
        ``"order-spectrum"`` (default).
    fastener_spacing_m : float
        Fastener (sleeper) spacing in m; its passing lines sit at the wheel
        order ``2 pi R / fastener_spacing_m`` and its harmonics.
    fastener_harmonics : int
        How many harmonics of the fastener passing order to exclude.
    speed_from_fastener : bool
        Correct the given speed from the fastener passing line (``v = f l_s``,
        independent of the wheel) when it is clear and within 5 % of where the
        given speed puts it; a warning says by how much.
    speed_profile_from_fastener : bool
        When one constant speed is given but the fastener passing line moves
        between record segments (the train accelerates), analyse with the
        speed profile estimated from that line (``v = f l_s``), with a
        warning. On by default: on a ±15 % ramp with only the mean speed it
        finds 20 of 24 polygons where the mean speed finds none, and at a
        constant speed it never triggers (benchmarks/RESULTS.md). Off: the
        analysis only warns that the speed is not constant.
    speed_uncertainty : float
        Relative uncertainty of the speed (and so of the rotation rate);
        widens the order tolerance proportionally to the order.
    radius_uncertainty : float
        Relative uncertainty of the rolling radius; combined with the speed
        uncertainty in quadrature.
    order_tolerance_bins : float
        Minimum half-width of the order tolerance in order-spectrum bins
        (the resolution part of the tolerance).
    max_order_tolerance : float
        Upper bound on the order tolerance (orders): it must stay well below
        0.5 so that neighbouring orders and the fastener line (≈ 4.45) stay apart.
    detection_snr : float
        A line is a candidate when its amplitude exceeds ``detection_snr``
        times the local noise floor (running median of the order spectrum).
        For Gaussian noise the amplitude of a bin is Rayleigh-distributed and
        ``P(A > c median) = 2 ** -c**2``: 4 gives 1.5e-5 per bin.
    floor_window_orders : float
        Width (orders) of the running-median noise floor.
    min_amplitude_mm : float
        Polygons smaller than this (mm) are not reported (a "round" wheel).
    persistence_threshold : float
        Minimum fraction of the record's segments in which a line must be
        present to be a polygon (a polygon is fixed to the wheel, present all
        the time; corrugation is fixed to the track, present over a stretch).
    segment_revolutions : int
        Length of one persistence segment in wheel revolutions.
    segment_snr : float
        Per-segment presence threshold relative to the segment's noise floor.
    fixed_line_ratio : float
        When the speed varies enough to tell, a line whose time-domain
        spectrum peak is ``fixed_line_ratio`` times more concentrated than its
        order-spectrum peak is a fixed-frequency line (resonance, hum).
    resonances_hz : tuple of float
        Known fixed-frequency lines of the vehicle (Hz). A candidate within
        the tolerance (at least 1 % of the frequency) of one of them at
        constant speed is flagged in the warnings (it cannot be told apart
        without a speed change). Default ``DEFAULT_RESONANCES_HZ``: the lines
        of this vehicle type on slab track (P2 ~58 Hz, pinned-pinned ~945 Hz,
        contact ~1.1 kHz); ``()`` turns the warning off.
    preprocess : str
        ``"none"``, ``"line_enhancer"`` (adaptive line enhancer from
        :mod:`polywheel.signal`, used for the pictures) or ``"anc"`` (adaptive
        noise cancellation with ``reference_channel``).
    reference_channel : str or None
        Channel used as the ANC reference.
    tf_picture : bool
        Compute the WVD / EEMD-WVD pictures (for reports and as a second
        persistence estimate). The decision and the amplitude never depend on it.
    tf_max_seconds : float
        Length of the excerpt (s, centred) on which the pictures are computed.
    tf_max_frequency_hz : float
        The signal is low-passed and decimated to twice this before EEMD-WVD.
    tf_n_freq : int
        Frequency bins of the pictures.
    tf_n_times : int
        Time frames of the pictures.
    ensemble_size : int
        EEMD ensemble members for the picture.
    noise_width : float
        EEMD added-noise standard deviation relative to the signal's.
    seed : int
        Seed of every random step (EEMD noise).
    severity_thresholds_db : tuple of 3 floats
        Roughness levels (dB re 1 µm) separating low | medium | high | critical.
    calibration : str or None
        Path of a calibration file; ``None`` uses the shipped default.
    crosstalk_correction : bool
        Attribute lines seen on several axle boxes of a bogie to their source
        wheel with the calibration's cross-talk ratios (needs wheel positions).
    crosstalk_margin : float
        After the separation, a wheel's own part of a line must be at least
        this fraction of the cross-talk it receives from the other wheels
        (the ratios are known to ~30 %, so smaller residues are not trusted).
    crosstalk_floor_ratio : float
        A line weaker than this fraction of the same order's line on another
        channel of the recording is cross-talk (also across bogies).
    crosstalk_neighbour_ratio : float
        The same for a line on the other wheel of the same axle or the other
        axle of the same rail in the bogie: the tabulated ratios (14 % across
        the axle, up to 31 % along the rail at order 24) belong to the
        calibration's vehicle and track, and on another one the separation
        leaves residues of 5-20 % of the source. A genuine polygon under 20 %
        of its neighbour's at the same frequency cannot be told from that
        residue.
    wheelbase_m : float
        Axle spacing within a bogie (m). A line seen with the same amplitude on
        both axles of one rail, and the phase lag of a profile passed
        ``wheelbase_m`` later, is track irregularity, not a polygon.
    track_line_tolerance : float
        How close (``|Y_rear / Y_front - exp(-i n b / R)|``) a pair must be to
        that track signature.
    track_cancellation : bool
        Remove the track irregularity common to the axle boxes of one rail
        before reading the lowest orders (needs wheel positions on at least
        three axles of a rail; see :mod:`polywheel.detect.track_cancel`).
        Not combined with ``preprocess="anc"``.
    bogie_distance_m : float
        Distance between the bogie centres (m): with ``wheelbase_m`` the
        nominal axle positions, refined from the data.
    track_coherence : float
        A band of orders is cancelled while the component common to the
        rail's axle boxes holds this fraction of its power.
    track_delay_search_m : float
        How far (m) from the nominal axle positions the delays are searched
        (0: take them as given). 4 m covers bogie distances of 13.5-21.5 m and
        wheelbases of 2-3 m around the defaults.
    track_cancel_max_order : float
        Highest order ever cancelled.
    track_line_phase_tolerance : float
        A line on at least three axle boxes of a rail whose phases, once the
        measured axle delays are removed, lie within this many radians of
        their mean is fixed to the track (rail corrugation), not a polygon.
    track_line_amplitude_ratio : float
        ... provided its largest amplitude is within this factor of its
        smallest (a polygon towers over its cross-talk on the other wheels).
        Both settings also judge a line common to all (>= 4) channels in phase
        in time: electrical interference, not a wheel.
    """

    max_order: int = 25
    line_method: str = "order-spectrum"
    fastener_spacing_m: float = 0.65
    fastener_harmonics: int = 8
    speed_from_fastener: bool = True
    speed_profile_from_fastener: bool = True
    speed_uncertainty: float = 0.01
    radius_uncertainty: float = 0.0
    order_tolerance_bins: float = 1.5
    max_order_tolerance: float = 0.3
    detection_snr: float = 4.0
    floor_window_orders: float = 1.5
    min_amplitude_mm: float = 0.003
    persistence_threshold: float = 0.75
    segment_revolutions: int = 8
    segment_snr: float = 2.0
    fixed_line_ratio: float = 1.5
    resonances_hz: tuple[float, ...] = DEFAULT_RESONANCES_HZ
    preprocess: str = "none"
    reference_channel: str | None = None
    tf_picture: bool = True
    tf_max_seconds: float = 0.5
    tf_max_frequency_hz: float = 1250.0
    tf_n_freq: int = 256
    tf_n_times: int = 128
    ensemble_size: int = 20
    noise_width: float = 0.2
    seed: int = 0
    severity_thresholds_db: tuple[float, float, float] = field(
        default=DEFAULT_SEVERITY_THRESHOLDS_DB
    )
    calibration: str | None = None
    crosstalk_correction: bool = True
    crosstalk_margin: float = 0.5
    crosstalk_floor_ratio: float = 0.05
    crosstalk_neighbour_ratio: float = 0.2
    wheelbase_m: float = 2.5
    track_line_tolerance: float = 0.35
    track_cancellation: bool = True
    bogie_distance_m: float = 17.5
    track_coherence: float = 0.9
    track_delay_search_m: float = 4.0
    track_cancel_max_order: float = 6.0
    track_line_phase_tolerance: float = 0.6
    track_line_amplitude_ratio: float = 2.5

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "resonances_hz", tuple(float(f) for f in self.resonances_hz))
        set_(self, "severity_thresholds_db", tuple(float(t) for t in self.severity_thresholds_db))
        _int_at_least("max_order", self.max_order, 1)
        _int_at_least("fastener_harmonics", self.fastener_harmonics, 0)
        _int_at_least("segment_revolutions", self.segment_revolutions, 2)
        _int_at_least("tf_n_freq", self.tf_n_freq, 8)
        _int_at_least("tf_n_times", self.tf_n_times, 2)
        _int_at_least("ensemble_size", self.ensemble_size, 1)
        _int_at_least("seed", self.seed, 0)
        for name in (
            "fastener_spacing_m",
            "order_tolerance_bins",
            "max_order_tolerance",
            "detection_snr",
            "floor_window_orders",
            "segment_snr",
            "fixed_line_ratio",
            "tf_max_seconds",
            "tf_max_frequency_hz",
            "wheelbase_m",
            "track_line_tolerance",
            "bogie_distance_m",
            "track_cancel_max_order",
            "track_line_phase_tolerance",
        ):
            _positive(name, getattr(self, name))
        for name in (
            "speed_uncertainty",
            "radius_uncertainty",
            "min_amplitude_mm",
            "noise_width",
            "crosstalk_margin",
            "crosstalk_floor_ratio",
            "crosstalk_neighbour_ratio",
            "track_delay_search_m",
        ):
            _non_negative(name, getattr(self, name))
        if self.track_line_amplitude_ratio < 1.0:
            raise ValueError(
                f"track_line_amplitude_ratio must be >= 1, was {self.track_line_amplitude_ratio!r}"
            )
        if not 0.0 < self.track_coherence < 1.0:
            raise ValueError(f"track_coherence must be in (0, 1), was {self.track_coherence!r}")
        if self.bogie_distance_m <= self.wheelbase_m:
            raise ValueError(
                f"bogie_distance_m ({self.bogie_distance_m!r}) must exceed wheelbase_m ({self.wheelbase_m!r})"
            )
        if self.max_order_tolerance >= 0.5:
            raise ValueError(
                f"max_order_tolerance must be < 0.5 order, was {self.max_order_tolerance!r}"
            )
        if not 0.0 < self.persistence_threshold <= 1.0:
            raise ValueError(
                f"persistence_threshold must be in (0, 1], was {self.persistence_threshold!r}"
            )
        if self.preprocess not in ("none", "line_enhancer", "anc"):
            raise ValueError(
                "preprocess must be 'none', 'line_enhancer' or 'anc', "
                f"was {self.preprocess!r}"
            )
        if self.preprocess == "anc" and not self.reference_channel:
            raise ValueError("preprocess='anc' needs reference_channel")
        th = self.severity_thresholds_db
        if len(th) != 3 or not all(math.isfinite(t) for t in th) or not th[0] < th[1] < th[2]:
            raise ValueError(
                f"severity_thresholds_db must be 3 increasing finite levels, was {th!r}"
            )
        for f in self.resonances_hz:
            _positive("resonances_hz", f)

    # -- construction ------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> AnalysisConfig:
        """Build a config from a mapping (e.g. the ``[analysis]`` table of a TOML file).

        Raises
        ------
        ValueError
            On an unknown key or an invalid value (the message names the key).
        """
        if data is None:
            return cls()
        if not isinstance(data, dict):
            raise ValueError(f"analysis config must be a table, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise ValueError(
                    f"unknown analysis setting {key!r} (known: {', '.join(sorted(known))})"
                )
        values = dict(data)
        for key in ("resonances_hz", "severity_thresholds_db"):
            if key in values and not isinstance(values[key], list | tuple):
                raise ValueError(f"{key} must be a list, was {values[key]!r}")
        try:
            return cls(**values)
        except TypeError as exc:  # pragma: no cover - defensive
            raise ValueError(f"bad analysis config: {exc}") from exc

    def replace(self, **changes: Any) -> AnalysisConfig:
        """A copy with some settings changed."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready dict of the settings."""
        out = dataclasses.asdict(self)
        out["resonances_hz"] = list(self.resonances_hz)
        out["severity_thresholds_db"] = list(self.severity_thresholds_db)
        return out


def _int_at_least(name: str, value: Any, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, was {value!r}")


def _positive(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0, was {value!r}")


def _non_negative(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, was {value!r}")
