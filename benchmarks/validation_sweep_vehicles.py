"""Robustness sweep outside the car grid: vehicles, wheel radii, speed profiles, speed and gain errors.

Whole cars from the independent generator ``tests/validation/independent_car.py``
analysed by ``polywheel.detect.analyze`` (shipped calibration, defaults, the
car's geometry not given) and scored like ``tests/validation/car_grid.py``.
Conditions the grid does not hold:

1. wheels of different radii within one car (all new 0.46 m, all worn 0.43 m,
   one bogie 0.44 m and the other 0.41 m) with the per-channel radii given, and
   with only a nominal radius given (an order is then off by the radius ratio);
2. unsprung mass 500 / 2000 kg, pad stiffness 20e6 / 300e6 N/m, wheel radius
   0.39 / 0.50 m;
3. speed ramps in the record (+25 %, -25 %, stop-and-go above ~10 km/h) with
   the speed channel given and with only the mean speed;
4. the speed given 2 % and 5 % high;
5. one channel with a gain 10x high, 10x low, or its polarity inverted.

Each condition runs the same set of cars (one per preset: a round car, a car
with one polygonised wheel, a car with several). Prints per condition: wheel
F1, round cars with an order, misses / extras, median |amplitude error|, the
warnings shown (shortened, with counts) and any exception. Seeded.

Usage::

    python benchmarks/validation_sweep_vehicles.py
    python benchmarks/validation_sweep_vehicles.py --only radii   # conditions whose name contains it
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import traceback
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.validation.car_grid import Score, polygon_mm, reported, score  # noqa: E402
from tests.validation.independent_car import (  # noqa: E402
    HIDDEN,
    HIGH_SPEED,
    INTERCITY,
    METRO,
    WHEELS,
    CarVehicle,
    car_recording,
)

DURATION_S = 4.0
FS = 10_000.0
#: (vehicle, speed km/h) of the sweep's cars, one per preset.
CARS: tuple[tuple[CarVehicle, float], ...] = ((METRO, 60.0), (INTERCITY, 150.0), (HIGH_SPEED, 260.0),
                                               (HIDDEN, 130.0))


def _polygons(kind: str, ci: int) -> dict[str, dict[int, float]]:
    if kind == "round":
        return {}
    if kind == "single":
        n = (7, 19, 4, 27)[ci]
        return {WHEELS[(3 * ci + 1) % 8]: {n: polygon_mm(n)}}
    ns = (3 + ci, 12 + 2 * ci, 22 + ci)
    return {"1R": {ns[0]: polygon_mm(ns[0])}, "3L": {ns[1]: polygon_mm(ns[1])}, "4R": {ns[2]: polygon_mm(ns[2])}}


KINDS = ("round", "single", "several")


@dataclasses.dataclass
class Condition:
    """One sweep condition: how a car's vehicle, speed, radii and recording are altered."""

    name: str
    vehicle: Callable[[CarVehicle], CarVehicle] = lambda v: v
    radii: Callable[[CarVehicle], dict[str, float]] = lambda v: {}
    speed: Callable[[float], Any] = lambda v: v
    speed_channel: bool = True
    gains: dict[str, float] = dataclasses.field(default_factory=dict)
    alter: Callable[[Any, CarVehicle], Any] | None = None  # the recording as handed to analyze


def _bogies(r1: float, r2: float) -> Callable[[CarVehicle], dict[str, float]]:
    return lambda v: {w: (r1 if int(w[0]) <= 2 else r2) for w in WHEELS}


def _all(r: float) -> Callable[[CarVehicle], dict[str, float]]:
    return lambda v: {w: r for w in WHEELS}


def _nominal_radius(rec: Any, veh: CarVehicle) -> Any:
    return dataclasses.replace(rec, wheel_radius=veh.wheel_radius)


def _speed_scale(k: float) -> Callable[[Any, CarVehicle], Any]:
    def alter(rec: Any, veh: CarVehicle) -> Any:
        return dataclasses.replace(rec, speed=rec.speed * k)
    return alter


def _ramp(a: float, b: float) -> Callable[[float], Any]:
    return lambda v: ((0.0, a * v), (DURATION_S, b * v))


def _stop_go(v: float) -> Any:
    lo = max(12.0, 0.3 * v)
    return ((0.0, v), (1.5, lo), (2.5, lo), (DURATION_S, v))


def _mass(m: float) -> Callable[[CarVehicle], CarVehicle]:
    return lambda v: dataclasses.replace(v, unsprung_mass=m)


def _pad(k: float) -> Callable[[CarVehicle], CarVehicle]:
    return lambda v: dataclasses.replace(v, pad_stiffness=k)


def _radius(r: float) -> Callable[[CarVehicle], CarVehicle]:
    return lambda v: dataclasses.replace(v, wheel_radius=r)


