"""What the exclusion rules judge a line by: typed evidence of one channel and of the record.

:class:`ChannelContext` is one channel on its way through the rules (its
samples, speed, lines and the fastener orders); :class:`ChannelEvidence` is
what a channel leaves for the cross-channel rules (its complex integer-order
lines, refined orders, and how to rebuild its time and angle records);
:class:`RecordEvidence` holds those of every channel with the record's wheel
positions, radii, measured axle positions and calibration.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np

from polywheel._renamed import renamed_attribute
from polywheel.calibration.model import Calibration
from polywheel.detect.candidates import LineTable
from polywheel.detect.findings import ChannelFindings, ExcludedLine
from polywheel.detect.orders import AngleSignal
from polywheel.io.recording import WheelPosition

T = TypeVar("T")

__all__ = ["ChannelContext", "ChannelEvidence", "RecordEvidence", "exclude_order", "in_phase_and_alike"]


class _TimeRecord:
    """The time record of a channel, held as an array or as a function that rebuilds it."""

    samples: np.ndarray | Callable[[], np.ndarray]
    n_samples: int | None

    def time_samples(self) -> np.ndarray:
        """The record in time (m/s², as analysed); rebuilt on each call when stored as a function."""
        return self.samples() if callable(self.samples) else self.samples

    @property
    def sample_count(self) -> int:
        """Length of the time record, without rebuilding it."""
        if self.n_samples is not None:
            return self.n_samples
        return int(self.time_samples().size)


@dataclass
class ChannelContext(_TimeRecord):
    """One channel as the per-line rules see it.

    Attributes
    ----------
    samples : 1-D array or callable
        The record the lines were read from (m/s², mean removed, preprocessed),
        or a function that rebuilds it (same values); read it through
        :meth:`time_samples` and its length through :attr:`sample_count`.
    fs : float
        Sampling rate, Hz.
    speed_mps : 1-D array
        Speed per sample used for the angle domain, m/s.
    radius_m : float
        Rolling radius, m.
    table : LineTable
        The extractor's lines.
    fast_orders : 1-D array
        Orders of the fastener passing line and its harmonics.
    observable_order : int
        Highest order below the observable band's edge at the top speed.
    observable_hz : float
        That edge, Hz.
    calibration : Calibration
        Severity calibration (line sizing).
    n_samples : int or None
        Length of the record when ``samples`` is a function (else its size is used).
    comb_orders : frozenset of int
        The orders of a local defect's comb found on this wheel (a flat; empty without one): lines at
        these integer orders are the impact's, not a fastener line a distance scale could be read from.
    given_speed_ratio : float or None
        The given (mean) speed over the one used, when the fastener spacing was not given (the default,
        or measured from the record at the given speed): the fastener line then gives the distance
        scale only up to the track's unknown spacing, and the given speed is a distance scale as good.
        ``None`` when the spacing was given (settings or metadata).
    """

    samples: np.ndarray | Callable[[], np.ndarray]
    fs: float
    speed_mps: np.ndarray
    speed_ms = renamed_attribute("speed_ms", "speed_mps")  # its name until 0.2 (m/s, not ms)
    radius_m: float
    table: LineTable
    fast_orders: np.ndarray
    observable_order: int
    observable_hz: float
    calibration: Calibration
    time_spectra: dict[bool, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict, repr=False)
    _memo: dict[str, object] = field(default_factory=dict, repr=False)
    n_samples: int | None = None
    comb_orders: frozenset[int] = frozenset()
    given_speed_ratio: float | None = None

    def memo(self, key: str, compute: Callable[[], T]) -> T:
        """``compute()`` once per channel: what several lines' checks share (e.g. a scale read on the record)."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]  # type: ignore[return-value]

    @property
    def rev_rate_hz(self) -> np.ndarray:
        """Wheel revolutions per second, per sample."""
        v = self.speed_mps
        if v.ndim == 1 and v.size > 1 and v.strides == (0,):  # a constant speed: a view of one number again
            return np.broadcast_to(v[0] / (2.0 * math.pi * self.radius_m), v.shape)
        return v / (2.0 * math.pi * self.radius_m)

    @property
    def rev_rate_mean_hz(self) -> float:
        return float(np.mean(self.rev_rate_hz))

    @property
    def fastener_order(self) -> float:
        return float(self.fast_orders[0]) if self.fast_orders.size else math.inf


