"""Runs shaped like issue 22's real on-board data, from the modal-car family: do decisions hold file to file?

The real data the issue describes: 2 kHz left and right axle boxes of one wheelset, one-second files,
one run of one vehicle over normal and over corrugated track. Here each run is one modal car
(``tests/validation/modal_car.py``, never used to choose a threshold of the wheelset-only case) at one
speed, ``--files`` files of 1 s at 2 kHz with the mains hum on, cut to axle boxes 1L and 1R, once on
normal track and once with 65 mm corrugation on both rails. Per run it prints:

- the (channel, order) stated firmly (attribution "wheel", state "confirmed") in 10-70 % of the
  files of either track (the check: none);
- the orders stated firmly on corrugated track but never on normal track (the check: none);
- in how many files each true polygon is stated at all, and firmly.

Usage::

    python benchmarks/real_like_runs.py --files 12
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: (name, car seed, speed km/h, polygons): one car a run; the last but one carries its polygon on a
#: wheel that is not in the files.
RUNS = (("round car", 11, 90.0, {}), ("1L order 20, 0.012 mm", 12, 160.0, {"1L": {20: 0.012}}),
        ("1R order 5, 0.03 mm", 13, 100.0, {"1R": {5: 0.03}}), ("1L order 2, 0.04 mm", 14, 70.0, {"1L": {2: 0.04}}),
        ("1R order 12, 0.004 mm (at the threshold)", 15, 120.0, {"1R": {12: 0.004}}),
        ("2L order 8, 0.03 mm (not recorded)", 16, 130.0, {"2L": {8: 0.03}}),
        ("1L order 19, 0.02 mm", 17, 200.0, {"1L": {19: 0.02}}))
BOXES = ("axlebox_1L", "axlebox_1R")
FS_HZ = 2000.0
CORRUGATION = {"L": (0.065, 0.01), "R": (0.065, 0.01)}  # (wavelength m, amplitude mm) on both rails


def one_track(car, speed: float, polygons: dict, n_files: int, seed: int,
              corrugated: bool) -> tuple[dict[tuple[str, int], int], dict[tuple[str, int], int]]:
    """(firm, stated) counts per (wheel, order) over ``n_files`` one-second files of one track."""
    from tests.validation.modal_car import modal_car_recording

    from polywheel.detect import AnalysisConfig, analyze

    cfg = AnalysisConfig(tf_picture=False)
    firm: dict[tuple[str, int], int] = {}
    stated: dict[tuple[str, int], int] = {}
    for k in range(n_files):
        rec, _ = modal_car_recording(car, speed_kmh=speed, duration_s=1.0, fs=FS_HZ, polygons=polygons, hum=True,
                                     corrugation=CORRUGATION if corrugated else None,
                                     seed=1000 * seed + k + (500 if corrugated else 0))
        with contextlib.redirect_stderr(io.StringIO()):
            f = analyze(rec.select(list(BOXES)), config=cfg)
        for c in f.channels:
            for o in c.orders:
                key = (c.channel.removeprefix("axlebox_"), int(o.order))
                stated[key] = stated.get(key, 0) + 1
                firm[key] = firm.get(key, 0) + (o.attribution == "wheel" and o.state == "confirmed")
    return firm, stated


def main(argv: list[str] | None = None) -> int:
    from tests.validation.modal_car import random_car

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=12)
    args = ap.parse_args(argv)
    if args.files < 2:
        print("error: --files must be >= 2", file=sys.stderr)
        return 2
    n = args.files
    print("| run | km/h | firm in 10-70 % of files (normal / corrugated) | firm only on corrugated track | "
          "true polygon: files stated, firm (normal / corrugated) |")
    print("|---|---|---|---|---|")
    for name, seed, speed, polygons in RUNS:
        car = random_car(np.random.default_rng(seed))
        normal = one_track(car, speed, polygons, n, seed, corrugated=False)
        corr = one_track(car, speed, polygons, n, seed, corrugated=True)

        def flicker(firm: dict[tuple[str, int], int]) -> str:
            return ", ".join(f"{w}:{o} {c}/{n}" for (w, o), c in sorted(firm.items()) if 0.1 <= c / n <= 0.7) or "none"

        only = ", ".join(f"{w}:{o}" for (w, o), c in sorted(corr[0].items()) if c and not normal[0].get((w, o)))
        truth = [(w, o) for w, p in polygons.items() for o in p]
        own = "; ".join(f"{w}:{o} {normal[1].get((w, o), 0)}, {normal[0].get((w, o), 0)} / "
                        f"{corr[1].get((w, o), 0)}, {corr[0].get((w, o), 0)}" for w, o in truth) or "-"
        print(f"| {name} | {speed:.0f} | {flicker(normal[0])} / {flicker(corr[0])} | {only or 'none'} | {own} |")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
