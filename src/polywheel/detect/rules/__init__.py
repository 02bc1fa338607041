"""The exclusion rules: every line a round wheel also makes, each with a stable code.

One ordered registry, :data:`RULES` (like ``solve_ivp``'s ``METHODS``), runs
them; :func:`rule` finds one by code. Each rule is a module of this package
with its code (``CODE``), a docstring saying why such a line is not a polygon
with a case that triggers it and one that must not, and one function:

- ``scope="line"``: ``check(line, ctx, settings) -> reason | None`` on each
  candidate line of a channel, in registry order, the first reason wins;
  a ``warning_only`` rule returns notes instead (warnings of a kept line);
- ``scope="sized_line"``: the same, after the line is sized
  (:mod:`polywheel.detect.sizing`: persistence, mm, m/s²);
- ``scope="channel"``: ``apply(ctx, settings) -> [ExcludedLine]`` on the lines
  away from integer orders;
- ``scope="record"``: ``apply(findings, evidence, settings) -> findings`` across
  channels (:class:`~polywheel.detect.evidence.RecordEvidence`).

A rule never sees the whole :class:`~polywheel.detect.config.AnalysisConfig`.
Its entry declares its ``section`` (``"rules.crosstalk"``) and the function
receives that section's frozen dataclass
(:data:`~polywheel.detect.config.SECTION_TYPES`) as ``settings``; a rule with
no settings of its own (``section=None``) gets no ``settings`` argument.
What it needs from other stages is declared in ``needs`` (flat setting
names, e.g. ``detection_snr``) and passed as keyword arguments of those names.
:meth:`Rule.apply` does this; the pipeline calls it with the config.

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
    rail_common,
    resonance,
    sideband,
    threshold,
    track_fixed,
    track_period,
    track_wavelength,
)

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig

from polywheel.detect.config import SECTIONS

__all__ = ["Rule", "RULES", "RULE_CODES", "rule", "Scope"]

Scope = Literal["line", "sized_line", "channel", "record"]


def _always(cfg: AnalysisConfig) -> bool:
    return True


def _crosstalk_on(cfg: AnalysisConfig) -> bool:
    return bool(cfg.rules.crosstalk.enabled)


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
    section : str or None
        The config section (a key of :data:`~polywheel.detect.config.SECTIONS`)
        whose dataclass ``run`` receives as ``settings``; ``None``: no settings.
    needs : tuple of str
        Flat settings of other stages ``run`` receives as keyword arguments.
    """

    code: str
    scope: Scope
    run: Callable[..., Any]
    summary: str
    warning_only: bool = False
    enabled: Callable[[AnalysisConfig], bool] = _always
    section: str | None = None
    needs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.section is not None and self.section not in SECTIONS:
            raise ValueError(f"rule {self.code!r}: no config section {self.section!r}")

    def settings(self, config: AnalysisConfig) -> tuple[tuple[Any, ...], dict[str, Any]]:
        """The arguments ``run`` takes from ``config``: ``((section,) or (), {need: value})``."""
        section = () if self.section is None else (config.section_config(self.section),)
        return section, {name: getattr(config, name) for name in self.needs}

    def apply(self, *inputs: Any, config: AnalysisConfig) -> Any:
        """Run the rule on ``inputs`` (line and context, context, or findings and evidence) under ``config``."""
        section, needs = self.settings(config)
        return self.run(*inputs, *section, **needs)


#: Every rule, in the order it runs.
RULES: tuple[Rule, ...] = (
    Rule(observable_band.CODE, "line", observable_band.check, "orders above 0.4 fs at the top speed"),
    Rule(sideband.CODE, "line", sideband.check, "a stronger line ± a fastener harmonic"),
    Rule(fastener.CODE, "line", fastener.check, "fastener passing line and its harmonics",
         section="rules.fastener"),
    Rule(track_period.CODE, "line", track_period.check,
         "a harmonic of the track's long period (slab or rail joints) not clearly above its neighbours",
         needs=("track_period_m",)),
    Rule(fixed_frequency.CODE, "line", fixed_frequency.check, "a line that does not move with the speed",
         section="rules.fixed_frequency"),
    Rule(resonance.CODE, "line", resonance.notes, "a line on a known resonance at constant speed (warning)",
         warning_only=True, section="rules.resonance"),
    Rule(corrugation_stretch.CODE, "sized_line", corrugation_stretch.check,
         "a line present over a stretch of the record only", section="rules.corrugation_stretch"),
    Rule(threshold.CODE, "sized_line", threshold.check, "a polygon under min_amplitude_mm",
         section="rules.threshold"),
    Rule(track_wavelength.CODE, "sized_line", track_wavelength.check,
         "a steady line off its integer order by more than the radius allows (a wavelength on the track)",
         needs=("radius_uncertainty", "track_period_m")),
    Rule(non_integer.CODE, "channel", non_integer.apply, "a significant line away from integer orders",
         needs=("track_period_m",)),
    Rule(track_fixed.CODE, "record", track_fixed.apply, "a line fixed to the track, seen by the axles of a rail",
         section="rules.track_fixed"),
    Rule(common_mode.CODE, "record", common_mode.apply, "a line in phase in time on every channel",
         section="rules.track_fixed"),
    Rule(crosstalk.CODE, "record", crosstalk.apply, "another wheel's line through the wheelset or the rail",
         enabled=_crosstalk_on, section="rules.crosstalk",
         needs=("detection_snr", "min_amplitude_mm", "severity_thresholds_db")),
    Rule(crosstalk_residue.CODE, "record", crosstalk_residue.apply,
         "a line far weaker than the same frequency on another channel", enabled=_crosstalk_on,
         section="rules.crosstalk", needs=("speed_uncertainty", "radius_uncertainty", "max_order_tolerance")),
    Rule(rail_common.CODE, "record", rail_common.apply,
         "one order on every axle box of one rail, alike, and on none of the other", section="rules.track_fixed"),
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
