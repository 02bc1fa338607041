"""What the attribution's confidence is worth on a family it was not fitted on, and what mends it.

Offline, on a collect of :mod:`attribution_families` (each line's features, truth and the stored
lines of every axle box of the whole car). Leave-one-family-out: the weights and thresholds are
chosen on the other families (:func:`attribution_families.choose`) and every whole-car line of the
held-out family is scored: expected calibration error (ECE, over the reliability bins), log loss,
the reliability bins, and the F1 of the lines stated "wheel". Each line is classed by what states it
(``wheel``, or the rule that states it ``unresolved``: the rail, a copy of the axle partner, the
shared partner path, improbable with a stronger box, improbable on its own) and by ``k``, the wheels
it then names.

Remedies of the stated confidence (none changes a decision unless it says so):

- ``cap 1/k``: every line stated unresolved among ``k`` named wheels states at most ``1/k``;
- ``cap 1/k, rules``: only those the rules of :data:`attribution_named.RULES` state unresolved (the
  rail's, the axle partner's, the shared path's: whatever the probability), not the improbable ones
  (:func:`polywheel.detect.confidence.stated_confidence`, shipped);
- ``Platt`` / ``isotonic``: the score recalibrated by a map fitted on scores each *training*
  family got from weights fitted on the other training families (nested; the held-out family is
  never seen);
- ``ridge 10`` / ``ridge 30``: shrinkage of the weights (changes the decisions: its F1 is shown);
- ``car rule``: the both-rails rule emulated (a line alike within a factor 2, above detection, on every
  box of both rails, >= 3 a rail, is stated unresolved naming those wheels).

Usage::

    python benchmarks/attribution_families.py collect --cars 60 --out /tmp/attr.jsonl
    python benchmarks/attribution_calibration.py /tmp/attr.jsonl
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import attribution_families as af
from attribution_named import RULES, classify

EDGES = (0.0, 0.5, 0.7, 0.8, 0.9, 0.97, 1.0001)


def ece(p: np.ndarray, y: np.ndarray) -> float:
    """Expected calibration error over :data:`EDGES` (weighted by the lines in each bin)."""
    total = 0.0
    for lo, hi in zip(EDGES[:-1], EDGES[1:], strict=True):
        sel = (p >= lo) & (p < hi)
        if sel.any():
            total += sel.sum() * abs(float(p[sel].mean()) - float(y[sel].mean()))
    return total / max(len(p), 1)


def logloss(p: np.ndarray, y: np.ndarray) -> float:
    q = np.clip(p, 1e-4, 1 - 1e-4)
    return float(-np.mean(y * np.log(q) + (1 - y) * np.log(1 - q)))


def pav(score: np.ndarray, y: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """Isotonic (non-decreasing) map of score to the fraction true, pool-adjacent-violators;
    applied by linear interpolation between the blocks' mean scores, clipped to [0.01, 0.99]."""
    order = np.argsort(score)
    xs, ys = score[order], y[order].astype(float)
    blocks: list[list[float]] = []  # [sum y, count, sum x]
    for xv, yv in zip(xs, ys, strict=True):
        blocks.append([yv, 1.0, xv])
        while len(blocks) > 1 and blocks[-2][0] / blocks[-2][1] >= blocks[-1][0] / blocks[-1][1]:
            a = blocks.pop()
            blocks[-1] = [blocks[-1][0] + a[0], blocks[-1][1] + a[1], blocks[-1][2] + a[2]]
    bx = np.array([b[2] / b[1] for b in blocks])
    by = np.clip(np.array([b[0] / b[1] for b in blocks]), 0.01, 0.99)
    return lambda s: np.interp(s, bx, by)


