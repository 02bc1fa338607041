"""One car, one speed: the axle boxes' speed votes pooled and the boxes the car's decision puts at
another speed analysed again (``detect.car_speed``)."""

import numpy as np
import pytest
from tests.validation.independent_car import POLYWHEEL_DEFAULT, car_recording

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.car_speed import SAME_SPEED, car_speed
from polywheel.detect.speed_scale import SpeedVote
from polywheel.io.recording import Recording

CFG = AnalysisConfig(tf_picture=False)
NAMES = ("1L", "1R", "2L", "2R")


def test_a_polygons_vote_puts_the_whole_car_at_its_speed():
    # 1L's order 14 sits on an integer only at the corrected speed; 1R and 2L have no line of their own
    # (factor 1, or no fastener line at all: 2R) and are read again at 1L's speed
    votes = {"1L": SpeedVote(0.9756, 300.0, 0.0, factor=0.9756), "1R": SpeedVote(0.9757, 0.0, 0.0, factor=1.0),
             "2L": SpeedVote(0.9755, 0.0, 0.0, factor=1.0)}
    plan = car_speed(votes, NAMES)
    assert plan.factor == 0.9756 and plan.decided_by == ("1L",)
    assert plan.redo == ("1R", "2L", "2R")


def test_the_car_speed_is_the_vote_weighted_median_and_boxes_near_it_stay():
    votes = {"1L": SpeedVote(0.975, 300.0, 0.0, factor=0.975), "1R": SpeedVote(0.976, 100.0, 0.0, factor=0.976),
             "2L": SpeedVote(0.980, 50.0, 0.0, factor=0.980)}
    plan = car_speed(votes, NAMES[:3])
    assert plan.factor == 0.975
    assert plan.redo == ("2L",)  # 1R is within SAME_SPEED of it, 2L is not
    assert abs(0.976 / 0.975 - 1) <= SAME_SPEED < abs(0.980 / 0.975 - 1)


def test_a_box_alone_against_the_cars_lines_is_read_again_at_the_given_speed():
    # 1L's own lines vote "speed"; 1R's and 2L's sit on integers at the given speed and outweigh it
    votes = {"1L": SpeedVote(1.02, 100.0, 0.0, factor=1.02), "1R": SpeedVote(1.02, 0.0, 150.0, factor=1.0),
             "2L": SpeedVote(1.02, 0.0, 80.0, factor=1.0)}
    plan = car_speed(votes, NAMES)
    assert plan.factor == 1.0 and plan.redo == ("1L",)


def test_no_vote_changes_nothing():
    votes = {n: SpeedVote(1.02, 0.0, 0.0, factor=1.0) for n in NAMES}
    assert car_speed(votes, NAMES).redo == ()


@pytest.mark.parametrize("off", [1.025, 0.98])
def test_a_whole_car_given_a_wrong_speed_is_read_at_one_speed(off):
    # the independent car model, a 0.03 mm order-14 polygon on 1L only, the speed given 2.5 % high or 2 %
    # low and no fastener spacing: 1L's polygon says the speed is off; every box, round ones included,
    # is then analysed at the corrected speed (before, the round boxes kept the given one)
    rec, truth = car_recording(POLYWHEEL_DEFAULT, speed_kmh=200.0, polygons={"1L": {14: 0.03}}, seed=21,
                               speed_channel=False)
    given = Recording(channels=rec.channels, fs=rec.fs, speed=float(np.mean(rec.speed_series())) * off,
                      wheel_radius=rec.wheel_radius, positions=rec.positions)
    f = analyze(given, config=CFG)
    speeds = {c.channel: c.speed_kmh for c in f.channels}
    assert all(v == pytest.approx(200.0, rel=0.003) for v in speeds.values()), speeds
    assert [o.order for o in f.channel("axlebox_1L").orders] == [14]
    assert not any("different speeds" in w for w in f.warnings), f.warnings
    others = [c for c in f.channels if c.channel != "axlebox_1L"]
    assert any(w.startswith("speed corrected") and "with the car" in w for c in others for w in c.warnings)
