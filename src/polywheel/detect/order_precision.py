"""Is a line at its integer order, within the precision its peak can be read with?

A polygon is periodic in the wheel's angle: its line sits at order ``n`` exactly, and its peak
is read there to within the spread of a frequency estimate in noise, plus the scale error of the
revolution rate (speed and radius). A hump (a bogie or wheelset mode excited by the track's long
waves, broadband) or a line of the track read near ``n`` has no reason to: its peak sits where the
response peaks. In a short record the integer-order window is wide (one and a half bins: 0.17 of an
order at 9 revolutions), so a hump's peak 0.05-0.1 order off ``n`` passes as order ``n``; a strong
polygon's peak is within 0.005.

The spread of the peak's frequency for a sinusoid in white noise (the Cramér-Rao bound for one
frequency, N samples, amplitude-to-noise ratio ``r`` of its DFT bin) is ``sqrt(6) / (2 pi r)``
bins; the peak reading (a parabola through the log amplitudes of the Hann-windowed spectrum) adds
a bias of its own, at most :data:`PEAK_BIAS_BINS`; a bin of an ``N_rev``-revolution record is
``1 / N_rev`` of an order. The scale error moves order ``n`` by
``n * hypot(speed_uncertainty, radius_uncertainty)``. All three in quadrature give the line's
sigma; beyond :data:`OFF_ORDER_SIGMAS` of it the line is not read as this wheel's polygon with
confidence.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig
    from polywheel.detect.evidence import ChannelEvidence

__all__ = ["OFF_ORDER_SIGMAS", "PEAK_BIAS_BINS", "off_order_sigmas", "order_sigma"]

#: A line's peak this many of its sigmas (:func:`order_sigma`) off its integer order is off it
#: (three standard deviations: a polygon's line is beyond it in about 0.3 % of records).
OFF_ORDER_SIGMAS = 3.0
#: The largest bias (bins) of the peak reading: a Monte Carlo of sinusoids at integer orders in white
#: noise through the order spectrum (7-40 revolutions, orders 1-30) read them at most 0.046 bins off
#: at amplitude-to-noise ratios over 30 (``benchmarks/order_peak_bias.py``).
PEAK_BIAS_BINS = 0.05
_PEAK_SPREAD_BINS = math.sqrt(6.0) / (2.0 * math.pi)  # at unit amplitude-to-noise ratio


def order_sigma(order: int, snr: float, n_revolutions: float, speed_uncertainty: float,
                radius_uncertainty: float = 0.0) -> float:
    """Standard deviation (orders) of the peak of a polygon's line of ``order`` read off its order.

    Parameters
    ----------
    order : int
        The integer order.
    snr : float
        The line's amplitude over the noise floor of its bin (> 0).
    n_revolutions : float
        Wheel revolutions in the record (> 0): one bin is ``1 / n_revolutions`` of an order.
    speed_uncertainty, radius_uncertainty : float
        Relative uncertainties of the speed and the wheel radius.

    Examples
    --------
    >>> round(order_sigma(1, snr=5.0, n_revolutions=9.0, speed_uncertainty=0.01), 4)
    0.0143
    >>> round(order_sigma(20, snr=50.0, n_revolutions=100.0, speed_uncertainty=0.01), 4)
    0.2
    """
    if snr <= 0 or n_revolutions <= 0:
        raise ValueError(f"order_sigma needs snr > 0 and n_revolutions > 0, got {snr!r}, {n_revolutions!r}")
    peak = math.hypot(_PEAK_SPREAD_BINS / snr, PEAK_BIAS_BINS) / n_revolutions
    return math.hypot(peak, abs(order) * math.hypot(speed_uncertainty, radius_uncertainty))


def off_order_sigmas(order: int, ev: ChannelEvidence, cfg: AnalysisConfig) -> float:
    """How many of its sigmas (:func:`order_sigma`) the peak of ``ev``'s line of ``order`` lies off
    ``order`` (0 where the channel holds no such line or no refined peak)."""
    line = ev.lines.get(order)
    refined = ev.refined_orders.get(order)
    n_revs = ev.n_revolutions
    if line is None or refined is None or line[1] <= 0 or abs(line[0]) <= 0 or n_revs <= 0:
        return 0.0
    sigma = order_sigma(order, abs(line[0]) / line[1], n_revs, cfg.speed_uncertainty, cfg.radius_uncertainty)
    return abs(float(refined) - order) / sigma
