"""One-channel recordings of one wheel from three generator families: choose on two, score on the third.

The issue-22 checks "single channel: F1 of stated findings" and "false alarms" on files that hold
one axle box of one wheel. Families (none shares physics with another):

- ``sim``: :mod:`polywheel.dynamics` (``model="wheelset"``, wheel 1L, rail roughness);
- ``indep``: ``tests/validation/independent.py`` (one wheel on a Winkler rail, linear, frequency
  domain; fastener lines, broadband roughness, noise);
- ``chain4``: ``tests/validation/chain4.py`` (car-bogie-axle box-wheel chain, nonlinear Hertz
  contact, rail mode on a sleeper-modulated foundation, integrated in time).

Each record draws (seeded): fs from 2, 5, 10, 12.8, 20 kHz; 40-380 km/h (a third a ramp of
+-5-15 %); a worn wheel of 0.40-0.47 m whose file states its radius within +-2.5 mm; a round wheel
(1 in 4), one polygon (1 in 2) or two, orders 1-36 (a third of them 1-8) at 0.02-0.10 mm
(log-uniform), trimmed to 1.5 kHz and 0.4 fs; whole-record rail corrugation at a random order
8-40 (1 in 5; ``corr_on_order`` marks one within the radius uncertainty of an integer, which no
single channel can tell from a polygon); electrical hum, three harmonics of 50 or 16.7 Hz at
0.5-3 m/s^2 (1 in 3); sensor noise 0.3-2 m/s^2; 2 s or 16 wheel revolutions (at most 5 s).

``collect`` analyses each record as a user would (``analyze``, defaults, no pictures) with the
shipped attribution except that no line is dropped as noise and the ``contact_tone`` rule is off,
and keeps every stated line with its attribution features. ``rotate`` then chooses
:attr:`AttributionModel.alone_drop_below` on two families (the largest F1 over both, the middle of
the best interval on a log scale) and scores it once on the third, in every rotation; then
``contact_tone.MARGIN`` the same way (the tones applied to the collected lines first, as the
analysis does); and reports the shipped values on each family. Scores: F1 of stated orders (either
attribution; an order is a hit when it is a polygon order of the wheel), round wheels with any
order stated, the lines dropped that were true.

``--clusters K`` adds K records per family (from index :data:`CLUSTER_START`) whose wheel carries
three polygons of adjacent orders, as worn wheels do: each order is the third-order tone ``2n - m``
of the other two, so these records put a price on the tone rule, which the one- and two-polygon
records cannot (there a true line is at most the tone of a true line and a false one). ``--pairs
K`` adds K records (from :data:`PAIR_START`) whose polygon of order 2-18 carries its second
harmonic at 0.1-0.6 of its size (a polygon that is not a sine): the price of the harmonic rules.

Usage::

    python benchmarks/single_channel_families.py collect --n 150 --out /tmp/sc.jsonl [--families sim,indep]
    python benchmarks/single_channel_families.py collect --n 0 --clusters 50 --pairs 50 --out /tmp/cl.jsonl
    python benchmarks/single_channel_families.py rotate /tmp/sc.jsonl /tmp/cl.jsonl [--partial /tmp/attr.jsonl ...]

``--partial`` takes ``attribution_families.py`` collects (they keep the lone lines the drop takes,
marked ``lone_dropped``; those made on 2026-12-25 before the mark, with the drop at 0.4, lack them):
a threshold that drops a true line of their one-box or one-wheelset views is not chosen (the
partial-car recall check).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import io
import json
import math
import sys
import types
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "validation"))

FAMILIES = ("sim", "indep", "chain4")
FS_CHOICES = (2000.0, 5000.0, 10000.0, 12800.0, 20000.0)
#: alone_drop_below values tried by ``rotate`` (0: drop nothing)
THRESHOLDS = (0.0, 0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5)
#: Records from this index on carry three polygons of adjacent orders (``collect --clusters``).
CLUSTER_START = 1000
#: Records from this index on carry a polygon and its second harmonic (``collect --pairs``).
PAIR_START = 2000
#: ``contact_tone.MARGIN`` values tried by ``rotate`` (0: the rule is off)
MARGINS = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)


def band_limit_hz(fs: float) -> float:
    """The highest polygon line frequency counted as observable."""
    return min(1500.0, 0.4 * fs)


def draw(family: str, i: int, seed: int = 0) -> dict[str, Any]:
    """The seeded parameters of record ``i`` of ``family``."""
    rng = np.random.default_rng([seed, i, 1 + FAMILIES.index(family), 22])
    fs = float(rng.choice(FS_CHOICES))
    speed = float(rng.uniform(40.0, 380.0))
    ramp = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 0.15)) if rng.uniform() < 1 / 3 else 0.0
    radius = float(rng.uniform(0.40, 0.47))
    given = radius + float(rng.uniform(-2.5e-3, 2.5e-3))
    k = rng.uniform()
    count = 0 if k < 0.25 else 1 if k < 0.75 else 2
    polygons: dict[int, float] = {}
    while len(polygons) < count:
        n = int(rng.integers(1, 9)) if rng.uniform() < 1 / 3 else int(rng.integers(1, 37))
        polygons[n] = round(float(math.exp(rng.uniform(math.log(0.02), math.log(0.10)))), 4)
    if i >= PAIR_START:  # a polygon and its second harmonic, as a polygon that is not a sine carries it
        crng = np.random.default_rng([seed, i, 1 + FAMILIES.index(family), 24])
        first = int(crng.integers(2, 19))
        a = round(float(math.exp(crng.uniform(math.log(0.02), math.log(0.10)))), 4)
        polygons = {first: a, 2 * first: round(max(0.005, a * float(crng.uniform(0.1, 0.6))), 4)}
    elif i >= CLUSTER_START:  # three adjacent orders, as worn wheels carry them (each the 2n - m tone of the others)
        crng = np.random.default_rng([seed, i, 1 + FAMILIES.index(family), 23])
        first = int(crng.integers(3, 31))
        polygons = {first + j: round(float(math.exp(crng.uniform(math.log(0.02), math.log(0.10)))), 4) for j in range(3)}
    corr_order = float(rng.uniform(8.0, 40.0)) if rng.uniform() < 0.2 else 0.0
    corr_mm = round(float(rng.uniform(0.005, 0.02)), 4) if corr_order else 0.0
    hum_base = float(rng.choice([50.0, 50.0 / 3])) if rng.uniform() < 1 / 3 else 0.0
    hum = [(hum_base * h, round(float(rng.uniform(0.5, 3.0)), 2)) for h in (1, 2, 3)] if hum_base else []
    noise = round(float(rng.uniform(0.3, 2.0)), 2)
    v_max = speed / 3.6 * (1 + abs(ramp))
    polygons = {n: a for n, a in polygons.items() if n * v_max / (2 * math.pi * radius) <= band_limit_hz(fs)}
    rev_s = 2 * math.pi * radius / (speed / 3.6)
    duration = round(float(min(5.0, max(2.0, 16 * rev_s))), 2)
    return {"family": family, "i": i, "fs": fs, "speed_kmh": speed, "ramp": ramp, "radius": radius,
            "given_radius": given, "polygons": {str(n): a for n, a in polygons.items()},
            "corr_order": corr_order, "corr_mm": corr_mm, "hum": hum, "noise": noise, "duration": duration,
            "gen_seed": int(rng.integers(0, 2**31))}


def corr_on_order(p: dict[str, Any], uncertainty: float) -> bool:
    """Whether the record's corrugation sits on an integer order within the analysis's radius
    uncertainty (read at the given radius; 0.05 order more for the read-out of a 2 s record): a
    line no single channel can tell from a polygon."""
    if not p["corr_order"]:
        return False
    seen = p["corr_order"] * p["given_radius"] / p["radius"]
    n = round(seen)
    return n >= 1 and abs(seen - n) <= max(uncertainty, 0.002) * n + 0.05


def record(p: dict[str, Any]) -> Any:
    """The one-channel :class:`polywheel.io.Recording` of the drawn parameters (hum added)."""
    from polywheel.io import Recording

    poly = {int(n): a for n, a in p["polygons"].items()}
    v, dur, fs, r = p["speed_kmh"], p["duration"], p["fs"], p["radius"]
    lam = 2 * math.pi * r / p["corr_order"] if p["corr_order"] else 0.0
    if p["family"] == "indep":
        import independent as ind

        sp = ((0.0, v), (dur, v * (1 + p["ramp"]))) if p["ramp"] else v
        sig = ind.generate(speed_kmh=sp, duration=dur, fs=fs, radius=r, polygon_mm=poly, noise_rms=p["noise"],
                           corrugation=(lam, p["corr_mm"], -1e3, 1e5) if lam else None, seed=p["gen_seed"])
        acc, speed = sig.acc, sig.speed_mps
    elif p["family"] == "chain4":
        import chain4

        sig4 = chain4.generate(speed_kmh=(v, v * (1 + p["ramp"])) if p["ramp"] else v, duration=dur, fs=fs,
                               radius=r, polygon_mm=poly, noise_rms=p["noise"], seed=p["gen_seed"],
                               corrugation=(lam, p["corr_mm"]) if lam else None)
        acc, speed = sig4.acc, sig4.speed_mps
    else:
        from polywheel.dynamics import Scenario, simulate
        from polywheel.excitation.track import Corrugation
        from polywheel.params import Harmonic

        prof = ((0.0, v), (dur, v * (1 + p["ramp"]))) if p["ramp"] else None
        sc = Scenario(speed_kmh=v, duration=dur, fs=fs, model="wheelset", wheels=("1L",), wheel_radii={"1L": r},
                      polygons={"1L": tuple(Harmonic(order=n, amplitude=a * 1e-3) for n, a in poly.items())},
                      speed_profile_kmh=prof, rail_roughness=True, noise_rms=p["noise"], seed=p["gen_seed"],
                      corrugation=Corrugation(wavelength=lam, amplitude=p["corr_mm"] * 1e-3, start=-100.0,
                                              length=1e4) if lam else None)
        rec = simulate(sc).select(["axlebox_1L"])
        acc, speed = np.asarray(rec.channels["axlebox_1L"]), rec.speed
    t = np.arange(acc.size) / fs
    hum_rng = np.random.default_rng([p["gen_seed"], 50])
    for f0, a in p["hum"]:
        acc = acc + a * np.sin(2 * math.pi * f0 * t + hum_rng.uniform(0, 2 * math.pi))
    return Recording(channels={"axlebox_1L": acc}, fs=fs, speed=speed, wheel_radius=p["given_radius"])


def collect_one(p: dict[str, Any]) -> dict[str, Any]:
    """Analyse the record of ``p``: every stated line with its features (no line dropped as noise)."""
    import polywheel.detect.analysis as analysis
    import polywheel.detect.rules.contact_tone as contact_tone
    from polywheel.detect import AnalysisConfig, analyze
    from polywheel.detect.attribution import DEFAULT_MODEL, attribute

    keep = dataclasses.replace(DEFAULT_MODEL, alone_drop_below=0.0)
    plain, plain_margin = analysis.attribute, contact_tone.MARGIN
    analysis.attribute = lambda r, e, c: attribute(r, e, c, keep)  # type: ignore[assignment]
    contact_tone.MARGIN = 0.0  # every tone kept: ``rotate`` applies the rule at each margin
    cfg = AnalysisConfig(tf_picture=False)
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            f = analyze(record(p), config=cfg)
        err = None
    except Exception as exc:  # noqa: BLE001 - a failure is a result here
        f, err = None, f"{type(exc).__name__}: {exc}"
    finally:
        analysis.attribute = plain  # type: ignore[assignment]
        contact_tone.MARGIN = plain_margin
    lines = []
    if f is not None:
        (c,) = f.channels
        for o in c.orders:
            x = f.attribution_features.get((c.channel, int(o.order)))
            lines.append({"order": int(o.order), "mm": round(float(o.amplitude_mm), 5), "attribution": o.attribution,
                          "state": o.state, "x": [round(float(v), 4) for v in (x or ())]})
    return p | {"error": err, "lines": lines, "corr_on_order": corr_on_order(p, cfg.radius_uncertainty)}


def collect(families: Iterable[str], n: int, seed: int, out: Path, clusters: int = 0, pairs: int = 0) -> None:
    """Append the records of each family missing from ``out`` (JSON lines): ``n`` drawn as above, then
    ``clusters`` of three adjacent orders and ``pairs`` of a polygon and its second harmonic."""
    done = set()
    if out.exists():
        done = {(r["family"], r["i"]) for r in map(json.loads, out.read_text().splitlines())}
    with out.open("a") as fh:
        for fam in families:
            for i in [*range(n), *range(CLUSTER_START, CLUSTER_START + clusters), *range(PAIR_START, PAIR_START + pairs)]:
                if (fam, i) not in done:
                    fh.write(json.dumps(collect_one(draw(fam, i, seed))) + "\n")
                    fh.flush()


@functools.lru_cache(maxsize=1)
def _delta0_mm() -> float:
    from polywheel.calibration.model import default_calibration
    from polywheel.detect.rules.contact_harmonic import static_compression

    return static_compression(default_calibration()) * 1e3


def stated(row: dict[str, Any], threshold: float, margin: float | None = None) -> set[int]:
    """The orders stated on the record with ``alone_drop_below`` = ``threshold`` (every line of a
    one-channel file is alone) and ``contact_tone.MARGIN`` = ``margin`` (``None``: the shipped one),
    applied in the analysis' order: the tones first, then the drop."""
    from polywheel.detect.attribution import DEFAULT_MODEL, is_alone_noise
    from polywheel.detect.rules import contact_tone

    m = dataclasses.replace(DEFAULT_MODEL, alone_drop_below=threshold)
    lines = [types.SimpleNamespace(order=s["order"], amplitude_mm=s["mm"]) for s in row["lines"]]
    tones = contact_tone.tones_of(lines, _delta0_mm(), contact_tone.MARGIN if margin is None else margin)
    return {s["order"] for s in row["lines"]
            if s["order"] not in tones and not (s["x"] and is_alone_noise(s["x"], m, witnessed=False))}


