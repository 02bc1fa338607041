"""How wrong is an amplitude read with the shipped calibration on a vehicle it was not built for?

Measures the error ``20 log10(found / true)`` (dB) of ``polywheel.detect.analyze``'s
``amplitude_mm`` with the shipped calibration (the seed's Table 1 vehicle on its
slab track, tabled over orders 1-40 and 30-400 km/h) on recordings of *other*
vehicles and tracks:

- ``indep``: the independent receptance-model generator of
  ``tests/validation/independent.py`` (no ``polywheel.dynamics``), with
  ``TrackVehicle`` variants drawn at random (seeded): unsprung mass 500-1400 kg,
  linearised Hertz stiffness 0.7-2.8 GN/m, pad stiffness 25-200 MN/m, pad damping
  30-120 kN s/m, CHN60 or UIC54 rail; plus the nominal vehicle (the same vehicle
  type in another model);
- ``sim``: our simulator (``model="wheelset"``) with other ``polywheel.params``:
  wheelset mass +-30 %, axle box 80 kg, fastener stiffness x0.5 / x2, conical tread;
- ``car``: whole 8-channel cars of ``tests/validation/independent_car.py``
  (presets METRO, INTERCITY, HIGH_SPEED, HIDDEN at speeds of their service), one
  single-order polygon on every wheel.

One single-order polygon of 0.03 mm per record (per wheel for the cars), orders
3-34; each vehicle x order draws its speed alternately from the metro band
40-140 km/h and the high-speed band 150-400 km/h, both inside the table. Prints
the quantiles of |error| (68 %, 95 %), the RMS error, the median signed error and
the worst, overall, per speed band and per order band x speed band, as Markdown.

Usage::

    python benchmarks/amplitude_uncertainty.py            # ~330 amplitudes (~10 min on 2 busy cores)
    python benchmarks/amplitude_uncertainty.py --quick    # about a third of them
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.validation.independent import DEFAULT_TV, TrackVehicle, generate, recording  # noqa: E402
from tests.validation.independent_car import HIDDEN, HIGH_SPEED, INTERCITY, METRO, car_recording  # noqa: E402

from polywheel.detect import AnalysisConfig, analyze  # noqa: E402

CFG = AnalysisConfig(tf_picture=False)
AMP_MM = 0.03
ORDERS = (3, 6, 10, 14, 18, 22, 26, 30, 34)
SPEED_BANDS: dict[str, tuple[float, float]] = {"metro 40-140 km/h": (40.0, 140.0),
                                               "high 150-400 km/h": (150.0, 400.0)}
ORDER_BANDS = ((1, 8), (9, 17), (18, 25), (26, 40))
MIN_REVOLUTIONS = 10.0  # record length at low speed (the low orders need ~8 revolutions)
UIC54 = (54.77, 2.059e11 * 2.346e-5)  # kg/m, EI N m^2
CHN60 = (DEFAULT_TV.rail_mass, DEFAULT_TV.rail_ei)
#: car presets and the speeds (km/h) they run at: their services, all inside the table
CARS = ((METRO, (45.0, 70.0, 90.0)), (INTERCITY, (120.0, 160.0, 200.0)),
        (HIGH_SPEED, (220.0, 280.0, 340.0)), (HIDDEN, (100.0, 170.0, 250.0)))
WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")

Case = tuple[str, int, float, "float | None"]


def _loguniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def random_vehicle(rng: np.random.Generator) -> TrackVehicle:
    """A vehicle and track the shipped calibration was not built for."""
    rail_mass, rail_ei = CHN60 if rng.uniform() < 0.5 else UIC54
    return TrackVehicle(
        unsprung_mass=_loguniform(rng, 500.0, 1400.0),
        hertz_stiffness=_loguniform(rng, 0.7e9, 2.8e9),
        pad_stiffness=_loguniform(rng, 25e6, 200e6),
        pad_damping=_loguniform(rng, 30e3, 120e3),
        rail_mass=rail_mass,
        rail_ei=rail_ei,
    )


def _error_db(findings, order: int, true_mm: float, channel: int = 0) -> float | None:
    for o in findings.channels[channel].orders:
        if o.order == order and o.amplitude_mm > 0:
            return 20.0 * math.log10(o.amplitude_mm / true_mm)
    return None


def _speed(rng: np.random.Generator, k: int) -> float:
    """Alternately from the metro and the high-speed band."""
    lo, hi = list(SPEED_BANDS.values())[k % 2]
    return float(rng.uniform(lo, hi))


def _duration(speed_kmh: float, radius: float = 0.46, floor: float = 2.0) -> float:
    return max(floor, MIN_REVOLUTIONS * 2.0 * math.pi * radius / (speed_kmh / 3.6))


def indep_cases(n_vehicles: int, seed: int, nominal: bool = False) -> Iterator[Case]:
    """``(label, order, speed, error dB or None)`` for ``n_vehicles`` vehicles x the orders."""
    rng = np.random.default_rng(seed)
    for k in range(n_vehicles):
        tv = DEFAULT_TV if nominal else random_vehicle(rng)
        for i, n in enumerate(ORDERS):
            v = _speed(rng, k + i)
            sig = generate(polygon_mm={n: AMP_MM}, speed_kmh=v, duration=_duration(v), seed=seed + 100 * k + n,
                           tv=tv)
            f = analyze(recording(sig), config=CFG)
            yield f"vehicle {k}", n, v, _error_db(f, n, AMP_MM)


def sim_cases(seed: int, quick: bool) -> Iterator[Case]:
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import ContactParams, Harmonic, ParameterSet, TrackParams, VehicleParams

    base = VehicleParams()
    variants = {
        "wheelset mass -30 %": ParameterSet(vehicle=VehicleParams(wheelset_mass=0.7 * base.wheelset_mass)),
        "wheelset mass +30 %, box 80 kg": ParameterSet(
            vehicle=VehicleParams(wheelset_mass=1.3 * base.wheelset_mass, axlebox_mass=80.0)),
        "fastener stiffness x0.5": ParameterSet(track=TrackParams(fastener_stiffness=25e6)),
        "fastener stiffness x2": ParameterSet(track=TrackParams(fastener_stiffness=100e6)),
        "conical tread": ParameterSet(contact=ContactParams(tread="conical")),
    }
    rng = np.random.default_rng(seed)
    orders = ORDERS[::2] if quick else ORDERS
    for j, (name, params) in enumerate(variants.items()):
        for i, n in enumerate(orders):
            v = _speed(rng, j + i)
            rec = simulate(Scenario(speed_kmh=v, duration=_duration(v, floor=1.5), model="wheelset", noise_rms=0.5,
                                    seed=seed + n, polygons={"1L": (Harmonic(n, AMP_MM * 1e-3, phase=0.7 * n),)},
                                    params=params))
            f = analyze(rec, config=CFG)
            yield name, n, v, _error_db(f, n, AMP_MM)


def car_cases(seed: int, quick: bool) -> Iterator[Case]:
    """Whole cars, one single-order polygon per wheel (orders drawn from :data:`ORDERS`, all different)."""
    rng = np.random.default_rng(seed)
    for vehicle, speeds in CARS:
        for j, v in enumerate(speeds[1:2] if quick else speeds):
            orders = rng.choice(ORDERS, size=len(WHEELS), replace=False)
            polygons = {w: {int(n): AMP_MM} for w, n in zip(WHEELS, orders, strict=True)}
            rec, truth = car_recording(vehicle, speed_kmh=v, duration_s=_duration(v, vehicle.wheel_radius, 4.0),
                                       polygons=polygons, hum=True, seed=seed + 10 * j)
            f = analyze(rec, config=CFG)
            found = {ch.channel.removeprefix("axlebox_"): ch for ch in f.channels}
            for w in WHEELS:
                n = int(next(iter(truth.wheels[w])))
                mm = truth.wheels[w][n].mm
                ch = found.get(w)
                hit = None if ch is None else next((o for o in ch.orders if o.order == n and o.amplitude_mm > 0),
                                                   None)
                yield f"{vehicle.name} {v:.0f} km/h {w}", n, v, (None if hit is None
                                                                 else 20.0 * math.log10(hit.amplitude_mm / mm))


def summary(errors: list[float]) -> dict[str, float]:
    e = np.asarray(errors, dtype=float)
    a = np.abs(e)
    return {
        "n": float(e.size),
        "q68": float(np.quantile(a, 0.68)),
        "q95": float(np.quantile(a, 0.95)),
        "rms": float(np.sqrt(np.mean(e**2))),
        "median": float(np.median(e)),
        "worst": float(e[np.argmax(a)]),
    }


def row(name: str, cases: list[Case]) -> str:
    errors = [e for *_, e in cases if e is not None]
    missed = sum(e is None for *_, e in cases)
    if not errors:
        return f"| {name} | 0 | {missed} | - | - | - | - | - |"
    s = summary(errors)
    return (f"| {name} | {int(s['n'])} | {missed} | {s['q68']:.1f} | {s['q95']:.1f} | {s['rms']:.1f} | "
            f"{s['median']:+.1f} | {s['worst']:+.1f} |")


def _in_band(v: float, band: tuple[float, float]) -> bool:
    return band[0] <= v <= band[1]


HEADER = ("| {} | found | missed | 68 % of abs err (dB) | 95 % | RMS | median signed | worst |\n"
          "|---|---|---|---|---|---|---|---|")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-sim", action="store_true", help="without the simulator variants")
    ap.add_argument("--no-car", action="store_true", help="without the whole cars")
    args = ap.parse_args(argv)
    t0 = time.time()
    n_veh = 6 if args.quick else 16
    groups: dict[str, list[Case]] = {
        "indep: nominal vehicle (another model of it)": list(indep_cases(2, 7, nominal=True)),
        "indep: other vehicles and tracks": list(indep_cases(n_veh, 11)),
    }
    print(f"indep done {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    if not args.no_sim:
        groups["sim: other polywheel.params"] = list(sim_cases(31, args.quick))
        print(f"sim done {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    if not args.no_car:
        groups["car: METRO/INTERCITY/HIGH_SPEED/HIDDEN"] = list(car_cases(41, args.quick))
        print(f"car done {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    unseen = [c for g, cases in groups.items() if not g.startswith("indep: nominal") for c in cases]

    print(f"amplitude put in: {AMP_MM} mm; error = 20 log10(found / true) dB; shipped calibration\n")
    print(HEADER.format("records"))
    for name, cases in groups.items():
        for band, rng in SPEED_BANDS.items():
            print(row(f"{name}, {band}", [c for c in cases if _in_band(c[2], rng)]), flush=True)
    print("\nunseen vehicles (all but the nominal), by speed band:\n")
    print(HEADER.format("speeds"))
    print(row("all", unseen))
    for band, rng in SPEED_BANDS.items():
        print(row(band, [c for c in unseen if _in_band(c[2], rng)]))
    print("\nunseen vehicles by order band, all speeds and per speed band:\n")
    print(HEADER.format("orders"))
    for lo, hi in ORDER_BANDS:
        sel = [c for c in unseen if lo <= c[1] <= hi]
        print(row(f"{lo}-{hi}", sel))
        for band, rng in SPEED_BANDS.items():
            print(row(f"{lo}-{hi}, {band}", [c for c in sel if _in_band(c[2], rng)]))
    s = summary([e for *_, e in unseen if e is not None])
    print(f"\nALL UNSEEN: q68 {s['q68']:.2f} dB, q95 {s['q95']:.2f} dB, rms {s['rms']:.2f} dB, n {int(s['n'])}, "
          f"missed {sum(e is None for *_, e in unseen)}")
    print(f"\n{time.time() - t0:.0f} s wall")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
