"""Order spectrum vs the seed's EEMD-WVD detector on the same simulated cases.

Run: ``python benchmarks/compare_methods.py [--cases 0,1,12] [--duration 3]``

Cases: the 12 accuracy cases of ``bench_detect.py`` (full coupled car, Chinese track
irregularity, 0.5 m/s² sensor noise) and the seed's Fig. 7-8 (24th order, 0.02 mm, 300 km/h)
and Fig. 11 (orders 1 / 23 / 24, 321 km/h; ``paper.reproduce``'s amplitudes) cases, numbered
12 and 13. Per case and method: found / missed / extra (over every channel), the largest
amplitude error of the found orders, and seconds per recording (simulation excluded).

Methods:

- ``order-spectrum``: ``analyze(rec, config=AnalysisConfig(tf_picture=False))``, the whole
  detector with its exclusion rules;
- ``eemd-wvd``: ``analyze(..., method="eemd-wvd")``, the same rules and severity on the
  EEMD-WVD ridge lines (skipped when the detector has no ``method``);
- ``eemd-wvd-raw``: :meth:`polywheel.detect.eemd_wvd_lines.EemdWvdLines.candidates` per channel +
  the calibration's inversion (``Calibration.amplitude_mm``) + the reporting threshold
  ``min_amplitude_mm`` and nothing else (no cross-talk, sideband, track or corrugation rule),
  so its extras include the cross-talk that the rules remove.

``extra_on_truth`` counts the extras on the channels of the simulated polygons only.

Prints one JSON line per case and a summary; write what you measured into ``RESULTS.md``.
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bench_detect import CASES, case_recording  # noqa: E402

#: The seed's own cases (label, polygons {wheel: [(order, mm)]}, speed_kmh, extra).
SEED_CASES = [
    ("seed Fig.7-8 24th 0.02 mm 300", {"1L": [(24, 0.02)]}, 300.0, {}),
    ("seed Fig.11 1/23/24 321", {"1L": [(1, 0.10), (23, 0.015), (24, 0.02)]}, 321.0, {}),
]
ALL_CASES = CASES + SEED_CASES


def _recording(i: int, duration: float):
    return case_recording(ALL_CASES[i], i, duration)


def _has_method() -> bool:
    from polywheel.detect import analyze

    return "method" in inspect.signature(analyze).parameters


def _order_spectrum(rec) -> dict[str, dict[int, float]]:
    from polywheel.detect import AnalysisConfig, analyze

    f = analyze(rec, config=AnalysisConfig(tf_picture=False))
    return {c.channel: {o.order: o.amplitude_mm for o in c.orders} for c in f.channels}


def _eemd_wvd(rec) -> dict[str, dict[int, float]]:
    from polywheel.detect import AnalysisConfig, analyze

    f = analyze(rec, config=AnalysisConfig(tf_picture=False), method="eemd-wvd")
    return {c.channel: {o.order: o.amplitude_mm for o in c.orders} for c in f.channels}


def _eemd_wvd_raw(rec) -> dict[str, dict[int, float]]:
    from polywheel.calibration.model import default_calibration
    from polywheel.detect import AnalysisConfig
    from polywheel.detect.eemd_wvd_lines import eemd_wvd_lines

    cfg = AnalysisConfig()
    cal = default_calibration()
    v = rec.speed_series()
    speed_kmh = 3.6 * float(v.mean())
    radius = 0.46
    out: dict[str, dict[int, float]] = {}
    for name, x in rec.channels.items():
        found = {}
        lines = eemd_wvd_lines(x, fs=rec.fs, speed_mps=v, radius_m=radius, max_order=cfg.max_order_for(radius))
        for c in lines.candidates():
            mm = cal.amplitude_mm(c.amplitude, c.nearest * cal.wheel_radius_m / radius, speed_kmh)
            if mm >= cfg.min_amplitude_mm:
                found[c.nearest] = mm
        out[name] = found
    return out


def _score(found: dict[str, dict[int, float]], truth: dict[str, dict[int, float]]) -> dict:
    ok = missed = extra = extra_truth = 0
    errs = []
    for ch, orders in found.items():
        want = truth.get(ch, {})
        for n, a in orders.items():
            if n in want:
                ok += 1
                errs.append(abs(a / want[n] - 1) * 100)
            else:
                extra += 1
                extra_truth += ch in truth
    for ch, want in truth.items():
        missed += sum(1 for n in want if n not in found.get(ch, {}))
    return {"found": ok, "missed": missed, "extra": extra, "extra_on_truth": extra_truth,
            "max_amp_err_pct": round(max(errs), 1) if errs else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=None, help="comma-separated case numbers (0-13); default all")
    ap.add_argument("--duration", type=float, default=3.0, help="record length, s")
    args = ap.parse_args()
    idx = range(len(ALL_CASES)) if args.cases is None else [int(s) for s in args.cases.split(",")]
    bad = [i for i in idx if not 0 <= i < len(ALL_CASES)]
    if bad:
        raise SystemExit(f"error: case numbers must be 0-{len(ALL_CASES) - 1}, got {bad}")
    methods = [("order-spectrum", _order_spectrum), ("eemd-wvd-raw", _eemd_wvd_raw)]
    if _has_method():
        methods.insert(1, ("eemd-wvd", _eemd_wvd))
    print(json.dumps({"methods": [m for m, _ in methods]}))
    rows = []
    for k, i in enumerate(idx):
        rec, truth = _recording(i, args.duration)
        if k == 0:  # warm-up: imports and numba compilation out of the timings
            for _, fn in methods:
                fn(rec)
        row: dict = {"case": i, "label": ALL_CASES[i][0]}
        for method, fn in methods:
            t0 = time.perf_counter()
            found = fn(rec)
            row[method] = {**_score(found, truth), "s_per_recording": round(time.perf_counter() - t0, 2),
                           "truth_channels": {ch: {n: round(a, 4) for n, a in found.get(ch, {}).items()}
                                              for ch in (truth or {"axlebox_1L": {}})}}
        rows.append(row)
        print(json.dumps(row), flush=True)
    summary = {m: {k: sum(r[m][k] for r in rows) for k in ("found", "missed", "extra", "extra_on_truth")}
               for m, _ in methods}
    for m in summary:
        summary[m]["s_per_recording_mean"] = round(sum(r[m]["s_per_recording"] for r in rows) / len(rows), 2)
    print(json.dumps({"summary": summary}))


if __name__ == "__main__":
    main()