def score(rows: Sequence[dict[str, Any]], threshold: float, skip_corr_on_order: bool = False,
          margin: float | None = None) -> dict[str, Any]:
    """F1 of stated orders, round wheels with an order stated, true lines lost to the threshold and
    the tone margin (``None``: the shipped one)."""
    tp = fp = fn = alarms = rounds = lost = 0
    for r in rows:
        if skip_corr_on_order and r["corr_on_order"]:
            continue
        truth = {int(n) for n in r["polygons"]}
        got = stated(r, threshold, margin) if r["error"] is None else set()
        tp, fp, fn = tp + len(got & truth), fp + len(got - truth), fn + len(truth - got)
        lost += len((stated(r, 0.0, 0.0) - got) & truth)
        if not truth:
            rounds += 1
            alarms += bool(got)
    f1 = 2 * tp / (2 * tp + fp + fn) if tp + fp + fn else 1.0
    return {"f1": round(f1, 3), "tp": tp, "fp": fp, "fn": fn, "round_alarms": alarms, "rounds": rounds, "lost": lost}


def partial_recall(collects: Sequence[dict[str, Any]], threshold: float) -> dict[tuple[str, str], tuple[int, int]]:
    """(family, condition) -> (true lines stated, true lines) over the one-box and one-wheelset views of
    ``attribution_families.py`` collects (every line, the lone ones too), with ``alone_drop_below`` =
    ``threshold``. A line is alone when the features it was collected with hold no witness
    (dominance, copies and phase lock all 0: exact for one box, and for a wheelset whose partner is
    of another wheel size)."""
    from polywheel.detect.attribution import DEFAULT_MODEL, is_alone_noise

    m = dataclasses.replace(DEFAULT_MODEL, alone_drop_below=threshold)
    out: dict[tuple[str, str], tuple[int, int]] = {}
    for r in collects:
        if r["view"] not in ("box", "wheelset"):
            continue
        key = (r["family"], f"{r.get('radius_spread_mm', 0.0):g} mm {r.get('radii_given', 'exact')}")
        want = {(w["wheel"], w["order"]) for w in r["want"]}
        got = {(s["wheel"], s["order"]) for s in r["stated"]
               if not (s["x"] and is_alone_noise(s["x"], m, witnessed=bool(s["x"][2] or s["x"][3] or s["x"][8])))}
        hit, n = out.get(key, (0, 0))
        out[key] = (hit + len(want & got), n + len(want))
    return out


