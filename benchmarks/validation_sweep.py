"""Robustness sweep: ``analyze`` outside the grids' sampling rate, record length and noise level.

The grids (``validation_car_grid.py``) record 4 s at 10 kHz with each preset's
sensor noise. This sweep changes one of them at a time, on whole cars from the
independent generator ``tests/validation/independent_car.py`` (METRO,
INTERCITY, HIGH_SPEED, HIDDEN at the lowest and highest grid speed of each;
per speed a round car and a car with 1-3 polygons of orders 1-35 at the grid's
0.02-0.08 mm) and on a few single wheels from ``tests/validation/independent.py``:

* sampling rate 2 kHz (what a real on-board system delivered), 5, 25.6, 51.2 kHz;
* record length 1.5, 2, 10 s, and 30 s (one preset at one speed);
* sensor noise rms x4 and x10 of the preset's.

Two round and two polygon cars per preset and speed; the expensive conditions
(25.6 / 51.2 kHz, 10 s, 30 s) one of each. The analysis uses the
shipped calibration, default settings and no geometry. Scored like
``tests/validation/car_grid.py``; a polygon line whose order the channel
declares not observable ("orders above N are not observable") and that is not
reported counts as "not judged", not as a miss. Any exception is listed with
its traceback. Seeded and deterministic.

Usage::

    python benchmarks/validation_sweep.py              # every condition
    python benchmarks/validation_sweep.py --only fs2k  # conditions whose name contains fs2k
"""

from __future__ import annotations

import argparse
import re
import sys
import time
import traceback
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.validation.car_grid import SPEEDS, VEHICLES, Score, polygon_mm, reported, score  # noqa: E402
from tests.validation.independent import generate, recording  # noqa: E402
from tests.validation.independent_car import WHEELS, car_recording  # noqa: E402

_NOT_OBSERVABLE = re.compile(r"orders above (\d+) are not observable")


@dataclass(frozen=True)
class Condition:
    """One departure from the grid's recording conditions."""

    name: str
    fs: float = 10_000.0
    duration_s: float = 4.0
    noise_factor: float = 1.0
    cars_per_kind: int = 2  # round cars and polygon cars at each speed
    presets: tuple[str, ...] = ()  # default all
    speeds: tuple[int, ...] = (0, 2)  # indices into the grid's SPEEDS


CONDITIONS = (
    Condition("reference 10 kHz 4 s"),
    Condition("fs2k", fs=2_000.0),
    Condition("fs5k", fs=5_000.0),
    Condition("fs25.6k", fs=25_600.0, cars_per_kind=1),
    Condition("fs51.2k", fs=51_200.0, cars_per_kind=1),
    Condition("1.5 s", duration_s=1.5),
    Condition("2 s", duration_s=2.0),
    Condition("10 s", duration_s=10.0, cars_per_kind=1),
    Condition("30 s", duration_s=30.0, cars_per_kind=1, presets=("intercity",), speeds=(1,)),
    Condition("noise x4", noise_factor=4.0),
    Condition("noise x10", noise_factor=10.0),
)

#: Single-wheel cases (independent.py): (name, fs, duration s, noise factor).
SINGLE = (
    ("single fs2k", 2_000.0, 3.0, 1.0),
    ("single fs51.2k", 51_200.0, 3.0, 1.0),
    ("single 1.5 s", 10_000.0, 1.5, 1.0),
    ("single noise x10", 10_000.0, 3.0, 10.0),
)


def _polygons(rng: np.random.Generator) -> dict[str, dict[int, float]]:
    out: dict[str, dict[int, float]] = {}
    for _ in range(int(rng.integers(1, 4))):
        n = int(rng.integers(1, 36))
        out.setdefault(str(rng.choice(WHEELS)), {})[n] = polygon_mm(n)
    return out


def _not_observable(findings: Any) -> dict[str, int]:
    """Wheel label -> the highest observable order, for channels that declare one."""
    out: dict[str, int] = {}
    for ch in findings.channels:
        for w in ch.warnings:
            m = _NOT_OBSERVABLE.search(w)
            if m:
                out[ch.channel.removeprefix("axlebox_")] = int(m.group(1))
    return out


@dataclass
class Tally:
    """Per condition: the score, the round cars with an order, not-judged lines and exceptions."""

    score: Score
    round_cars: int = 0
    round_bad: int = 0
    not_judged: int = 0
    errors: list[str] = field(default_factory=list)
    seconds: float = 0.0


def _score_with_band(findings: Any, truth_wheels: dict[str, dict[int, Any]], truth: Any) -> tuple[Score, int]:
    """Score, dropping from the truth the lines the channel declares unobservable (and did not report)."""
    found = reported(findings)
    n_obs = _not_observable(findings)
    kept: dict[str, dict[int, Any]] = {}
    not_judged = 0
    for w, lines in truth_wheels.items():
        for n, line in lines.items():
            if w in n_obs and n > n_obs[w] and n not in found.get(w, {}):
                not_judged += 1
            else:
                kept.setdefault(w, {})[n] = line
    truth.wheels = kept
    return score(found, truth), not_judged


