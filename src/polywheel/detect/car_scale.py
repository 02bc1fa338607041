"""One distance scale for the car: its strong off-integer lines on integer orders at another radius or speed.

A polygon is periodic in its wheel's angle, so its lines sit at integer orders of the distance the
wheel rolls. Read with a rolling radius or a speed that is off by one factor for the whole car (every
wheel worn and the new radius given, an odometer reading a few per cent high), every polygon line of
the car sits at ``n / r`` instead of ``n``, where ``r`` is the true over the read order; the
:mod:`~polywheel.detect.rules.non_integer` rule then takes each of them for a line from elsewhere, and
the car reads round.

One line can be made integer by many factors. Two unrelated lines at orders 2-36 share one by chance
(within :data:`ON_INTEGER_BINS` of a bin, factors in :data:`SCALE_RANGE`) about one time in ten in a
record of 25 wheel revolutions and one in twenty-five at 60 (a Monte Carlo of random orders); three
independent lines (none a harmonic of another, one line heard on several boxes counted once) about one
time in three hundred at 25 revolutions and one in two thousand at 60. Three lines then put the car
through the analysis again at their factor, and every box says so first among its warnings; two only
name it in a warning (:func:`car_scale`). The fastener line is not used: its spacing is not known to
the order scale of the wheels.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

from polywheel.detect.car_speed import SAME_SPEED, CarSpeedHook
from polywheel.detect.rules.non_integer import CODE as NON_INTEGER
from polywheel.detect.rules.non_integer import HINT_SNR
from polywheel.detect.rules.track_wavelength import CODE as TRACK_WAVELENGTH

if TYPE_CHECKING:
    from polywheel.detect.evidence import ChannelEvidence
    from polywheel.detect.findings import ChannelFindings

__all__ = ["SCALE_RANGE", "MIN_LINES_TO_RESCALE", "StrongLine", "CarScale", "strong_lines",
           "car_scale", "analyze_at_car_scale"]

_R = TypeVar("_R", bound=tuple[Any, ...])

#: True over read order searched: a wheel worn 12 % under the radius given ... a speed read 6 % low.
SCALE_RANGE = (0.88, 1.06)
#: Independent lines that must share the factor before the car is analysed again at it.
MIN_LINES_TO_RESCALE = 3
#: ... and before it is named in a warning.
MIN_LINES_TO_HINT = 2
#: A line is on an integer order when within this many bins of it (a strong line's peak is read to
#: a small fraction of a bin).
ON_INTEGER_BINS = 0.4
#: Two lines within this relative frequency of each other are one line heard on several boxes;
#: one within this of a multiple of another is that line's harmonic.
SAME_LINE = 0.003


@dataclass(frozen=True)
class StrongLine:
    """A strong line of a box.

    Attributes
    ----------
    channel : str
    order : float
        The order read (a stated order's: where its line was refined to).
    frequency_hz : float
    bin_orders : float
        The width of a bin of the box's order spectrum (one over its revolutions).
    kind : {"off", "stated", "track"}
        Excluded by the ``non_integer`` rule; stated as a polygon; excluded by ``track_wavelength``
        (seen on several boxes at one wavelength: the track's, or a polygon and its copies).
    """

    channel: str
    order: float
    frequency_hz: float
    bin_orders: float
    kind: str = "off"

    def on_integer(self, ratio: float = 1.0) -> bool:
        """Within :data:`ON_INTEGER_BINS` of an integer order at ``ratio`` times the order read."""
        x = self.order * ratio
        return abs(x - round(x)) <= ON_INTEGER_BINS * self.bin_orders * ratio


@dataclass(frozen=True)
class CarScale:
    """The factor that puts every strong off-integer line of the car on an integer order.

    Attributes
    ----------
    ratio : float
        True over read order.
    lines : tuple of StrongLine
        The independent lines off the integer orders that it puts on them.
    orders : tuple of int
        Their orders at ``ratio``.
    """

    ratio: float
    lines: tuple[StrongLine, ...]
    orders: tuple[int, ...]

    @property
    def rescales(self) -> bool:
        """Enough lines share the factor to analyse the car at it."""
        return len(self.lines) >= MIN_LINES_TO_RESCALE

    def describe(self, radius_m: float) -> str:
        """The lines, their orders at the factor and what it means for a wheel of ``radius_m``."""
        listed = ", ".join(f"{ln.channel.removeprefix('axlebox_')} {ln.order:.2f}" for ln in self.lines)
        integers = ", ".join(str(n) for n in self.orders)
        worn = ": worn wheels?" if self.ratio < 1 else ""
        return (f"the strong lines off the integer orders ({listed}) are orders {integers} at {self.ratio:.4f} "
                f"times the orders read: each wheel's rolling radius {self.ratio:.4f} times the one given "
                f"({radius_m * self.ratio:.3f} m for {radius_m:.3f} m{worn}) or the speed given "
                f"{100 * (self.ratio - 1):+.1f} % off the true one")


def strong_lines(
    results: Sequence[tuple[ChannelFindings, Any, ChannelEvidence | None]], min_snr: float = HINT_SNR
) -> list[StrongLine]:
    """The boxes' stated orders and the lines their ``non_integer`` and ``track_wavelength`` rules
    excluded, at ``min_snr`` over their floor or more (the floor at the nearest integer order),
    strongest first."""
    found = []
    kinds = {NON_INTEGER: "off", TRACK_WAVELENGTH: "track"}
    for cf, _, ev in results:
        if ev is None or ev.n_revolutions <= 0:
            continue
        read = [(e.order_estimate, e.acceleration_ms2, e.frequency_hz, kinds[e.rule]) for e in cf.excluded
                if e.rule in kinds and e.order_estimate is not None and e.order_estimate >= 1.5]
        read += [(ev.refined_orders.get(o.order, float(o.order)), o.acceleration_ms2, o.frequency_hz, "stated")
                 for o in cf.orders]
        for order, amplitude, frequency, kind in read:
            line = ev.lines.get(int(round(order)))
            if line is not None and line[1] > 0 and frequency > 0 and amplitude >= min_snr * line[1]:
                found.append((amplitude / line[1], StrongLine(cf.channel, order, frequency, 1 / ev.n_revolutions, kind)))
    return [ln for _, ln in sorted(found, key=lambda t: -t[0])]


def _related(a: float, b: float) -> bool:
    """Frequencies ``a`` and ``b`` are one line, or one is a harmonic of the other."""
    high, low = max(a, b), min(a, b)
    return abs(high / low / round(high / low) - 1.0) < SAME_LINE


def _independent(lines: Sequence[StrongLine]) -> list[StrongLine]:
    """``lines`` without repeats of a line on other boxes and without a line's harmonics or subharmonics
    (what puts a line on an integer order puts them on one too)."""
    kept: list[StrongLine] = []
    for ln in lines:
        if not any(_related(ln.frequency_hz, k.frequency_hz) for k in kept):
            kept.append(ln)
    return kept


def car_scale(lines: Sequence[StrongLine], scale_range: tuple[float, float] = SCALE_RANGE) -> CarScale | None:
    """The one factor in ``scale_range`` that puts the car's strong lines off the integer orders on them.

    Every ``non_integer`` line and every stated order must be on an integer order at the factor: a
    stated order on its integer one that the factor moves off rules the factor out. A stated order off
    its integer one (within the candidates' allowance) that the factor puts on one supports it, as a
    ``track_wavelength`` line does; one the factor leaves off is not held against it (it may be the
    track's).

    Parameters
    ----------
    lines : sequence of StrongLine
        The car's strong lines (:func:`strong_lines`), strongest first.
    scale_range : (float, float)
        True over read orders searched.

    Returns
    -------
    CarScale or None
        ``None`` with fewer than :data:`MIN_LINES_TO_HINT` ``non_integer`` lines, when no factor puts
        them all on integer orders, or when two or more do (the lines cannot tell which).
    """
    independent = _independent(lines)
    required = [ln for ln in independent if ln.kind != "track"]
    off = [ln for ln in required if ln.kind == "off"]
    if len(off) < MIN_LINES_TO_HINT:
        return None
    lo, hi = scale_range
    fits = []
    for n in range(max(1, math.ceil(off[0].order * lo)), math.floor(off[0].order * hi) + 1):
        ratio = n / off[0].order
        if abs(ratio - 1.0) > SAME_SPEED and all(ln.on_integer(ratio) for ln in required):
            fits.append(ratio)
    if len(fits) != 1:
        return None
    ratio = fits[0]
    support = tuple(ln for ln in independent if not ln.on_integer() and ln.on_integer(ratio))
    return CarScale(ratio, support, tuple(int(round(ln.order * ratio)) for ln in support))


def analyze_at_car_scale(
    results: list[_R],
    radius_m: Callable[[str], float],
    again: Callable[[Sequence[str], float, CarSpeedHook], list[_R]],
) -> tuple[list[_R], tuple[str, ...]]:
    """``results`` (one ``(findings, analysis, evidence)`` per box), analysed again at the car's scale when
    :data:`MIN_LINES_TO_RESCALE` independent lines share one; the record's warnings about it.

    ``again(boxes, factor, hook)`` analyses ``boxes`` at the given speed times ``factor``. Boxes read at
    different speeds (no one factor to start from) are left as they are.
    """
    scale = car_scale(strong_lines(results))
    if scale is None:
        return results, ()
    radius = radius_m(scale.lines[0].channel)
    if not scale.rescales:
        return results, (f"radius: {scale.describe(radius)}; two lines can share a factor by chance, so the "
                         "car was analysed at the radius and speed given - check --wheel-radius and the speed",)
    used = [ev.distance_scale for _, _, ev in results if ev is not None]
    if not used or None in used or max(used) / min(used) - 1.0 > SAME_SPEED:
        return results, ()
    factor = float(sorted(used)[len(used) // 2]) / scale.ratio
    note = (f"orders rescaled with the car: {scale.describe(radius)}; the car was analysed at that factor "
            "- give --wheel-radius (or the speed) to confirm")
    names = [r[0].channel for r in results]
    return again(names, factor, CarSpeedHook(decided="given", note=note)), (note,)
