"""A track line on a car whose wheels are worn to unequal radii (issue 22, worn wheel radii).

A corrugation of wavelength ``L`` is at order ``2 pi R_j / L`` on wheel ``j``: with the wheels of a
car a few tenths of a mm to 1.7 mm apart, the rail's boxes read it at orders up to 0.1 apart, and a
line read at one order on each drifts in phase by ``2 pi dn N`` over the ``N`` revolutions of the
record. ``track_fixed`` compares the boxes' phases; read at one order, it no longer saw the track's
signature and the corrugation was stated on the rail's wheels. Both cars are round (no polygon is put
in) and carry a whole-record corrugation on an integer order of their nominal radius, on rail L; the
radii are those ``benchmarks/attribution_families.py collect --radius-spread-mm 2`` draws for
simulator car 0 and modal car 45 (nominal + uniform(-1, +1) mm per wheel).
"""

from __future__ import annotations

import math

import numpy as np

from polywheel.detect import AnalysisConfig, analyze

CFG = AnalysisConfig(tf_picture=False)
WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")


def corrugated_worn_car(speed_kmh: float, order: int, seed: int, radii_mm: tuple[float, ...]):
    """The simulator for 2 s: a round car on wheels of ``radii_mm`` (in ``WHEELS`` order), both rails
    corrugated over the whole record at ``order`` of the nominal 0.46 m wheel."""
    from polywheel.dynamics import Scenario, simulate
    from polywheel.excitation.track import Corrugation

    sc = Scenario(speed_kmh=speed_kmh, duration=2.0, track_irregularity="chinese", noise_rms=0.5, seed=seed,
                  corrugation=Corrugation(wavelength=2 * math.pi * 0.46 / order, amplitude=0.01e-3, start=-100.0,
                                          length=1e4),
                  wheel_radii={w: r * 1e-3 for w, r in zip(WHEELS, radii_mm, strict=True)})
    return simulate(sc)


def _track_named(f, order: int) -> tuple[dict[str, list[int]], list[str]]:
    """(orders stated near ``order`` per box, the boxes whose line there is excluded as the track's)."""
    stated = {c.channel[-2:]: [int(o.order) for o in c.orders if abs(o.order - order) <= 1] for c in f.channels}
    named = [c.channel[-2:] for c in f.channels
             if any(e.rule == "track_fixed" and e.order_estimate is not None and abs(e.order_estimate - order) < 0.5
                    for e in c.excluded)]
    return {k: v for k, v in stated.items() if v}, named


def test_corrugation_on_worn_wheels_two_axles_of_a_rail():
    """Simulator, 88.5 km/h, order 24 of 0.46 m: each bogie's axle pair of a rail is the track's (the pair test)."""
    radii_mm = (460.957, 460.391, 459.215, 459.866, 460.688, 459.381, 459.471, 459.446)
    f = analyze(corrugated_worn_car(88.5, 24, 35520358, radii_mm), config=CFG)
    stated, named = _track_named(f, 24)
    assert not stated, stated
    assert {"1L", "2L", "3L", "4L"} <= set(named), named


def test_corrugation_on_worn_wheels_measured_positions():
    """Modal car, 287.9 km/h, order 13 of its nominal radius: the L rail's four boxes in phase (measured positions)."""
    from tests.validation.modal_car import modal_car_recording, random_car

    car = random_car(np.random.default_rng(1387112151))
    radii_mm = (411.712, 410.692, 411.109, 411.473, 410.864, 411.401, 412.298, 410.574)
    assert abs(car.wheel_radius - 0.411558) < 1e-6  # the nominal these radii were drawn about
    rec, truth = modal_car_recording(car, speed_kmh=287.9, duration_s=2.0,
                                     corrugation={"L": (2 * math.pi * car.wheel_radius / 13, 0.01)}, hum=False,
                                     seed=1387112151,
                                     radii={w: r * 1e-3 for w, r in zip(WHEELS, radii_mm, strict=True)})
    assert not truth.wheels  # a round car
    f = analyze(rec, config=CFG)
    stated, named = _track_named(f, 13)
    assert not stated, stated
    assert set(named) == {"1L", "2L", "3L", "4L"}, named
