"""Which distance scale the record's wheel lines keep (``detect.speed_scale``), on spectra built by hand.

A polygon of order ``n`` of the true distance run reads ``n r`` at a given speed ``1 / r`` of the
true one: the test spectra put Hann-shaped lines at chosen orders and ask which scale they fit.
"""

import numpy as np
import pytest

from polywheel.detect.orders import OrderSpectrum
from polywheel.detect.speed_scale import wheel_lines_scale

N_REVS = 100
O_FAST = 4.447  # 2 pi 0.46 / 0.65


def _spectrum(lines: dict[float, float]) -> tuple[OrderSpectrum, np.ndarray]:
    orders = np.arange(40 * N_REVS) / N_REVS
    amp = np.full(orders.size, 1e-3)
    for order, snr in lines.items():
        k = order * N_REVS
        for j in range(int(k) - 2, int(k) + 3):  # a Hann main lobe, two bins either side
            amp[j] = max(amp[j], 1e-3 * snr * 0.5 * (1 + np.cos(np.pi * min(abs(j - k), 2.0) / 2.0)))
    return OrderSpectrum(orders=orders, amplitude=amp, resolution=1.0 / N_REVS, n_revs=N_REVS), np.full(orders.size, 1e-3)


@pytest.mark.parametrize("ratio", [1.025, 0.985])
def test_lines_on_integers_of_the_corrected_scale_say_the_speed_is_off(ratio):
    spec, floor = _spectrum({14 * ratio: 300.0, 6 * ratio: 80.0, O_FAST * ratio: 500.0})
    assert wheel_lines_scale(spec, floor, ratio, O_FAST) == "speed"


def test_lines_on_integers_at_the_given_speed_say_the_spacing_is_off():
    spec, floor = _spectrum({14.0: 300.0, 6.0: 80.0, O_FAST * 1.025: 500.0})
    assert wheel_lines_scale(spec, floor, 1.025, O_FAST) == "given"


def test_no_wheel_line_or_weak_ones_decide_nothing():
    # the fastener family alone (the line and its second harmonic, at either scale) is the track's
    spec, floor = _spectrum({O_FAST * 1.025: 500.0, 2 * O_FAST * 1.025: 100.0})
    assert wheel_lines_scale(spec, floor, 1.025, O_FAST) is None
    spec, floor = _spectrum({14 * 1.025: 5.0})  # under the voting SNR
    assert wheel_lines_scale(spec, floor, 1.025, O_FAST) is None


def test_votes_on_both_sides_without_a_clear_margin_decide_nothing():
    spec, floor = _spectrum({14 * 1.025: 100.0, 9.0: 80.0})
    assert wheel_lines_scale(spec, floor, 1.025, O_FAST) is None


def test_a_ratio_too_small_to_move_a_low_order_a_bin_casts_no_vote():
    # order 3 at 0.2 %: 0.006 orders, under one bin of 0.01: it sits on an integer at both scales
    spec, floor = _spectrum({3.0: 300.0})
    assert wheel_lines_scale(spec, floor, 1.002, O_FAST) is None
