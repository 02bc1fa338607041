"""``resonance`` (warning only): a line on a known resonance at constant speed.

Why a round wheel makes it: at one speed a resonance listed in
``resonances_hz`` and a polygon at the same frequency cannot be told apart,
so the line is reported with a warning, not excluded.

Triggers: order 20 at 300 km/h on 0.46 m (576 Hz) with a resonance at 576 Hz.
Does not: the same on a speed ramp (``fixed_frequency`` decides there).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from polywheel.detect.lines import LineCandidate
from polywheel.detect.rules.fixed_frequency import speed_moves_line

if TYPE_CHECKING:
    from polywheel.detect.config import ResonanceRuleConfig
    from polywheel.detect.evidence import ChannelContext

CODE = "resonance"
#: Relative half-width of a known resonance (at least the order tolerance).
RESONANCE_BAND = 0.01


def notes(line: LineCandidate, ctx: ChannelContext, cfg: ResonanceRuleConfig) -> list[str]:
    """The warnings for a line near a configured resonance at constant speed (none on a ramp)."""
    if speed_moves_line(line, ctx):
        return []
    f_rev_mean = ctx.rev_rate_mean_hz
    out = []
    for f0 in cfg.resonances_hz:
        band = max(line.tolerance * f_rev_mean, RESONANCE_BAND * f0)
        if abs(line.order * f_rev_mean - f0) <= band:
            out.append(
                f"order {line.nearest} at {line.order * f_rev_mean:.1f} Hz coincides with the "
                f"known resonance {f0:g} Hz; constant speed cannot tell them apart"
            )
    return out