def nested_scores(rows: list[dict[str, Any]], ridge: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Scores of each family's whole-car lines under weights fitted on the other families of ``rows``."""
    fams = sorted({r["family"] for r in rows})
    sc, tr = [], []
    for f in fams:
        x, y = af._xy([r for r in rows if r["family"] != f], ("whole",))
        xt, yt = af._xy([r for r in rows if r["family"] == f], ("whole",))
        b0, wts = af.fit_logistic(x[:, :-1], y, ridge)
        sc.append(b0 + xt[:, :-1] @ np.array(wts))
        tr.append(yt)
    return np.concatenate(sc), np.concatenate(tr)


def lines_of(rows: list[dict[str, Any]], model: Any, car_rule: bool, view: str = "whole"
             ) -> list[tuple[float, float, bool, str, int]]:
    """(score, p, true, why, k) of every whole-car line of ``rows``."""
    whole = {(r["family"], r["car"]): r["lines"] for r in rows if r["view"] == "whole"}
    out = []
    for r in rows:
        if r["view"] not in ((view,) if view == "whole" else ("box", "wheelset")):
            continue
        for s in r["stated"]:
            if not s["x"]:
                continue
            x = s["x"]
            score = model.intercept + float(np.dot(model.weights, x))
            why, k = classify(r, s, model, whole[(r["family"], r["car"])], af._rail_boxes(r, s["wheel"]), car_rule)
            if why == "wheel" and s["order"] <= 2 and r["speed_kmh"] < 80.0:
                why = "wheel (order 1-2, < 80 km/h)"
            out.append((score, af._p(model, x), bool(s["true"]), why, k))
    return out


def wheel_f1(rows: list[dict[str, Any]], model: Any, car_rule: bool) -> float:
    whole = {(r["family"], r["car"]): r["lines"] for r in rows if r["view"] == "whole"}
    tp = fp = fn = 0
    for r in rows:
        if r["view"] != "whole":
            continue
        firm = {(s["wheel"], s["order"]) for s in r["stated"] if s["x"]
                and classify(r, s, model, whole[(r["family"], r["car"])], af._rail_boxes(r, s["wheel"]), car_rule)[0] == "wheel"}
        want = {(w["wheel"], w["order"]) for w in r["want"]}
        tp, fp, fn = tp + len(firm & want), fp + len(firm - want), fn + len(want - firm)
    return 1.0 if tp + fp + fn == 0 else 2 * tp / (2 * tp + fp + fn)


def bins(p: np.ndarray, y: np.ndarray) -> str:
    cells = []
    for lo, hi in zip(EDGES[:-1], EDGES[1:], strict=True):
        sel = (p >= lo) & (p < hi)
        if sel.any():
            cells.append(f"{lo:.2f}-{min(hi, 1):.2f}: {int(sel.sum())}, {p[sel].mean():.2f} -> {y[sel].mean():.2f}")
    return "; ".join(cells)


def study(path: Path) -> int:
    from polywheel.detect.attribution import DEFAULT_MODEL

    rows = af.load(path)
    fams = [f for f in af.FAMILIES if any(r["family"] == f for r in rows)]
    table: list[str] = []
    rel: list[str] = []
    kinds: list[str] = []
    chosen = {held: af.choose([r for r in rows if r["family"] != held], DEFAULT_MODEL, platt=False) for held in fams}
    for car_rule in (False, True):
        for held in fams:
            test = [r for r in rows if r["family"] == held]
            train = [r for r in rows if r["family"] != held]
            models = {"shipped": DEFAULT_MODEL, "LOFO": chosen[held]}
            for ridge in (10.0, 30.0):
                fitted = af.fit_two_stage(train, ridge=ridge, platt=False)
                models[f"LOFO ridge {ridge:g}"] = dataclasses.replace(models["LOFO"], **fitted)
            a, b = af.cross_family_platt(train)
            iso = pav(*nested_scores(train))
            for name, m in models.items():
                ls = lines_of(test, m, car_rule)
                sc = np.array([v[0] for v in ls])
                p = np.array([v[1] for v in ls])
                y = np.array([v[2] for v in ls], dtype=float)
                amb = np.array([not v[3].startswith("wheel") for v in ls])
                ruled = np.array([v[3] in RULES for v in ls])
                cap = np.array([1.0 / v[4] for v in ls])
                f1 = wheel_f1(test, m, car_rule)
                variants = {"as fitted": p, "cap 1/k": np.where(amb, np.minimum(p, cap), p),
                            "cap 1/k, rules": np.where(ruled, np.minimum(p, cap), p)}
                if name == "LOFO":
                    platt = 1 / (1 + np.exp(-(a + b * sc)))
                    variants["Platt (nested)"] = platt
                    variants["isotonic (nested)"] = iso(sc)
                    variants["Platt + cap 1/k"] = np.where(amb, np.minimum(platt, cap), platt)
                    variants["isotonic + cap 1/k"] = np.where(amb, np.minimum(iso(sc), cap), iso(sc))
                    variants["Platt + cap 1/k, rules"] = np.where(ruled, np.minimum(platt, cap), platt)
                for vname, q in variants.items():
                    table.append(f"| {'on' if car_rule else 'off'} | {held} | {name} | {vname} | {len(q)} | "
                                 f"{ece(q, y):.3f} | {logloss(q, y):.3f} | {f1:.3f} |")
                    rel.append(f"  car rule {'on ' if car_rule else 'off'} {held:11s} {name:16s} {vname:20s} {bins(q, y)}")
                if name in ("shipped", "LOFO"):
                    for why in sorted({v[3] for v in ls}):
                        sel = np.array([v[3] == why for v in ls])
                        ks = sorted({v[4] for v in ls if v[3] == why})
                        kinds.append(f"| {'on' if car_rule else 'off'} | {held} | {name} | {why} | {int(sel.sum())} | "
                                     f"{p[sel].mean():.2f} | {y[sel].mean():.2f} | {int((p[sel] >= 0.7).sum())} "
                                     f"({y[sel & (p >= 0.7)].mean() if (sel & (p >= 0.7)).any() else float('nan'):.2f}) | "
                                     f"{ks[0]}-{ks[-1]}, mean {np.mean([v[4] for v in ls if v[3] == why]):.1f} |")
            # partial cars (box, wheelset): the confidence an unrecorded wheel rescales
            for name in ("shipped", "LOFO"):
                m = models[name]
                ls = lines_of(test, m, car_rule, view="partial")
                p = np.array([v[1] for v in ls])
                y = np.array([v[2] for v in ls], dtype=float)
                amb = np.array([v[3] in RULES for v in ls])
                cap = np.array([1.0 / v[4] for v in ls])
                allcap = np.array([not v[3].startswith("wheel") for v in ls])
                for vname, q in {"as fitted": p, "cap 1/k, rules": np.where(amb, np.minimum(p, cap), p),
                                 "cap 1/k (every unresolved)": np.where(allcap, np.minimum(p, cap), p)}.items():
                    table.append(f"| {'on' if car_rule else 'off'} | {held} (partial) | {name} | {vname} | {len(q)} | "
                                 f"{ece(q, y):.3f} | {logloss(q, y):.3f} | |")
                    rel.append(f"  car rule {'on ' if car_rule else 'off'} {held + ' partial':11s} {name:16s} "
                               f"{vname:20s} {bins(q, y)}")
            print(f"{held} done (car rule {car_rule})", file=sys.stderr)
    print("| car rule | held out | weights | stated confidence | lines | ECE | log loss | F1 'wheel' |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(table))
    print("\n| car rule | held out | weights | stated by | lines | mean p | fraction true | p >= 0.7 (true) | k |")
    print("|---|---|---|---|---|---|---|---|---|")
    print("\n".join(kinds))
    print("\nreliability (bin: lines, mean stated confidence -> fraction true)")
    print("\n".join(rel))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path", type=Path)
    args = ap.parse_args(argv)
    if not args.path.exists():
        print(f"error: {args.path} does not exist", file=sys.stderr)
        return 2
    return study(args.path)


if __name__ == "__main__":
    raise SystemExit(main())
