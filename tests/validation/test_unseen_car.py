"""Issue 13's check on whole cars from the independent generator (no ``polywheel.dynamics``).

"On the whole-car independent grid: wheel-level F1 >= 0.97 and no order on a
round-wheel car" - here on a fixed subset of ``car_grid.grid_cases`` (every
preset at its middle speed, the conditions that matter most), the whole grid
under ``slow``. The analysis is blind to the car's geometry and uses the
shipped calibration. Truth is what the generator put in.
"""

from __future__ import annotations

import math

import pytest

from polywheel.detect import AnalysisConfig, analyze

from .car_grid import ROUND_KINDS, Score, analyse_case, grid_cases
from .independent_car import POLYWHEEL_DEFAULT, car_recording

CFG = AnalysisConfig(tf_picture=False)
SUBSET_KINDS = ("round", "round+corrugation", "round+axle4-leading", "several", "worn-radius", "varying-speed")


def _subset():
    cases = grid_cases(quick=True)
    out = [c for c in cases if c.kind in SUBSET_KINDS]
    firsts = {}
    for c in cases:  # the first one-wheel case of each preset
        if c.kind == "single":
            firsts.setdefault(c.vehicle, c)
    return out + list(firsts.values())


def _check(cases) -> None:
    total = Score()
    round_bad, failures = [], []
    for case in cases:
        sc, _ = analyse_case(case, config=CFG)
        total.add(sc)
        if case.kind in ROUND_KINDS and sc.fp:
            round_bad.append(case.label)
        if sc.fn or sc.fp:
            failures.append(f"{case.label}: missed {sc.missed}, extra {sc.extra}")
    assert total.f1 >= 0.97 and not round_bad, (
        f"wheel-level F1 {total.f1:.3f} (hits {total.tp}, missed {total.fn}, extra {total.fp}); "
        f"round cars with an order: {len(round_bad)}; failures: " + "; ".join(failures)
    )


def test_whole_car_grid_subset_f1_and_clean_round_cars():
    _check(_subset())


@pytest.mark.slow
def test_whole_car_grid_f1_and_clean_round_cars():
    _check(grid_cases())


@pytest.mark.parametrize(("order", "speed"), [(28, 250.0), (32, 200.0)])
def test_high_order_polygon_on_polywheels_own_vehicle(order, speed):
    # POLYWHEEL_DEFAULT is polywheel.params' vehicle and track: the shipped calibration applies
    rec, truth = car_recording(POLYWHEEL_DEFAULT, speed_kmh=speed, duration_s=4.0, polygons={"1L": {order: 0.04}},
                               seed=order)
    ch = next(c for c in analyze(rec, config=CFG).channels if c.channel == "axlebox_1L")
    found = {o.order: o.amplitude_mm for o in ch.orders}
    assert order in found, f"order {order} at {speed:g} km/h not found on 1L (found {sorted(found)})"
    assert abs(20 * math.log10(found[order] / truth.wheels["1L"][order].mm)) <= 3.0, found[order]