CONDITIONS: tuple[Condition, ...] = (
    Condition("baseline"),
    Condition("radii all 0.46 given", radii=_all(0.46)),
    Condition("radii all 0.43 given", radii=_all(0.43)),
    Condition("radii bogies 0.44/0.41 given", radii=_bogies(0.44, 0.41)),
    Condition("radii bogies 0.44/0.41 nominal", radii=_bogies(0.44, 0.41),
              alter=lambda rec, v: dataclasses.replace(rec, wheel_radius=0.44)),
    Condition("radii all 0.43 nominal 0.46", radii=_all(0.43),
              alter=lambda rec, v: dataclasses.replace(rec, wheel_radius=0.46)),
    Condition("unsprung 500 kg", vehicle=_mass(500.0)),
    Condition("unsprung 2000 kg", vehicle=_mass(2000.0)),
    Condition("pad 20e6 N/m", vehicle=_pad(20e6)),
    Condition("pad 300e6 N/m", vehicle=_pad(300e6)),
    Condition("wheel radius 0.39", vehicle=_radius(0.39)),
    Condition("wheel radius 0.50", vehicle=_radius(0.50)),
    Condition("accelerate +25% channel", speed=_ramp(1.0, 1.25)),
    Condition("brake -25% channel", speed=_ramp(1.0, 0.75)),
    Condition("stop-and-go channel", speed=_stop_go),
    Condition("accelerate +25% mean only", speed=_ramp(1.0, 1.25), speed_channel=False),
    Condition("brake -25% mean only", speed=_ramp(1.0, 0.75), speed_channel=False),
    Condition("stop-and-go mean only", speed=_stop_go, speed_channel=False),
    Condition("speed +2%", alter=_speed_scale(1.02)),
    Condition("speed +5%", alter=_speed_scale(1.05)),
    Condition("speed -5%", alter=_speed_scale(0.95)),
    Condition("gain 2L x10", gains={"2L": 10.0}),
    Condition("gain 2L x0.1", gains={"2L": 0.1}),
    Condition("polarity 3R inverted", gains={"3R": -1.0}),
)


def _short(w: str) -> str:
    w = " ".join(str(w).split())
    return w[:110] + ("..." if len(w) > 110 else "")


def run_condition(cond: Condition, cfg: Any) -> dict[str, Any]:
    """Analyse every car of ``cond``; the scores, warnings and exceptions."""
    from polywheel.detect import analyze

    total = Score()
    round_cars = round_bad = 0
    warnings: Counter[str] = Counter()
    errors: list[str] = []
    fails: list[str] = []
    for ci, (base, kmh) in enumerate(CARS):
        veh = cond.vehicle(base)
        radii = cond.radii(veh)
        for ki, kind in enumerate(KINDS):
            seed = 7100 + 10 * ci + ki
            label = f"{veh.name} {kmh:g} km/h {kind}"
            try:
                rec, truth = car_recording(veh, speed_kmh=cond.speed(kmh), duration_s=DURATION_S, fs=FS,
                                           polygons=_polygons(kind, ci), radii=radii, gains=cond.gains,
                                           speed_channel=cond.speed_channel, seed=seed)
                if cond.alter is not None:
                    rec = cond.alter(rec, veh)
                findings = analyze(rec, config=cfg)
            except Exception as exc:  # a traceback on a valid recording is a bug: report it
                errors.append(f"{label}: {type(exc).__name__}: {exc}")
                traceback.print_exc()
                continue
            sc = score(reported(findings), truth)
            total.add(sc)
            if kind == "round":
                round_cars += 1
                round_bad += bool(sc.fp)
            if sc.fn or sc.fp:
                fails.append(f"{label}: missed {sc.missed} extra {sc.extra}")
            shown = list(findings.warnings) + [f"[ch] {w}" for ch in findings.channels for w in ch.warnings]
            for w in dict.fromkeys(_short(x) for x in shown):
                warnings[w] += 1
    return {"score": total, "round": (round_bad, round_cars), "warnings": warnings, "errors": errors,
            "fails": fails}


def main(argv: list[str] | None = None) -> int:
    from polywheel.detect import AnalysisConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="run only the conditions whose name contains this")
    args = ap.parse_args(argv)
    cfg = AnalysisConfig(tf_picture=False)
    t0 = time.perf_counter()
    rows = []
    for cond in CONDITIONS:
        if args.only and args.only not in cond.name:
            continue
        res = run_condition(cond, cfg)
        sc = res["score"]
        amp = f"{float(np.median(np.abs(sc.amplitude_db))):4.1f}" if sc.amplitude_db else "  -"
        row = (f"| {cond.name} | {sc.f1:.3f} | {res['round'][0]}/{res['round'][1]} | {sc.fn} / {sc.fp} | "
               f"{amp} | {len(res['errors'])} |")
        rows.append(row)
        print(row, flush=True)
        for f in res["fails"]:
            print(f"    fail: {f}")
        for w, c in res["warnings"].most_common():
            print(f"    warn x{c}: {w}")
        for e in res["errors"]:
            print(f"    EXCEPTION: {e}")
    print("\n| condition | wheel F1 | round cars with an order | missed / extra | median abs amp err dB | exceptions |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))
    print(f"\n{len(rows)} conditions x {len(CARS) * len(KINDS)} cars, {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
