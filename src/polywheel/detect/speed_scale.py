"""Which distance scale a record's own wheel lines keep: the given speed's or the fastener line's.

The fastener passing line sits at ``v / l_s``. Read at the given speed ``v'`` against a spacing
``l_s'`` that nobody gave (the default, or one measured from the record at the given speed), it is off
its nominal order by a ratio ``r``: either the speed is off by ``r`` (the spacing is ``l_s'``) or the
track's spacing is ``l_s' / r`` (the speed is right). Real spacings run 0.55-0.70 m and real speed
readings are off by a per cent or two, so the line alone cannot tell them apart.

A wheel's own lines can. A polygon is an integer order of the true distance run: read at the given
speed it sits at ``n r`` when the speed is off and at ``n`` when it is right. A strong line within a
bin of an integer order at one scale and clearly off it at the other is a vote for that scale; lines
of the fastener family (at either scale) are the track's and are not counted. With no strong wheel
line, or votes on both sides, nothing is decided and the given speed stands
(:func:`polywheel.detect.speed.estimate_speed` warns).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.signal import find_peaks

from polywheel.detect.lines import refine_peak
from polywheel.detect.orders import OrderSpectrum

__all__ = ["WHEEL_LINE_SNR", "SpeedVote", "wheel_line_votes", "wheel_lines_scale", "decide"]

#: A line this far over its floor is strong enough to vote (the fastener ratio's own SNR).
WHEEL_LINE_SNR = 10.0
#: A vote: within this many bins of an integer order at one scale ...
_ON_BINS = 1.0
#: ... and more than this many bins off it at the other.
_OFF_BINS = 2.5
#: A line within this many bins of a fastener harmonic (at either scale) is the track's.
_FASTENER_CLEAR_BINS = 3.0
#: The strongest lines read (a polygon's orders are few; the rest would be noise peaks and sidebands).
_MAX_LINES = 12
#: One scale wins when its votes outweigh the other's by this factor.
_MARGIN = 2.0


def wheel_lines_scale(
    spec: OrderSpectrum,
    floor: np.ndarray,
    ratio: float,
    fastener_order: float,
    *,
    min_snr: float = WHEEL_LINE_SNR,
) -> Literal["speed", "given"] | None:
    """The scale at which the record's strong wheel lines sit on integer orders.

    :func:`decide` on :func:`wheel_line_votes` (the same parameters).

    Parameters
    ----------
    spec : OrderSpectrum
        The channel's order spectrum at the given speed.
    floor : ndarray
        Its noise floor, bin by bin.
    ratio : float
        The fastener line's order over its nominal one (:func:`~polywheel.detect.speed.fastener_speed_ratio`):
        the true / given speed if the spacing is the nominal one.
    fastener_order : float
        The fastener line's nominal order (``2 pi R / l_s``).
    min_snr : float
        A line's amplitude over its floor to vote.

    Returns
    -------
    {"speed", "given"} or None
        ``"speed"``: the lines keep integer orders once the speed is scaled by ``ratio`` (the given
        speed is off); ``"given"``: they do at the given speed (the spacing is off); ``None``: no strong
        line decides, or the votes are not clear.
    """
    return decide(*wheel_line_votes(spec, floor, ratio, fastener_order, min_snr=min_snr))


def wheel_line_votes(
    spec: OrderSpectrum,
    floor: np.ndarray,
    ratio: float,
    fastener_order: float,
    *,
    min_snr: float = WHEEL_LINE_SNR,
) -> tuple[float, float]:
    """``(speed, given)``: the summed SNR of the strong lines on integer orders at the corrected
    speed only, and at the given speed only (the parameters of :func:`wheel_lines_scale`)."""
    amp = spec.amplitude
    res = spec.resolution
    lo = max(1, int(0.5 / res))  # orders from 0.5 up: bin lo - 1 is the first one's left neighbour
    peaks = lo - 1 + find_peaks(amp[lo - 1 :], height=min_snr * floor[lo - 1 :])[0]
    votes = {"speed": 0.0, "given": 0.0}
    for j in peaks[np.argsort(-amp[peaks], kind="stable")][:_MAX_LINES]:
        o = refine_peak(amp, int(j), res)
        if _on_fastener_family(o, fastener_order, ratio, res):
            continue
        n_given, n_speed = round(o), round(o / ratio)
        if n_given < 1 or n_speed < 1:
            continue
        off_given = abs(o - n_given) / res
        off_speed = abs(o - ratio * n_speed) / res
        snr = float(amp[j] / floor[j])
        if off_speed <= _ON_BINS < _OFF_BINS < off_given:
            votes["speed"] += snr
        elif off_given <= _ON_BINS < _OFF_BINS < off_speed:
            votes["given"] += snr
    return votes["speed"], votes["given"]


def decide(speed: float, given: float) -> Literal["speed", "given"] | None:
    """The scale whose votes outweigh the other's by the margin (``None``: no clear answer)."""
    if speed > _MARGIN * given:
        return "speed"
    if given > _MARGIN * speed:
        return "given"
    return None


@dataclass(frozen=True)
class SpeedVote:
    """What one axle box's speed stage read, for the car's decision (:func:`polywheel.detect.car_speed.car_speed`).

    Attributes
    ----------
    ratio : float
        The fastener line's true / given speed ratio (:func:`~polywheel.detect.speed.fastener_speed_ratio`).
    speed, given : float
        Its wheel lines' votes (:func:`wheel_line_votes`).
    factor : float
        The speed factor the box was analysed at (``ratio`` when it corrected its speed, else 1).
    """

    ratio: float
    speed: float
    given: float
    factor: float


def _on_fastener_family(order: float, fastener_order: float, ratio: float, res: float) -> bool:
    """Whether ``order`` is within a few bins of a harmonic of the fastener line, nominal or as read."""
    for base in (fastener_order, fastener_order * ratio):
        h = max(1, round(order / base))
        if abs(order - h * base) <= _FASTENER_CLEAR_BINS * res:
            return True
    return False
