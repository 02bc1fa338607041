"""Single-channel files over the three generator families of ``attribution_families.py``.

Each car of each family (the same seeded cases as ``attribution_families.py collect``) is cut into
files holding one axle box's channel each, every axle box of the car (8 files a car), and each
file is analysed as a user would: ``analyze`` on the one-channel :class:`Recording` (the channel's
wheel position and radius kept, as ``Recording.select`` gives them). The detector then has no
neighbour to compare with.

What is scored, per family (every file of every car pooled):

- **F1 of stated findings**: an order stated on the file's wheel, either attribution, is a hit when it is
  one of that wheel's own polygon orders (the generator's truth, trimmed to the observable band as
  ``build`` does); a polygon order of that wheel not stated is a miss. Separately the same with only
  the lines stated "wheel".
- **False alarms**: orders stated "wheel" on a round wheel (the check's 0), and orders stated at all
  on a round wheel (files of a round wheel with any line, and the lines).
- **Copies**: stated lines that are not the wheel's own polygon but an order another wheel of the car
  carries (the generator knows which); whether each is stated "unresolved", and whether its source
  wheel is among ``possible_wheels`` (the source may be a wheel of the other bogie, which an
  unrecorded-neighbour candidate list of the same bogie does not name).
- The reliability of the stated confidence (is it the fraction of lines that are the wheel's own).
- The other false lines by class: the rail's corrugation order (corrugation cars), an order beside
  one of the wheel's own polygon orders (|n - n_true| = 1), or other.

Usage::

    python benchmarks/attribution_single.py --cars 60 --out /tmp/single.jsonl   # collect what is missing, then score
    python benchmarks/attribution_single.py --score-only --out /tmp/single.jsonl
    python benchmarks/attribution_single.py --cars 60 --wheels 1L,2R,3L,4R --out ...  # a fixed subset of boxes
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from attribution_families import FAMILIES, WHEELS, append_cases, build, reliability


def collect_single(case: dict[str, Any], wheels: Iterable[str]) -> list[dict[str, Any]]:
    """One row per one-channel file of ``case`` (each of ``wheels``): every stated order with its
    attribution, candidates and confidence."""
    from polywheel.detect import AnalysisConfig, analyze

    cfg = AnalysisConfig(tf_picture=False)
    rec = build(case)  # trims case["polygons"] to the observable band
    truth = {w: sorted(int(n) for n in p) for w, p in case["polygons"].items()}
    rows = []
    for w in wheels:
        with contextlib.redirect_stderr(io.StringIO()):
            f = analyze(rec.select([f"axlebox_{w}"]), config=cfg)
        (c,) = f.channels
        rows.append({"family": case["family"], "car": case["car"], "kind": case["kind"], "wheel": w,
                     "speed_kmh": case["speed_kmh"], "polygons": truth, "corr_order": case["corr_order"],
                     "corr_rail": case["corr_rail"], "hum": case["hum"],
                     "stated": [{"order": int(o.order), "mm": round(float(o.amplitude_mm), 5),
                                 "attribution": o.attribution, "possible": list(o.possible_wheels),
                                 "confidence": float(o.confidence), "state": o.state} for o in c.orders]})
    return rows


def collect(families: Iterable[str], n: int, wheels: tuple[str, ...], out: Path) -> None:
    """Collect the one-channel files of ``n`` cars (and the ``n // 3`` same-order cars) of each family
    into ``out`` (JSON lines; appended; cars already there skipped)."""
    append_cases(families, n, out, lambda case: collect_single(case, wheels))


def classify(s: dict[str, Any], r: dict[str, Any]) -> str:
    """The class of stated line ``s`` of file ``r``: "own" (the wheel's polygon), "copy" (another wheel's
    polygon order), "corrugation", "beside" (one order from an own polygon order) or "other"."""
    own = r["polygons"].get(r["wheel"], [])
    n = s["order"]
    if n in own:
        return "own"
    if any(n in p for w, p in r["polygons"].items() if w != r["wheel"]):
        return "copy"
    if r["corr_order"] and n == r["corr_order"]:
        return "corrugation"
    if any(abs(n - m) == 1 for m in own):
        return "beside"
    return "other"


#: The files by what their wheel could show: its own polygon; a neighbour's (a round wheel of a car with
#: a polygon); only the car's and track's (a round car: corrugation, hum, track).
GROUPS = ("polygon wheel", "round wheel of a polygon car", "round car")


def f1(tp: int, fp: int, fn: int) -> float:
    """F1 from counts (1 when there is nothing to find and nothing stated)."""
    return 1.0 if tp + fp + fn == 0 else 2 * tp / (2 * tp + fp + fn)


def score(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The single-channel numbers of ``rows`` (one family's files)."""
    out: dict[str, Any] = {"files": len(rows), "cars": len({r["car"] for r in rows}),
                           "round_files": 0, "round_files_stated": 0, "round_files_wheel": 0,
                           "classes": {}, "copy_unresolved": 0, "copy_source_named": 0,
                           "copy_source_other_bogie": 0, "false_wheel": []}
    tp = fp = fn = wtp = wfp = wfn = on_round = wheel_on_round = hedged = 0
    groups: dict[str, list[int]] = {g: [0, 0, 0, 0] for g in GROUPS}
    for r in rows:
        own = set(r["polygons"].get(r["wheel"], []))
        stated = {s["order"] for s in r["stated"]}
        firm = {s["order"] for s in r["stated"] if s["attribution"] == "wheel"}
        tp, fp, fn = tp + len(stated & own), fp + len(stated - own), fn + len(own - stated)
        g = groups[GROUPS[0] if own else GROUPS[1] if r["polygons"] else GROUPS[2]]
        g[0], g[1], g[2], g[3] = g[0] + len(stated & own), g[1] + len(stated - own), g[2] + len(own - stated), g[3] + 1
        wtp, wfp, wfn = wtp + len(firm & own), wfp + len(firm - own), wfn + len(own - firm)
        if not own:
            out["round_files"] += 1
            out["round_files_stated"] += bool(stated)
            out["round_files_wheel"] += bool(firm)
            on_round += len(stated)
            wheel_on_round += len(firm)
        for s in r["stated"]:
            cls = classify(s, r)
            key = f"{cls} ({s['attribution']})"
            out["classes"][key] = out["classes"].get(key, 0) + 1
            if cls != "own" and s["attribution"] == "wheel":
                out["false_wheel"].append(f"car {r['car']} {r['wheel']} order {s['order']} {s['mm']} mm ({cls})")
            if cls == "copy":
                sources = [w for w, p in r["polygons"].items() if w != r["wheel"] and s["order"] in p]
                out["copy_unresolved"] += s["attribution"] == "unresolved"
                out["copy_source_named"] += any(w in s["possible"] for w in sources)
                hedged += s["attribution"] == "unresolved" and any(w in s["possible"] for w in sources)
                out["copy_source_other_bogie"] += all((int(w[0]) - 1) // 2 != (int(r["wheel"][0]) - 1) // 2
                                                      for w in sources)
    out.update(f1=f1(tp, fp, fn), tp=tp, fp=fp, fn=fn, wheel_f1=f1(wtp, wfp, wfn), wtp=wtp, wfp=wfp, wfn=wfn,
               stated_on_round=on_round, wheel_on_round=wheel_on_round, groups=groups,
               hedged_f1=f1(tp, fp - hedged, fn),
               chosen_f1=f1(groups[GROUPS[0]][0] + groups[GROUPS[2]][0], groups[GROUPS[0]][1] + groups[GROUPS[2]][1],
                            groups[GROUPS[0]][2] + groups[GROUPS[2]][2]))
    return out


def report(path: Path) -> None:
    """Print the per-family table and the false lines by class."""
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    print("| family | cars (files) | F1 stated (either attribution) | tp / extra / missed | F1 stated 'wheel' | "
          "'wheel' tp / extra / missed | 'wheel' on a round wheel | round-wheel files with a line (lines) | "
          "copies of another wheel: stated / unresolved / source named / source on the other bogie |")
    print("|---|---|---|---|---|---|---|---|---|")
    per = {}
    for fam in FAMILIES:
        sel = [r for r in rows if r["family"] == fam]
        if not sel:
            continue
        s = per[fam] = score(sel)
        n_copy = sum(v for k, v in s["classes"].items() if k.startswith("copy"))
        print(f"| {fam} | {s['cars']} ({s['files']}) | {s['f1']:.3f} | {s['tp']} / {s['fp']} / {s['fn']} | "
              f"{s['wheel_f1']:.3f} | {s['wtp']} / {s['wfp']} / {s['wfn']} | {s['wheel_on_round']} | "
              f"{s['round_files_stated']} of {s['round_files']} ({s['stated_on_round']}) | "
              f"{n_copy} / {s['copy_unresolved']} / {s['copy_source_named']} / {s['copy_source_other_bogie']} |")
    print("\n| family | F1: polygon wheels' and round cars' files only | F1: a copy stated 'unresolved' naming its "
          "source not counted as extra | " + " | ".join(f"{g}: files, tp / extra / missed" for g in GROUPS) + " |")
    print("|---|---|---|" + "---|" * len(GROUPS))
    for fam, s in per.items():
        cells = " | ".join(f"{v[3]}, {v[0]} / {v[1]} / {v[2]}" for v in s["groups"].values())
        print(f"| {fam} | {s['chosen_f1']:.3f} | {s['hedged_f1']:.3f} | {cells} |")
    if per:
        worst = min(per, key=lambda f: per[f]["f1"])
        print(f"\nworst family: {worst}, F1 of stated findings {per[worst]['f1']:.3f}")
    print("\nreliability of the stated confidence (bin: lines, mean confidence -> fraction the wheel's own polygon)")
    for fam in per:
        conf = [(s["confidence"], classify(s, r) == "own") for r in rows if r["family"] == fam for s in r["stated"]]
        print(f"  {fam:12s} " + "; ".join(f"{b}: {n}, {m:.2f} -> {t:.2f}" for b, n, m, t in reliability(conf)))
    print("\nstated lines by class (attribution):")
    for fam, s in per.items():
        print(f"  {fam:12s} " + ", ".join(f"{k} {v}" for k, v in sorted(s["classes"].items())))
        for line in s["false_wheel"]:
            print(f"    stated 'wheel', not the wheel's own: {line}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cars", type=int, default=60)
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--wheels", default=",".join(WHEELS), help="the axle boxes cut into files (default: all 8)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--score-only", action="store_true")
    args = ap.parse_args(argv)
    fams = [f.strip() for f in args.families.split(",") if f.strip()]
    wheels = tuple(w.strip() for w in args.wheels.split(",") if w.strip())
    bad = [f for f in fams if f not in FAMILIES] + [w for w in wheels if w not in WHEELS]
    if bad or not 1 <= args.cars <= 99:
        print(f"error: unknown {', '.join(bad) or 'value'}; families among {', '.join(FAMILIES)}, wheels among "
              f"{', '.join(WHEELS)}, --cars in 1-99", file=sys.stderr)
        return 2
    if args.score_only and not args.out.exists():
        print(f"error: {args.out} does not exist", file=sys.stderr)
        return 2
    if not args.score_only:
        collect(fams, args.cars, wheels, args.out)
    report(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
