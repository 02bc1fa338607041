"""Phantom orders from a corrugated route section, before and after the fleet's place rule.

A simulated fleet of single instrumented wheelsets (axle boxes 1L, 1R; ``model="wheelset"``),
sections A and B, a corrugation on B at order 17.03 of the nominal wheel (within the
single-recording allowance of 17). Counted against ``truth.json``: *phantoms* are order-17
findings on wheels without that polygon (before: all stored; after: those the place rule did
not move to the track), *polygons kept* the true orders' findings not moved to the track.

Run ``python benchmarks/fleet_place.py [--trains 3 --days 3 --duration 2]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from polywheel.fleet import analyze_fleet, discover, open_store, simulate_fleet
from polywheel.fleet.engines import LocalEngine
from polywheel.fleet.track_place import apply_track_place


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trains", type=int, default=3)
    ap.add_argument("--days", type=int, default=3)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "fleet"
        simulate_fleet(root, trains=args.trains, days=args.days, seed=args.seed, duration=args.duration,
                       model="wheelset", wheels=("1L", "1R"), sections=("A", "B"), corrugated_section="B")
        truth = json.loads((root / "truth.json").read_text())
        orders = {w["wheel"]: w["order"] for w in truth["wheels"]}
        phantom = round(truth["corrugation"]["order"])
        with open_store(Path(tmp) / "s.db") as st:
            summary = analyze_fleet(discover([root / "catalog.csv"]), st, engine=LocalEngine(workers=args.workers))
            result = apply_track_place(st, settings_hash=summary.settings_hash)
            counts = {"phantom_before": 0, "phantom_after": 0, "polygon": 0, "polygon_kept": 0, "other": 0}
            for obs in st.observations():
                wid = f"{obs['train']}/{obs['car']}/{obs['wheel_position']}"
                for o in obs["orders"]:
                    moved = o["track_place_reason"] is not None
                    if o["order"] == orders[wid]:
                        counts["polygon"] += 1
                        counts["polygon_kept"] += not moved
                    elif o["order"] == phantom:
                        counts["phantom_before"] += 1
                        counts["phantom_after"] += not moved
                    else:
                        counts["other"] += 1
        print(f"{summary.done} runs analysed; wheel orders {sorted(set(orders.values()))}; "
              f"phantom findings {counts['phantom_before']} -> {counts['phantom_after']}; "
              f"polygon findings kept {counts['polygon_kept']}/{counts['polygon']}; other orders {counts['other']}")
        for line in result.lines():
            print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
