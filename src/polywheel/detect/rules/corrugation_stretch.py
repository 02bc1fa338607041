"""``corrugation_stretch``: a line present over a stretch of the record only.

Why a round wheel makes it: rail corrugation is fixed to the track, so a
wheel sees it only while it runs over the corrugated stretch; a polygon is
fixed to the wheel and present all the time. A line present in fewer than
``persistence_threshold`` of the record's segments is corrugation.

Triggers: a 0.1 m corrugation over 40 % of the run. Does not: a polygon.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from polywheel.detect.lines import LineCandidate

if TYPE_CHECKING:
    from polywheel.detect.config import CorrugationStretchRuleConfig
    from polywheel.detect.evidence import ChannelContext

CODE = "corrugation_stretch"


def check(line: LineCandidate, ctx: ChannelContext, cfg: CorrugationStretchRuleConfig) -> str | None:
    """The reason when the (sized) line's persistence is below ``persistence_threshold``."""
    if line.persistence >= cfg.persistence_threshold:
        return None
    return (
        f"rail corrugation (present in {100 * line.persistence:.0f}% of the record only; "
        "a polygon is present all the time)"
    )