@dataclass(frozen=True)
class ChannelEvidence(_TimeRecord):
    """What one channel contributes to the cross-channel rules.

    Attributes
    ----------
    lines : dict of int -> (complex, float)
        Complex amplitude (m/s², phase at the record's start) and noise floor
        of every integer order (the track-cancelled view's for the orders it covers).
    mean_speed_kmh : float
    signal : AngleSignal or callable
        The whole record in the angle domain, or a function that rebuilds it
        (same values); read it through :meth:`angle_signal`.
    samples : 1-D array or callable
        The record in time (m/s²), as analysed, or a function that rebuilds
        it (same values); read it through :meth:`time_samples`.
    fs : float
    rev_rate_hz : float
        Mean revolutions per second.
    refined_orders : dict of int -> float
        Refined order of each candidate line by its integer order.
    cancelled_max_order : int
        Orders up to this were read from the track-cancelled record (0: none).
    distance_scale : float or None
        Used / given speed when one constant factor relates them (else ``None``).
    n_samples : int or None
        Length of the time record when ``samples`` is a function (else its size is used).
    off_bin_lines : dict of float -> complex
        Lines the record rules and the attribution read on the angle signal at orders off its
        whole-order bins (a refined order, one track wavelength on a worn wheel, another box's line
        frequency on a wheel of another size), by the order read, kept so that the signal is built once
        for them all (:mod:`polywheel.detect.signal_reads`).

    Notes
    -----
    The cross-channel rules run after every channel is analysed; keeping each
    channel's records until then made the memory grow with the channel count
    (one time record and four angle-grid arrays per channel). :func:`~polywheel.detect.analyze`
    passes functions that rebuild them one channel at a time instead.
    """

    lines: dict[int, tuple[complex, float]]
    mean_speed_kmh: float
    signal: AngleSignal | Callable[[], AngleSignal] = field(repr=False)
    samples: np.ndarray | Callable[[], np.ndarray] = field(repr=False)
    fs: float
    rev_rate_hz: float
    refined_orders: dict[int, float]
    cancelled_max_order: int
    distance_scale: float | None
    n_samples: int | None = None
    off_bin_lines: dict[float, complex] = field(default_factory=dict, repr=False, compare=False)

    def angle_signal(self) -> AngleSignal:
        """The record in the angle domain; rebuilt on each call when stored as a function."""
        return self.signal() if callable(self.signal) else self.signal

    @property
    def n_revolutions(self) -> float:
        """Wheel revolutions in the record (a bin of its order spectrum is ``1 / n_revolutions`` of an
        order); 0 without a sampling rate."""
        return self.sample_count / self.fs * self.rev_rate_hz if self.fs > 0 else 0.0


@dataclass(frozen=True)
class RecordEvidence:
    """Everything the cross-channel rules judge by.

    Attributes
    ----------
    channels : mapping of str -> ChannelEvidence
        Evidence of the analysed channels that left some.
    positions : mapping of str -> WheelPosition or None
        Wheel position of every channel of the recording.
    radii : mapping of str -> float
        Rolling radius (m) of every channel.
    axle_positions : mapping of str -> float
        Along-track axle positions measured from the data (m; empty when not measured).
    calibration : Calibration
    wheelbase_m : float
        Axle spacing within a bogie (m).
    axle_position_uncertainty_m : float
        How far a measured axle position may be off (m): the spread of the
        lengths the measured positions give that should be equal (wheelbases,
        bogie-centre distances; :func:`polywheel.detect.geometry.vehicle_geometry`);
        0 when not stated (the phase test then takes the positions as exact).
    """

    channels: Mapping[str, ChannelEvidence]
    positions: Mapping[str, WheelPosition | None]
    radii: Mapping[str, float]
    axle_positions: Mapping[str, float]
    calibration: Calibration
    wheelbase_m: float
    axle_position_uncertainty_m: float = 0.0


def exclude_order(
    by_name: dict[str, ChannelFindings],
    names: Sequence[str],
    order: int,
    reason: str,
    *,
    rule: str,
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
            rule=rule,
        )
        by_name[m] = replace(cf, orders=tuple(x for x in cf.orders if x is not found), excluded=(ex, *cf.excluded))


def in_phase_and_alike(z: np.ndarray, amplitude_ratio: float, phase_tolerance: float) -> bool:
    """Complex line amplitudes ``z`` that agree: the largest within ``amplitude_ratio``
    of the smallest (a polygon towers over its cross-talk) and every phase within
    ``phase_tolerance`` (rad) of their mean."""
    amp = np.abs(z)
    if float(amp.min()) <= 0 or float(amp.max()) > amplitude_ratio * float(amp.min()):
        return False
    deviation = np.abs(np.angle(z * np.exp(-1j * np.angle(np.sum(z / amp)))))
    return float(deviation.max()) <= phase_tolerance
