"""One speed for a car: the axle boxes' speed stages pooled (:func:`car_speed`).

Each axle box's speed stage reads the fastener line and its own wheel lines
(:func:`polywheel.detect.speed.estimate_speed`). Against a spacing nobody gave, only the wheel
lines can say whether the line's offset is the speed's; a round wheel has none. Decided box by box,
a polygon's box would be read at the corrected speed and its round neighbours at the given one: one
car at two speeds, whose orders are not the same frequencies. :class:`CarSpeedHook` collects the
boxes' votes during the analysis; the boxes the car's decision puts at another speed are then
analysed again at it (:func:`analyze_at_car_speed`), with a note saying so.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal, TypeVar

import numpy as np

from polywheel.detect.speed_scale import SpeedVote, decide

if TYPE_CHECKING:
    from polywheel.detect.speed import SpeedEstimate

__all__ = ["SAME_SPEED", "CarSpeed", "CarSpeedHook", "car_speed", "analyze_at_car_speed"]

_T = TypeVar("_T")

#: Two boxes analysed at speeds within this (relative) are at one speed (the smallest correction the
#: fastener line makes, :data:`polywheel.detect.speed.FASTENER_MIN_CORRECTION`).
SAME_SPEED = 0.002


@dataclass(frozen=True)
class CarSpeed:
    """The car's decision: the speed factor every box is read at, and the boxes to read again."""

    factor: float
    redo: tuple[str, ...]
    decided_by: tuple[str, ...] = ()


def car_speed(votes: Mapping[str, SpeedVote], names: tuple[str, ...]) -> CarSpeed:
    """Pool the axle boxes' votes (``votes``: the boxes whose fastener line gave a ratio) into one
    speed factor for the car's boxes ``names``.

    "speed" (:func:`decide` on the summed votes): the factor is the voting boxes' ratio (the
    vote-weighted median), and every box analysed at another factor (beyond :data:`SAME_SPEED`)
    is read again at it, those without a fastener line or a line of their own included. Otherwise
    the given speed (factor 1): a box that corrected its speed on its own lines alone is read
    again at the given one.
    """
    speed = sum(v.speed for v in votes.values())
    given = sum(v.given for v in votes.values())
    if decide(speed, given) == "speed":
        voters = sorted((v.ratio, v.speed, n) for n, v in votes.items() if v.speed > 0)
        weight = np.cumsum([w for _, w, _ in voters])
        factor = voters[int(np.searchsorted(weight, 0.5 * weight[-1]))][0]  # the vote-weighted median
        at = {n: votes[n].factor if n in votes else 1.0 for n in names}
        redo = tuple(n for n in names if abs(at[n] / factor - 1.0) > SAME_SPEED)
        return CarSpeed(factor, redo, tuple(n for _, _, n in voters))
    return CarSpeed(1.0, tuple(n for n in names if n in votes and votes[n].factor != 1.0))


@dataclass
class CarSpeedHook:
    """What the boxes' speed stages said (:attr:`votes`), or, on the second pass, the car's decision.

    Attributes
    ----------
    decided : "given" or None
        ``"given"``: the car decided the speed the box is given; its own lines correct nothing.
    note : str or None
        Said first among the box's warnings on the second pass.
    votes : dict
        Box -> :class:`~polywheel.detect.speed_scale.SpeedVote` (boxes whose fastener line gave a ratio).
    """

    decided: Literal["given"] | None = None
    note: str | None = None
    votes: dict[str, SpeedVote] = field(default_factory=dict)

    def said(self, channel: str, estimate: SpeedEstimate) -> SpeedEstimate:
        """Keep ``channel``'s vote; the estimate with the note, if any."""
        if estimate.vote is not None:
            self.votes[channel] = estimate.vote  # one key per channel thread
        if self.note is None:
            return estimate
        return replace(estimate, warnings=(self.note, *estimate.warnings))


def analyze_at_car_speed(
    names: Sequence[str],
    results: list[_T],
    hook: CarSpeedHook,
    again: Callable[[Sequence[str], float, CarSpeedHook], list[_T]],
) -> list[_T]:
    """``results`` (one per box of ``names``) with the boxes the car's speed puts elsewhere analysed again.

    ``again(boxes, factor, hook)`` analyses ``boxes`` at the given speed times ``factor`` with
    ``hook`` (its ``decided`` and ``note`` set) and returns their results in that order.
    """
    plan = car_speed(hook.votes, tuple(names))
    if not plan.redo:
        return results
    if plan.factor != 1.0:
        note = (f"speed corrected by {100 * (plan.factor - 1):+.2f}% with the car: the wheel lines of "
                f"{', '.join(plan.decided_by)} sit on integer orders at that speed, not at the given one "
                "(the fastener spacing was not given; one car runs at one speed)")
    else:
        note = ("speed not corrected: this axle box's own lines alone put it off the given speed, which the "
                "car's other axle boxes do not support (one car runs at one speed); the given speed is used")
    redone = dict(zip(plan.redo, again(plan.redo, plan.factor, CarSpeedHook(decided="given", note=note)),
                      strict=True))
    return [redone.get(n, r) for n, r in zip(names, results, strict=True)]
