"""Validation of ``polywheel.detect.analyze`` on conditions it was not tuned on.

Runs a grid (order x speed x condition) on two sources of recordings:

- ``indep:*`` the independent receptance-model generator of
  ``tests/validation/independent.py`` (no ``polywheel.dynamics``);
- ``sim:*`` our simulator (full car, 8 axle boxes) with non-default settings.

and prints, per condition, the detection rate (the polygon's order found on
its wheel), the false-order rate (extra orders per analysed channel), and
the amplitude error (median signed, median and 90th percentile of |error|)
against the amplitude put in. Amplitude errors outside the calibration's
physics (other vehicle, other track, worn radius) are *reported*, not
judged: the shipped calibration belongs to the default vehicle.

With ``--method both`` every recording is analysed by both line extractors
(``order-spectrum``, the default, and the seed's ``eemd-wvd``, through the same
rules and severity) and each condition row shows both, with the seconds per
recording of each (simulation excluded, after one untimed warm-up per method).

Usage::

    python benchmarks/validation_report.py            # full grid (~10 min on 2 busy cores)
    python benchmarks/validation_report.py --quick    # a few cases per condition
    python benchmarks/validation_report.py --only indep
    python benchmarks/validation_report.py --quick --method both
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

from tests.validation.independent import TrackVehicle, generate, recording  # noqa: E402

from polywheel.detect import AnalysisConfig, analyze  # noqa: E402
from polywheel.io import Recording  # noqa: E402

CFG = AnalysisConfig(tf_picture=False)
METHODS = ("order-spectrum", "eemd-wvd")
ORDERS = (2, 5, 9, 14, 19, 24)
SPEEDS = (160.0, 250.0, 300.0, 380.0)
AMP_MM = 0.03


class Tally:
    def __init__(self) -> None:
        self.wanted = 0
        self.found = 0
        self.channels = 0
        self.extra = 0
        self.errors: list[float] = []
        self.failures: list[str] = []
        self.seconds: list[float] = []

    def add(self, findings, truth: dict[str, dict[int, float]], label: str) -> None:
        for c in findings.channels:
            w = c.channel.removeprefix("axlebox_")
            want = truth.get(w, {})
            got = {o.order: o.amplitude_mm for o in c.orders}
            self.channels += 1
            extra = sorted(set(got) - set(want))
            self.extra += len(extra)
            if extra:
                self.failures.append(f"{label} {w}: extra {extra}")
            for n, a in want.items():
                self.wanted += 1
                if n in got:
                    self.found += 1
                    self.errors.append(got[n] / a - 1.0)
                else:
                    self.failures.append(f"{label} {w}: missed {n}")

    def detected(self) -> str:
        return f"{self.found}/{self.wanted}" if self.wanted else "-"

    def row(self, name: str) -> str:
        e = np.asarray(self.errors)
        if e.size:
            amp = (f"{100 * np.median(e):+.1f} | {100 * np.median(np.abs(e)):.1f} | "
                   f"{100 * np.percentile(np.abs(e), 90):.1f}")
        else:
            amp = "- | - | -"
        return f"| {name} | {self.detected()} | {self.extra}/{self.channels} | {amp} |"

    def cells(self) -> str:
        """Detected | extra | amplitude error median signed / 90th pct abs | s per recording."""
        e = np.asarray(self.errors)
        amp = f"{100 * np.median(e):+.1f} / {100 * np.percentile(np.abs(e), 90):.1f}" if e.size else "-"
        sec = f"{np.mean(self.seconds):.2f}" if self.seconds else "-"
        return f"{self.detected()} | {self.extra}/{self.channels} | {amp} | {sec}"


Case = tuple[Recording, dict[str, dict[int, float]], str]


def _indep(cond: str, quick: bool) -> Iterator[Case]:
    orders = ORDERS[::2] if quick else ORDERS
    speeds = SPEEDS[::2] if quick else SPEEDS
    seed = 0
    for n in orders:
        for v in speeds:
            seed += 1
            kw: dict = {"speed_kmh": v, "duration": 3.0, "seed": seed}
            radius = 0.46
            truth = {n: AMP_MM}
            if cond == "round":
                truth = {}
            elif cond == "worn R=0.43 given":
                radius = 0.43
            elif cond == "fasteners 0.60+0.65 m, tones 58/180/1100 Hz":
                kw["fastener"] = ((0.60, 0.003), (0.65, 0.002))
                kw["tones"] = {58.0: 5.0, 180.0: 5.0, 1100.0: 10.0}
            elif cond == "ramp +-15 % (speed channel)":
                kw["speed_kmh"] = ((0.0, 0.85 * v), (3.0, 1.15 * v))
            elif cond == "ramp +-15 % (mean speed only)":
                kw["speed_kmh"] = ((0.0, 0.85 * v), (3.0, 1.15 * v))
            elif cond == "noise 5 m/s2 + rough rail 0.01 mm":
                kw["noise_rms"] = 5.0
                kw["roughness_rms_mm"] = 0.01
            elif cond == "corrugation at order n+1 over 25 m":
                lam = 2 * math.pi * 0.46 / (n + 1)
                kw["corrugation"] = (lam, 0.02, 0.25 * v / 3.6, 0.25 * v / 3.6 + 25.0)
            elif cond == "heavier unsprung mass 1100 kg":
                kw["tv"] = TrackVehicle(unsprung_mass=1100.0)
            elif cond == "worn R=0.42 given, support modulation 0.2":
                radius = 0.42
                kw["support_modulation"] = 0.2
            elif cond == "sensor gain +20 %":
                kw["gain"] = 1.2
            sig = generate(polygon_mm=truth, radius=radius, **kw)
            rec = recording(sig, radius=radius, speed_channel=cond != "ramp +-15 % (mean speed only)")
            yield rec, {"1L": truth}, f"n={n} v={v:.0f}"


INDEP_CONDITIONS = (
    "default", "round", "worn R=0.43 given", "fasteners 0.60+0.65 m, tones 58/180/1100 Hz",
    "ramp +-15 % (speed channel)", "ramp +-15 % (mean speed only)", "noise 5 m/s2 + rough rail 0.01 mm",
    "worn R=0.42 given, support modulation 0.2", "corrugation at order n+1 over 25 m",
    "heavier unsprung mass 1100 kg", "sensor gain +20 %",
)


def _sim(cond: str, quick: bool) -> Iterator[Case]:
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import Harmonic, ParameterSet, TrackParams, VehicleParams

    speeds = (160.0, 300.0) if quick else (160.0, 250.0, 350.0)
    pairs = ((2, 14), (24, 9)) if quick else ((2, 14), (5, 19), (24, 9))
    seed = 100
    for v in speeds:
        for a, b in pairs:
            seed += 1
            kw: dict = {"track_irregularity": "chinese"}
            polys = {"1L": {a: AMP_MM}, "3R": {b: AMP_MM}}
            if cond == "default vehicle and track":
                pass
            elif cond == "heavy unsprung (2 t wheelset, 80 kg box), primary 1.5 MN/m":
                kw["params"] = ParameterSet(vehicle=VehicleParams(wheelset_mass=2000.0, axlebox_mass=80.0,
                                                                  primary_stiffness=1.5e6))
            elif cond == "Zhai mortar 1.5e9 N/m2":
                kw["params"] = ParameterSet(track=TrackParams(mortar_stiffness=1.5e9))
            elif cond == "subgrade base":
                kw["track_base"] = "subgrade"
            elif cond == "german-high + rail roughness":
                kw["track_irregularity"] = "german-high"
                kw["rail_roughness"] = True
            elif cond == "worn radius 0.43 m, all wheels":
                kw["wheel_radii"] = {w: 0.43 for w in ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")}
            elif cond == "worn radii 0.42-0.44 (unequal on a bogie)":
                kw["wheel_radii"] = {"1L": 0.43, "1R": 0.43, "2L": 0.44, "2R": 0.44,
                                     "3L": 0.42, "3R": 0.42, "4L": 0.44, "4R": 0.44}
            elif cond == "ramp +-15 % (speed channel)":
                kw["speed_profile_kmh"] = ((0.0, 0.85 * v), (2.0, 1.15 * v))
            elif cond == "dip -15 % mid-record (speed channel)":
                kw["speed_profile_kmh"] = ((0.0, v), (1.0, 0.85 * v), (2.0, v))
            polygons = {w: tuple(Harmonic(n, amp * 1e-3, phase=0.7 * n) for n, amp in hs.items())
                        for w, hs in polys.items()}
            rec: Recording = simulate(Scenario(speed_kmh=v, duration=2.0, polygons=polygons, noise_rms=0.5,
                                               seed=seed, **kw))
            yield rec, polys, f"v={v:.0f} 1L:{a} 3R:{b}"


SIM_CONDITIONS = (
    "default vehicle and track", "german-high + rail roughness", "subgrade base", "Zhai mortar 1.5e9 N/m2",
    "heavy unsprung (2 t wheelset, 80 kg box), primary 1.5 MN/m", "worn radius 0.43 m, all wheels",
    "worn radii 0.42-0.44 (unequal on a bogie)", "ramp +-15 % (speed channel)",
    "dip -15 % mid-record (speed channel)",
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", choices=("indep", "sim"))
    ap.add_argument("--method", choices=(*METHODS, "both"), default="order-spectrum",
                    help="line extractor of analyze(); both: each recording through both (default order-spectrum)")
    ap.add_argument("--failures", action="store_true", help="list every miss and extra order")
    args = ap.parse_args(argv)
    methods = METHODS if args.method == "both" else (args.method,)
    t0 = time.time()
    print(f"amplitude put in: {AMP_MM} mm; error = found / true - 1 (%); methods: {', '.join(methods)}\n")
    if len(methods) == 1:
        print("| condition | detected | extra orders / channels | amp. err. median signed | median abs | 90th pct abs |")
        print("|---|---|---|---|---|---|")
    else:
        head = " | ".join(f"{m}: detected | extra / channels | amp. err. median / 90th pct abs | s / rec."
                          for m in methods)
        print(f"| condition | {head} |")
        print("|---|" + "---|" * 4 * len(methods))
    fails: list[str] = []
    groups = []
    if args.only in (None, "indep"):
        groups += [("indep: " + c, _indep, c) for c in INDEP_CONDITIONS]
    if args.only in (None, "sim"):
        groups += [("sim: " + c, _sim, c) for c in SIM_CONDITIONS]
    warm = False
    for name, fn, cond in groups:
        tallies = {m: Tally() for m in methods}
        for rec, truth, label in fn(cond, args.quick):
            if not warm:  # imports and numba compilation out of the timings
                for m in methods:
                    analyze(rec, config=CFG, method=m)
                warm = True
            for m in methods:
                start = time.perf_counter()
                findings = analyze(rec, config=CFG, method=m)
                tallies[m].seconds.append(time.perf_counter() - start)
                tallies[m].add(findings, truth, label)
        if len(methods) == 1:
            print(tallies[methods[0]].row(name), flush=True)
        else:
            print(f"| {name} | " + " | ".join(tallies[m].cells() for m in methods) + " |", flush=True)
        fails += [f"{name} [{m}]: {f}" for m in methods for f in tallies[m].failures]
    print(f"\n{time.time() - t0:.0f} s wall")
    if args.failures and fails:
        print("\n" + "\n".join(fails))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
