"""A polygon with its own harmonic is not taken for the support line on one axle box (issue 22).

On one or two channels a polygon of order 4 with its harmonic 8 makes the same line family as a
fastener spacing of ``2 pi R / 4``. Where the record also shows the line at the spacing in force,
the family is the wheel's: the default spacing stands and both orders are stated. Control: the
same family with no line at the spacing in force is the track's (a spacing the default does not
know), and its fundamental is excluded as the fastener passing line.
"""

from __future__ import annotations

import math

import pytest

from polywheel.detect import AnalysisConfig, analyze

from ._synth import flat_calibration, synth

CFG = AnalysisConfig(tf_picture=False)
R = 0.4574  # the default 0.65 m spacing is order 4.42 on this wheel; order 4 is a spacing of 0.718 m


def _analyse(**kw):
    rec = synth(speed_kmh=175.0, duration=2.0, radius=R, resonance=None, **kw)
    f = analyze(rec, config=CFG, calibration=flat_calibration())
    return [o.order for o in f.channels[0].orders], f.geometry["fastener_spacing_m"], " ".join(f.warnings)


def test_a_polygon_and_its_harmonic_beside_the_support_line_are_stated():
    orders, spacing, warnings = _analyse(harmonics={4: 0.05, 8: 0.02}, fastener=3.0)
    assert orders == [4, 8]
    assert spacing["value"] == 0.65 and spacing["source"] == "default"
    assert spacing["measured"] == pytest.approx(2 * math.pi * R / 4, rel=0.01)  # the family, read and kept aside
    assert "polygon of order 4 with its harmonic, not as the fastener spacing" in warnings  # said, not silent


def test_the_same_family_alone_is_the_tracks():
    orders, spacing, _ = _analyse(harmonics={}, fastener=10.0, fastener_spacing=2 * math.pi * R / 4)
    assert 4 not in orders
    assert spacing["source"] == "measured" and spacing["value"] == pytest.approx(2 * math.pi * R / 4, rel=0.01)
