"""How wrong is an amplitude read with the shipped calibration on a vehicle it was not built for?

Measures the error ``20 log10(found / true)`` (dB) of ``polywheel.detect.analyze``'s
``amplitude_mm`` with the shipped calibration (the seed's Table 1 vehicle on its
slab track) on recordings of *other* vehicles and tracks:

- ``indep``: the independent receptance-model generator of
  ``tests/validation/independent.py`` (no ``polywheel.dynamics``), with
  ``TrackVehicle`` variants drawn at random (seeded): unsprung mass 500-1400 kg,
  linearised Hertz stiffness 0.7-2.8 GN/m, pad stiffness 25-200 MN/m, pad damping
  30-120 kN s/m, CHN60 or UIC54 rail; plus the nominal vehicle (the same vehicle
  type in another model);
- ``sim``: our simulator (``model="wheelset"``) with other ``polywheel.params``:
  wheelset mass +-30 %, axle box 80 kg, fastener stiffness x0.5 / x2, conical tread.

One single-order polygon of 0.03 mm per record, orders 3-25, speeds drawn inside
the calibration's speeds (150-400 km/h); a second set at 60-140 km/h, outside
them (flat extrapolation), measures how much wider the error gets there per
octave of speed. Prints the quantiles of |error| (68 %, 95 %), the RMS error, the
median signed error and the worst, overall and per order band, as Markdown.

Usage::

    python benchmarks/amplitude_uncertainty.py            # ~150 records (~5 min on 2 busy cores)
    python benchmarks/amplitude_uncertainty.py --quick    # a third of them
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.validation.independent import DEFAULT_TV, TrackVehicle, generate, recording  # noqa: E402

from polywheel.detect import AnalysisConfig, analyze  # noqa: E402

CFG = AnalysisConfig(tf_picture=False)
AMP_MM = 0.03
ORDERS = (3, 6, 10, 14, 18, 22, 25)
UIC54 = (54.77, 2.059e11 * 2.346e-5)  # kg/m, EI N m^2
CHN60 = (DEFAULT_TV.rail_mass, DEFAULT_TV.rail_ei)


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


def _error_db(findings, order: int, true_mm: float) -> float | None:
    for o in findings.channels[0].orders:
        if o.order == order and o.amplitude_mm > 0:
            return 20.0 * math.log10(o.amplitude_mm / true_mm)
    return None


def indep_cases(n_vehicles: int, speeds_kmh: tuple[float, float], seed: int, nominal: bool = False):
    """``(label, order, speed, error dB or None)`` for ``n_vehicles`` vehicles x the orders."""
    rng = np.random.default_rng(seed)
    for k in range(n_vehicles):
        tv = DEFAULT_TV if nominal else random_vehicle(rng)
        for n in ORDERS:
            v = float(rng.uniform(*speeds_kmh))
            sig = generate(polygon_mm={n: AMP_MM}, speed_kmh=v, duration=2.0, seed=seed + 100 * k + n, tv=tv)
            f = analyze(recording(sig), config=CFG)
            yield f"vehicle {k}", n, v, _error_db(f, n, AMP_MM)


def sim_cases(speeds_kmh: tuple[float, float], seed: int, quick: bool):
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
    for name, params in variants.items():
        for n in orders:
            v = float(rng.uniform(*speeds_kmh))
            rec = simulate(Scenario(speed_kmh=v, duration=1.5, model="wheelset", noise_rms=0.5, seed=seed + n,
                                    polygons={"1L": (Harmonic(n, AMP_MM * 1e-3, phase=0.7 * n),)},
                                    params=params))
            f = analyze(rec, config=CFG)
            yield name, n, v, _error_db(f, n, AMP_MM)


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


def row(name: str, errors: list[float], missed: int) -> str:
    if not errors:
        return f"| {name} | 0 | {missed} | - | - | - | - | - |"
    s = summary(errors)
    return (f"| {name} | {int(s['n'])} | {missed} | {s['q68']:.1f} | {s['q95']:.1f} | {s['rms']:.1f} | "
            f"{s['median']:+.1f} | {s['worst']:+.1f} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-sim", action="store_true", help="only the independent generator")
    args = ap.parse_args(argv)
    t0 = time.time()
    n_veh = 6 if args.quick else 16
    inside = (150.0, 400.0)
    outside = (60.0, 140.0)
    groups: dict[str, list[tuple[str, int, float, float | None]]] = {
        "indep: nominal vehicle (another model of it)": list(indep_cases(1, inside, 7, nominal=True)),
        "indep: other vehicles and tracks": list(indep_cases(n_veh, inside, 11)),
    }
    if not args.no_sim:
        groups["sim: other polywheel.params"] = list(sim_cases(inside, 31, args.quick))
    groups["indep: other vehicles, 60-140 km/h (outside)"] = list(indep_cases(n_veh // 2, outside, 53))
    groups["indep: nominal vehicle, 60-140 km/h (outside)"] = list(indep_cases(1, outside, 57, nominal=True))

    print(f"amplitude put in: {AMP_MM} mm; error = 20 log10(found / true) dB; shipped calibration\n")
    print("| records | found | missed | 68 % of abs err (dB) | 95 % | RMS | median signed | worst |")
    print("|---|---|---|---|---|---|---|---|")
    for name, cases in groups.items():
        errs = [e for *_, e in cases if e is not None]
        print(row(name, errs, sum(e is None for *_, e in cases)), flush=True)
    unseen = [e for g in ("indep: other vehicles and tracks", "sim: other polywheel.params")
              for *_, e in groups.get(g, []) if e is not None]
    print("\nunseen vehicles inside the calibration's speeds, by order band:\n")
    print("| orders | found | missed | 68 % | 95 % | RMS | median signed | worst |")
    print("|---|---|---|---|---|---|---|---|")
    for lo, hi in ((1, 8), (9, 17), (18, 30)):
        sel = [(n, e) for g in ("indep: other vehicles and tracks", "sim: other polywheel.params")
               for _, n, _, e in groups.get(g, []) if lo <= n <= hi]
        print(row(f"{lo}-{hi}", [e for _, e in sel if e is not None], sum(e is None for _, e in sel)))
    s_in = summary(unseen)
    print(f"\nALL UNSEEN INSIDE: q68 {s_in['q68']:.2f} dB, q95 {s_in['q95']:.2f} dB, rms {s_in['rms']:.2f} dB, "
          f"n {int(s_in['n'])}")
    # widening outside the speeds: extra error (in quadrature) per octave below 150 km/h
    out = [(v, e) for *_, v, e in groups["indep: other vehicles, 60-140 km/h (outside)"] if e is not None]
    if out:
        octaves = np.array([math.log2(inside[0] / v) for v, _ in out])
        extra2 = np.maximum(np.array([e for _, e in out]) ** 2 - s_in["rms"] ** 2, 0.0)
        per_octave = math.sqrt(float(np.sum(extra2 * octaves**2) / np.sum(octaves**4)))
        print(f"OUTSIDE: rms {summary([e for _, e in out])['rms']:.2f} dB at {np.mean(octaves):.2f} octaves "
              f"below on average; extra (quadrature) {per_octave:.2f} dB per octave")
    print(f"\n{time.time() - t0:.0f} s wall")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
