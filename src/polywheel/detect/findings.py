"""What an analysis finds: per channel, the polygon orders and their severity.

These plain dataclasses are the contract between :mod:`polywheel.detect`
(which fills them), :mod:`polywheel.report` (which shows them) and
:mod:`polywheel.fleet` (which stores them). ``to_dict`` gives the JSON
document of ``polywheel analyze --json``::

    {"channels": [{"channel": "axlebox_1L", "speed_kmh": 300.0,
                   "wheel_radius_m": 0.46, "polygon_detected": true,
                   "orders": [{"order": 24, "frequency_hz": 691.9,
                               "amplitude_mm": 0.02, "roughness_db": 23.0,
                               "acceleration_ms2": 34.1, "severity": "medium",
                               "amplitude_uncertainty_db": 6.0,
                               "amplitude_range_mm": [0.01, 0.04],
                               "possible_severities": ["low", "medium", "high", "critical"]}]}],
     "calibration": {"kind": "shipped-default", "calibrated_for_this_vehicle": false,
                     "uncertainty_db": 6.0, ...}}

A channel that could not be judged (``"status": "not_judged"``, a dead sensor) has
``"polygon_detected": null`` and a ``status_reason``: it is neither round nor polygonised.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from polywheel._levels import SEVERITY_CLASSES
from polywheel.detect.local_defects import LocalDefectFinding

__all__ = [
    "OrderFinding",
    "ExcludedLine",
    "ChannelFindings",
    "ChannelAnalysis",
    "Findings",
    "SEVERITY_CLASSES",
    "ATTRIBUTIONS",
    "FINDING_STATES",
    "UNRESOLVED_REASONS",
    "CHANNEL_STATUSES",
]

#: What a channel's verdict can be: judged (polygon or round), or not judged (with a reason).
CHANNEL_STATUSES: tuple[str, ...] = ("judged", "not_judged")

#: Whose polygon a stated order is, and how firmly it is stated (:mod:`polywheel.detect.attribution`).
ATTRIBUTIONS: tuple[str, ...] = ("wheel", "unresolved")
FINDING_STATES: tuple[str, ...] = ("confirmed", "tentative")
#: Why a stated order is ``"unresolved"``: the alternatives to this wheel's polygon that the evidence
#: could not rule out, in the order :func:`polywheel.detect.unresolved.unresolved_reasons` lists them
#: (the words: ``polywheel.report.text``). ``no_position``: the channel names no wheel (or shares its
#: wheel with another channel); ``both_rails``: alike on every axle box of both rails (corrugation of
#: both rails, a support line, or one order on every wheel); ``rail``: alike on every axle box of its
#: rail (that rail's corrugation, or one order on each of its wheels); ``partner_copy``: much weaker
#: than on the axle partner; ``partner_path``: its ratio to the axle partner's line repeats on the
#: other bogie (the partner's polygon through the wheelset); ``off_order``: its peak lies off the
#: whole order (a resonance hump); ``unrecorded_wheel``: a wheel not in the file could be the source;
#: ``stronger_elsewhere``: stronger on another axle box and not probable enough as this wheel's;
#: ``weak``: not probable enough as a polygon (noise, a hump, a resonance).
UNRESOLVED_REASONS: tuple[str, ...] = ("no_position", "both_rails", "rail", "partner_copy", "partner_path",
                                       "off_order", "unrecorded_wheel", "stronger_elsewhere", "weak")



@dataclass(frozen=True)
class OrderFinding:
    """One polygon harmonic found on one wheel.

    ``acceleration_ms2`` is the line's axle-box acceleration amplitude (m/s²)
    that the calibration inverts into ``amplitude_mm`` (radius deviation
    amplitude, mm) and ``roughness_db`` (dB re 1 µm, RMS).

    ``amplitude_uncertainty_db`` is the calibration's RMS error (dB) at this
    order and speed (:meth:`polywheel.calibration.model.Calibration.uncertainty_db`),
    with ``separation_uncertainty_db`` in quadrature where the cross-talk
    separation took other wheels' lines off this one, ``amplitude_range_mm`` the amplitude within that many dB either side, and
    ``possible_severities`` the classes that range touches (``severity``
    among them); ``None`` / ``()`` in findings made before they existed.

    ``line_acceleration_ms2`` differs from ``acceleration_ms2`` under a varying
    speed (the amplitude is then a weighted mean of per-segment readings): it
    is the equivalent acceleration at the mean speed.
    """

    order: int
    frequency_hz: float
    amplitude_mm: float
    roughness_db: float
    acceleration_ms2: float
    severity: str
    #: The probability that the line is this wheel's polygon (fitted: :mod:`polywheel.detect.attribution`).
    confidence: float = 1.0
    persistence: float = 1.0  # fraction of the record's time frames in which the line is present
    amplitude_uncertainty_db: float | None = None
    amplitude_range_mm: tuple[float, float] | None = None
    possible_severities: tuple[str, ...] = ()
    #: Why ``amplitude_mm`` was read outside the calibration's table (speed or order beyond it: the
    #: table's edge is used, so the amplitude is an extrapolation); ``None`` inside the table.
    amplitude_extrapolated: str | None = None
    #: The line acceleration (m/s²) that the calibration, read at this wheel's calibration order and
    #: the channel's mean speed, inverts into ``amplitude_mm``: the line's own part after the
    #: cross-talk separation (the acceleration at which a new calibration re-reads the amplitude
    #: without the recording, :mod:`polywheel.fleet.calibration`); ``None`` in findings made before it.
    line_acceleration_ms2: float | None = None
    #: Whose polygon (:mod:`polywheel.detect.attribution`): ``"wheel"`` (this wheel's), or
    #: ``"unresolved"`` when another wheel (one not in the file, one showing the line stronger, or
    #: any wheel for a channel without a position) could be the source; then ``possible_wheels``
    #: names the candidates, this wheel first.
    attribution: str = "wheel"
    possible_wheels: tuple[str, ...] = ()
    #: ``"confirmed"``, or ``"tentative"`` for a line near a threshold, of middling ``confidence``
    #: or unresolved.
    state: str = "confirmed"
    #: Why an ``"unresolved"`` order is so: the codes of :data:`UNRESOLVED_REASONS` that hold, in that
    #: tuple's order; ``()`` for ``"wheel"`` and in findings made before it existed.
    unresolved_because: tuple[str, ...] = ()
    #: The part of ``amplitude_uncertainty_db`` (which holds it in quadrature with the calibration's)
    #: that the cross-talk separation adds (:mod:`polywheel.detect.rules.crosstalk`): the other
    #: wheels of the bogie carry the same order, and the ratios their lines are taken off with are
    #: known only to :data:`~polywheel.detect.rules.crosstalk.RATIO_UNCERTAINTY`; ``None`` where
    #: it adds less than :data:`~polywheel.detect.rules.crosstalk.SEPARATION_STATED_DB`, and in findings
    #: made before it existed.
    separation_uncertainty_db: float | None = None

    def __post_init__(self) -> None:
        if self.severity not in SEVERITY_CLASSES:
            raise ValueError(f"severity must be one of {SEVERITY_CLASSES}, was {self.severity!r}")
        if self.attribution not in ATTRIBUTIONS:
            raise ValueError(f"attribution must be one of {ATTRIBUTIONS}, was {self.attribution!r}")
        if self.state not in FINDING_STATES:
            raise ValueError(f"state must be one of {FINDING_STATES}, was {self.state!r}")
        object.__setattr__(self, "possible_wheels", tuple(str(w) for w in self.possible_wheels))
        because = tuple(str(r) for r in self.unresolved_because)
        if unknown_reasons := [r for r in because if r not in UNRESOLVED_REASONS]:
            raise ValueError(f"unresolved_because must be among {UNRESOLVED_REASONS}, got {unknown_reasons!r}")
        if because and self.attribution != "unresolved":
            raise ValueError(f"unresolved_because {because!r} given for an order attributed {self.attribution!r}")
        object.__setattr__(self, "unresolved_because", because)
        # JSON gives lists: kept as tuples so that findings read back compare equal
        if self.amplitude_range_mm is not None:
            lo, hi = (float(x) for x in self.amplitude_range_mm)
            object.__setattr__(self, "amplitude_range_mm", (lo, hi))
        possible = tuple(self.possible_severities)
        unknown = [s for s in possible if s not in SEVERITY_CLASSES]
        if unknown:
            raise ValueError(f"possible_severities must be among {SEVERITY_CLASSES}, got {unknown!r}")
        object.__setattr__(self, "possible_severities", possible)


@dataclass(frozen=True)
class ExcludedLine:
    """A spectral line seen but not reported as a polygon, with the reason."""

    frequency_hz: float
    acceleration_ms2: float
    reason: str  # e.g. "fixed-frequency resonance", "fastener passing", "rail corrugation", "non-integer order"
    order_estimate: float | None = None
    #: Stable code of the exclusion rule (``fastener``, ``sideband``, ``track_fixed``, ...); the
    #: ``reason`` is the human message and may change wording, the code does not.
    rule: str = ""


@dataclass(frozen=True)
class ChannelFindings:
    """Findings for one channel (one axle box, i.e. one wheel)."""

    channel: str
    speed_kmh: float
    wheel_radius_m: float
    orders: tuple[OrderFinding, ...] = ()
    excluded: tuple[ExcludedLine, ...] = ()
    wheel_position: str | None = None
    warnings: tuple[str, ...] = ()
    #: ``"judged"``, or ``"not_judged"`` when the channel cannot carry a verdict (dead sensor, ...):
    #: then ``status_reason`` says why, and "no polygon" must not be read from ``orders``.
    status: str = "judged"
    status_reason: str | None = None
    #: The wheel's one-third-octave roughness spectrum against a limit curve
    #: (:class:`polywheel.detect.roughness.RoughnessSpectrum`); ``None`` for a channel not judged
    #: and in findings made before it existed.
    roughness_spectrum: Any = field(default=None)
    #: Once-per-revolution impacts on this wheel (flats, spalls; :mod:`polywheel.detect.local_defects`).
    local_defects: tuple[LocalDefectFinding, ...] = ()

    def __post_init__(self) -> None:
        if self.status not in CHANNEL_STATUSES:
            raise ValueError(f"status must be one of {CHANNEL_STATUSES}, was {self.status!r}")
        if self.status == "not_judged" and not self.status_reason:
            raise ValueError("a not_judged channel needs a status_reason")

    @property
    def judged(self) -> bool:
        """True when the channel carries a verdict (polygon or round)."""
        return self.status == "judged"

    @property
    def polygon_detected(self) -> bool:
        """True when at least one polygon order was found."""
        return len(self.orders) > 0

    @property
    def worst_severity(self) -> str | None:
        """The most severe class among the orders, or ``None`` for a round wheel."""
        if not self.orders:
            return None
        return max((o.severity for o in self.orders), key=SEVERITY_CLASSES.index)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (see the module docstring for the layout)."""
        return {
            "channel": self.channel,
            "wheel_position": self.wheel_position,
            "speed_kmh": self.speed_kmh,
            "wheel_radius_m": self.wheel_radius_m,
            "status": self.status,
            "status_reason": self.status_reason,
            # null, not false, when not judged: a dead sensor's wheel is not a round one
            "polygon_detected": self.polygon_detected if self.judged else None,
            "orders": [asdict(o) for o in self.orders],
            "excluded_lines": [asdict(e) for e in self.excluded],
            "warnings": list(self.warnings),
            "local_defects": [d.to_dict() for d in self.local_defects],
        } | ({} if self.roughness_spectrum is None else {"roughness_spectrum": self.roughness_spectrum.to_dict()})