def middle_of_best(values: Sequence[float], keys: Sequence[tuple[float, float]]) -> float:
    """The middle, on a log scale, of the ``values`` whose key is the best (0 when 0 is among them)."""
    best = max(keys)
    run = [v for v, k in zip(values, keys, strict=True) if k == best]
    if run[0] == 0.0:
        return 0.0
    return float(math.exp(0.5 * (math.log(run[0]) + math.log(run[-1]))))


def choose(rows: Sequence[dict[str, Any]], families: Sequence[str],
           collects: Sequence[dict[str, Any]] = ()) -> float:
    """The threshold of the best summed F1 over ``families`` (the worst family's F1 breaks ties), the
    middle of the best run of :data:`THRESHOLDS` on a log scale; with ``collects``, only among the
    thresholds that lose no true line of their partial views (:func:`partial_recall`: the issue's
    partial-car recall)."""
    def key(t: float) -> tuple[float, float]:
        f1s = [score([r for r in rows if r["family"] == f], t)["f1"] for f in families]
        return round(sum(f1s), 6), round(min(f1s), 6)

    base = partial_recall(collects, 0.0) if collects else {}
    allowed = [t for t in THRESHOLDS if not collects or partial_recall(collects, t) == base]
    return middle_of_best(THRESHOLDS, [key(t) if t in allowed else (-math.inf, -math.inf) for t in THRESHOLDS])


