"""Corrugation on a round car whose wheels are worn to unequal radii is no wheel's polygon (issue 22).

A track wavelength ``L`` is at order ``2 pi R_k / L`` on wheel ``k``: on a wheel 0.5 % larger the
corrugation of order 14 reads at order 14.07, within the integer-order window (it is stated "order 14"
there), but a few bins off the box's whole-order bin over a record of some 20 revolutions. Read only
at those bins, the other boxes of the rail looked silent at order 14 and the rail's (and both rails')
pattern failed: a round wheel was stated to carry the line. Each box is read at the line's frequency
now (:mod:`polywheel.detect.line_witnesses`). The cars are those of
``benchmarks/attribution_families.py collect --radius-spread-mm 5`` (simulator car 201, independent
car 42: radii nominal + uniform(-2.5, +2.5) mm, given exactly per channel); both are round, so no line
may be stated "wheel".
"""

from __future__ import annotations

import math

import pytest

from polywheel.detect import AnalysisConfig, analyze

CFG = AnalysisConfig(tf_picture=False)
WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")


def _no_wheel_line(f, order: int) -> None:
    on_order = [(c.channel, o) for c in f.channels for o in c.orders if o.order == order]
    assert on_order, "the corrugation line is expected among the stated orders (the test would then prove nothing)"
    wheel = [(c.channel, o.order, o.confidence) for c in f.channels for o in c.orders if o.attribution == "wheel"]
    assert not wheel, wheel  # a round car: every stated line is the track's, unresolved
    for channel, o in on_order:  # the wheels that could carry it are named, this box's first
        assert o.possible_wheels[0] == channel.removeprefix("axlebox_") and len(o.possible_wheels) >= 4


def test_corrugation_of_both_rails_on_worn_wheels_is_no_wheels_polygon():
    """Simulator (both rails corrugated), 130.2 km/h, order 14 of 0.46 m."""
    from tests.detect.test_worn_radii_track import corrugated_worn_car

    radii_mm = (459.004, 460.337, 461.597, 457.551, 457.714, 460.067, 461.013, 461.029)
    _no_wheel_line(analyze(corrugated_worn_car(130.2, 14, 1395858, radii_mm), config=CFG), 14)


def test_corrugation_of_one_rail_on_worn_wheels_is_no_wheels_polygon():
    """Independent car (metro vehicle, 0.40 m wheels), 102.6 km/h, rail R corrugated at order 22."""
    from tests.validation.independent_car import METRO, car_recording

    radii_mm = (398.727, 398.857, 400.006, 400.581, 399.849, 402.494, 400.595, 398.888)
    rec, truth = car_recording(METRO, speed_kmh=102.6, duration_s=2.0, polygons={},
                               corrugation={"R": (2 * math.pi * METRO.wheel_radius / 22, 0.01)}, hum=False,
                               seed=900513906, radii={w: r * 1e-3 for w, r in zip(WHEELS, radii_mm, strict=True)})
    assert not truth.wheels
    # the radii given as exact (radius_uncertainty 0), as the collect gave them: the line is stated on
    # the R boxes, and the rail's pattern names its wheels
    f = analyze(rec, config=CFG.replace(radius_uncertainty=0.0))
    _no_wheel_line(f, 22)
    assert {c.channel[-1] for c in f.channels for o in c.orders if o.order == 22} == {"R"}
    # known to 0.6 % (the default): no line is stated "wheel" either
    assert not [(c.channel, o.order) for c in analyze(rec, config=CFG).channels for o in c.orders
                if o.attribution == "wheel"]


def _box(rate_hz: float, line_hz: float, amp: float, lines: dict[int, tuple[complex, float]], built: list[str],
         name: str):
    """A box turning at ``rate_hz`` for 2 s whose record is one sinusoid of ``amp`` (m/s^2) at ``line_hz``,
    with the stored whole-order ``lines``; each build of its angle signal is noted in ``built``."""
    import numpy as np

    from polywheel.detect.evidence import ChannelEvidence
    from polywheel.detect.orders import AngleSignal

    spr, n_revs = 256, int(round(2.0 * rate_hz))

    def signal() -> AngleSignal:
        built.append(name)
        revs = np.arange(n_revs * spr) / spr
        values = amp * np.cos(2 * math.pi * line_hz / rate_hz * revs + 0.3)
        return AngleSignal(values, None, revs / rate_hz, np.full(revs.size, 10.0), spr, n_revs)

    return ChannelEvidence(lines=lines, mean_speed_kmh=36.0, signal=signal, samples=np.zeros(8), n_samples=20000,
                           fs=1e4, rev_rate_hz=rate_hz, refined_orders={}, cancelled_max_order=0, distance_scale=None)


def test_a_box_of_another_wheel_size_is_read_at_the_lines_frequency_once():
    from polywheel.calibration.model import default_calibration
    from polywheel.detect.evidence import RecordEvidence
    from polywheel.detect.line_witnesses import read_witness_lines, witness_lines
    from polywheel.io.recording import WheelPosition

    built: list[str] = []
    # 1L at 10 rev/s shows 0.8 m/s^2 at order 20 (200 Hz); 2L's wheel is 1 % larger: 200 Hz is its
    # order 20.2, four bins off its order-20 bin over its 20 revolutions, where it holds nothing
    lines = {19: (0j, 0.02), 20: (0.001 + 0j, 0.01), 21: (0j, 0.03)}
    chans = {"axlebox_1L": _box(10.0, 200.0, 0.8, {20: (0.8 + 0j, 0.01)}, built, "1L"),
             "axlebox_2L": _box(10.0 / 1.01, 200.0, 0.5, lines, built, "2L"),
             "axlebox_3L": _box(10.0, 200.0, 0.7, {20: (0.7 + 0j, 0.01)}, built, "3L")}
    ev = RecordEvidence(channels=chans, positions={k: WheelPosition(int(k[-2]), "L") for k in chans},
                        radii=dict.fromkeys(chans, 0.46), axle_positions={}, calibration=default_calibration(),
                        wheelbase_m=2.5)
    read_witness_lines(ev, [("axlebox_1L", 20), ("axlebox_3L", 20)])
    assert built == ["2L"]  # one build of the one box off its bin, for both lines
    got = witness_lines("axlebox_1L", 20, ev)
    assert got["axlebox_3L"] == (0.7 + 0j, 0.01)  # its own bin holds the frequency: the stored line
    z, floor = got["axlebox_2L"]
    assert abs(z) == pytest.approx(0.5, rel=1e-3)  # the sinusoid's amplitude (a whole number of its periods)
    assert floor == 0.01  # the floor at order 20, the whole order nearest 20.2
    witness_lines("axlebox_3L", 20, ev)
    assert built == ["2L"]
