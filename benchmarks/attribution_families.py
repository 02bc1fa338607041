"""Attribution across four generator families: fit on the others, score on each held out, report the worst.

Families (the first three structurally different; none shares physics with another):

- ``simulator``: :mod:`polywheel.dynamics` (the project's own simulator);
- ``independent``: ``tests/validation/independent_car.py`` (receptance car, random preset);
- ``modal``: ``tests/validation/modal_car.py`` (discrete sleepers, flexible frame, patch filter,
  bracket-mounted sensors; random geometry);
- ``simvar``: the project's simulator on a vehicle and track drawn per car from wide ranges
  (``benchmarks/simvar_family.py``; added after the rules were written, so none was tuned on it).

Each family draws the same kinds of case (seeded): round cars (some with hum or whole-record
corrugation on an integer order of one rail), one or two polygonal wheels with orders 1-36
(low orders 1-8 over-drawn: the lines that travel), 40-350 km/h. Each car is analysed whole,
as one axle box and as one wheelset (partial cars). Every line the exclusion rules leave is kept
with its attribution features (:data:`polywheel.detect.attribution.FEATURES`) and its truth
(is it this wheel's polygon). Then, in each rotation, the logistic weights and the drop threshold
are chosen on the other families and scored once on the held-out one: wheel-level F1 of the whole car (stated
= kept), round-wheel cars flagged, partial cars' lines stated "wheel" on a round wheel, partial
recall, and a reliability table of the stated confidence (held-out). The rule set is judged by
its worst family.

Usage::

    python benchmarks/attribution_families.py collect --cars 60 --out /tmp/attr.jsonl   # 80 cars per family
    python benchmarks/attribution_families.py collect --cars 60 --families simulator,independent,modal \
        --radius-spread-mm 2 [--radii-given nominal] [--radius-uncertainty 0] --out /tmp/worn.jsonl
    # worn radii: nominal + uniform(-1, +1) mm a wheel; nominal: the file states one radius (wear unknown);
    # the analysis's radius_uncertainty is its default (0.006) unless given
    python benchmarks/attribution_families.py rotate /tmp/attr.jsonl [--shipped] [--copy-ties off]
    python benchmarks/attribution_families.py rotate /tmp/attr.jsonl /tmp/worn.jsonl   # pooled, each scored too
    python benchmarks/attribution_families.py round /tmp/attr.jsonl   # lines stated "wheel" on round cars
    python benchmarks/attribution_families.py flicker --files 12   # decisions across files of one run

One-box files of the same cases: ``benchmarks/attribution_single.py``.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import math
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FAMILIES = ("simulator", "independent", "modal", "simvar")
WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")
DURATION_S = 2.0
#: ``AttributionModel.rail_alike_at`` tried (with three other boxes on a rail: 1, 2 or 3 of them alike);
#: 1.0 + 1e-6 never fires (``rail_alike`` is at most 1).
RAIL_ALIKE_GRID = (1.0 + 1e-6, 1.0, 2 / 3, 1 / 3)
#: ``AttributionModel.copy_ratio_at`` tried (0: never; a line at most 1/4 ... 2/3 of its axle partner's).
COPY_RATIO_GRID = (0.0, 1 / 4, 1 / 3, 1 / 2.5, 1 / 2, 1 / 1.5)


def _draw_case(rng: np.random.Generator, family: str, k: int) -> dict[str, Any]:
    speed = float(np.exp(rng.uniform(math.log(40.0), math.log(350.0))))
    u = rng.uniform()
    kind = "round" if u < 0.15 else "corrugation" if u < 0.25 else "single" if u < 0.75 else "two"
    polygons: dict[str, dict[int, float]] = {}
    n_wheels = {"round": 0, "corrugation": 0, "single": 1, "two": 2}[kind]
    for w in rng.choice(WHEELS, size=n_wheels, replace=False):
        n = int(rng.integers(1, 9)) if rng.uniform() < 0.4 else int(rng.integers(1, 37))
        lo, hi = (0.03, 0.1) if n <= 3 else (0.02, 0.08) if n <= 10 else (0.012, 0.05)
        polygons[str(w)] = {n: round(float(np.exp(rng.uniform(math.log(lo), math.log(hi)))), 4)}
    return {"family": family, "car": k, "speed_kmh": round(speed, 1), "kind": kind, "polygons": polygons,
            "corr_order": int(rng.integers(6, 26)) if kind == "corrugation" else 0,
            "corr_rail": str(rng.choice(["L", "R"])), "hum": bool(rng.uniform() < 0.3),
            "seed": int(rng.integers(0, 2**31)), "box": str(rng.choice(WHEELS)), "axle": int(rng.integers(1, 5))}


def cases(family: str, n: int, seed: int = 22) -> list[dict[str, Any]]:
    """``n`` seeded cases of ``family`` (the same draw for every family but its seed offset), then
    ``n // 3`` cars (numbered from 100) with one order on 2-4 wheels (fleet-wide polygonisation),
    then ``n // 6`` cars (numbered from 200) with corrugation of both rails alike (order 3-25, the
    fastener line's orders among them), round or with one polygon on one wheel (the simulator and
    ``simvar`` corrugate both rails in every corrugation case)."""
    rng = np.random.default_rng([seed, FAMILIES.index(family)])
    out = [_draw_case(rng, family, k) for k in range(n)]
    rng = np.random.default_rng([seed, FAMILIES.index(family), 1])
    for k in range(n // 3):
        case = _draw_case(rng, family, 100 + k)
        n_order = int(rng.integers(1, 9)) if rng.uniform() < 0.4 else int(rng.integers(1, 37))
        lo, hi = (0.03, 0.1) if n_order <= 3 else (0.02, 0.08) if n_order <= 10 else (0.012, 0.05)
        wheels = rng.choice(WHEELS, size=int(rng.integers(2, 5)), replace=False)
        case.update(kind="same-order", corr_order=0, polygons={
            str(w): {n_order: round(float(np.exp(rng.uniform(math.log(lo), math.log(hi)))), 4)} for w in wheels})
        out.append(case)
    rng = np.random.default_rng([seed, FAMILIES.index(family), 2])
    for k in range(n // 6):
        case = _draw_case(rng, family, 200 + k)
        case.update(corr_order=int(rng.integers(3, 26)), corr_rail="both")
        if case["kind"] in ("two", "same-order"):
            first = next(iter(case["polygons"]))
            case["polygons"] = {first: case["polygons"][first]}
        case["kind"] = "single" if case["polygons"] else "corrugation"
        out.append(case)
    return out


def _rails(case: dict[str, Any], lam: float) -> dict[str, tuple[float, float]] | None:
    """The corrugation (wavelength m, 0.01 mm) per rail of ``case``: its rail, or both rails alike."""
    if not lam:
        return None
    return dict.fromkeys(("L", "R") if case["corr_rail"] == "both" else (case["corr_rail"],), (lam, 0.01))


def _observable(case: dict[str, Any], radius: float | dict[str, float]) -> None:
    """Drop polygon orders above 1.5 kHz (beyond the observable band of every family), each wheel's
    against its own radius (one radius for the car, or per wheel)."""
    v = case["speed_kmh"] / 3.6
    for w in list(case["polygons"]):
        r = radius[w] if isinstance(radius, dict) else radius
        case["polygons"][w] = {n: mm for n, mm in case["polygons"][w].items()
                               if n * v / (2 * math.pi * r) <= 1500.0}
        if not case["polygons"][w]:
            del case["polygons"][w]


def wheel_radii(case: dict[str, Any], nominal: float) -> dict[str, float] | None:
    """Worn radii (m) of ``case``'s wheels: ``nominal`` + uniform(-S/2, +S/2) mm per wheel, S =
    ``case["radius_spread_mm"]``, from the car's own stream (the case's other draws are untouched);
    None at S = 0 (every wheel ``nominal``: the cases of before)."""
    spread = float(case.get("radius_spread_mm", 0.0))
    if spread <= 0:
        return None
    dev = np.random.default_rng([case["seed"], 7]).uniform(-spread / 2, spread / 2, len(WHEELS))
    return {w: nominal + float(d) * 1e-3 for w, d in zip(WHEELS, dev, strict=True)}


def _as_given(rec: Any, case: dict[str, Any], nominal: float) -> Any:
    """``rec`` with the radii a user gives: the worn ones (``case["radii_given"]`` "exact", the
    generators' own) or ``nominal`` for every channel ("nominal": wear unknown to the user)."""
    if case.get("radii_given", "exact") == "exact" or not case.get("radius_spread_mm", 0.0):
        return rec
    return dataclasses.replace(rec, wheel_radius=dict.fromkeys(rec.channels, nominal))


def build(case: dict[str, Any]) -> Any:
    """The case's 8-channel recording; ``case["polygons"]`` is trimmed to what was put in."""
    fam, seed, speed = case["family"], case["seed"], case["speed_kmh"]
    rng = np.random.default_rng(seed)
    if fam == "modal":
        from tests.validation.modal_car import modal_car_recording, random_car

        car = random_car(rng)
        radii = wheel_radii(case, car.wheel_radius)
        _observable(case, radii or car.wheel_radius)
        lam = 2 * math.pi * car.wheel_radius / case["corr_order"] if case["corr_order"] else 0.0
        rec, _ = modal_car_recording(car, speed_kmh=speed, duration_s=DURATION_S, polygons=case["polygons"],
                                     corrugation=_rails(case, lam),
                                     hum=case["hum"], seed=seed, radii=radii)
        return _as_given(rec, case, car.wheel_radius)
    if fam == "independent":
        from tests.validation.independent_car import (
            HIDDEN,
            HIGH_SPEED,
            INTERCITY,
            METRO,
            car_recording,
        )

        veh = (METRO, INTERCITY, HIGH_SPEED, HIDDEN)[int(rng.integers(0, 4))]
        radii = wheel_radii(case, veh.wheel_radius)
        _observable(case, radii or veh.wheel_radius)
        lam = 2 * math.pi * veh.wheel_radius / case["corr_order"] if case["corr_order"] else 0.0
        rec, _ = car_recording(veh, speed_kmh=speed, duration_s=DURATION_S, polygons=case["polygons"],
                               corrugation=_rails(case, lam),
                               hum=case["hum"], seed=seed, radii=radii)
        return _as_given(rec, case, veh.wheel_radius)
    if fam == "simvar":  # benchmarks/simvar_family.py: the simulator on a vehicle and track drawn per car
        from simvar_family import simvar_recording

        return simvar_recording(case, _observable, DURATION_S)  # one radius per car (no --radius-spread-mm)
    from polywheel.dynamics import Scenario, simulate
    from polywheel.excitation.track import Corrugation
    from polywheel.params import Harmonic

    radius = 0.46
    radii = wheel_radii(case, radius)
    _observable(case, radii or radius)
    corr = None
    if case["corr_order"]:
        lam = 2 * math.pi * radius / case["corr_order"]
        corr = Corrugation(wavelength=lam, amplitude=0.01e-3, start=-100.0, length=1e4)
    sc = Scenario(speed_kmh=speed, duration=DURATION_S, track_irregularity="chinese", noise_rms=0.5, seed=seed,
                  polygons={w: tuple(Harmonic(n, mm * 1e-3, phase=float(rng.uniform(0, 6.28)))
                                     for n, mm in p.items()) for w, p in case["polygons"].items()},
                  corrugation=corr, **({"wheel_radii": radii} if radii else {}))
    return _as_given(simulate(sc), case, radius)


def _views(case: dict[str, Any]) -> list[tuple[str, list[str]]]:
    ax = case["axle"]
    return [("whole", list(WHEELS)), ("box", [case["box"]]), ("wheelset", [f"{ax}L", f"{ax}R"]), ("channel", [case["box"]])]


def collect_case(case: dict[str, Any]) -> list[dict[str, Any]]:
    """Every line the rules leave in each view of ``case``, with its features and truth."""
    import polywheel.detect.analysis as analysis
    from polywheel.detect import AnalysisConfig, analyze
    from polywheel.detect.attribution import (
        DEFAULT_MODEL,
        AttributionModel,
        attribute,
        is_alone_noise,
        on_both_rails,
        partner_dominance,
        rail_witnesses,
        shared_partner_path,
        witness_boxes,
    )
    from polywheel.detect.order_precision import off_order_sigmas

    # every line kept, the lone ones too: the shipped drop of a lone line is marked ("lone_dropped"),
    # and load() leaves such lines out, as the analysis does
    keep_all = AttributionModel(drop_below=0.0, confirm_at=0.0, alone_drop_below=0.0)
    seen: dict[str, Any] = {}

    def _attribute(r: Any, e: Any, c: Any) -> Any:
        seen["evidence"] = e
        return attribute(r, e, c, keep_all)

    analysis.attribute = _attribute  # type: ignore[assignment]
    cfg = AnalysisConfig(tf_picture=False, radius_uncertainty=float(case.get("radius_uncertainty", 0.0)))
    rec = build(case)
    truth = case["polygons"]
    rows: list[dict[str, Any]] = []
    whole_f = None
    for view, wheels in _views(case):
        names = [f"axlebox_{w}" for w in wheels]
        with contextlib.redirect_stderr(io.StringIO()):
            if view == "channel" and whole_f is not None:
                # --channel on the whole-car file: the whole car's findings for that box
                # (tests/detect/test_attribution_modal.py asserts they are equal)
                f = dataclasses.replace(whole_f, channels=(whole_f.channel(names[0]),), attribution_features={
                    k: v for k, v in whole_f.attribution_features.items() if k[0] == names[0]})
            else:
                f = analyze(rec.select(names) if view != "whole" else rec, config=cfg)
        if view == "whole":
            whole_f = f
            ev = whole_ev = seen["evidence"]
            raw = {k.removeprefix("axlebox_"): {str(n): [round(z.real, 7), round(z.imag, 7), round(fl, 7)]
                                                for n, (z, fl) in c.lines.items() if n <= 40}
                   for k, c in ev.channels.items()}
        stated = []
        for c in f.channels:
            w = c.channel.removeprefix("axlebox_")
            for o in c.orders:
                x = f.attribution_features.get((c.channel, int(o.order)))
                ev_view = seen["evidence"] if view != "channel" else whole_ev
                partner = partner_dominance(o, c.channel, ev_view)
                rail = rail_witnesses(o, c.channel, ev_view, cfg)
                path = shared_partner_path(o, c.channel, ev_view, cfg, keep_all)
                both = len(on_both_rails(o, c.channel, ev_view, cfg))
                off_z = off_order_sigmas(int(o.order), ev_view.channels[c.channel], cfg) \
                    if c.channel in ev_view.channels else 0.0
                lone = bool(x) and is_alone_noise(x or (), DEFAULT_MODEL,
                                                  bool(witness_boxes(int(o.order), c.channel, ev_view)))
                stated.append({"wheel": w, "order": int(o.order), "mm": round(float(o.amplitude_mm), 5),
                               "x": [round(float(v), 4) for v in (x or ())],
                               "partner": None if partner is None else round(partner, 4),
                               "rail": [round(rail[0], 4), rail[1]],
                               "path": None if path is None else round(path, 4), "both": both,
                               "off_z": round(off_z, 3), "lone_dropped": lone,
                               "unresolved": o.attribution == "unresolved", "possible": list(o.possible_wheels),
                               "true": int(o.order) in {int(n) for n in truth.get(w, {})}})
        want = [{"wheel": w, "order": int(n)} for w in wheels for n in truth.get(w, {})]
        rows.append({"family": case["family"], "car": case["car"], "kind": case["kind"], "view": view,
                     **_wear(case.get("radius_spread_mm", 0.0), case.get("radii_given", "exact"),
                             case.get("radius_uncertainty", 0.0)),
                     **({"lines": raw} if view == "whole" else {}),
                     "speed_kmh": case["speed_kmh"], "wheels": wheels, "round": [w for w in wheels if w not in truth],
                     "stated": stated, "want": want})
    return rows


def _wear(spread_mm: float, given: str, uncertainty: float = 0.0) -> dict[str, Any]:
    """What a case and its rows carry of the worn radii and the analysis's radius uncertainty: nothing
    at S = 0 and 0 (the rows of before)."""
    return ({"radius_spread_mm": spread_mm, "radii_given": given} if spread_mm > 0 else {}) | (
        {"radius_uncertainty": uncertainty} if uncertainty else {})


def _setting(r: dict[str, Any]) -> tuple[float, str, float]:
    return r.get("radius_spread_mm", 0.0), r.get("radii_given", "exact"), r.get("radius_uncertainty", 0.0)


def append_cases(families: Iterable[str], n: int, out: Path,
                 rows_of: Callable[[dict[str, Any]], list[dict[str, Any]]],
                 spread_mm: float = 0.0, given: str = "exact", uncertainty: float = 0.0) -> None:
    """Append ``rows_of(case)`` for the ``n`` cars of each family to ``out`` (JSON lines), skipping
    the cars already there: a collect stopped half way goes on where it stopped. ``spread_mm`` and
    ``given``: the wheels' worn radii (:func:`wheel_radii`) and the radii the recording states
    ("exact" or "nominal"), ``uncertainty`` the analysis's ``radius_uncertainty``; a file collected with
    other radii is not appended to."""
    wear = _wear(spread_mm, given, uncertainty)
    done = set()
    if out.exists():
        old = list(map(json.loads, out.read_text().splitlines()))
        other = {_setting(r) for r in old} - {_setting(wear)}
        if other:
            raise SystemExit(f"error: {out} holds cars collected with radius spread / given / uncertainty {sorted(other)}; "
                             "collect this setting into another file")
        done = {(r["family"], r["car"]) for r in old}
    with out.open("a") as fh:
        for fam in families:
            t0 = time.process_time()
            for case in cases(fam, n):
                case.update(wear)
                if (fam, case["car"]) not in done:
                    fh.writelines(json.dumps(row) + "\n" for row in rows_of(case))
                    fh.flush()
            print(f"{fam}: {n} cars collected in {time.process_time() - t0:.0f} CPU s", file=sys.stderr)


def collect(families: Iterable[str], n: int, out: Path, spread_mm: float = 0.0, given: str = "exact",
            uncertainty: float = 0.0) -> int:
    """Collect ``n`` cars of each family into ``out`` (JSON lines; appended, cars already there
    skipped); the radii as :func:`append_cases` says."""
    append_cases(families, n, out, collect_case, spread_mm, given, uncertainty)
    return 0


# ---------------------------------------------------------------- fitting and scoring


def _xy(rows: list[dict[str, Any]], views: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    from polywheel.detect.attribution import FEATURES

    lines = [s for r in rows if r["view"] in views for s in r["stated"] if s["x"]]
    return (np.array([s["x"] for s in lines], dtype=float).reshape(-1, len(FEATURES)),
            np.array([s["true"] for s in lines], dtype=float))


def fit_logistic(x: np.ndarray, y: np.ndarray, ridge: float = 1.0) -> tuple[float, tuple[float, ...]]:
    """Ridge-penalised logistic regression by Newton's method: (intercept, weights)."""
    a = np.hstack([np.ones((x.shape[0], 1)), x])
    w = np.zeros(a.shape[1])
    pen = ridge * np.eye(a.shape[1])
    pen[0, 0] = 0.0
    for _ in range(50):
        p = 1 / (1 + np.exp(-np.clip(a @ w, -40, 40)))
        g = a.T @ (p - y) + pen @ w
        h = (a * (p * (1 - p))[:, None]).T @ a + pen + 1e-9 * np.eye(a.shape[1])
        step = np.linalg.solve(h, g)
        w -= step
        if float(np.max(np.abs(step))) < 1e-8:
            break
    return float(w[0]), tuple(float(v) for v in w[1:])


def cross_family_platt(rows: list[dict[str, Any]], ridge: float = 1.0) -> tuple[float, float]:
    """Platt scaling ``(a, b)`` of the logistic score, fitted on scores each family's whole-car lines
    get from weights fitted on the *other* families (a weight set meets a family it was not fitted
    on; the in-family fit is over-confident there). ``(0, 1)`` with fewer than two families."""
    fams = sorted({r["family"] for r in rows})
    if len(fams) < 2:
        return 0.0, 1.0
    scores, truth = [], []
    for f in fams:
        x, y = _xy([r for r in rows if r["family"] != f], ("whole",))
        xt, yt = _xy([r for r in rows if r["family"] == f], ("whole",))
        if not len(y) or not len(yt):
            continue
        b0, w = fit_logistic(x[:, :-1], y, ridge)
        scores.append(b0 + xt[:, :-1] @ np.array(w))
        truth.append(yt)
    if not scores:
        return 0.0, 1.0
    a, (b,) = fit_logistic(np.concatenate(scores)[:, None], np.concatenate(truth), 0.1)
    return a, max(b, 0.05)


def fit_two_stage(rows: list[dict[str, Any]], ridge: float = 1.0, platt: bool = True) -> dict[str, Any]:
    """The weights from the whole-car lines (where ``unrecorded`` is 0), rescaled by the cross-family
    Platt scaling (:func:`cross_family_platt`, folded into the intercept and weights), then the
    rescaling of the score of the unresolved lines (Platt) from the partial cars' lines, so both
    kinds are calibrated."""
    x, y = _xy(rows, ("whole",))
    intercept, weights = fit_logistic(x[:, :-1], y, ridge)
    if platt:
        a, b = cross_family_platt(rows, ridge)
        intercept, weights = a + b * intercept, tuple(b * w for w in weights)
    out = {"intercept": intercept, "weights": (*weights, 0.0)}
    xp, yp = _xy(rows, ("box", "wheelset"))
    sel = xp[:, -1] > 0.5
    if sel.sum() >= 5:
        score = intercept + xp[sel, :-1] @ np.array(weights)
        a, (b,) = fit_logistic(score[:, None], yp[sel], 0.1)
        out.update(unresolved_intercept=a, unresolved_scale=b)
    return out


def _is_dropped(x: list[float], model: Any) -> bool:
    from polywheel.detect.attribution import is_dropped as dropped

    return dropped(x, model)


def _rail_boxes(r: dict[str, Any], wheel: str) -> int:
    """The other axle boxes of ``wheel``'s rail that informed row ``r``'s view (``--channel``: every box)."""
    seen = WHEELS if r["view"] in ("whole", "channel") else r["wheels"]
    return sum(1 for w in seen if w != wheel and w[-1] == wheel[-1])


def _ambiguous(s: dict[str, Any], model: Any, rail_boxes: int) -> bool:
    """Stated "unresolved" by a recorded neighbour, the rail or the axle partner under ``model``; the
    rail's pattern over the boxes analysed at this box's speed where the collect stored it (``rail``:
    :func:`polywheel.detect.attribution.rail_witnesses`), else the ``rail_alike`` feature over
    ``rail_boxes``."""
    from polywheel.detect.attribution import is_ambiguous
    from polywheel.detect.order_precision import OFF_ORDER_SIGMAS

    # alike on every box of both rails, or off its order beyond its precision (files collected before
    # they were stored: never)
    if s.get("both") or s.get("off_z", 0.0) > OFF_ORDER_SIGMAS:
        return True
    alike, boxes = s["rail"] if s.get("rail") is not None else (None, rail_boxes)
    return bool(s["x"]) and is_ambiguous(s["x"], model, rail_boxes=boxes, partner=s.get("partner"), rail_alike=alike,
                                         path=s.get("path"), order=s["order"])


def _unresolved(s: dict[str, Any], model: Any, rail_boxes: int) -> bool:
    """A partial car's line stated "unresolved" under ``model`` (an unrecorded wheel could be its
    source, or a recorded box shows it stronger and it is not probable enough, or the rail's, or the
    axle partner's)."""
    if not s["x"]:
        return bool(s["unresolved"])
    return s["x"][-1] > 0.5 or _ambiguous(s, model, rail_boxes)


def load(path: Path) -> list[dict[str, Any]]:
    """The collected rows of ``path``, without the lone lines the shipped drop takes (``lone_dropped``:
    collected, and read by ``single_channel_families.py rotate --partial``, but not stated); a line
    collected before ``partner`` was stored gets it from the whole-car view's stored lines (whole car,
    ``--channel``) or its ``dominance`` (a wheelset file: the partner is the only other box), None in a
    file of one box."""
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    whole = {(r["family"], r["car"]): r["lines"] for r in rows if r["view"] == "whole"}
    for r in rows:
        r["stated"] = [s for s in r["stated"] if not s.get("lone_dropped")]
        lines = whole[(r["family"], r["car"])]
        for s in r["stated"]:
            if "partner" in s:
                continue
            w, n = s["wheel"], str(s["order"])
            mate = f"{w[0]}{'R' if w[1] == 'L' else 'L'}"
            if r["view"] == "box" or not s["x"] or mate not in r["wheels"] and r["view"] == "wheelset":
                s["partner"] = None
            elif r["view"] == "wheelset":
                s["partner"] = s["x"][2]
            elif n in lines.get(w, {}) and n in lines.get(mate, {}):
                own = abs(complex(*lines[w][n][:2]))
                s["partner"] = math.log(max(own, 1e-12) / max(abs(complex(*lines[mate][n][:2])), 1e-12))
            else:
                s["partner"] = None
    return rows


#: Car numbers of the k-th collect of a pool are offset by k times this (the cars of one collect are
#: numbered below 300: 0-99, the same-order cars from 100, the corrugated single-polygon cars from 200).
POOL_CAR_OFFSET = 1000


def condition(r: dict[str, Any]) -> str:
    """The radii of a row's collect in words: "equal radii", or "worn 5 mm, exact" ... with the
    analysis's ``radius_uncertainty`` when not 0."""
    spread, given, uncertainty = _setting(r)
    text = f"worn {spread:g} mm, {given}" if spread else "equal radii"
    return text + (f", radius_uncertainty {uncertainty:g}" if uncertainty else "")


def load_pool(paths: Iterable[Path]) -> list[dict[str, Any]]:
    """The rows of several collects (:func:`load`) as one set: the k-th file's cars are numbered from
    ``k * POOL_CAR_OFFSET`` so that a car of one collect is never taken for another's."""
    rows: list[dict[str, Any]] = []
    for k, path in enumerate(paths):
        for r in load(path):
            r["car"] += k * POOL_CAR_OFFSET
            rows.append(r)
    return rows


def _p(model: Any, x: list[float]) -> float:
    from polywheel.detect.attribution import probability

    return probability(x, model)


def score(rows: list[dict[str, Any]], model: Any, confidence: bool = True) -> dict[str, Any]:
    """Whole-car and partial-car numbers of ``rows`` under ``model`` (drop below ``model.drop_below``);
    ``confidence`` False: the reliability tables are left empty (no decision depends on them)."""
    from attribution_named import stated

    tp = fp = fn = 0
    round_cars, round_flagged, round_flagged_wheel = 0, 0, 0
    partial_wheel_on_round, partial_tp, partial_want = 0, 0, 0
    chan_tp = chan_fp = chan_fn = 0
    chan_wtp = chan_wfp = chan_wfn = 0
    firm_wrong = 0
    conf: list[tuple[float, bool]] = []
    conf_partial: list[tuple[float, bool]] = []
    n_amb = n_amb_true = wheel_fp = wtp = wfn = 0
    w25 = [0, 0, 0]  # tp, fp, fn of the lines stated "wheel", orders 1-25 (the seed's harmonics)
    whole_lines = {(r["family"], r["car"]): r["lines"] for r in rows if r["view"] == "whole"}
    for r in rows:
        kept = []
        for s in r["stated"]:  # the confidence stated (capped by the rules naming k wheels: attribution_named)
            p = stated(r, s, model, whole_lines[(r["family"], r["car"])], _rail_boxes(r, s["wheel"])) \
                if s["x"] and confidence and r["view"] != "channel" else 1.0
            if s["x"] and _is_dropped(s["x"], model):
                continue
            kept.append((s, p))
        got = {(s["wheel"], s["order"]) for s, _ in kept}
        want = {(w["wheel"], w["order"]) for w in r["want"]}
        if r["view"] == "whole":
            tp += len(got & want)
            fp += len(got - want)
            fn += len(want - got)
            conf += [(p, bool(s["true"])) for s, p in kept]
            amb = [s for s, _ in kept if _ambiguous(s, model, _rail_boxes(r, s["wheel"]))]
            n_amb += len(amb)
            n_amb_true += sum(1 for s in amb if s["true"])
            firm = {(s["wheel"], s["order"]) for s, _ in kept
                    if not _ambiguous(s, model, _rail_boxes(r, s["wheel"]))}
            wheel_fp += len(firm - want)
            wtp += len(firm & want)
            wfn += len(want - firm)
            firm25, want25 = {k for k in firm if k[1] <= 25}, {k for k in want if k[1] <= 25}
            w25[0] += len(firm25 & want25)
            w25[1] += len(firm25 - want25)
            w25[2] += len(want25 - firm25)
            if r["kind"] in ("round", "corrugation"):
                round_cars += 1
                round_flagged += bool(got)
                round_flagged_wheel += bool(firm)
        elif r["view"] == "channel":
            chan_tp += len(got & want)
            chan_fp += len(got - want)
            chan_fn += len(want - got)
            firm_c = {(s["wheel"], s["order"]) for s, _ in kept if not _unresolved(s, model, _rail_boxes(r, s["wheel"]))}
            chan_wtp += len(firm_c & want)
            chan_wfp += len(firm_c - want)
            chan_wfn += len(want - firm_c)
        else:
            conf_partial += [(p, bool(s["true"])) for s, p in kept]
            partial_want += len(want)
            partial_tp += len(got & want)
            firm_p = [(s, p) for s, p in kept if not _unresolved(s, model, _rail_boxes(r, s["wheel"]))]
            partial_wheel_on_round += sum(1 for s, _ in firm_p if s["wheel"] in r["round"])
            firm_wrong += sum(1 for s, _ in firm_p if not s["true"])

    def f1(a: int, b: int, c: int) -> float:
        return 1.0 if a + b + c == 0 else 2 * a / (2 * a + b + c)

    return {"f1": f1(tp, fp, fn), "tp": tp, "fp": fp, "fn": fn, "round_cars": round_cars,
            "round_flagged": round_flagged, "round_flagged_wheel": round_flagged_wheel, "channel_f1": f1(chan_tp, chan_fp, chan_fn),
            "channel_wheel_f1": f1(chan_wtp, chan_wfp, chan_wfn), "channel_wheel_fp": chan_wfp,
            "partial_wheel_on_round": partial_wheel_on_round, "partial_wheel_wrong": firm_wrong,
            "partial_recall": partial_tp / partial_want if partial_want else 1.0, "partial_want": partial_want,
            "wheel_f1": f1(wtp, wheel_fp, wfn), "wheel_f1_25": f1(*w25), "ambiguous": n_amb, "ambiguous_true": n_amb_true, "wheel_fp": wheel_fp,
            "reliability": reliability(conf), "reliability_partial": reliability(conf_partial),
            "firm_partial_wrong": sum(1 for p, t in conf_partial if p >= model.confirm_at and not t)}


def log_loss(rows: list[dict[str, Any]], model: Any) -> float:
    """Mean log loss of the stated confidence of the whole-car lines of ``rows``."""
    x, y = _xy(rows, ("whole",))
    p = np.clip([_p(model, list(v)) for v in x], 1e-6, 1 - 1e-6)
    return float(-np.mean(y * np.log(p) + (1 - y) * np.log(1 - p))) if len(y) else float("nan")


def reliability(conf: list[tuple[float, bool]], edges: tuple[float, ...] = (0.0, 0.5, 0.7, 0.8, 0.9, 0.97, 1.0001)
                ) -> list[tuple[str, int, float, float]]:
    """(bin, lines, mean stated confidence, fraction true) per confidence bin."""
    out = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = [(p, t) for p, t in conf if lo <= p < hi]
        if sel:
            out.append((f"{lo:.2f}-{min(hi, 1.0):.2f}", len(sel), float(np.mean([p for p, _ in sel])),
                        float(np.mean([t for _, t in sel]))))
    return out


def choose(rows: list[dict[str, Any]], base: Any, platt: bool = True, copy_ties: str = "protect",
           copy_grid: tuple[float, ...] = COPY_RATIO_GRID) -> Any:
    """Fit the weights on ``rows``; nothing is dropped (``drop_below`` 0: amplitudes cannot tell a
    travelling copy from the same order on a neighbour); choose ``resolve_at``, ``rail_alike_at`` and
    ``copy_ratio_at`` first by the round training cars with a line stated "wheel" (the fewest: a round
    wheel sent to the lathe is the one error the checks allow none of), then by the worst training
    family's F1 of the lines stated "wheel". Ties: the highest
    ``rail_alike_at`` (the fewest lines unresolved), then, ``copy_ties`` "protect", the highest
    ``copy_ratio_at`` (the widest protection against a copy of the axle partner's polygon that costs
    the training families nothing), or "off" the lowest."""
    fitted = fit_two_stage(rows, platt=platt)
    fams = sorted({r["family"] for r in rows})
    sign = 1.0 if copy_ties == "protect" else -1.0
    best, best_key = base, (-math.inf, -1.0, 0.0, 0.0, 0.0)
    for rail_at in RAIL_ALIKE_GRID:
        for copy_at in copy_grid:
            for thr in np.arange(0.3, 0.81, 0.05):
                m = dataclasses.replace(base, **fitted, drop_below=0.0, resolve_at=float(thr), rail_alike_at=rail_at,
                                        copy_ratio_at=copy_at)
                scores = [score([r for r in rows if r["family"] == f], m, confidence=False) for f in fams]
                flagged = sum(sc["round_flagged_wheel"] for sc in scores)
                worst = min(sc["wheel_f1"] for sc in scores)
                key = (-flagged, round(worst, 4), rail_at, sign * copy_at, -abs(float(thr) - 0.5))
                if key > best_key:
                    best, best_key = m, key
    return best


def _score_cells(s: dict[str, Any]) -> str:
    """The rotation table's cells after the model's name, of one :func:`score`."""
    return (f"{s['f1']:.3f} | {s['fp']} / {s['fn']} | {s['wheel_f1']:.3f} | {s['wheel_f1_25']:.3f} | {s['wheel_fp']} | "
            f"{s['ambiguous']} ({s['ambiguous_true']}) | {s['round_flagged']} ('wheel' {s['round_flagged_wheel']})"
            f"/{s['round_cars']} | {s['channel_f1']:.3f} ('wheel' {s['channel_wheel_f1']:.3f}, extra "
            f"{s['channel_wheel_fp']}) | {s['partial_wheel_on_round']} (wrong 'wheel' {s['partial_wheel_wrong']}) | "
            f"{s['partial_recall']:.2f} of {s['partial_want']}")


def rotate(paths: Sequence[Path], shipped: bool, copy_ties: str = "protect") -> int:
    """The rotation table over the collects ``paths`` pooled (:func:`load_pool`): every weight and
    threshold chosen on the other families' rows of every collect, scored on the held-out family's;
    with several collects, each held-out model is scored on each collect's rows too."""
    from polywheel.detect.attribution import DEFAULT_MODEL, AttributionModel

    rows = load_pool(paths)
    conditions = list(dict.fromkeys(condition(r) for r in rows)) if len(paths) > 1 else []
    fams = [f for f in FAMILIES if any(r["family"] == f for r in rows)]
    none = AttributionModel(drop_below=0.0, confirm_at=0.0, resolve_at=0.0, rail_alike_at=RAIL_ALIKE_GRID[0],
                            copy_ratio_at=0.0, wheel_at=0.0, path_match_at=0.0)
    print("| held out | cars | model | F1 whole car (every stated line) | extra / missed | F1 of lines stated 'wheel' | "
          "orders 1-25 | extra stated 'wheel' | unresolved (true) | "
          "round cars flagged | --channel F1 | partial: 'wheel' on a round wheel | partial recall |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    worst: dict[str, float] = {}
    worst_wheel: dict[str, float] = {}
    worst_wheel25: dict[str, float] = {}
    rel_all: dict[str, list[Any]] = {}
    for held in fams:
        test = [r for r in rows if r["family"] == held]
        train = [r for r in rows if r["family"] != held]
        models = {"rules only": none, "shipped": DEFAULT_MODEL}
        if not shipped and len(fams) > 1:
            others = f"fit on the other {('one', 'two', 'three')[len(fams) - 2] if len(fams) <= 4 else len(fams) - 1}"
            models[others] = choose(train, DEFAULT_MODEL, platt=False, copy_ties=copy_ties)
            models[others + ", cross-family Platt"] = choose(train, DEFAULT_MODEL, copy_ties=copy_ties)
        for name, m in models.items():
            s = score(test, m)
            worst[name] = min(worst.get(name, 1.0), s["f1"])
            worst_wheel[name] = min(worst_wheel.get(name, 1.0), s["wheel_f1"])
            worst_wheel25[name] = min(worst_wheel25.get(name, 1.0), s["wheel_f1_25"])
            print(f"| {held} | {len({r['car'] for r in test})} | {name} | {_score_cells(s)} |")
            if name.startswith("fit on the other"):
                print(f"|  |  | ({_model_text(m)}) |  |  |  |  |  |  |  |  |  |  |")
            for cond in conditions:
                part = [r for r in test if condition(r) == cond]
                if part:
                    print(f"|  | {len({r['car'] for r in part})} | ... {cond} | "
                          f"{_score_cells(score(part, m, confidence=False))} |")
            if name == "rules only":  # main's confidence 1 - 1/SNR^2 is >= 0.94 for every stated line
                n_w = sum(n for _, n, _, _ in s["reliability"])
                n_p = sum(n for _, n, _, _ in s["reliability_partial"])
                true_w = sum(n * t for _, n, _, t in s["reliability"]) / max(n_w, 1)
                true_p = sum(n * t for _, n, _, t in s["reliability_partial"]) / max(n_p, 1)
                rel_all.setdefault(name, []).append((held, [(">=0.94", n_w, float("nan"), true_w)]))
                rel_all.setdefault(name + " (partial cars)", []).append((held, [(">=0.94", n_p, float("nan"),
                                                                                  true_p)]))
                continue
            rel_all.setdefault(name, []).append((held, s["reliability"]))
            rel_all.setdefault(name + " (partial cars)", []).append((held, s["reliability_partial"]))
    print()
    for name, v in worst.items():
        print(f"worst-family whole-car F1, {name}: every stated line {v:.3f}, lines stated 'wheel' "
              f"{worst_wheel[name]:.3f} (orders 1-25: {worst_wheel25[name]:.3f})")
    print("\nreliability (held-out family; stated confidence bin: lines, mean confidence, fraction true)")
    for name, per in rel_all.items():
        for held, table in per:
            cells = "; ".join(f"{b}: {n}, {mp:.2f} -> {ft:.2f}" for b, n, mp, ft in table)
            print(f"  {name:36s} {held:12s} {cells}")
    if not shipped and len(fams) > 1:
        for platt in (False, True):
            m = choose(rows, DEFAULT_MODEL, platt=platt, copy_ties=copy_ties)
            per = ", ".join(f"{f} {score([r for r in rows if r['family'] == f], m)['wheel_f1']:.3f}" for f in fams)
            print(f"\nfit on all families{', cross-family Platt' if platt else ''}: {_model_text(m, 3)}; "
                  f"in-sample F1 of lines stated 'wheel': {per}; log loss of the whole-car lines "
                  f"{log_loss(rows, m):.3f}")
    return 0


#: Runs of consecutive files of one car (fixed geometry; each file another stretch of track, noise):
#: (name, car seed, speed km/h, polygons).
_RUNS = (("round car", 11, 90.0, {}), ("2L order 20, 0.012 mm", 12, 160.0, {"2L": {20: 0.012}}),
         ("1R order 5, 0.03 mm", 13, 100.0, {"1R": {5: 0.03}}), ("3L order 2, 0.04 mm", 14, 70.0, {"3L": {2: 0.04}}),
         ("2R order 12, 0.004 mm (near the 0.003 mm threshold)", 15, 120.0, {"2R": {12: 0.004}}))


def flicker(n_files: int) -> int:
    """Per run of ``n_files`` files of one modal car: the (wheel, order) stated firmly (attribution
    "wheel", state "confirmed") in 10-70 % of the files (a decision near its threshold), shipped
    model against the rules alone (every stated line firm)."""
    from tests.validation.modal_car import modal_car_recording, random_car

    from polywheel.detect import AnalysisConfig, analyze

    cfg = AnalysisConfig(tf_picture=False)
    print("| run | files | (wheel, order) firm in 10-70 % of files: rules alone | shipped | "
          "true polygon firm in (shipped) |")
    print("|---|---|---|---|---|")
    for name, car_seed, speed, polygons in _RUNS:
        car = random_car(np.random.default_rng(car_seed))
        firm: dict[tuple[str, int], int] = {}
        stated: dict[tuple[str, int], int] = {}
        for k in range(n_files):
            rec, _ = modal_car_recording(car, speed_kmh=speed, duration_s=1.0, polygons=polygons, hum=True,
                                         seed=1000 * car_seed + k)
            with contextlib.redirect_stderr(io.StringIO()):
                f = analyze(rec, config=cfg)
            for c in f.channels:
                for o in c.orders:
                    key = (c.channel.removeprefix("axlebox_"), int(o.order))
                    stated[key] = stated.get(key, 0) + 1
                    firm[key] = firm.get(key, 0) + (o.attribution == "wheel" and o.state == "confirmed")
        truth = {(w, n) for w, p in polygons.items() for n in p}

        def flick(counts: dict[tuple[str, int], int]) -> str:
            bad = [f"{w}:{n} {c}/{n_files}" for (w, n), c in sorted(counts.items()) if 0.1 <= c / n_files <= 0.7]
            return ", ".join(bad) or "none"

        own = ", ".join(f"{w}:{n} {firm.get((w, n), 0)}/{n_files}" for w, n in sorted(truth)) or "-"
        print(f"| {name} | {n_files} | {flick(stated)} | {flick(firm)} | {own} |")
    return 0


def _radius(case: dict[str, Any]) -> float:
    """The wheel radius of ``case``'s car (as :func:`build` draws it), m."""
    rng = np.random.default_rng(case["seed"])
    if case["family"] == "modal":
        from tests.validation.modal_car import random_car

        return float(random_car(rng).wheel_radius)
    if case["family"] == "independent":
        from tests.validation.independent_car import HIDDEN, HIGH_SPEED, INTERCITY, METRO

        return float((METRO, INTERCITY, HIGH_SPEED, HIDDEN)[int(rng.integers(0, 4))].wheel_radius)
    if case["family"] == "simvar":
        from simvar_family import draw_car

        return draw_car(case).wheel_radius
    return 0.46


def round_lines(path: Path) -> int:
    """Every line stated "wheel" on a round car (round or corrugated; whole car and ``--channel``)
    under the weights fitted on the other families: its features and the same order's size on
    every axle box relative to this one."""
    from polywheel.detect.attribution import DEFAULT_MODEL, FEATURES

    rows = load(path)
    n_cars = max(r["car"] for r in rows if r["car"] < 100) + 1
    for held in [f for f in FAMILIES if any(r["family"] == f for r in rows)]:
        m = choose([r for r in rows if r["family"] != held], DEFAULT_MODEL, platt=False)
        drawn = {c["car"]: c for c in cases(held, n_cars)}
        whole = {r["car"]: r for r in rows if r["family"] == held and r["view"] == "whole"}
        for r in rows:
            if r["family"] != held or r["view"] not in ("whole", "channel") or r["kind"] not in ("round", "corrugation"):
                continue
            case = drawn[r["car"]]
            for s in r["stated"]:
                if not s["x"] or _is_dropped(s["x"], m) or _unresolved(s, m, _rail_boxes(r, s["wheel"])):
                    continue
                hz = s["order"] * case["speed_kmh"] / 3.6 / (2 * math.pi * _radius(case))
                lines = whole[r["car"]]["lines"]
                own = abs(complex(*lines[s["wheel"]][str(s["order"])][:2]))
                ratios = {w: round(abs(complex(*v[str(s["order"])][:2])) / own, 2) for w, v in lines.items()
                          if w != s["wheel"] and str(s["order"]) in v}
                corr = f"corrugation order {case['corr_order']} rail {case['corr_rail']}" if case["corr_order"] else ""
                print(f"{held} car {r['car']} ({r['view']}; {case['speed_kmh']} km/h; {corr or 'round'}"
                      f"{'; hum' if case['hum'] else ''}): {s['wheel']} order {s['order']} {hz:.1f} Hz {s['mm']} mm, "
                      f"p {_p(m, s['x']):.3f}; " + ", ".join(f"{k} {v:.2f}" for k, v in zip(FEATURES, s["x"], strict=True))
                      + f"; other boxes / this {ratios}")
    return 0


def _model_text(m: Any, digits: int = 2) -> str:
    return (f"intercept {m.intercept:.{digits}f}, weights ({', '.join(f'{w:.{digits}f}' for w in m.weights)}), "
            f"unresolved {m.unresolved_intercept:.{digits}f} + {m.unresolved_scale:.{digits}f} x score, "
            f"drop below {m.drop_below:.2f}, unresolved below {m.resolve_at:.2f} when stronger elsewhere "
            f"(below {m.wheel_at:.2f} when not), "
            + (f"unresolved at rail_alike >= {m.rail_alike_at:.2f}" if m.rail_alike_at <= 1 else "rail rule off")
            + f", or at most {m.copy_ratio_at:.2f} of the axle partner")


def main(argv: list[str] | None = None) -> int:
    from polywheel.detect.config import RADIUS_UNCERTAINTY

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect")
    c.add_argument("--cars", type=int, default=40)
    c.add_argument("--families", default=",".join(FAMILIES))
    c.add_argument("--out", type=Path, required=True)
    c.add_argument("--radius-spread-mm", type=float, default=0.0,
                   help="worn radii: each wheel nominal + uniform(-S/2, +S/2) mm (default 0: one radius per car)")
    c.add_argument("--radii-given", choices=("exact", "nominal"), default="exact",
                   help="the radii the recording states: each wheel's own, or the nominal one for every channel")
    c.add_argument("--radius-uncertainty", type=float, default=RADIUS_UNCERTAINTY,
                   help=f"the analysis's radius_uncertainty (default {RADIUS_UNCERTAINTY}, the analysis's own; "
                        "rows collected at 0 carry none)")
    r = sub.add_parser("rotate")
    r.add_argument("path", type=Path, nargs="+", help="one collect, or several pooled (each scored on its own too)")
    r.add_argument("--shipped", action="store_true")
    r.add_argument("--copy-ties", choices=("protect", "off"), default="protect",
                   help="copy_ratio_at tied on the training families: the widest protection, or the rule off")
    rl = sub.add_parser("round", help="lines stated 'wheel' on round cars, held-out family")
    rl.add_argument("path", type=Path)
    fl = sub.add_parser("flicker")
    fl.add_argument("--files", type=int, default=12)
    args = ap.parse_args(argv)
    if args.cmd == "flicker":
        return flicker(args.files) if args.files >= 2 else ap.exit(2, "error: --files must be >= 2\n")
    if args.cmd == "collect":
        fams = [f.strip() for f in args.families.split(",") if f.strip()]
        bad = [f for f in fams if f not in FAMILIES]
        if bad or not 1 <= args.cars <= 99:  # the same-order cars are numbered from 100
            print(f"error: families must be among {', '.join(FAMILIES)} and --cars in 1-99", file=sys.stderr)
            return 2
        if not 0 <= args.radius_spread_mm <= 50 or (args.radii_given == "nominal" and not args.radius_spread_mm):
            print("error: --radius-spread-mm must be in 0-50 mm, and --radii-given nominal needs a spread > 0",
                  file=sys.stderr)
            return 2
        if args.radius_spread_mm and "simvar" in fams:
            print("error: the simvar family draws one radius per car; leave it out of --families with "
                  "--radius-spread-mm", file=sys.stderr)
            return 2
        return collect(fams, args.cars, args.out, args.radius_spread_mm, args.radii_given, args.radius_uncertainty)
    if args.cmd == "round":
        return round_lines(args.path)
    return rotate(args.path, args.shipped, args.copy_ties)


if __name__ == "__main__":
    raise SystemExit(main())
