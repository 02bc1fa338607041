"""Whole-car independent grid: ``polywheel.detect.analyze`` on 8-channel cars it was not tuned on.

Recordings come from ``tests/validation/independent_car.py`` (no
``polywheel.dynamics``): the presets METRO (40-90 km/h), INTERCITY (120-200),
HIGH_SPEED (200-350) and HIDDEN (90-250) at three speeds each, times the
conditions of ``tests/validation/car_grid.py`` (round cars plain, with hum,
with corrugation over the whole record or a stretch, running axle 4 first;
one wheel with an order 1-35; several wheels; a worn wheelset; a +-10 % speed
ramp; hum; a corrugation stretch; axle 4 leading). The analysis uses the
shipped calibration and default settings and is blind to the car's geometry.

Prints, for the whole-car analysis and for each channel analysed alone:
wheel-level and axle-level F1, the round-wheel cars with any order reported
(false alarms), the median |amplitude error| (dB, hits only), per preset and
per condition, then every case that failed. Seeded and deterministic.

Usage::

    python benchmarks/validation_car_grid.py            # 168 cars
    python benchmarks/validation_car_grid.py --quick    # the middle speed of each preset (56 cars)
    python benchmarks/validation_car_grid.py --no-single  # whole-car analysis only
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.validation.car_grid import ROUND_KINDS, Score, analyse_case, grid_cases  # noqa: E402


def _row(name: str, sc: Score, round_cars: int, round_bad: int) -> str:
    amp = f"{float(np.median(np.abs(sc.amplitude_db))):5.1f}" if sc.amplitude_db else "    -"
    fa = f"{round_bad}/{round_cars}" if round_cars else "-"
    return (f"  {name:28s} F1 wheel {sc.f1:5.3f}  axle {sc.axle_f1:5.3f}  hits {sc.tp:3d}  missed {sc.fn:3d}  "
            f"extra {sc.fp:3d}  round cars with an order {fa:>6s}  median |amp err| {amp} dB")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the middle speed of each preset only")
    ap.add_argument("--no-single", action="store_true", help="skip the single-channel analyses")
    args = ap.parse_args(argv)

    cases = grid_cases(quick=args.quick)
    modes = ("whole car",) if args.no_single else ("whole car", "single channels")
    totals = {m: Score() for m in modes}
    by_group: dict[str, dict[str, Score]] = {m: defaultdict(Score) for m in modes}
    round_count: dict[str, int] = defaultdict(int)
    round_bad: dict[str, dict[str, int]] = {m: defaultdict(int) for m in modes}
    failures: dict[str, list[str]] = {m: [] for m in modes}
    t0 = time.perf_counter()
    for i, case in enumerate(cases):
        whole, single = analyse_case(case, single_channels=not args.no_single)
        is_round = case.kind in ROUND_KINDS
        for key in ("all", case.vehicle, case.kind):
            round_count[key] += is_round
        for mode, sc in zip(modes, (whole, single), strict=False):
            assert sc is not None
            totals[mode].add(sc)
            for key in (case.vehicle, case.kind):
                by_group[mode][key].add(sc)
            if is_round and sc.fp:
                for key in ("all", case.vehicle, case.kind):
                    round_bad[mode][key] += 1
            if sc.fn or sc.fp:
                failures[mode].append(f"{case.label} (seed {case.seed}): missed {sc.missed or '-'}; "
                                      f"extra {sc.extra or '-'}")
        print(f"\r{i + 1}/{len(cases)} cars", end="", file=sys.stderr, flush=True)
    elapsed = time.perf_counter() - t0
    print(file=sys.stderr)

    print(f"Whole-car independent grid: {len(cases)} cars{' (quick)' if args.quick else ''}, "
          f"{elapsed:.0f} s on {platform.node()} ({platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()})")
    for mode in modes:
        print(f"\n[{mode}]")
        print(_row("all", totals[mode], round_count["all"], round_bad[mode]["all"]))
        groups = by_group[mode]
        for key in sorted(groups, key=lambda k: (k not in {c.vehicle for c in cases}, k)):
            print(_row(key, groups[key], round_count[key], round_bad[mode][key]))
    for mode in modes:
        print(f"\nFailures ({mode}): {len(failures[mode])}")
        for line in failures[mode]:
            print("  " + line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
