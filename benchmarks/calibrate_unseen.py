"""Amplitude after ``calibrate --measured`` on vehicles of a model the calibration was not built with.

Run: ``python benchmarks/calibrate_unseen.py [--families modal,independent,simvar] [--vehicles 3] [--first 0]
[--known-track-base] [--runs 12] [--held-out 24] [--workers 2]``

Issue 22's check "amplitude after calibration from 12 measured runs of an unseen vehicle: <= 1.0 dB
median, worst <= 3 dB" is measured from outside on real runs. This is its analogue on models that
share no code with ``polywheel.dynamics`` and on that simulator with what the fit is not told drawn:
per vehicle drawn from the modal car model (``tests/validation/modal_car.py``: flexible frame,
car-body modes, sensor resonance, its own contact law and track), the independent car model's
presets, or ``simvar`` (``benchmarks/simvar_family.py``: unsprung masses, suspension, pads, mortar
and track base drawn), ``--runs`` car runs with known polygons (three wheels, two orders each,
0.015-0.06 mm, 60-320 km/h) are the workshop-measured wheels; the parameter file gives what an operator knows (wheelbase, bogie centres, wheel radius,
fastener spacing). ``--held-out`` other runs of the same vehicle are analysed with the result and
with the shipped calibration. Per vehicle: median and worst |amplitude error| (dB) of the true
lines found stated "wheel" (with the shares whose error is within the stated uncertainty ``u``,
the edge of ``amplitude_range_mm``, and within 2u), and of every true line found; the same with the shipped calibration.
Seeded.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")


def _runs(rng: np.random.Generator, n: int) -> list[tuple[float, dict[str, dict[int, float]]]]:
    out = []
    for _ in range(n):
        speed = float(rng.uniform(60.0, 320.0))
        polygons = {}
        for w in rng.choice(WHEELS, size=3, replace=False):
            orders = rng.choice(np.arange(2, 24), size=2, replace=False)
            polygons[str(w)] = {int(o): float(rng.uniform(0.015, 0.06)) for o in orders}
        out.append((speed, polygons))
    return out


def _known_params(wheelbase: float, bogie_distance: float, radius: float, fastener_spacing: float) -> str:
    """The parameter file of what an operator knows of a vehicle (m): the rest stays at polywheel's defaults."""
    return (f"[vehicle]\nhalf_wheelbase = {wheelbase / 2:.4f}\nhalf_bogie_distance = {bogie_distance / 2:.4f}\n"
            f"wheel_radius = {radius:.4f}\n[track]\nfastener_spacing = {fastener_spacing:.4f}\n")


def _vehicle(family: str, k: int) -> tuple[str, Any, str]:
    """The k-th vehicle of ``family``: (its parameter file's text, its recording function, the simulator's
    ``track_base`` that its track is, or ``""`` for a model whose track is none of them)."""
    if family == "modal":
        from tests.validation.modal_car import modal_car_recording, random_car

        car = random_car(np.random.default_rng([22, k]), name=f"modal{k}")
        toml = _known_params(car.wheelbase, car.bogie_distance, car.wheel_radius, car.sleeper_spacing)

        def record(speed: float, polygons: dict, seed: int) -> Any:
            return modal_car_recording(car, speed_kmh=speed, duration_s=2.0, polygons=polygons, hum=False, seed=seed)

        return toml, record, ""
    if family == "simvar":
        return _simvar_vehicle(k)
    from tests.validation.independent_car import HIDDEN, HIGH_SPEED, INTERCITY, METRO, car_recording

    veh = (METRO, INTERCITY, HIGH_SPEED, HIDDEN)[k % 4]
    toml = _known_params(veh.wheelbase, veh.bogie_distance, veh.wheel_radius, veh.fastener_spacing)

    def record_independent(speed: float, polygons: dict, seed: int) -> Any:
        return car_recording(veh, speed_kmh=speed, duration_s=2.0, polygons=polygons, seed=seed)

    return toml, record_independent, ""


def _simvar_vehicle(k: int) -> tuple[str, Any, str]:
    """The k-th vehicle of the ``simvar`` family (``simvar_family.draw_car``: the project's simulator with
    unsprung masses, suspension, radius, geometry, rail and track drawn), held for every run."""
    from types import SimpleNamespace

    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import Harmonic
    from simvar_family import draw_car

    car = draw_car({"seed": 9000 + k})
    v, t = car.params.vehicle, car.params.track
    toml = _known_params(2 * v.half_wheelbase, 2 * v.half_bogie_distance, v.wheel_radius, t.fastener_spacing)

    def record_simvar(speed: float, polygons: dict, seed: int) -> Any:
        rng = np.random.default_rng([seed, 3])
        harmonics = {w: tuple(Harmonic(n, mm * 1e-3, phase=float(rng.uniform(0, 2 * math.pi))) for n, mm in p.items())
                     for w, p in polygons.items()}
        scenario = Scenario(speed_kmh=speed, duration=2.0, track_irregularity=car.track_irregularity,
                            rail_roughness=car.rail_roughness, noise_rms=car.noise_rms, seed=seed, params=car.params,
                            track_base=car.track_base, polygons=harmonics)
        truth = SimpleNamespace(wheels={w: {n: SimpleNamespace(mm=mm) for n, mm in p.items()} for w, p in polygons.items()})
        return simulate(scenario), truth

    return toml, record_simvar, car.track_base


