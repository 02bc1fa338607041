"""Track lines blamed on a wheel, and polygons lost, with one channel or one wheelset's two axle boxes.

The test set of issue 13 item 3: recordings where the rules that need three
or more axle boxes of a rail (``track_fixed`` measured positions, track
cancellation) cannot run.

- **simulator** (``polywheel.dynamics.simulate``, ``model="wheelset"``, axle
  boxes 1L and 1R, Chinese irregularity, 0.5 m/s² noise): rail corrugation
  over the whole record or over a stretch (both rails), round wheels; and
  polygons (orders 1-3 at 40-90 km/h, higher orders beside corrugation);
- **independent generator** (``tests/validation/independent.py``, no
  ``polywheel.dynamics``): the same kinds of case; a pair is two generator
  wheels (independent roughness and noise) running over the same corrugation.

Each case is analysed as a single channel (1L alone) and as the left/right
pair. A *track line blamed on a wheel*: an order within 0.5 of the
corrugation's order ``2 pi R / lambda`` reported on a wheel that has no
polygon there. A *polygon lost*: a polygon order not reported on its wheel.

Run ``python benchmarks/track_single.py [--quick] [--only sim|gen]``.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from polywheel.detect import AnalysisConfig, Findings, analyze
from polywheel.io import Recording, WheelPosition

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "validation"))
from independent import generate  # noqa: E402

R = 0.46
CFG = AnalysisConfig(tf_picture=False)


@dataclass(frozen=True)
class Case:
    """One recording of the set and its truth."""

    name: str
    source: str  # "sim" | "gen"
    speed_kmh: float
    duration_s: float
    fs: float
    polygons: dict[str, dict[int, float]] = field(default_factory=dict)  # wheel -> order -> mm
    track_order: float | None = None  # corrugation's order 2 pi R / lambda
    stretch: tuple[float, float] | None = None  # corrugated stretch (m from the start); None: whole record
    corr_mm: float = 0.0
    seed: int = 0


def cases(quick: bool = False) -> list[Case]:
    out: list[Case] = []
    for src in ("sim", "gen"):
        # rail corrugation (round wheels): the order sits off an integer by a wheel-radius-scale amount
        for i, (v, o) in enumerate(((120.0, 8.12), (200.0, 13.85), (300.0, 19.80), (160.0, 11.06), (250.0, 17.03))):
            amp = 0.004 if src == "sim" else 0.004
            out.append(Case(f"{src}-corr-whole-{o:g}@{v:g}", src, v, 3.0, 5000.0, track_order=o, corr_mm=amp,
                            seed=100 + i))
        for i, (v, o) in enumerate(((200.0, 11.0), (300.0, 16.1))):
            dist = v / 3.6 * 3.0
            out.append(Case(f"{src}-corr-stretch-{o:g}@{v:g}", src, v, 3.0, 5000.0, track_order=o,
                            stretch=(0.3 * dist, 0.65 * dist), corr_mm=0.006, seed=200 + i))
        # polygons beside whole-record corrugation at another order
        for i, (v, n, o) in enumerate(((200.0, 12, 7.9), (300.0, 20, 14.2))):
            out.append(Case(f"{src}-poly{n}+corr{o:g}@{v:g}", src, v, 3.0, 5000.0, polygons={"1L": {n: 0.03}},
                            track_order=o, corr_mm=0.004, seed=300 + i))
        # low orders at metro speeds, 2 kHz as on-board systems record
        speeds = (40.0, 90.0) if quick else (40.0, 60.0, 90.0)
        for v in speeds:
            for n in (1, 2, 3):
                out.append(Case(f"{src}-poly{n}@{v:g}", src, v, 6.0, 2000.0, polygons={"1L": {n: 0.05}},
                                seed=400 + n + int(v)))
    return out


def _corrugation_window(c: Case, dist: float) -> tuple[float, float]:
    return c.stretch if c.stretch is not None else (-60.0, dist + 60.0)


def recording(c: Case) -> Recording:
    """The case's two-channel recording (axle boxes 1L and 1R)."""
    lam = 2 * math.pi * R / c.track_order if c.track_order else None
    dist = c.speed_kmh / 3.6 * c.duration_s
    if c.source == "sim":
        from polywheel.dynamics import Scenario, simulate
        from polywheel.excitation.track import Corrugation
        from polywheel.params import Harmonic

        corr = None
        if lam is not None:
            x0, x1 = _corrugation_window(c, dist)
            corr = Corrugation(wavelength=lam, amplitude=c.corr_mm * 1e-3, start=x0, length=x1 - x0)
        polys = {w: tuple(Harmonic(n, a * 1e-3, phase=0.7 * n) for n, a in hs.items()) for w, hs in c.polygons.items()}
        sc = Scenario(speed_kmh=c.speed_kmh, duration=c.duration_s, fs=c.fs, polygons=polys, corrugation=corr,
                      track_irregularity="chinese", noise_rms=0.5, seed=c.seed, model="wheelset",
                      wheels=("1L", "1R"))
        return simulate(sc)
    chans = {}
    for k, wheel in enumerate(("1L", "1R")):
        corr = None
        if lam is not None:
            x0, x1 = _corrugation_window(c, dist)
            corr = (lam, c.corr_mm, x0, x1)
        sig = generate(speed_kmh=c.speed_kmh, duration=c.duration_s, fs=c.fs, radius=R,
                       polygon_mm=c.polygons.get(wheel, {}), corrugation=corr, seed=c.seed * 2 + k)
        chans[f"axlebox_{wheel}"] = sig.acc
    return Recording(channels=chans, fs=c.fs, speed=c.speed_kmh / 3.6, wheel_radius=R,
                     positions={"axlebox_1L": WheelPosition(1, "L"), "axlebox_1R": WheelPosition(1, "R")})