def rotate(rows: Sequence[dict[str, Any]], collects: Sequence[dict[str, Any]] = ()) -> None:
    """Print the held-out table and the shipped value's scores (``collects``: :func:`choose`'s)."""
    from polywheel.detect.attribution import DEFAULT_MODEL

    fams = [f for f in FAMILIES if any(r["family"] == f for r in rows)]
    print("| held out | chosen on | alone_drop_below | F1 (drop nothing) | F1 | round wheels with an order "
          "| true lines lost | F1 without corrugation on an order |")
    print("|---|---|---|---|---|---|---|---|")
    for f in fams:
        train = [g for g in fams if g != f]
        t = choose(rows, train, collects)
        mine = [r for r in rows if r["family"] == f]
        s0, s = score(mine, 0.0), score(mine, t)
        print(f"| {f} | {', '.join(train)} | {t:.4f} | {s0['f1']:.3f} | {s['f1']:.3f} | "
              f"{s['round_alarms']} of {s['rounds']} (before {s0['round_alarms']}) | {s['lost']} | "
              f"{score(mine, t, skip_corr_on_order=True)['f1']:.3f} |")
    t_all = choose(rows, fams, collects)
    print(f"\nchosen on all families: {t_all:.4f}; shipped: {DEFAULT_MODEL.alone_drop_below}")
    if collects:
        shipped = partial_recall(collects, DEFAULT_MODEL.alone_drop_below)
        print("  partial-car recall, shipped (before the drop): " + "; ".join(
            f"{f} {c} {hit / n:.3f} ({base[0] / base[1]:.3f}) of {n}"
            for (f, c), (hit, n) in sorted(shipped.items()) for base in [partial_recall(collects, 0.0)[(f, c)]]))
    for f in fams:
        mine = [r for r in rows if r["family"] == f]
        s = score(mine, DEFAULT_MODEL.alone_drop_below)
        errs = sum(r["error"] is not None for r in mine)
        print(f"  shipped on {f}: {json.dumps(s)}, failures {errs}, corrugation on an order "
              f"{sum(r['corr_on_order'] for r in mine)}")


