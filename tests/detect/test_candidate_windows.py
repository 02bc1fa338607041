"""Each integer order's candidate window with a ``radius_uncertainty``: the order's own line first.

A weak line on order 9 and a line three times stronger at 8.90, resolved (forty bins apart in a
400-revolution record). Without a radius uncertainty the window (1.5 bins and the speed's 1 % of
the order, in quadrature: +-0.090 orders) holds only the line on 9; at 0.006 it widens to +-0.105 and
holds both. Taking the window's largest line would then read the neighbour as order 9.
"""

import math

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig
from polywheel.detect.lines import integer_order_candidates
from polywheel.detect.orders import angle_resample, order_spectrum, order_tolerance

RADIUS, SPEED, FS = 0.46, 50.0, 5000.0


def _spectrum(lines: dict[float, float]):
    n_revs = 400
    t = np.arange(int(n_revs * 2 * math.pi * RADIUS / SPEED * FS)) / FS
    theta = SPEED * t / RADIUS
    x = sum(a * np.cos(o * theta) for o, a in lines.items())
    sig = angle_resample(np.asarray(x), FS, SPEED, RADIUS)
    spec = order_spectrum(sig, max_order=20.0)
    return spec, sig, np.full(spec.amplitude.size, 1e-3)


@pytest.mark.parametrize("uncertainty", [0.0, 0.006])
def test_the_line_on_the_order_is_its_candidate_whatever_the_widened_window_holds(uncertainty):
    spec, sig, floor = _spectrum({9.0: 1.0, 8.90: 3.0})
    cfg = AnalysisConfig(tf_picture=False, radius_uncertainty=uncertainty)
    common = {"order_resolution": spec.resolution, "speed_uncertainty": cfg.speed_uncertainty,
              "resolution_bins": cfg.order_tolerance_bins, "max_tolerance": cfg.max_order_tolerance}
    wide = order_tolerance(9, radius_uncertainty=0.006, **common)
    narrow = order_tolerance(9, **common)
    assert narrow < 0.10 < wide  # the neighbour is inside the widened window only
    nine = [c for c in integer_order_candidates(spec, floor, cfg, sig) if c.nearest == 9]
    assert len(nine) == 1 and nine[0].order == pytest.approx(9.0, abs=0.003)
    assert nine[0].amplitude == pytest.approx(1.0, rel=0.05)


def test_without_a_line_on_the_order_the_widened_window_is_read():
    # a wheel worn 1.1 % under the radius given: its order-9 polygon reads at 9.10
    spec, sig, floor = _spectrum({9.10: 1.0})
    exact = AnalysisConfig(tf_picture=False, radius_uncertainty=0.0)  # radii measured: 9.10 is no order 9
    assert not [c for c in integer_order_candidates(spec, floor, exact, sig) if c.nearest == 9]
    nine = [c for c in integer_order_candidates(spec, floor, AnalysisConfig(tf_picture=False), sig)  # default 0.006
            if c.nearest == 9]
    assert len(nine) == 1 and nine[0].order == pytest.approx(9.10, abs=0.003)
