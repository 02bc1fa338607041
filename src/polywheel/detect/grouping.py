"""Channels grouped by rail, bogie or axle, and the one radius tolerance that says "same wheel size".

Every cross-channel rule compares lines of wheels that share something: the
rail they run on (track lines), the bogie (cross-talk through the frame and
the rail) or the axle (one wheelset, one radius). They all group here.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Literal

from polywheel.io.recording import WheelPosition

__all__ = ["RADIUS_TOLERANCE", "same_radius", "bogie_of", "group_channels", "Grouping"]

#: Wheels whose rolling radii differ by at most this fraction (of the smallest) are one size:
#: their integer orders sit at the same frequency, so their lines can be compared order by order.
RADIUS_TOLERANCE = 0.005

Grouping = Literal["rail", "bogie", "axle"]


def same_radius(radii: Iterable[float]) -> bool:
    """True when the radii differ by at most :data:`RADIUS_TOLERANCE` of the smallest."""
    r = [float(x) for x in radii]
    return max(r) - min(r) <= RADIUS_TOLERANCE * min(r)


def bogie_of(position: WheelPosition) -> int:
    """0 for axles 1-2 (the leading bogie), 1 for axles 3-4."""
    return (position.axle - 1) // 2


def group_channels(
    names: Iterable[str], positions: Mapping[str, WheelPosition | None], by: Grouping
) -> dict[str | int, list[str]]:
    """The channels ``names`` with a wheel position, grouped by rail side, bogie or axle.

    Groups and their members keep the order of ``names``; a channel without a
    position is left out.
    """
    out: dict[str | int, list[str]] = {}
    for name in names:
        p = positions.get(name)
        if p is None:
            continue
        key: str | int = p.side if by == "rail" else bogie_of(p) if by == "bogie" else p.axle
        out.setdefault(key, []).append(name)
    return out
