"""``threshold``: a polygon under the reporting threshold (a round wheel for maintenance).

Why a round wheel makes it: no wheel is perfectly round; polygons under
``min_amplitude_mm`` are within the tolerance of a new wheel.

Triggers: 0.001 mm at order 20. Does not: 0.02 mm.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from polywheel.detect.lines import LineCandidate

if TYPE_CHECKING:
    from polywheel.detect.config import ThresholdRuleConfig
    from polywheel.detect.evidence import ChannelContext

CODE = "threshold"


def check(line: LineCandidate, ctx: ChannelContext, cfg: ThresholdRuleConfig) -> str | None:
    """The reason when the (sized) line is under ``min_amplitude_mm``."""
    if line.amplitude_mm >= cfg.min_amplitude_mm:
        return None
    return f"below reporting threshold ({line.amplitude_mm:.4f} mm < {cfg.min_amplitude_mm} mm)"