@dataclass(frozen=True)
class Findings:
    """Everything an analysis of one recording found, with the settings used."""

    channels: tuple[ChannelFindings, ...]
    settings: dict[str, Any] = field(default_factory=dict)
    source: str | None = None
    version: str = ""
    warnings: tuple[str, ...] = ()
    #: The calibration's provenance (:attr:`polywheel.calibration.model.Calibration.provenance`):
    #: ``kind`` ("shipped-default" | "simulated" | "measured"), ``vehicle``,
    #: ``calibrated_for_this_vehicle``, ``uncertainty_db``, ``cv_error_db``, ``coverage``;
    #: empty in findings made before it existed.
    calibration: dict[str, Any] = field(default_factory=dict)
    #: Vehicle and track geometry used, per quantity ``{"value", "source": "measured" | "config" |
    #: "metadata" | "default", "uncertainty"?, "measured"?}`` (:mod:`polywheel.detect.geometry.record`).
    geometry: dict[str, Any] = field(default_factory=dict)
    #: Rule code -> why that cross-channel rule could not run (or not on every wheel) for lack of
    #: channels, e.g. ``{"crosstalk": "bogie 1 lacks axle box 1R, ..."}``; empty when every rule ran.
    skipped_rules: dict[str, str] = field(default_factory=dict)
    #: Per-channel pictures (:class:`ChannelAnalysis`) when asked for (``analyze(..., pictures=True)``);
    #: not part of the findings' value nor of :meth:`to_dict`.
    pictures: Mapping[str, ChannelAnalysis] = field(default_factory=dict, compare=False, repr=False)
    #: (channel, order) -> the attribution's features (:data:`polywheel.detect.attribution.FEATURES`)
    #: of every line it weighed, dropped or not (for fitting its model); not part of the value nor of
    #: :meth:`to_dict`.
    attribution_features: Mapping[tuple[str, int], tuple[float, ...]] = field(
        default_factory=dict, compare=False, repr=False)

    def channel(self, name: str) -> ChannelFindings:
        """The findings of the named channel.

        Raises
        ------
        KeyError
            If the channel was not analysed.
        """
        for c in self.channels:
            if c.channel == name:
                return c
        raise KeyError(f"no findings for channel {name!r}")

    @property
    def polygon_detected(self) -> bool:
        """True when any channel shows a polygon."""
        return any(c.polygon_detected for c in self.channels)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: ``{"channels": [...], "settings": ..., "source": ..., "version": ...}``."""
        return {
            "channels": [c.to_dict() for c in self.channels],
            "settings": self.settings,
            "source": self.source,
            "version": self.version,
            "warnings": list(self.warnings),
            "calibration": dict(self.calibration),
            "geometry": self.geometry,
            "skipped_rules": dict(self.skipped_rules),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Findings:
        """Rebuild findings from :meth:`to_dict` output."""
        channels = []
        for c in data["channels"]:
            channels.append(
                ChannelFindings(
                    channel=c["channel"],
                    speed_kmh=float(c["speed_kmh"]),
                    wheel_radius_m=float(c["wheel_radius_m"]),
                    orders=tuple(OrderFinding(**o) for o in c.get("orders", [])),
                    excluded=tuple(ExcludedLine(**e) for e in c.get("excluded_lines", [])),
                    wheel_position=c.get("wheel_position"),
                    warnings=tuple(c.get("warnings", [])),
                    status=c.get("status", "judged"),
                    status_reason=c.get("status_reason"),
                    roughness_spectrum=_roughness_from_dict(c.get("roughness_spectrum")),
                    local_defects=tuple(LocalDefectFinding.from_dict(d) for d in c.get("local_defects", [])),
                )
            )
        return cls(
            channels=tuple(channels),
            settings=dict(data.get("settings", {})),
            source=data.get("source"),
            version=data.get("version", ""),
            warnings=tuple(data.get("warnings", [])),
            calibration=dict(data.get("calibration") or {}),
            geometry=dict(data.get("geometry", {})),
            skipped_rules={str(k): str(v) for k, v in (data.get("skipped_rules") or {}).items()},
        )


def _roughness_from_dict(data: Any) -> Any:
    if data is None:
        return None
    from polywheel.detect.roughness_types import RoughnessSpectrum

    return RoughnessSpectrum.from_dict(data)


@dataclass(frozen=True, eq=False)
class ChannelAnalysis:
    """The intermediate pictures behind one channel's findings (for reports and plots).

    Arrays are NumPy; frequencies in Hz, times in s. ``order_axis`` /
    ``order_spectrum`` is the angle-domain amplitude spectrum (m/s² per order
    bin) the orders were read from: up to ``track_cancelled_order`` (0 when
    nothing was cancelled) that of the record with the rail's common track
    removed, above it that of the whole record; ``None`` where not computed.
    """

    channel: str
    times: Any  # (n_frames,) s
    frequencies: Any  # (n_bins,) Hz
    eemd_wvd: Any  # (n_bins, n_frames) EEMD-WVD (seed Eq. 14)
    wvd: Any | None = None  # (n_bins, n_frames) plain WVD of the same signal, for comparison
    order_axis: Any | None = None
    order_spectrum: Any | None = None
    harmonic_frequencies_hz: Any | None = None  # f_n = n v / (2 pi R), n = 1..max_order, at the mean speed
    kept_imfs: tuple[int, ...] = ()
    track_cancelled_order: float = 0.0
