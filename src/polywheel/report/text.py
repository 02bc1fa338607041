"""How findings read as text: amplitudes, levels and classes that agree, the uncertainty, the headline.

Shared by the terminal (``polywheel analyze``), the HTML and Markdown reports
and the fleet tables, so that a value and its class never contradict each
other: a level or amplitude is shown with the fewest digits (from a default)
whose shown value falls in the class given (``19.95 dB`` is ``19.95 dB, low``,
not ``20 dB, low``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from polywheel._names import short_name
from polywheel.detect.config import DEFAULT_SEVERITY_THRESHOLDS_DB
from polywheel.detect.findings import SEVERITY_CLASSES
from polywheel.detect.severity import amplitude_from_level_db, roughness_level_db, severity_class

if TYPE_CHECKING:
    from polywheel.detect.findings import ChannelFindings, Findings, OrderFinding

__all__ = [
    "level_text",
    "amplitude_text",
    "severity_text",
    "uncertainty_text",
    "order_text",
    "unresolved_text",
    "reasons_text",
    "worst_finding",
    "headline",
    "calibration_note",
    "days_text",
    "date_range_text",
    "class_bounds_mm",
]

_MAX_EXTRA_DIGITS = 3


def _agreeing(value: float, decimals: int, severity: str | None, class_of: Any) -> str:
    """``value`` with ``decimals`` or more decimals, the fewest whose shown number has class ``severity``."""
    if not math.isfinite(value):
        return "-"
    text = f"{value:.{decimals}f}"
    if severity is None or class_of(value) != severity:
        return text  # nothing to agree with (a critical from loss of contact, whatever its level)
    for extra in range(_MAX_EXTRA_DIGITS + 1):
        text = f"{value:.{decimals + extra}f}"
        if class_of(float(text)) == severity:
            return text
    return text


def level_text(
    level_db: float,
    severity: str | None = None,
    thresholds_db: Sequence[float] = DEFAULT_SEVERITY_THRESHOLDS_DB,
    decimals: int = 1,
) -> str:
    """A roughness level (dB re 1 µm) whose shown digits fall in ``severity``: ``"19.95"``, ``"23.0"``."""
    th = (float(thresholds_db[0]), float(thresholds_db[1]), float(thresholds_db[2]))
    return _agreeing(float(level_db), decimals, severity, lambda v: severity_class(v, th))


def amplitude_text(
    amplitude_mm: float,
    severity: str | None = None,
    thresholds_db: Sequence[float] = DEFAULT_SEVERITY_THRESHOLDS_DB,
    decimals: int = 3,
) -> str:
    """An amplitude (mm) whose shown digits fall in ``severity``: ``"0.0141"`` (low), ``"0.020"``."""
    th = (float(thresholds_db[0]), float(thresholds_db[1]), float(thresholds_db[2]))

    def class_of(mm: float) -> str:
        return severity_class(round(roughness_level_db(mm), 2), th) if mm > 0 else SEVERITY_CLASSES[0]

    return _agreeing(float(amplitude_mm), decimals, severity, class_of)


def class_bounds_mm(thresholds_db: Sequence[float] = DEFAULT_SEVERITY_THRESHOLDS_DB) -> list[str]:
    """The thresholds as amplitudes (mm), 4 significant digits: ``["0.01414", "0.03167", "0.04959"]``."""
    return [f"{amplitude_from_level_db(float(t)):.4g}" for t in thresholds_db]


def severity_text(o: OrderFinding) -> str:
    """The class with the others its amplitude range touches: ``"medium, possibly low or high"``."""
    others = [s for s in getattr(o, "possible_severities", ()) or () if s != o.severity]
    if not others:
        return o.severity
    return f"{o.severity}, possibly {' or '.join(others)}"


def uncertainty_text(o: OrderFinding) -> str:
    """``"+-6.0 dB, 0.015-0.061 mm"``, or ``""`` for findings without an uncertainty; with
    ``"+-6.0 dB including 3.2 dB from the cross-talk separation, ..."`` where that separation adds some."""
    u = getattr(o, "amplitude_uncertainty_db", None)
    rng = getattr(o, "amplitude_range_mm", None)
    if u is None or rng is None:
        return ""
    sep = getattr(o, "separation_uncertainty_db", None)
    part = f" including {sep:.1f} dB from the cross-talk separation" if sep is not None and sep >= 0.05 else ""
    return f"+-{u:.1f} dB{part}, {rng[0]:.3g}-{rng[1]:.3g} mm"


def order_text(o: OrderFinding, thresholds_db: Sequence[float] = DEFAULT_SEVERITY_THRESHOLDS_DB) -> str:
    """``"order 24, 0.020 mm, 23.0 dB (+-6.0 dB, 0.010-0.040 mm), severity medium, possibly high"``."""
    unc = uncertainty_text(o)
    return (
        f"order {o.order}, {amplitude_text(o.amplitude_mm, o.severity, thresholds_db)} mm, "
        f"{level_text(o.roughness_db, o.severity, thresholds_db)} dB"
        + (f" ({unc})" if unc else "")
        + f", severity {severity_text(o)}"
        + attribution_text(o)
    )


#: What each code of :data:`polywheel.detect.findings.UNRESOLVED_REASONS` says to the user;
#: ``{rail}`` is the wheel's rail ("left" / "right").
UNRESOLVED_WORDS: dict[str, str] = {
    "no_position": "the channel names no wheel of its own",
    "both_rails": "alike on every axle box of both rails: may be corrugation of both rails or a support line",
    "rail": "alike on every axle box of the {rail} rail: may be that rail's corrugation",
    "partner_copy": "much weaker than on its axle partner: may be the partner's polygon",
    "partner_path": "weaker than its axle partner's line as on the other bogie: may be the partner's polygon",
    "off_order": "its peak lies off the whole order: may be a resonance excited by the track",
    "unrecorded_wheel": "a wheel not in the file may put it here",
    "stronger_elsewhere": "stronger on another axle box: may be that wheel's polygon",
    "weak": "weak for a polygon: may be noise or a resonance",
}


def unresolved_text(o: OrderFinding, first_only: bool = False) -> str:
    """Why an unresolved line is so, in words (``""`` when it says nothing: a "wheel" line, or
    findings made before the reasons were kept): :func:`reasons_text` of its reasons."""
    return reasons_text(getattr(o, "unresolved_because", ()) or (), getattr(o, "possible_wheels", ()) or (), first_only)


def reasons_text(because: Sequence[str], possible_wheels: Sequence[str], first_only: bool = False) -> str:
    """``because`` (codes of :data:`UNRESOLVED_WORDS`) in words: ``"alike on every axle box of the left
    rail: ..."``, the reasons joined by ``"; "``; with ``first_only`` the first, and how many more. The
    rail is that of the first of ``possible_wheels`` (the line's own wheel)."""
    rail = {"L": "left", "R": "right"}.get(str((possible_wheels or ("",))[0])[-1:], "same")
    words = [UNRESOLVED_WORDS[r].format(rail=rail) for r in because]
    if first_only and len(words) > 1:
        return f"{words[0]} (+{len(words) - 1} more)"
    return "; ".join(words)


def attribution_text(o: OrderFinding) -> str:
    """``""`` for a confirmed line of this wheel; else ``"; tentative (p=0.55)"`` and/or
    ``"; unresolved: 1L, 2L or 2R (p=0.40) - stronger on another axle box: ..."`` (whose polygon it may
    be, this wheel first, and why: :func:`unresolved_text`)."""
    attribution = getattr(o, "attribution", "wheel")
    state = getattr(o, "state", "confirmed")
    if attribution == "wheel" and state == "confirmed":
        return ""
    parts = []
    if state == "tentative":
        parts.append("tentative")
    if attribution == "unresolved":
        wheels = tuple(getattr(o, "possible_wheels", ()) or ())
        who = (", ".join(wheels[:-1]) + " or " + wheels[-1]) if len(wheels) > 1 else (wheels or ("any wheel",))[0]
        parts.append(f"unresolved: {who}")
    why = unresolved_text(o, first_only=True) if attribution == "unresolved" else ""
    return "; " + "; ".join(parts) + f" (p={o.confidence:.2f})" + (f" - {why}" if why else "")


def worst_finding(findings: Findings) -> tuple[ChannelFindings, OrderFinding] | None:
    """The most severe order of all channels (the larger amplitude among equals), with its channel."""
    best: tuple[ChannelFindings, OrderFinding] | None = None
    for c in findings.channels:
        for o in c.orders:
            key = (SEVERITY_CLASSES.index(o.severity), o.amplitude_mm)
            if best is None or key > (SEVERITY_CLASSES.index(best[1].severity), best[1].amplitude_mm):
                best = (c, o)
    return best


def headline(findings: Findings, thresholds_db: Sequence[float] = DEFAULT_SEVERITY_THRESHOLDS_DB) -> str | None:
    """``"worst: wheel 1L (axlebox_1L), order 24, 0.020 mm, 23.0 dB (...), severity medium"``; None if round."""
    worst = worst_finding(findings)
    if worst is None:
        return None
    c, o = worst
    who = f"wheel {c.wheel_position} ({short_name(c.channel)})" if c.wheel_position else short_name(c.channel)
    return f"worst: {who}, {order_text(o, thresholds_db)}"


def calibration_note(calibration: Mapping[str, Any] | None) -> str | None:
    """The one line saying what the calibration is, or ``None`` when unknown.

    Shipped and simulated for the seed paper's vehicle (on a simulation of that very
    vehicle, ``provenance["recorded_vehicle"]``, it is simply that); simulated for the
    given parameters; or measured from N wheels. It quotes no uncertainty: each
    amplitude states the one that applies to it, once (``+-`` dB next to the value).
    """
    if not calibration or "kind" not in calibration:
        return None
    kind = calibration.get("kind")
    if kind == "measured":
        n = calibration.get("n_wheels")
        what = f"{int(n)} wheel(s)" if isinstance(n, int | float) else "measured wheels"
        vehicle = calibration.get("vehicle")
        return f"calibration: measured from {what}" + (f" ({vehicle})" if vehicle else "")
    if calibration.get("recorded_vehicle"):
        return ("calibration: shipped with polywheel and simulated for the seed paper's vehicle, the vehicle "
                "recorded here")
    if kind == "shipped-default":
        return (
            "calibration: shipped with polywheel and simulated for the seed paper's vehicle (Table 1, CRTS II "
            "slab track), not measured on this one: each amplitude's +- is its error on other vehicles; "
            "`polywheel calibrate --params VEHICLE.toml` simulates one for yours, `polywheel calibrate "
            "--measured MEASUREMENTS.csv` fits one to workshop measurements of some wheels"
        )
    return (
        "calibration: simulated for the given vehicle parameters, not checked against measured wheels; "
        "`polywheel calibrate --measured MEASUREMENTS.csv` fits one to workshop measurements of some wheels"
    )


def days_text(days: float | None, missing: str = "-") -> str:
    """Whole days, never ``-0`` (a crossing hours ago reads ``0``); ``missing`` when unknown or never."""
    if days is None or not math.isfinite(days):
        return missing
    whole = round(days)
    return str(int(whole) if whole != 0 else 0)


def date_range_text(early: Any, late: Any, missing: str = "-", open_end: str | None = None) -> str:
    """``2026-01-05 .. 2026-01-09`` (ISO dates or datetimes); one date when both ends fall on the same day.

    ``""`` when both ends are unknown; a missing late end reads ``open_end`` when given
    (``"never"``: the upper bound of the growth never reaches the threshold).
    """
    def day(v: Any) -> str | None:
        return None if not v else (v.isoformat() if hasattr(v, "isoformat") else str(v))[:10]

    a, b = day(early), day(late)
    if a is None and b is None:
        return ""
    a_text = a or missing
    b_text = b if b is not None else (open_end if open_end is not None else missing)
    return a_text if a_text == b_text else f"{a_text} .. {b_text}"