def run_car(cond: Condition, veh: Any, speed: float, polygons: dict[str, dict[int, float]], seed: int,
            cfg: Any) -> tuple[Score, int, str]:
    from polywheel.detect import analyze

    v = veh.replace(noise_rms=veh.noise_rms * cond.noise_factor) if cond.noise_factor != 1.0 else veh
    rec, truth = car_recording(v, speed_kmh=speed, duration_s=cond.duration_s, fs=cond.fs, polygons=polygons,
                               seed=seed)
    f = analyze(rec, config=cfg)
    sc, nj = _score_with_band(f, dict(truth.wheels), truth)
    return sc, nj, f"{veh.name} {speed:g} km/h [{polygons or 'round'}]"


def run_single(fs: float, duration: float, noise_factor: float, speed: float, poly: dict[int, float],
               seed: int, cfg: Any) -> tuple[Score, int]:
    from polywheel.detect import analyze

    sig = generate(polygon_mm=poly, speed_kmh=speed, duration=duration, fs=fs, noise_rms=0.5 * noise_factor,
                   seed=seed)
    f = analyze(recording(sig), config=cfg)
    found = {"1L": {int(o.order): float(o.amplitude_mm) for o in f.channels[0].orders}}
    n_obs = _not_observable(f)
    nobs = next(iter(n_obs.values()), None)
    sc = Score()
    nj = 0
    for n, mm in poly.items():
        if n in found["1L"]:
            sc.tp += 1
            sc.amplitude_db.append(20 * np.log10(max(found["1L"][n], 1e-9) / mm))
        elif nobs is not None and n > nobs:
            nj += 1
        else:
            sc.fn += 1
            sc.missed.append(f"1L:{n}")
    for n, mm in found["1L"].items():
        if n not in poly:
            sc.fp += 1
            sc.extra.append(f"1L:{n} ({mm:.3f} mm)")
    sc.axle_tp, sc.axle_fn, sc.axle_fp = sc.tp, sc.fn, sc.fp
    return sc, nj


def _row(name: str, t: Tally) -> str:
    sc = t.score
    amp = f"{float(np.median(np.abs(sc.amplitude_db))):4.1f}" if sc.amplitude_db else "   -"
    fa = f"{t.round_bad}/{t.round_cars}" if t.round_cars else "-"
    return (f"| {name:20s} | {sc.f1:5.3f} | {fa:>5s} | {sc.tp:3d} | {sc.fn:3d} | {sc.fp:3d} | {t.not_judged:3d} | "
            f"{amp} | {len(t.errors)} | {t.seconds:5.0f} |")


def main(argv: list[str] | None = None) -> int:
    from polywheel.detect import AnalysisConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="run only the conditions whose name contains this")
    args = ap.parse_args(argv)
    cfg = AnalysisConfig(tf_picture=False)
    tallies: dict[str, Tally] = {}
    failures: dict[str, list[str]] = defaultdict(list)
    for ci, cond in enumerate(CONDITIONS):
        if args.only not in cond.name:
            continue
        t = Tally(Score())
        t0 = time.perf_counter()
        for pi, veh in enumerate(VEHICLES):
            if cond.presets and veh.name not in cond.presets:
                continue
            for si in cond.speeds:
                speed = SPEEDS[veh.name][si]
                for kind, rep in [(k, r) for k in ("round", "polygon") for r in range(cond.cars_per_kind)]:
                    seed = 7919 * ci + 101 * pi + 10 * si + rep
                    polys = _polygons(np.random.default_rng(seed)) if kind == "polygon" else {}
                    try:
                        sc, nj, label = run_car(cond, veh, speed, polys, seed, cfg)
                    except Exception:  # noqa: BLE001 - an exception on a valid recording is what we look for
                        t.errors.append(f"{veh.name} {speed:g} {polys}: {traceback.format_exc()}")
                        continue
                    t.score.add(sc)
                    t.not_judged += nj
                    if kind == "round":
                        t.round_cars += 1
                        t.round_bad += sc.fp > 0
                    if sc.fn or sc.fp:
                        failures[cond.name].append(f"{label}: missed {sc.missed} extra {sc.extra}")
                    print(".", end="", file=sys.stderr, flush=True)
        t.seconds = time.perf_counter() - t0
        tallies[cond.name] = t
    for si, (name, fs, dur, nf) in enumerate(SINGLE):
        if args.only not in name:
            continue
        t = Tally(Score())
        t0 = time.perf_counter()
        for k, (speed, poly) in enumerate(((160.0, {}), (300.0, {}), (200.0, {4: 0.05, 19: 0.03}),
                                           (350.0, {2: 0.08, 30: 0.02, 12: 0.05}))):
            seed = 500 + 10 * si + k
            try:
                sc, nj = run_single(fs, dur, nf, speed, poly, seed, cfg)
            except Exception:  # noqa: BLE001
                t.errors.append(f"{speed:g} {poly}: {traceback.format_exc()}")
                continue
            t.score.add(sc)
            t.not_judged += nj
            if not poly:
                t.round_cars += 1
                t.round_bad += sc.fp > 0
            if sc.fn or sc.fp:
                failures[name].append(f"{speed:g} km/h {poly}: missed {sc.missed} extra {sc.extra}")
        t.seconds = time.perf_counter() - t0
        tallies[name] = t
    print(file=sys.stderr)
    print("| condition | wheel F1 | round cars with an order | hits | missed | extra | not judged | "
          "median abs amp err dB | exceptions | s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, t in tallies.items():
        print(_row(name, t))
    for name, lines in failures.items():
        print(f"\n{name}:")
        for line in lines:
            print(f"  {line}")
    for name, t in tallies.items():
        for e in t.errors:
            print(f"\nEXCEPTION {name}: {e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
