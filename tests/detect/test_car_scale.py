"""One distance scale for the car (``detect.car_scale``): strong lines off the integer orders that one
factor puts on them (worn wheels read with the new radius, a speed read a few per cent off)."""

import dataclasses

import pytest
from tests.validation.car_grid import reported, score
from tests.validation.independent_car import INTERCITY, WHEELS, car_recording

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.car_scale import MIN_LINES_TO_RESCALE, SCALE_RANGE, StrongLine, car_scale

CFG = AnalysisConfig(tf_picture=False)
BIN = 1 / 60  # a 4-s record at 150 km/h on a 0.46 m wheel runs about 60 revolutions


def _line(box: str, order: float, kind: str = "off", rev_hz: float = 15.0) -> StrongLine:
    return StrongLine(f"axlebox_{box}", order, order * rev_hz, BIN, kind)


def test_three_lines_of_worn_wheels_give_the_radius_ratio():
    # every wheel 0.43 m read with 0.46 m: orders 22, 13 and 3 read at n * 0.46 / 0.43
    ratio = 0.43 / 0.46
    lines = [_line("4R", 22 / ratio), _line("3L", 13 / ratio), _line("1R", 3 / ratio)]
    scale = car_scale(lines)
    assert scale is not None and scale.ratio == pytest.approx(ratio, rel=1e-4)
    assert scale.orders == (22, 13, 3) and scale.rescales
    assert "0.430 m for 0.460 m" in scale.describe(0.46) and "speed given -6.5 % off" in scale.describe(0.46)


def test_two_lines_name_the_factor_but_do_not_rescale():
    # the speed given 4.8 % low: orders read 5 % high
    scale = car_scale([_line("4R", 22 * 1.05), _line("3L", 13 * 1.05)])
    assert scale is not None and scale.ratio == pytest.approx(1 / 1.05, rel=1e-4)
    assert "speed given -4.8 % off" in scale.describe(0.46)
    assert len(scale.lines) == 2 < MIN_LINES_TO_RESCALE and not scale.rescales


def test_a_stated_order_on_its_integer_rules_out_a_factor_that_moves_it():
    # a polygon read at 12.000 at the given scale says the scale is right: 12 / 1.05 = 11.43 is off
    lines = [_line("4R", 22 * 1.05), _line("3L", 13 * 1.05), _line("1L", 12.0, "stated")]
    assert car_scale(lines) is None


def test_a_stated_order_off_its_integer_supports_the_factor():
    # order 20 of a wheel read 4.8 % high lands at 20.954: stated as order 21, nearly three bins off it;
    # the factor that puts the two off-integer lines on integers puts it on 20
    ratio = 0.9545
    stated = _line("2L", 20 / ratio, "stated")
    scale = car_scale([_line("3L", 13 / ratio), _line("1R", 3 / ratio), stated])
    assert scale is not None and stated in scale.lines and scale.orders == (13, 3, 20) and scale.rescales


def test_a_track_line_off_the_factor_does_not_block_it_and_one_on_it_counts():
    ratio = 0.95
    off = [_line("3L", 13 / ratio), _line("1R", 3 / ratio)]
    corrugation = _line("1L", 17.31, "track")  # a rail's corrugation: 17.31 * 0.95 = 16.44
    scale = car_scale([*off, corrugation])
    assert scale is not None and scale.ratio == pytest.approx(ratio, rel=1e-4) and not scale.rescales
    copy = _line("4L", 23 / ratio, "track")  # a polygon and its copy on a neighbour: one wavelength
    assert car_scale([*off, corrugation, copy]).rescales


def test_one_line_on_several_boxes_and_its_harmonics_count_once():
    # what puts order 13 / r on an integer puts 26 / r on one too: no more evidence; nor is order 3
    # beside order 12 (12 = 4 x 3), whichever is the stronger
    ratio = 0.95
    lines = [_line("3L", 13 / ratio), _line("3R", 13 / ratio), _line("4L", 26 / ratio), _line("1R", 3 / ratio)]
    scale = car_scale(lines)
    assert scale is not None and [ln.channel for ln in scale.lines] == ["axlebox_3L", "axlebox_1R"]
    scale = car_scale([_line("3L", 12 / ratio), _line("4R", 22 / ratio), _line("1R", 3 / ratio)])
    assert scale is not None and len(scale.lines) == 2 and not scale.rescales


def test_lines_that_two_factors_fit_decide_nothing():
    # 2.5 and 7.5 are orders 2 and 6 at 0.8, and 3 and 9 at 1.2
    assert car_scale([_line("3L", 2.5), _line("1R", 7.5)], scale_range=(0.7, 1.3)) is None


def test_a_factor_outside_the_range_is_not_searched():
    lo, hi = SCALE_RANGE
    assert car_scale([_line("3L", 12 / (lo - 0.03)), _line("1R", 5 / (lo - 0.03)), _line("2L", 7 / (lo - 0.03))]) is None


@pytest.mark.parametrize(("what", "alter"), [
    ("speed 5 % high", lambda rec: dataclasses.replace(rec, speed=rec.speed * 1.05)),
    ("every wheel worn to 0.43 m, 0.46 m given", lambda rec: dataclasses.replace(rec, wheel_radius=0.46)),
])
def test_a_car_read_at_a_wrong_scale_is_read_again_at_the_right_one(what, alter):
    # the independent car model (its fastener spacing is not the 0.65 m default, so the fastener line
    # cannot correct the speed): three wheels, orders 4, 14 and 23; at the wrong scale none of them is
    # found (each is off its integer order by 3-7 %)
    radii = dict.fromkeys(WHEELS, 0.43) if "worn" in what else None
    rec, truth = car_recording(INTERCITY, speed_kmh=150.0, polygons={"1R": {4: 0.05}, "3L": {14: 0.03}, "4R": {23: 0.03}},
                               radii=radii, seed=7111)
    f = analyze(alter(rec), config=CFG)
    sc = score(reported(f), truth)
    assert sc.fn == 0 and sc.fp == 0, (sc.missed, sc.extra)
    assert any(w.startswith("orders rescaled with the car") for w in f.warnings), f.warnings


def test_a_car_read_at_its_scale_is_not_rescaled():
    rec, truth = car_recording(INTERCITY, speed_kmh=150.0, polygons={"1R": {4: 0.05}, "3L": {14: 0.03}, "4R": {23: 0.03}},
                               seed=7111)
    f = analyze(rec, config=CFG)
    assert not any("rescaled" in w or "times the orders read" in w for w in f.warnings), f.warnings
    assert score(reported(f), truth).fn == 0
