"""Benchmark: ``polywheel calibrate --measured`` from 12 car runs (issue 12: <= 2 minutes on 2 cores).

Run: ``python benchmarks/bench_calibrate.py [--workers 2] [--duration 2.0]``

The 12 runs are the independent whole-car generator's ``HIDDEN`` vehicle
(``tests/validation/independent_car.py``; 8 channels, 10 kHz, ``--duration`` s each, three
polygonised wheels of two orders each, 60-320 km/h), written as CSV to a temporary folder
with the measured CSV of their polygons. The timed part is the whole command in a fresh
subprocess (reading and analysing the 12 recordings, the fit, the leave-one-recording-out
cross-validation, the 40 x 89 table); the generator is not timed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--check", action="store_true", help="also --check (the full simulator at the fitted parameters)")
    args = ap.parse_args()
    from tests.validation.independent_car import HIDDEN, car_recording

    from polywheel.io.formats import write_recording

    rng = np.random.default_rng(12)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        rows = ["recording,wheel,order,amplitude_mm"]
        for i in range(args.runs):
            speed = float(rng.uniform(60.0, 320.0))
            polygons = {}
            for w in rng.choice(WHEELS, size=3, replace=False):
                orders = rng.choice(np.arange(2, 24), size=2, replace=False)
                polygons[str(w)] = {int(o): float(rng.uniform(0.015, 0.06)) for o in orders}
            rec, _ = car_recording(HIDDEN, speed_kmh=speed, duration_s=args.duration, polygons=polygons, seed=100 + i)
            write_recording(rec, folder / f"cal{i:02d}.csv")
            rows += [f"cal{i:02d}.csv,{w},{n},{mm}" for w, lines in polygons.items() for n, mm in lines.items()]
        (folder / "measured.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
        (folder / "hidden.toml").write_text(
            "[vehicle]\nhalf_wheelbase = 1.4\nhalf_bogie_distance = 7.5\nwheel_radius = 0.44\n"
            "[track]\nfastener_spacing = 0.70\n", encoding="utf-8")
        cmd = [sys.executable, "-m", "polywheel", "calibrate", "--measured", str(folder / "measured.csv"),
               "--params", str(folder / "hidden.toml"), "--out", str(folder / "cal.json"),
               "--report-json", str(folder / "report.json"), "--workers", str(args.workers)] + (["--check"] if args.check else [])
        env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
        t0 = time.perf_counter()
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t0
        if res.returncode != 0:
            raise SystemExit(f"calibrate failed: {res.stderr.strip()}")
        report = json.loads((folder / "report.json").read_text())
    load = os.getloadavg()[0]
    print(f"calibrate --measured, {args.runs} car runs x {args.duration:g} s, --workers {args.workers}: "
          f"{wall:.1f} s wall (goal <= 120 s), load average {load:.1f}; {report['n_pairs']} pairs, "
          f"residual {report['rms_db']:.2f} dB, cross-validation {report['cv_error_db']:.2f} dB")
    print(f"cross-talk: {report.get('crosstalk_pass', {}).get('summary', '-')}")
    if report.get("check"):
        c = report["check"]
        print(f"check: {c['runs']} runs, {c['signal_s']} s of signal, RMS {c['rms_db']:.2f} dB, "
              f"worst {c['max_abs_db']:.2f} dB (uncertainty {c['uncertainty_db']:.2f} dB)")


if __name__ == "__main__":
    main()
