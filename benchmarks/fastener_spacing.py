"""How often the record's support line gives the fastener spacing, and how far off it is, per family.

For each car of ``attribution_families.cases(family, n)`` (the whole car, the spacing not given):
the spacing :func:`polywheel.detect.geometry.record.resolve_geometry` reads from the record (taken
when it lies outside the 5 % window of the default, noted beside the default inside it) against the
spacing the generator drew:

- ``simvar``: ``simvar_family.draw_car(case).params.track.fastener_spacing``;
- ``modal``: ``tests/validation/modal_car.random_car(rng).sleeper_spacing`` (as ``build`` draws it);
- ``independent``: the vehicle's ``fastener_spacing`` (0.55-0.70 m);
- ``simulator-spacing``: the project's simulator on the default car with
  ``TrackParams(fastener_spacing=L)``, L uniform 0.55-0.70 m from the case's seed.

Run: ``PYTHONPATH=src:benchmarks:. python benchmarks/fastener_spacing.py --cars 30``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any

import numpy as np

import attribution_families as af

FAMILIES = ("simvar", "modal", "independent", "simulator-spacing")
#: A measured spacing this far (relative) from the drawn one is wrong.
WRONG = 0.02


def _simulator_at_spacing(case: dict[str, Any]) -> tuple[Any, float]:
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import ParameterSet, TrackParams

    spacing = float(np.random.default_rng([case["seed"], 13]).uniform(0.55, 0.70))
    params = dataclasses.replace(ParameterSet(), track=dataclasses.replace(TrackParams(), fastener_spacing=spacing))
    sc = Scenario(speed_kmh=case["speed_kmh"], duration=af.DURATION_S, track_irregularity="chinese", noise_rms=0.5,
                  seed=case["seed"], params=params)
    return simulate(sc), spacing


def recording_and_spacing(family: str, case: dict[str, Any]) -> tuple[Any, float]:
    """The case's whole-car recording (no spacing in its metadata) and the spacing drawn for it (m)."""
    if family == "simulator-spacing":
        return _simulator_at_spacing(case)
    rec = af.build(case)
    if family == "simvar":
        from simvar_family import draw_car

        spacing = float(draw_car(case).params.track.fastener_spacing)
    elif family == "modal":
        from tests.validation.modal_car import random_car

        spacing = float(random_car(np.random.default_rng(case["seed"])).sleeper_spacing)
    else:
        from tests.validation.independent_car import HIDDEN, HIGH_SPEED, INTERCITY, METRO

        rng = np.random.default_rng(case["seed"])
        spacing = float((METRO, INTERCITY, HIGH_SPEED, HIDDEN)[int(rng.integers(0, 4))].fastener_spacing)
    meta = {k: v for k, v in (rec.metadata or {}).items() if k != "fastener_spacing_m"}
    return dataclasses.replace(rec, metadata=meta), spacing


def measure(family: str, n: int) -> list[dict[str, Any]]:
    """One row per car: the drawn spacing, the geometry entry, the measured value and how it was read."""
    from polywheel.detect import AnalysisConfig
    from polywheel.detect.geometry.record import resolve_geometry

    source = "simulator" if family == "simulator-spacing" else family
    rows = []
    for case in af.cases(source, n):  # and its same-order cars (one order on 2-4 wheels)
        rec, drawn = recording_and_spacing(family, dict(case))
        cfg, src = AnalysisConfig().with_geometry()
        speed = np.broadcast_to(np.float64(rec.speed), (rec.n_samples,)) if np.ndim(rec.speed) == 0 \
            else rec.speed_series()
        entry = resolve_geometry(rec, speed, cfg, src).geometry["fastener_spacing_m"]
        value = entry["value"] if entry["source"] == "measured" else entry.get("measured")
        rows.append({"car": case["car"], "speed_kmh": case["speed_kmh"], "drawn": round(drawn, 4), "entry": entry,
                     "measured": value, "lone": entry.get("harmonic") is False,
                     "error": None if value is None else round(value / drawn - 1.0, 4)})
    return rows


def summary(family: str, rows: list[dict[str, Any]]) -> str:
    got = [r for r in rows if r["measured"] is not None]
    wrong = [r for r in got if abs(r["error"]) > WRONG]
    errs = [abs(r["error"]) for r in got]
    used = sum(1 for r in rows if r["entry"]["source"] == "measured")
    return (f"| {family} | {len(rows)} | {len(got)} ({sum(r['lone'] for r in got)} without harmonic) | {used} | "
            f"{100 * max(errs, default=math.nan):.2f} % | {len(wrong)} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cars", type=int, default=30)
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--verbose", action="store_true", help="one line per car")
    args = ap.parse_args()
    print("| family | cars | spacing read from the record | used (outside the 5 % window) | largest error | wrong (> 2 %) |")
    print("|---|---|---|---|---|---|")
    for family in args.families.split(","):
        rows = measure(family, args.cars)
        if args.verbose:
            for r in rows:
                print(r)
        print(summary(family, rows), flush=True)


if __name__ == "__main__":
    main()
