"""Every finding of the full grid and the validation report, for a before/after comparison.

A restructuring of the detector must not change what it finds. This script runs the cases
of ``benchmarks/full_grid.py`` and ``benchmarks/validation_report.py`` and writes each
analysed recording's findings (orders, amplitudes, excluded lines, warnings; not the
settings or the version) as one JSON line. The simulated recordings are cached by their
scenario, so a rerun on new detector code analyses exactly the same samples and takes
minutes instead of the simulator's time.

Usage::

    python benchmarks/findings_digest.py --cache /tmp/pw-cache --out before.jsonl
    # ... change the detector ...
    python benchmarks/findings_digest.py --cache /tmp/pw-cache --out after.jsonl
    python benchmarks/findings_digest.py --compare before.jsonl after.jsonl
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import pickle
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: Fields that say how the analysis ran rather than what it found (they may change freely).
_VOLATILE = ("settings", "version", "source")
#: Per-line fields added by a restructuring (codes beside the unchanged messages), the
#: roughness spectrum (issue 24), the attribution (issue 22) with its reasons and the cross-talk
#: separation's share of the uncertainty, which a digest written before them lacks.
_ADDED_FIELDS = ("rule", "status", "status_reason", "roughness_spectrum", "attribution", "possible_wheels", "state",
                 "unresolved_because", "separation_uncertainty_db")


def _strip(doc: dict[str, Any], ignore: tuple[str, ...]) -> dict[str, Any]:
    doc = {k: v for k, v in doc.items() if k not in _VOLATILE}
    for ch in doc.get("channels", []):
        for key in ignore:
            ch.pop(key, None)
        for line in (*ch.get("excluded_lines", []), *ch.get("orders", [])):
            for key in ignore:
                line.pop(key, None)
    return doc


def _stated(doc: dict[str, Any]) -> dict[tuple[str, int], dict[str, Any]]:
    return {(c["channel"], int(o["order"])): o for c in doc.get("channels", []) for o in c.get("orders", [])}


def run(cache: Path, out: Path, *, quick: bool) -> int:
    """Run both grids with a caching simulator and a recording analyser; write JSON lines."""
    import polywheel.detect as detect
    import polywheel.dynamics as dynamics

    cache.mkdir(parents=True, exist_ok=True)
    real_simulate, real_analyze = dynamics.simulate, detect.analyze
    label: list[str] = ["?"]
    lines: list[str] = []

    def cached_simulate(scenario: Any, **kw: Any) -> Any:
        text = repr((scenario, sorted(kw.items())))
        if getattr(scenario, "track_joints", None) is not None:  # not in the Scenario's repr (older keys stay)
            text += repr(scenario.track_joints)
        key = hashlib.sha256(text.encode()).hexdigest()[:24]
        path = cache / f"{key}.pkl"
        if path.exists():
            return pickle.loads(path.read_bytes())
        rec = real_simulate(scenario, **kw)
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps(rec))
        tmp.replace(path)
        return rec

    last_call: list[Any] = [None]

    def recording_analyze(recording: Any, **kw: Any) -> Any:
        findings = real_analyze(recording, **kw)
        # a benchmark's untimed warm-up analyses the same recording the same way just before:
        # one line per distinct call, so that a warm-up added to a script changes nothing here
        call = (recording, repr(sorted(kw.items())))  # the object itself: no reused id()
        if last_call[0] is not None and last_call[0][0] is recording and last_call[0][1] == call[1]:
            return findings
        last_call[0] = call
        doc = findings.to_dict()
        lines.append(json.dumps({"case": label[0], "n": len(lines), "findings": _strip(doc, ())},
                                sort_keys=True))
        return findings

    dynamics.simulate = cached_simulate
    detect.analyze = recording_analyze
    import full_grid
    import validation_report

    full_grid.simulate, full_grid.analyze = cached_simulate, recording_analyze
    validation_report.analyze = recording_analyze
    label[0] = "full_grid"
    with contextlib.redirect_stdout(io.StringIO()):
        full_grid.main(["300", "0.05"] if quick else [])
    label[0] = "validation"
    with contextlib.redirect_stdout(io.StringIO()):
        validation_report.main(["--quick"] if quick else [])
    out.write_text("\n".join(lines) + "\n")
    print(f"{len(lines)} analysed recordings -> {out}")
    return 0


def compare(before: Path, after: Path) -> int:
    """Exit 0 when both files hold the same findings (ignoring the added code fields).

    Also says which findings changed: (channel, order) no longer stated (and the rule that now
    excludes it), newly stated, and those whose amplitude or confidence changed.
    """
    a = [json.loads(s) for s in before.read_text().splitlines() if s.strip()]
    b = [json.loads(s) for s in after.read_text().splitlines() if s.strip()]
    if len(a) != len(b):
        print(f"different numbers of recordings: {len(a)} vs {len(b)}")
        return 1
    differ = 0
    gone: list[str] = []
    new: list[str] = []
    n_amp = n_conf = 0
    for x, y in zip(a, b, strict=True):
        fx = _strip(x["findings"], _ADDED_FIELDS)
        fy = _strip(y["findings"], _ADDED_FIELDS)
        if fx != fy:
            differ += 1
            if differ <= 5:
                print(f"recording {x['n']} ({x['case']}) differs:")
                print("  before:", json.dumps(fx)[:600])
                print("  after: ", json.dumps(fy)[:600])
        sx, sy = _stated(fx), _stated(fy)
        rules = {(c["channel"], round(float(e.get("order_estimate") or -1))): e.get("rule") or "?"
                 for c in y["findings"].get("channels", []) for e in c.get("excluded_lines", [])}
        for key in sorted(set(sx) - set(sy)):
            gone.append(f"{x['n']} ({x['case']}) {key[0]} order {key[1]} -> {rules.get(key, 'not stated')}")
        new += [f"{x['n']} ({x['case']}) {k[0]} order {k[1]}" for k in sorted(set(sy) - set(sx))]
        for key in set(sx) & set(sy):
            n_amp += sx[key]["amplitude_mm"] != sy[key]["amplitude_mm"]
            n_conf += sx[key].get("confidence") != sy[key].get("confidence")
    print(f"{len(a)} recordings, {differ} differ")
    print(f"stated orders: {len(gone)} no longer stated, {len(new)} newly stated, "
          f"{n_amp} with another amplitude, {n_conf} with another confidence")
    for text in gone[:40]:
        print("  no longer stated:", text)
    for text in new[:40]:
        print("  newly stated:    ", text)
    return 1 if differ else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, default=Path("/tmp/polywheel-digest-cache"))
    ap.add_argument("--out", type=Path)
    ap.add_argument("--quick", action="store_true", help="one full-grid cell and the quick validation")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = ap.parse_args(argv)
    if args.compare:
        return compare(*args.compare)
    if args.out is None:
        ap.error("--out is required unless --compare is given")
    return run(args.cache, args.out, quick=args.quick)


if __name__ == "__main__":
    raise SystemExit(main())