def rotate_margin(rows: Sequence[dict[str, Any]]) -> None:
    """Print the held-out table of ``contact_tone.MARGIN`` (chosen as the threshold is, among
    :data:`MARGINS`, ``alone_drop_below`` at the shipped value)."""
    from polywheel.detect.attribution import DEFAULT_MODEL
    from polywheel.detect.rules import contact_tone

    t = DEFAULT_MODEL.alone_drop_below
    fams = [f for f in FAMILIES if any(r["family"] == f for r in rows)]

    def key(margin: float, families: Sequence[str]) -> tuple[float, float]:
        f1s = [score([r for r in rows if r["family"] == f], t, margin=margin)["f1"] for f in families]
        return round(sum(f1s), 6), round(min(f1s), 6)

    def chosen(families: Sequence[str]) -> float:
        return middle_of_best(MARGINS, [key(m, families) for m in MARGINS])

    print("\n| held out | chosen on | contact_tone margin | F1 (rule off) | F1 | true lines lost |\n|---|---|---|---|---|---|")
    for f in fams:
        train = [g for g in fams if g != f]
        m = chosen(train)
        mine = [r for r in rows if r["family"] == f]
        s0, s1 = score(mine, t, margin=0.0), score(mine, t, margin=m)
        lost = s1["fn"] - s0["fn"]
        print(f"| {f} | {', '.join(train)} | {m:g} | {s0['f1']:.3f} | {s1['f1']:.3f} | {lost} |")
    print(f"\nchosen on all families: {chosen(fams):g}; shipped: {contact_tone.MARGIN:g}")


