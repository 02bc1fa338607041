"""What states a collected line, and how many wheels it names, under a model (offline).

A collect of :mod:`attribution_families` stores each line's features, its rule inputs (``rail``,
``partner``, ``path``) and the whole car's lines of every axle box; from them
:func:`classify` redoes what :func:`polywheel.detect.attribution.attribute` decides under any
:class:`~polywheel.detect.attribution.AttributionModel`: "wheel", or the rule that states the line
unresolved, and the number of wheels ``possible_wheels`` then names (this one included). The
whole car's lines stand for a partial view's boxes (those of ``r["wheels"]``); the unrecorded
sources are those the collect stored.
"""

from __future__ import annotations

from typing import Any

DETECTION_SNR = 4.0  # AnalysisConfig().detection_snr
#: What states a line unresolved whatever its probability, naming candidates alike to it
#: (:func:`polywheel.detect.confidence.stated_confidence` caps their confidence): both rails' (``car``:
#: alike on every box of both rails, :func:`polywheel.detect.attribution.on_both_rails`; stored by the
#: collect as ``both``, emulated for older files with ``car_rule``), the rail's, the axle partner's, the
#: shared path's.
RULES = ("car", "rail", "copy", "path")

Lines = dict[str, dict[str, list[float]]]


def _amp(lines: Lines, w: str, n: int) -> tuple[float, float] | None:
    """(|line|, floor) of order ``n`` on wheel ``w`` (None where ``w`` left no such line)."""
    v = lines.get(w, {}).get(str(n))
    return None if v is None else (abs(complex(v[0], v[1])), v[2])


def car_alike(lines: Lines, w: str, n: int, wheels: list[str]) -> list[str]:
    """The other wheels of ``wheels`` showing order ``n`` above detection within a factor 2 of
    ``w``'s when every box of both rails (>= 3 a rail) does; else []."""
    own = _amp(lines, w, n)
    out: list[str] = []
    for rail in "LR":
        boxes = [v for v in wheels if v[-1] == rail]
        if own is None or len(boxes) < 3:
            return []
        for v in boxes:
            a = _amp(lines, v, n)
            if v == w:
                continue
            if a is None or not (a[0] > DETECTION_SNR * a[1] and 0.5 * own[0] <= a[0] <= 2.0 * own[0]):
                return []
            out.append(v)
    return out


def classify(r: dict[str, Any], s: dict[str, Any], model: Any, lines: Lines, rail_boxes: int,
             car_rule: bool = False) -> tuple[str, int]:
    """(what states line ``s`` of row ``r`` under ``model``, the wheels it names).

    The first is "wheel", one of :data:`RULES`, "improbable, stronger box", "improbable, own" or
    "unrecorded"; the second ``len(possible_wheels)`` as
    :func:`polywheel.detect.attribution.attribute` builds it (1 for "wheel"). ``lines``: the whole
    car's stored lines; ``rail_boxes``: the other recorded boxes of the line's rail (used where the
    collect stored no ``rail``); ``car_rule``: emulate the rule of lines alike on both rails.
    """
    from polywheel.detect.attribution import (
        copy_of_partner,
        is_improbable,
        on_its_rail,
        on_shared_path,
    )
    from polywheel.detect.order_precision import OFF_ORDER_SIGMAS

    x, w, n = s["x"], s["wheel"], s["order"]
    seen = [v for v in r["wheels"] if v != w]
    own = _amp(lines, w, n)
    own_a = own[0] if own else 0.0
    amps = {v: a for v in seen if (a := _amp(lines, v, n)) is not None}
    alike, boxes = s["rail"] if s.get("rail") is not None else (None, rail_boxes)
    rail = on_its_rail(x, model, boxes, alike)
    copy = copy_of_partner(s.get("partner"), model)
    path = on_shared_path(s.get("path"), model)
    improbable = is_improbable(x, model, n)
    off_order = s.get("off_z", 0.0) > OFF_ORDER_SIGMAS  # polywheel.detect.order_precision
    if s.get("both"):  # the collect stored the product's rule (polywheel.detect.attribution.on_both_rails)
        car = car_alike(lines, w, n, r["wheels"]) or [f"wheel {i}" for i in range(1, s["both"])]
    elif car_rule and "both" not in s and r["view"] in ("whole", "channel"):
        car = car_alike(lines, w, n, r["wheels"])
    else:
        car = []
    sources = [v for v in s.get("possible", []) if v not in r["wheels"]] if x[-1] > 0.5 else []
    ambiguous = rail or copy or path or improbable or bool(car) or off_order
    if not ambiguous and not sources:
        return "wheel", 1
    named = [v for v, a in sorted(amps.items(), key=lambda t: -t[1][0]) if a[0] > own_a] if ambiguous else []
    mate = f"{w[0]}{'R' if w[1] == 'L' else 'L'}"
    if path and mate in r["wheels"]:
        named.insert(0, mate)
    if off_order or improbable and x[2] >= 0.0:  # this wheel and those showing it at all
        named += [v for v, a in amps.items() if a[0] > DETECTION_SNR * a[1]]
    if rail:
        named += [v for v, a in amps.items() if v[-1] == w[-1] and 0.5 * own_a <= a[0] <= 2.0 * own_a]
    named += car
    k = 1 + len(dict.fromkeys(v for v in (*named, *sources) if v != w))
    why = ("car" if car else "rail" if rail else "copy" if copy else "path" if path
           else "off its order" if off_order
           else "improbable, stronger box" if improbable and x[2] < 0 else "improbable, own" if improbable
           else "unrecorded")
    return why, k


def stated(r: dict[str, Any], s: dict[str, Any], model: Any, lines: Lines, rail_boxes: int,
           car_rule: bool = False) -> float:
    """The confidence line ``s`` states under ``model``: its probability, capped at ``1 / k`` when one
    of :data:`RULES` states it unresolved among ``k`` wheels (as
    :func:`polywheel.detect.attribution.attribute` does)."""
    from polywheel.detect.attribution import probability
    from polywheel.detect.confidence import stated_confidence

    p = probability(s["x"], model)
    why, k = classify(r, s, model, lines, rail_boxes, car_rule)
    return stated_confidence(p, k) if why in RULES else p
