"""The exclusion rules: every line a round wheel also makes, each with a stable code.

One ordered registry, :data:`RULES` (like ``solve_ivp``'s ``METHODS``), runs
them; :func:`rule` finds one by code. Each rule is a module of this package
with its code (``CODE``), a docstring saying why such a line is not a polygon
with a case that triggers it and one that must not, and one function:

- ``scope="line"``: ``check(line, ctx, config) -> reason | None`` on each
  candidate line of a channel, in registry order, the first reason wins;
  a ``warning_only`` rule returns notes instead (warnings of a kept line);
- ``scope="sized_line"``: the same, after the line is sized
  (:mod:`polywheel.detect.sizing`: persistence, mm, m/s²);
- ``scope="channel"``: ``apply(ctx, config) -> [ExcludedLine]`` on the lines
  away from integer orders;
- ``scope="record"``: ``apply(findings, evidence, config) -> findings`` across
  channels (:class:`~polywheel.detect.evidence.RecordEvidence`).

The table of codes is in ``docs/architecture.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

from polywheel.detect.rules import (
    common_mode,
    corrugation_stretch,
    crosstalk,
    crosstalk_residue,
    fastener,
    fixed_frequency,
    non_integer,
    observable_band,
    resonance,
    sideband,
    threshold,
    track_fixed,
)

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig

__all__ = ["Rule", "RULES", "RULE_CODES", "rule", "Scope"]

Scope = Literal["line", "sized_line", "channel", "record"]


def _always(cfg: AnalysisConfig) -> bool:
    return True


def _crosstalk_on(cfg: AnalysisConfig) -> bool:
    return bool(cfg.crosstalk_correction)


@dataclass(frozen=True)
class Rule:
    """One exclusion rule of the registry.

    Attributes
    ----------
    code : str
        Stable code, carried by every :class:`~polywheel.detect.ExcludedLine` it makes.
    scope : {"line", "sized_line", "channel", "record"}
        What it runs on (see the module docstring).
    run : callable
        The rule's function.
    summary : str
        What it excludes, in a line.
    warning_only : bool
        It only adds warnings to kept lines (never excludes).
    enabled : callable
        ``enabled(config)``: whether it runs under this config.
    """

    code: str
    scope: Scope
    run: Callable[..., Any]
    summary: str
    warning_only: bool = False
    enabled: Callable[[AnalysisConfig], bool] = _always


#: Every rule, in the order it runs.
RULES: tuple[Rule, ...] = (
    Rule(observable_band.CODE, "line", observable_band.check, "orders above 0.4 fs at the top speed"),
    Rule(sideband.CODE, "line", sideband.check, "a stronger line ± a fastener harmonic"),
    Rule(fastener.CODE, "line", fastener.check, "fastener passing line and its harmonics"),
    Rule(fixed_frequency.CODE, "line", fixed_frequency.check, "a line that does not move with the speed"),
    Rule(resonance.CODE, "line", resonance.notes, "a line on a known resonance at constant speed (warning)",
         warning_only=True),
    Rule(corrugation_stretch.CODE, "sized_line", corrugation_stretch.check,
         "a line present over a stretch of the record only"),
    Rule(threshold.CODE, "sized_line", threshold.check, "a polygon under min_amplitude_mm"),
    Rule(non_integer.CODE, "channel", non_integer.apply, "a significant line away from integer orders"),
    Rule(track_fixed.CODE, "record", track_fixed.apply, "a line fixed to the track, seen by the axles of a rail"),
    Rule(common_mode.CODE, "record", common_mode.apply, "a line in phase in time on every channel"),
    Rule(crosstalk.CODE, "record", crosstalk.apply, "another wheel's line through the wheelset or the rail",
         enabled=_crosstalk_on),
    Rule(crosstalk_residue.CODE, "record", crosstalk_residue.apply,
         "a line far weaker than the same frequency on another channel", enabled=_crosstalk_on),
)

#: The codes, in registry order.
RULE_CODES: tuple[str, ...] = tuple(r.code for r in RULES)


def rule(code: str) -> Rule:
    """The rule registered under ``code``.

    Raises
    ------
    KeyError
        On an unknown code (the message lists the known ones).
    """
    for r in RULES:
        if r.code == code:
            return r
    raise KeyError(f"no exclusion rule {code!r} (known: {', '.join(RULE_CODES)})")