def failures(rows: Sequence[dict[str, Any]], threshold: float) -> None:
    """Every record whose stated orders differ from its truth at ``threshold``."""
    for r in rows:
        truth = {int(n) for n in r["polygons"]}
        got = stated(r, threshold) if r["error"] is None else set()
        if got != truth:
            print(f"{r['family']} {r['i']}: truth {sorted(truth)} stated {sorted(got)}; {r['speed_kmh']:.0f} km/h "
                  f"ramp {r['ramp']:+.2f} fs {r['fs']:.0f} R {r['radius']:.3f} corr {r['corr_order']:.2f} "
                  f"hum {[h[0] for h in r['hum']]} {r['error'] or ''}")


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect")
    c.add_argument("--n", type=int, default=150, help="records per family")
    c.add_argument("--clusters", type=int, default=0,
                   help="records per family with three polygons of adjacent orders (the tone rule's cost)")
    c.add_argument("--pairs", type=int, default=0,
                   help="records per family with a polygon and its second harmonic (the harmonic rules' cost)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--families", default=",".join(FAMILIES))
    c.add_argument("--out", type=Path, required=True, help="JSON lines (appended; records there are skipped)")
    r = sub.add_parser("rotate")
    r.add_argument("paths", type=Path, nargs="+")
    r.add_argument("--partial", type=Path, nargs="*", default=[], metavar="COLLECT",
                   help="attribution_families.py collects (every lone line kept): choose only thresholds "
                   "that lose none of their partial views' true lines")
    r.add_argument("--failures", type=float, default=None, metavar="THRESHOLD",
                   help="also list every record wrong at this alone_drop_below")
    args = ap.parse_args(argv)
    if args.cmd == "collect":
        fams = args.families.split(",")
        if unknown := sorted(set(fams) - set(FAMILIES)):
            raise SystemExit(f"error: unknown families {unknown}; choose among {', '.join(FAMILIES)}")
        collect(fams, args.n, args.seed, args.out, args.clusters, args.pairs)
        return 0
    rows = [json.loads(line) for p in args.paths for line in p.read_text().splitlines()]
    collects = [json.loads(line) for p in args.partial for line in p.read_text().splitlines()]
    rotate(rows, collects)
    rotate_margin(rows)
    if args.failures is not None:
        failures(rows, args.failures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