def _errors(findings: Any, truth: Any) -> tuple[list[float], list[float], list[float]]:
    """|dB| of the true lines stated "wheel", of every true line stated, and each "wheel" line's
    |dB| over its stated uncertainty (``amplitude_uncertainty_db``; 1 is the edge of its range)."""
    wheel, every, inside = [], [], []
    for c in findings.channels:
        lines = truth.wheels.get(str(c.wheel_position), {})
        for o in c.orders:
            if o.order in lines:
                e = abs(20 * math.log10(o.amplitude_mm / lines[o.order].mm))
                every.append(e)
                if o.attribution == "wheel":
                    wheel.append(e)
                    u = o.amplitude_uncertainty_db
                    inside.append(e / u if u else math.inf)
    return wheel, every, inside


def _summary(errs: list[float], over_u: list[float] | None = None) -> str:
    if not errs:
        return "- (0)"
    ratio = np.asarray(over_u or [])
    held = (f"; within u / 2u {100 * np.mean(ratio <= 1):.0f} / {100 * np.mean(ratio <= 2):.0f} %"
            if ratio.size else "")
    return f"{np.median(errs):.2f} / {max(errs):.2f} ({len(errs)}{held})"


def one_vehicle(family: str, k: int, n_runs: int, n_held: int, workers: int, known_base: bool = False) -> str:
    from polywheel.calibration.model import load_calibration
    from polywheel.detect import AnalysisConfig, analyze
    from polywheel.io.formats import write_recording

    toml, record, base = _vehicle(family, k)
    rng = np.random.default_rng([12, k, len(family)])
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        rows = ["recording,wheel,order,amplitude_mm"]
        for i, (speed, polygons) in enumerate(_runs(rng, n_runs)):
            rec, truth = record(speed, polygons, 100 + i)
            write_recording(rec, folder / f"cal{i:02d}.csv")
            rows += [f"cal{i:02d}.csv,{w},{n},{line.mm}" for w, lines in truth.wheels.items() for n, line in lines.items()]
        (folder / "measured.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
        (folder / "vehicle.toml").write_text(toml, encoding="utf-8")
        cmd = [sys.executable, "-m", "polywheel", "-q", "calibrate", "--measured", str(folder / "measured.csv"),
               "--params", str(folder / "vehicle.toml"), "--out", str(folder / "cal.json"), "--workers", str(workers)]
        if known_base and base:
            cmd += ["--track-base", base]
        res = subprocess.run(cmd, capture_output=True, text=True, check=False,
                             env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
        if res.returncode != 0:
            return f"| {family} {k} | calibrate failed: {res.stderr.strip()[-200:]} |"
        cal = load_calibration(folder / "cal.json")
    cfg = AnalysisConfig(tf_picture=False)
    fit_w, fit_all, ship_w, ship_all, fit_in, ship_in = [], [], [], [], [], []
    for i, (speed, polygons) in enumerate(_runs(rng, n_held)):
        rec, truth = record(speed, polygons, 500 + i)
        with contextlib.redirect_stderr(io.StringIO()):
            w, a, w_in = _errors(analyze(rec, config=cfg, calibration=cal), truth)
            sw, sa, sw_in = _errors(analyze(rec, config=cfg), truth)
        fit_in += w_in
        ship_in += sw_in
        fit_w += w
        fit_all += a
        ship_w += sw
        ship_all += sa
    label = f"{family} {k}" + (f" ({base} given)" if known_base and base else "")
    return (f"| {label} | {_summary(fit_w, fit_in)} | {_summary(fit_all)} | {_summary(ship_w, ship_in)} | {_summary(ship_all)} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="modal,independent")
    ap.add_argument("--vehicles", type=int, default=3)
    ap.add_argument("--first", type=int, default=0, help="the first vehicle's number")
    ap.add_argument("--known-track-base", action="store_true",
                    help="give calibrate the vehicle's track base (--track-base; simvar only: the other models' "
                    "tracks are none of the simulator's bases)")
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--held-out", type=int, default=24)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    print("| vehicle | measured calibration: median / worst abs dB ('wheel' lines) | (every true line stated) "
          "| shipped calibration ('wheel') | shipped (every) |")
    print("|---|---|---|---|---|")
    for family in args.families.split(","):
        for k in range(args.first, args.first + args.vehicles):
            print(one_vehicle(family, k, args.runs, args.held_out, args.workers, args.known_track_base), flush=True)


if __name__ == "__main__":
    main()
