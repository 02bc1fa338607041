"""A held-out family's whole-car errors by class, under the model chosen on the other families.

For one family of a collect of ``benchmarks/attribution_families.py``, the attribution is chosen on
every other family in the file (``choose(train, DEFAULT_MODEL, platt=False)``, as ``rotate`` does)
and, separately, the shipped model is applied. Each whole-car line stated "wheel" that is not that
wheel's polygon, and each polygon not stated "wheel", is put in one class:

- extra: ``copy`` (another wheel of the car carries this order), ``beside`` (a polygon of this
  wheel one order away), ``corrugation`` (the case's corrugation order), ``hum`` (within half an
  order of a hum tone or its 2nd/3rd harmonic), ``fastener`` (within half an order of the fastener
  passing frequency), ``track line`` (stated on 3 or more boxes, no polygon of that order),
  ``other``;
- missed: ``unresolved`` (stated, but not as "wheel") or ``not stated`` (the rules or the
  detection left it out), split by order 1-2, 3-8 and 9-36.

Usage::

    python benchmarks/family_failures.py /tmp/attr.jsonl --family simvar
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

import attribution_families as af


def _car_lines(case: dict[str, Any]) -> tuple[float, tuple[float, ...], float | None]:
    """(wheel radius m, hum tones Hz, fastener or sleeper spacing m or None) of ``case``'s car."""
    fam = case["family"]
    if fam == "simvar":
        from simvar_family import draw_car

        car = draw_car(case)
        return car.wheel_radius, (car.hum_hz,) if case["hum"] else (), float(car.params.track.fastener_spacing)
    if fam == "modal":
        from tests.validation.modal_car import random_car

        mc = random_car(np.random.default_rng(case["seed"]))
        return mc.wheel_radius, tuple(f for f, _ in mc.hum) if case["hum"] else (), mc.sleeper_spacing
    if fam == "independent":
        from tests.validation.independent_car import HIDDEN, HIGH_SPEED, INTERCITY, METRO

        veh = (METRO, INTERCITY, HIGH_SPEED, HIDDEN)[int(np.random.default_rng(case["seed"]).integers(0, 4))]
        return veh.wheel_radius, tuple(f for f, _ in veh.hum) if case["hum"] else (), None
    return 0.46, (), 0.65  # simulator: default car and track, no hum


def extra_class(case: dict[str, Any], wheel: str, order: int, stated_on: int) -> str:
    """The class of a line stated "wheel" on ``wheel`` at ``order`` that is not its polygon."""
    polys = {w: set(map(int, p)) for w, p in case["polygons"].items()}
    if any(order in p for w, p in polys.items() if w != wheel):
        return "copy"
    if any(abs(order - n) == 1 for n in polys.get(wheel, ())):
        return "beside"
    if case["corr_order"] and order == case["corr_order"]:
        return "corrugation"
    radius, hum, spacing = _car_lines(case)
    f_rot = case["speed_kmh"] / 3.6 / (2 * math.pi * radius)
    if any(abs(order * f_rot - k * f0) <= 0.5 * f_rot for f0 in hum for k in (1, 2, 3)):
        return "hum"
    if spacing and abs(order - 2 * math.pi * radius / spacing) <= 0.5:
        return "fastener"
    if stated_on >= 3:
        return "track line"
    return "other"


def classify(rows: list[dict[str, Any]], family: str, model: Any) -> tuple[Counter[str], list[str]]:
    """Counts of each class over ``family``'s whole cars under ``model``, and one line per error."""
    n_cars = max(r["car"] for r in rows if r["family"] == family and r["car"] < 100) + 1
    drawn = {c["car"]: c for c in af.cases(family, n_cars)}
    counts: Counter[str] = Counter()
    lines = []
    for r in rows:
        if r["family"] != family or r["view"] != "whole":
            continue
        case = drawn[r["car"]]
        af._observable(case, _car_lines(case)[0])
        want = {(w["wheel"], w["order"]) for w in r["want"]}
        firm: set[tuple[str, int]] = set()
        stated: Counter[int] = Counter()
        for s in r["stated"]:
            if s["x"] and af._is_dropped(s["x"], model):
                continue
            stated[s["order"]] += 1
            if not af._ambiguous(s, model, af._rail_boxes(r, s["wheel"])):
                firm.add((s["wheel"], s["order"]))
        kept = {(s["wheel"], s["order"]) for s in r["stated"] if not (s["x"] and af._is_dropped(s["x"], model))}
        head = f"car {r['car']} ({r['kind']}, {r['speed_kmh']} km/h, polygons {case['polygons']}" + (
            f", corrugation {case['corr_order']}" if case["corr_order"] else "") + (", hum" if case["hum"] else "") + ")"
        for w, n in sorted(firm - want):
            k = "extra: " + extra_class(case, w, n, stated[n])
            counts[k] += 1
            lines.append(f"{k}: {head}: {w} order {n}")
        for w, n in sorted(want - firm):
            band = "1-2" if n <= 2 else "3-8" if n <= 8 else "9-36"
            k = f"missed {band}: " + ("unresolved" if (w, n) in kept else "not stated")
            counts[k] += 1
            lines.append(f"{k}: {head}: {w} order {n}")
    return counts, lines


def main(argv: list[str] | None = None) -> int:
    from polywheel.detect.attribution import DEFAULT_MODEL

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path", type=Path)
    ap.add_argument("--family", required=True, choices=af.FAMILIES)
    args = ap.parse_args(argv)
    rows = af.load(args.path)
    if not any(r["family"] == args.family for r in rows) or all(r["family"] == args.family for r in rows):
        print(f"error: {args.path} needs rows of {args.family} and of another family", file=sys.stderr)
        return 2
    models = {"fit on the other families": af.choose([r for r in rows if r["family"] != args.family], DEFAULT_MODEL,
                                                     platt=False),
              "shipped": DEFAULT_MODEL}
    for name, m in models.items():
        counts, lines = classify(rows, args.family, m)
        print(f"\n## {args.family} held out, {name}")
        for k, v in sorted(counts.items()):
            print(f"- {k}: {v}")
        print()
        for line in lines:
            print(f"    {line}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
