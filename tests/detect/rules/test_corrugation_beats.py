"""``corrugation_stretch`` judges the line's own segments, not a neighbour's beat (issue 22, single channel).

A steady polygon beside a steady line the persistence segments cannot resolve reads absent in some
segments (the two beat); the rule's presence test then fails although the line is there all the
time. Expected: the polygon is stated, its persistence below the rule's threshold (so the presence
test alone would have excluded it); a corrugation line over a stretch, beside the same kind of
neighbour, is still excluded; and the Hann response against its closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.rules import corrugation_stretch as cs

from .._synth import SENS, flat_calibration, synth

CFG = AnalysisConfig(tf_picture=False)
R = 0.46
F_REV = 300.0 / 3.6 / (2 * math.pi * R)
THRESHOLD = cs.Settings().persistence_threshold


def _order_1(**kw):
    rec = synth(speed_kmh=300.0, duration=4.0, radius=R, fastener=0.0, resonance=None, **kw)
    (c,) = analyze(rec, config=CFG, calibration=flat_calibration()).channels
    stated = [o for o in c.orders if o.order == 1]
    excluded = [e for e in c.excluded if e.order_estimate is not None and abs(e.order_estimate - 1.0) < 0.02]
    return stated, excluded


@pytest.mark.parametrize(("ratio", "offset_hz"), [(0.8, 1.0), (0.8, 2.5)])
def test_a_polygon_beating_with_a_steady_neighbour_is_stated(ratio, offset_hz):
    # 8-revolution segments (0.28 s) resolve 3.6 Hz: a line 1-2.5 Hz off beats with the polygon
    stated, _ = _order_1(harmonics={1: 0.05}, fixed_lines={F_REV + offset_hz: ratio * SENS * 0.05})
    assert len(stated) == 1
    assert stated[0].persistence < THRESHOLD  # the presence test read it intermittent


def test_corrugation_over_a_stretch_beside_a_steady_neighbour_is_excluded():
    corrugation = (2 * math.pi * R, SENS * 0.5, 50.0, 200.0)  # order 1 over 150 of the 333 m run
    stated, excluded = _order_1(harmonics={}, corrugation=corrugation, fixed_lines={F_REV + 1.5: 0.3 * SENS * 0.5})
    assert stated == []
    assert [e.rule for e in excluded] == [cs.CODE]


def test_hann_response_is_the_windows_spectrum():
    n = 4096
    w = 0.5 - 0.5 * np.cos(2 * math.pi * np.arange(n) / n)
    x = np.array([0.0, 0.4, 1.0, 1.5, 2.0, 3.3])
    direct = [abs(np.sum(w * np.exp(-2j * math.pi * d * np.arange(n) / n))) / w.sum() for d in x]
    np.testing.assert_allclose(cs.hann_response(x), direct, atol=2e-3)


def test_steady_segments_allow_the_beat_and_the_noise_only():
    steady = np.array([1.76, 2.5, 2.63, 1.75, 2.52, 2.6, 1.76, 2.58, 2.47])  # order 1 beside 33.3 Hz hum
    assert cs.steady_in_segments(steady, leak=0.53, noise=0.0)
    assert not cs.steady_in_segments(steady, leak=0.1, noise=0.1)
    stretch = np.array([0.05, 0.04, 2.5, 2.6, 2.55, 0.06, 0.05, 0.04])
    assert not cs.steady_in_segments(stretch, leak=0.53, noise=0.1)
