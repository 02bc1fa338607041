"""The whole-car independent grid: cases, their recordings, and how a result is scored.

Shared by ``benchmarks/validation_car_grid.py`` (the whole grid, printed) and
``tests/validation/test_unseen_car.py`` (issue 13's check on a subset).

A case is one car of a preset at one speed with one polygon condition; the
analysis is blind to the car's geometry (no ``wheelbase_m`` /
``bogie_distance_m`` / ``fastener_spacing_m`` in the metadata) and uses the
shipped calibration. Scoring: a (wheel, order) reported on its wheel is a hit,
any other reported (wheel, order) a false alarm; at axle level a hit is the
order reported on either wheel of its axle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .independent_car import (
    HIDDEN,
    HIGH_SPEED,
    INTERCITY,
    METRO,
    PRESETS,
    WHEELS,
    CarTruth,
    car_recording,
)

#: Speeds (km/h) per preset: the service range of each vehicle.
SPEEDS: dict[str, tuple[float, ...]] = {
    "metro": (40.0, 65.0, 90.0),
    "intercity": (120.0, 160.0, 200.0),
    "high-speed": (200.0, 275.0, 350.0),
    "hidden": (90.0, 160.0, 250.0),
}
VEHICLES = (METRO, INTERCITY, HIGH_SPEED, HIDDEN)
KINDS = ("round", "round+hum", "round+corrugation", "round+corrugation-stretch", "round+axle4-leading",
         "single", "single", "single", "several", "worn-radius", "varying-speed", "hum", "corrugation-stretch",
         "axle4-leading")
ROUND_KINDS = {k for k in KINDS if k.startswith("round")}
DURATION_S = 4.0
FS = 10_000.0
CORRUGATION_MM = 0.01


def polygon_mm(order: int) -> float:
    """The polygon amplitude used for ``order`` (mm): eccentricity-sized at the lowest orders."""
    return 0.08 if order <= 3 else 0.05 if order <= 10 else 0.03 if order <= 25 else 0.02


@dataclass(frozen=True)
class CarCase:
    """One car of the grid."""

    vehicle: str
    speed_kmh: float
    kind: str
    polygons: tuple[tuple[str, int, float], ...] = ()  # (wheel, order, mm)
    radii: tuple[tuple[str, float], ...] = ()
    corrugation: tuple[tuple[str, tuple[float, ...]], ...] = ()
    hum: bool = False
    leading_axle: int = 1
    speed_ramp: float = 0.0  # the speed goes from (1 - ramp) to (1 + ramp) times speed_kmh
    seed: int = 0

    @property
    def label(self) -> str:
        poly = ", ".join(f"{w}:{n}@{mm:g}" for w, n, mm in self.polygons) or "round"
        return f"{self.vehicle} {self.speed_kmh:g} km/h {self.kind} [{poly}]"


def grid_cases(quick: bool = False) -> list[CarCase]:
    """The grid (deterministic). ``quick``: the middle speed of each preset only."""
    orders = list(np.random.default_rng(13).permutation(np.arange(1, 36)))  # every order 1-35, spread
    cases: list[CarCase] = []
    g = 0
    for veh in VEHICLES:
        speeds = SPEEDS[veh.name]
        for si, speed in enumerate(speeds):
            if quick and si != 1:
                g += 1
                continue
            run_m = speed / 3.6 * DURATION_S
            lam = 2 * math.pi * veh.wheel_radius / (14 + g % 8)  # corrugation exactly on an integer order
            stretch = (lam, CORRUGATION_MM, 0.35 * run_m, 0.35 * run_m + 0.3 * run_m)
            n_single = 0
            for ki, kind in enumerate(KINDS):
                seed = 1000 * g + ki
                wheel = WHEELS[(g + ki) % 8]
                kw: dict[str, Any] = {"vehicle": veh.name, "speed_kmh": speed, "kind": kind, "seed": seed}
                if kind == "round+hum":
                    kw["hum"] = True
                elif kind == "round+corrugation":
                    kw["corrugation"] = (("L", (lam, CORRUGATION_MM)),)
                elif kind == "round+corrugation-stretch":
                    kw["corrugation"] = (("R", stretch),)
                elif kind == "round+axle4-leading":
                    kw["leading_axle"] = 4
                elif kind == "single":
                    n = int(orders[(3 * g + n_single) % 35])
                    n_single += 1
                    kw["polygons"] = ((wheel, n, polygon_mm(n)),)
                elif kind == "several":
                    ns = (2 + g % 5, 14 + g % 7, 21 + g % 4, 8 + g % 6)
                    kw["polygons"] = (("1L", ns[0], polygon_mm(ns[0])), ("2R", ns[1], polygon_mm(ns[1])),
                                      ("4L", ns[2], polygon_mm(ns[2])), ("4L", ns[3], polygon_mm(ns[3])))
                elif kind == "worn-radius":
                    n = 5 + (7 * g) % 20
                    worn = round(veh.wheel_radius - 0.035, 4)
                    kw["polygons"] = (("3R", n, polygon_mm(n)),)
                    kw["radii"] = (("3L", worn), ("3R", worn))
                elif kind == "varying-speed":
                    n = 4 + (5 * g) % 22
                    kw["polygons"] = (("2L", n, polygon_mm(n)),)
                    kw["speed_ramp"] = 0.1
                elif kind == "hum":
                    n = 3 + (11 * g) % 23
                    kw["polygons"] = (("1R", n, polygon_mm(n)),)
                    kw["hum"] = True
                elif kind == "corrugation-stretch":
                    n = 6 + (3 * g) % 19
                    kw["polygons"] = (("4R", n, polygon_mm(n)),)
                    kw["corrugation"] = (("R", stretch),)
                elif kind == "axle4-leading":
                    n = 2 + (9 * g) % 24
                    kw["polygons"] = (("1L", n, polygon_mm(n)),)
                    kw["leading_axle"] = 4
                cases.append(CarCase(**kw))
            g += 1
    return cases


def build(case: CarCase) -> tuple[Any, CarTruth]:
    """The case's recording and truth."""
    veh = PRESETS[case.vehicle]
    if case.leading_axle != veh.leading_axle:
        veh = veh.replace(leading_axle=case.leading_axle)
    polygons: dict[str, dict[int, float]] = {}
    for w, n, mm in case.polygons:
        polygons.setdefault(w, {})[n] = mm
    speed: Any = case.speed_kmh
    if case.speed_ramp:
        lo, hi = case.speed_kmh * (1 - case.speed_ramp), case.speed_kmh * (1 + case.speed_ramp)
        speed = ((0.0, lo), (DURATION_S, hi))
    return car_recording(veh, speed_kmh=speed, duration_s=DURATION_S, fs=FS, polygons=polygons,
                         radii=dict(case.radii), corrugation=dict(case.corrugation), hum=case.hum, seed=case.seed)


