"""Does the relative phase drift between two axle boxes tell a travelling copy from a polygon?

Physics. A copy of wheel W's polygon line on box B comes through a linear, time-invariant path
(the wheelset, the frame, the rail): it has W's frequency and a fixed transfer phase, so the phase
of B's line relative to W's is the same in the first and second half of the record. A polygon of
B's own of the same order ``n`` turns with B's radius: its frequency is ``n v / (2 pi r_B)``, and
relative to W's line its phase advances by ``n s (1/r_B - 1/r_W)`` over a distance ``s`` run. With
equal radii the two cases are the same (both drifts 0): the feature needs wheels of different
sizes. This script measures, on the modal family (``tests/validation/modal_car.py``, the cases of
``benchmarks/attribution_families.py`` with a polygon of order <= 8 or one order on several
wheels), the drift ``d = arg((z_B2 / z_W2) / (z_B1 / z_W1))`` of every polygon line W against each
other box B of its bogie where B's line is 0.3-1x W's (the range where the amplitudes cannot tell),
read on the time record at W's line frequency (Hann, each half), with each wheel's radius drawn
``r0 + N(0, sigma)``.

Usage::

    python benchmarks/phase_drift_study.py --sigma-mm 0 0.5 2
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _line(x: np.ndarray, fs: float, f: float) -> complex:
    """Complex amplitude of ``x`` at ``f`` Hz (Hann; phase at the segment's start)."""
    t = np.arange(x.size) / fs
    w = np.hanning(x.size)
    return complex(2.0 * np.sum(w * x * np.exp(-2j * math.pi * f * t)) / np.sum(w))


def pairs(sigma_mm: float, n_cars: int = 60) -> list[tuple[bool, float, float]]:
    """(B has its own polygon of the order, |B / W|, |drift| rad) of every pair in the ambiguous range."""
    from tests.validation.modal_car import modal_car_recording, random_car

    import attribution_families as af

    out = []
    for case in af.cases("modal", n_cars):
        car = random_car(np.random.default_rng(case["seed"]))
        af._observable(case, car.wheel_radius)
        polys = case["polygons"]
        if not polys or case["kind"] != "same-order" and not any(n <= 8 for p in polys.values() for n in p):
            continue
        rr = np.random.default_rng([case["seed"], 7])
        radii = {w: car.wheel_radius + sigma_mm * 1e-3 * float(rr.normal()) for w in af.WHEELS}
        rec, _ = modal_car_recording(car, speed_kmh=case["speed_kmh"], duration_s=2.0, polygons=polys, radii=radii,
                                     hum=case["hum"], seed=case["seed"])
        v = case["speed_kmh"] / 3.6
        for w, p in polys.items():
            for n in p:
                f = n * v / (2 * math.pi * radii[w])
                xw = rec.channels[f"axlebox_{w}"]
                h = xw.size // 2
                zw = (_line(xw[:h], rec.fs, f), _line(xw[h:2 * h], rec.fs, f))
                for b in af.WHEELS:
                    if b == w or (int(b[0]) - 1) // 2 != (int(w[0]) - 1) // 2:
                        continue
                    xb = rec.channels[f"axlebox_{b}"]
                    zb = (_line(xb[:h], rec.fs, f), _line(xb[h:2 * h], rec.fs, f))
                    ratio = abs(zb[0] + zb[1]) / abs(zw[0] + zw[1])
                    if 0.3 <= ratio <= 1.0:
                        d = abs(float(np.angle((zb[1] / zw[1]) / (zb[0] / zw[0]))))
                        out.append((n in polys.get(b, {}), ratio, d))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sigma-mm", type=float, nargs="+", default=[0.0, 0.5, 2.0])
    args = ap.parse_args(argv)
    print("| radius spread (mm, 1 sigma per wheel) | copies | own | median drift copy / own (rad) | "
          "copies / own over 0.2 rad | AUC (own drifts more) |")
    print("|---|---|---|---|---|---|")
    for s in args.sigma_mm:
        if s < 0:
            print("error: --sigma-mm must be >= 0", file=sys.stderr)
            return 2
        rows = pairs(s)
        c = [d for own, _, d in rows if not own]
        o = [d for own, _, d in rows if own]
        auc = sum((a > b) + 0.5 * (a == b) for a in o for b in c) / max(len(o) * len(c), 1)
        print(f"| {s:g} | {len(c)} | {len(o)} | {np.median(c):.3f} / {np.median(o):.3f} | "
              f"{np.mean(np.array(c) > 0.2):.2f} / {np.mean(np.array(o) > 0.2):.2f} | {auc:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
