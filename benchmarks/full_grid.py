"""The issue's full detection grid: orders 1-25 x 200/250/300/350 km/h x 0.01/0.05/0.10 mm.

13 runs per cell (order n on wheel 1L with n + 13 on 3R, n = 1..12, and 13 alone), full
coupled car, 8 axle boxes, Chinese irregularity, 0.5 m/s² sensor noise, 3 s records: the
cases of ``tests/detect/test_simulated.py::test_full_grid``. Prints one JSON line per cell
(worst amplitude error and its order, every miss / extra order / amplitude off by more
than 10 %, seconds).

Usage::

    python benchmarks/full_grid.py                      # the whole grid (~7 min on 2 cores)
    python benchmarks/full_grid.py 300,350 0.1 8,9,10   # some speeds, amplitudes, first orders
"""

from __future__ import annotations

import json
import sys
import time

from polywheel.detect import AnalysisConfig, analyze
from polywheel.dynamics import Scenario, simulate
from polywheel.params import Harmonic

CFG = AnalysisConfig(tf_picture=False)


def main(argv: list[str]) -> int:
    speeds = [float(s) for s in argv[0].split(",")] if argv else [200.0, 250.0, 300.0, 350.0]
    amps = [float(a) for a in argv[1].split(",")] if len(argv) > 1 else [0.01, 0.05, 0.10]
    pairs = [((n,), (n + 13,)) for n in range(1, 13)] + [((13,), ())]
    if len(argv) > 2:
        keep = {int(x) for x in argv[2].split(",")}
        pairs = [p for p in pairs if p[0][0] in keep]
    for speed in speeds:
        for amp in amps:
            t0 = time.time()
            fails: list[str] = []
            errors: list[tuple[float, int]] = []
            for a_orders, b_orders in pairs:
                polys = {"1L": tuple(Harmonic(n, amp * 1e-3, phase=0.3 * n) for n in a_orders)}
                if b_orders:
                    polys["3R"] = tuple(Harmonic(n, amp * 1e-3, phase=0.3 * n) for n in b_orders)
                rec = simulate(Scenario(speed_kmh=speed, duration=3.0, polygons=polys,
                                        track_irregularity="chinese", noise_rms=0.5, seed=int(speed) + a_orders[0]))
                for c in analyze(rec, config=CFG).channels:
                    wheel = c.channel.removeprefix("axlebox_")
                    want = {h.order for h in polys.get(wheel, ())}
                    got = {o.order: o for o in c.orders}
                    fails += [f"{wheel} extra {n} ({got[n].amplitude_mm} mm)" for n in sorted(set(got) - want)]
                    for n in sorted(want):
                        if n not in got:
                            fails.append(f"{wheel} missed {n}")
                            continue
                        e = got[n].amplitude_mm / amp - 1
                        errors.append((abs(e), n))
                        if abs(e) > 0.10:
                            fails.append(f"{wheel} order {n} {100 * e:+.1f}% {got[n].severity}")
            worst = max(errors) if errors else (float("nan"), 0)
            print(json.dumps({"speed_kmh": speed, "amplitude_mm": amp, "max_error": round(worst[0], 4),
                              "at_order": worst[1], "failures": fails, "seconds": round(time.time() - t0)}),
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