@dataclass
class Score:
    """Hits, misses and false alarms of one analysis (wheel level and axle level)."""

    tp: int = 0
    fn: int = 0
    fp: int = 0
    axle_tp: int = 0
    axle_fn: int = 0
    axle_fp: int = 0
    amplitude_db: list[float] = field(default_factory=list)
    missed: list[str] = field(default_factory=list)
    extra: list[str] = field(default_factory=list)

    def add(self, other: Score) -> None:
        for name in ("tp", "fn", "fp", "axle_tp", "axle_fn", "axle_fp"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.amplitude_db += other.amplitude_db
        self.missed += other.missed
        self.extra += other.extra

    @staticmethod
    def _f1(tp: int, fn: int, fp: int) -> float:
        return 1.0 if tp + fn + fp == 0 else 2 * tp / (2 * tp + fn + fp)

    @property
    def f1(self) -> float:
        """Wheel-level F1."""
        return self._f1(self.tp, self.fn, self.fp)

    @property
    def axle_f1(self) -> float:
        """Axle-level F1."""
        return self._f1(self.axle_tp, self.axle_fn, self.axle_fp)


def reported(findings: Any) -> dict[str, dict[int, float]]:
    """Wheel label -> order -> amplitude (mm) of every reported order."""
    out: dict[str, dict[int, float]] = {}
    for ch in findings.channels:
        label = ch.channel.removeprefix("axlebox_")
        for o in ch.orders:
            out.setdefault(label, {})[int(o.order)] = float(o.amplitude_mm)
    return out


def score(found: dict[str, dict[int, float]], truth: CarTruth, analysed: list[str] | None = None) -> Score:
    """Score ``found`` (see :func:`reported`) against ``truth`` on the ``analysed`` wheels (default all)."""
    wheels = list(WHEELS) if analysed is None else analysed
    sc = Score()
    for w in wheels:
        want = truth.wheels.get(w, {})
        got = found.get(w, {})
        for n, line in want.items():
            if n in got:
                sc.tp += 1
                sc.amplitude_db.append(20 * math.log10(max(got[n], 1e-9) / line.mm))
            else:
                sc.fn += 1
                sc.missed.append(f"{w}:{n}")
        for n, mm in got.items():
            if n not in want:
                sc.fp += 1
                sc.extra.append(f"{w}:{n} ({mm:.3f} mm)")
    for axle in sorted({int(w[0]) for w in wheels}):
        on = [w for w in wheels if int(w[0]) == axle]
        want_a = {n for w in on for n in truth.wheels.get(w, {})}
        got_a = {n for w in on for n in found.get(w, {})}
        sc.axle_tp += len(want_a & got_a)
        sc.axle_fn += len(want_a - got_a)
        sc.axle_fp += len(got_a - want_a)
    return sc


def analyse_case(case: CarCase, *, single_channels: bool = False, config: Any = None) -> tuple[Score, Score | None]:
    """Score the whole-car analysis of ``case`` and, with ``single_channels``, each channel analysed alone."""
    from polywheel.detect import AnalysisConfig, analyze

    cfg = AnalysisConfig(tf_picture=False) if config is None else config
    rec, truth = build(case)
    whole = score(reported(analyze(rec, config=cfg)), truth)
    if not single_channels:
        return whole, None
    alone: dict[str, dict[int, float]] = {}
    for w in WHEELS:
        alone.update(reported(analyze(rec.select([f"axlebox_{w}"]), config=cfg)))
    return whole, score(alone, truth)