@dataclass
class Tally:
    track_cases: int = 0
    track_blamed: int = 0
    polygons: int = 0
    polygons_lost: int = 0
    extra: int = 0
    track_excluded_by: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def judge(c: Case, f: Findings, tally: Tally, layout: str) -> None:
    for ch in f.channels:
        wheel = ch.channel.removeprefix("axlebox_")
        want = c.polygons.get(wheel, {})
        got = {o.order for o in ch.orders}
        for n in want:
            tally.polygons += 1
            if n not in got:
                tally.polygons_lost += 1
                tally.notes.append(f"{layout} {c.name} {ch.channel}: polygon {n} lost")
        track_n = round(c.track_order) if c.track_order else None
        if track_n is not None and track_n not in want:
            tally.track_cases += 1
            if track_n in got:
                tally.track_blamed += 1
                tally.notes.append(f"{layout} {c.name} {ch.channel}: track line reported as order {track_n}")
            else:
                codes = [e.rule for e in ch.excluded if e.order_estimate is not None
                         and abs(e.order_estimate - c.track_order) < 0.3]
                key = codes[0] if codes else "(not a line)"
                tally.track_excluded_by[key] = tally.track_excluded_by.get(key, 0) + 1
        extra = got - set(want) - ({track_n} if track_n else set())
        # cross-talk of the polygon of 1L on 1R (same order) is not an extra order of its own
        tally.extra += len(extra)
        for n in sorted(extra):
            tally.notes.append(f"{layout} {c.name} {ch.channel}: extra order {n}")


def run(selected: list[Case]) -> Iterator[tuple[str, str, Tally]]:
    tallies = {(s, lay): Tally() for s in ("sim", "gen") for lay in ("single", "pair")}
    for c in selected:
        rec = recording(c)
        judge(c, analyze(rec, config=CFG, channels=["axlebox_1L"]), tallies[(c.source, "single")], "single")
        judge(c, analyze(rec, config=CFG), tallies[(c.source, "pair")], "pair")
    for (s, lay), t in tallies.items():
        yield s, lay, t


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer low-order speeds")
    ap.add_argument("--only", choices=("sim", "gen"), help="one source")
    ap.add_argument("--verbose", action="store_true", help="list every miss")
    args = ap.parse_args(argv)
    selected = [c for c in cases(args.quick) if args.only is None or c.source == args.only]
    print("| source | layout | track lines blamed on a wheel | polygons lost | extra orders | track lines excluded by |")
    print("|---|---|---|---|---|---|")
    for s, lay, t in run(selected):
        if t.track_cases == 0 and t.polygons == 0:
            continue
        by = ", ".join(f"{k} {v}" for k, v in sorted(t.track_excluded_by.items()))
        print(f"| {s} | {lay} | {t.track_blamed}/{t.track_cases} | {t.polygons_lost}/{t.polygons} | {t.extra} | {by} |")
        if args.verbose:
            for n in t.notes:
                print("    ", n)
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
