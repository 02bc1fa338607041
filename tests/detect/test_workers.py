"""``analyze(workers=)``: channels analysed in threads give the findings of one at a time."""

from __future__ import annotations

import pytest
from tests.validation.independent_car import CarVehicle, car_recording

from polywheel.detect import AnalysisConfig, analyze


def test_two_workers_give_the_findings_of_one():
    # a whole car from the independent generator, geometry unknown (the axle search runs)
    rec, _ = car_recording(CarVehicle(), speed_kmh=200.0, duration_s=2.0, fs=5_000.0,
                           polygons={"1L": {12: 0.05}, "3R": {7: 0.05}}, seed=4)
    cfg = AnalysisConfig(tf_picture=False)
    one = analyze(rec, config=cfg, workers=1)
    two = analyze(rec, config=cfg, workers=2)
    assert [c.channel for c in two.channels] == list(rec.channels)  # the recording's order, not completion's
    assert two.to_dict() == one.to_dict()
    progress: list[tuple[int, str]] = []
    analyze(rec, config=cfg, workers=2, progress=lambda i, n, name: progress.append((i, name)))
    assert progress == [(i + 1, name) for i, name in enumerate(rec.channels)]


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_workers_must_be_a_positive_integer(bad):
    rec, _ = car_recording(CarVehicle(), speed_kmh=200.0, duration_s=0.5, fs=2_000.0, seed=1)
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        analyze(rec, workers=bad)
