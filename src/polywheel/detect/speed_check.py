"""Cross-check of the given speed against the speed the record itself shows.

The fastener (sleeper) passing line sits at ``v / l_s`` on every axle box, with
harmonics (:func:`polywheel.detect.geometry.track_lines`). Read at the given
speed ``v'`` its spatial period is ``l_s v' / v``. When no family has a
plausible spacing (:data:`~polywheel.detect.geometry.FASTENER_RANGE_M`) at the
given speed, but one has at the given speed times a known slip factor (m/s
typed as km/h: x3.6; mph as km/h: x1.609; and the reverse), the speed is a
unit slip: the factor is exact, so the record is analysed at the given speed
times that factor, and every channel says so (:func:`check_speed`).

A family at a mains frequency (16.7, 50, 60 Hz and multiples) is never taken
for a slipped support line: electrical hum also has harmonics and is the same
on every channel. Under a speed change a fixed tone is smeared on the distance
axis, so there "at" means within half the speed's range of it. Nor is a family
whose spacing, doubled, is plausible at the given speed: it may be the support
line's second harmonic with its fundamental under the floor (the speed is kept
and both readings are warned). Nor is a family whose fundamental sits on a low whole order of a
recorded wheel at the given speed: a polygon with its harmonics (an order-3 polygon of a lathe's
three-jaw chuck) makes such a family, while a slipped support line lands within the radius
uncertainty of a whole order ``n`` by chance with a probability of about ``2 n`` times that
uncertainty; under :data:`MAX_WHOLE_ORDER_CHANCE` (orders up to 7 or 8 at the default 0.006) the
polygon is the likelier reading, and the speed is kept and both readings are warned. Above it
(the default vehicle's sleepers read in m/s as km/h land on order 16.007) the slip stands when the
slipped support line lands on the spacing in force (within
:data:`~polywheel.detect.speed.FASTENER_RATIO_WINDOW`, as a unit slip on that track puts it); a family
on any whole order whose slipped spacing is elsewhere keeps the given speed, both readings warned: a
polygon with its second harmonic (orders 13-17 with 26-34 at 65-112 km/h on the one-wheel files,
read x3.6 as 0.60-0.75 m) lands anywhere in the plausible range. When the lines fit neither the
given speed nor a slip, a warning names the speed range they would mean; the given speed is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from polywheel.detect.geometry.common_lines import (
    FASTENER_RANGE_M,
    TrackLine,
    at_mains,
    fastener_line,
)
from polywheel.detect.speed import FASTENER_RATIO_WINDOW
from polywheel.io.validate import MAX_PLAUSIBLE_SPEED_KMH

__all__ = ["MAX_WHOLE_ORDER_CHANCE", "SLIPS", "SpeedCheck", "check_speed", "polygon_order_of"]

#: Known unit slips: (factor true / given, what was typed).
SLIPS: tuple[tuple[float, str], ...] = (
    (3.6, "a speed in m/s given as km/h"),
    (1.0 / 3.6, "a speed in km/h given as m/s"),
    (1.609344, "a speed in mph given as km/h"),
    (1.0 / 1.609344, "a speed in km/h given as mph"),
)
#: A line this far over its floor is strong enough to warn about when it fits no speed.
_UNEXPLAINED_SNR = 30.0
#: Below this speed (km/h) a corrected speed is not believed.
_MIN_CORRECTED_KMH = 10.0
#: A slip family on a whole wheel order is read as a polygon's when a slipped support line would land
#: that near a whole order by chance less often than this (``2 n`` x the order's relative tolerance).
MAX_WHOLE_ORDER_CHANCE = 0.1


@dataclass(frozen=True)
class SpeedCheck:
    """What the record's track lines say about the given speed.

    Attributes
    ----------
    factor : float
        Speed to use / given speed (1.0: the given speed stands).
    slip : str or None
        The slip named when ``factor != 1``.
    warning : str or None
        The message for the user (a slip corrected, or lines that fit no speed).
    fastener : TrackLine or None
        The support line family, its spacing at the speed to use.
    """

    factor: float = 1.0
    slip: str | None = None
    warning: str | None = None
    fastener: TrackLine | None = None


def polygon_order_of(
    line: TrackLine, radii_m: tuple[float, ...], radius_uncertainty: float, any_order: bool = False
) -> int | None:
    """The whole order of one of ``radii_m`` the family's fundamental sits on at the given speed, or
    ``None``: within ``n (radius_uncertainty + line.resolution)`` of ``n``, and (unless
    ``any_order``) a low order, where a slipped support line would land by chance less often than
    :data:`MAX_WHOLE_ORDER_CHANCE`."""
    tolerance = radius_uncertainty + line.resolution
    for radius in radii_m:
        order = 2.0 * math.pi * radius / line.spacing_m
        n = round(order)
        if n >= 1 and abs(order - n) <= n * tolerance and (any_order or 2.0 * n * tolerance < MAX_WHOLE_ORDER_CHANCE):
            return int(n)
    return None


def _either(line: TrackLine, given_kmh: float, factor: float, slip: str, other: str) -> SpeedCheck:
    """The given speed kept, warned: ``line`` is the support line at the slipped speed or ``other``."""
    return SpeedCheck(warning=(
        f"speed: the record's strongest common line family ({line.frequency_hz:.1f} Hz with harmonics, "
        f"spacing {line.spacing_m:.3f} m at the given {given_kmh:.1f} km/h) is either the fastener passing "
        f"line at {given_kmh * factor:.1f} km/h ({slip}, x{factor:.4g}; spacing {line.spacing_m * factor:.3f} m) "
        f"or {other}; the given speed is used - check the speed (--speed-kmh / the speed column)"
    ))


def check_speed(lines: list[TrackLine], given_kmh: float, speed_spread: float = 0.0,
                radii_m: tuple[float, ...] = (), radius_uncertainty: float = 0.0,
                spacing_m: float | None = None, support_seen: bool = False) -> SpeedCheck:
    """Compare the given (mean) speed with the record's track-line families.

    Parameters
    ----------
    lines : list of TrackLine
        :func:`~polywheel.detect.geometry.track_lines` at the given speed, strongest first.
    given_kmh : float
        The given mean speed (km/h).
    speed_spread : float
        Half the given speed's range over its mean: a family this close to a mains frequency
        (:func:`~polywheel.detect.geometry.common_lines.at_mains`) may be hum smeared by the speed
        change, and is never taken for a slipped support line.
    radii_m : tuple of float
        The recorded wheels' radii (m): a family on a low whole order of one of them may be a polygon
        with its harmonics (:func:`polygon_order_of`), and the given speed is then kept.
    radius_uncertainty : float
        How far a stated radius may be off (relative).
    spacing_m : float or None
        The fastener spacing in force (given or the default): a slip family on a whole order of a
        wheel whose slipped spacing is not this one (within
        :data:`~polywheel.detect.speed.FASTENER_RATIO_WINDOW`) may be a polygon with its harmonics
        whatever the order, and the given speed is then kept. ``None``: only the low orders.
    support_seen : bool
        A line stands at ``spacing_m`` at the given speed (read on one or two boxes, where a polygon
        with its harmonic makes a family too): the support line is where the given speed puts it, so
        a slip family on a whole order of a wheel is that polygon whatever its slipped spacing, and
        the given speed is kept.

    Returns
    -------
    SpeedCheck
        ``factor == 1`` unless a known slip explains the lines and the given speed does not.
    """
    lo, hi = FASTENER_RANGE_M
    at_given = fastener_line(lines)
    if at_given is not None or not lines:
        return SpeedCheck(fastener=at_given)
    candidates = [t for t in lines if not at_mains(t.frequency_hz, speed_spread)]
    for factor, slip in SLIPS:
        corrected = given_kmh * factor
        if not _MIN_CORRECTED_KMH <= corrected <= MAX_PLAUSIBLE_SPEED_KMH:
            continue
        line = fastener_line(candidates, factor)
        if line is None:
            continue
        if fastener_line([line], 2.0) is not None:
            # as plausible: the support line's second harmonic, its fundamental under the floor (at metro
            # speeds under the P2 resonance; 0.325 m read x1.609 is 0.523 m, x2 0.65 m)
            return _either(line, given_kmh, factor, slip, (
                f"the second harmonic of a support line at {2 * line.spacing_m:.3f} m whose fundamental is under the "
                "floor"))
        off_spacing = spacing_m is not None and abs(line.spacing_m * factor / spacing_m - 1.0) > FASTENER_RATIO_WINDOW
        if (n := polygon_order_of(line, radii_m, radius_uncertainty, any_order=off_spacing or support_seen)) is not None:
            return _either(line, given_kmh, factor, slip, (
                f"a polygon of order {n} with its harmonics (the family sits on that whole order of the wheel)"))
        warning = (
            f"speed: the given {given_kmh:.1f} km/h cannot be right - the record's fastener passing line "
            f"({line.frequency_hz:.1f} Hz, with its harmonics on every axle box) would mean a support spacing of "
            f"{line.spacing_m:.3f} m (plausible: {lo:g}-{hi:g} m); at {corrected:.1f} km/h it is "
            f"{line.spacing_m * factor:.3f} m. Probably {slip} (x{factor:.4g}): analysed at {corrected:.1f} km/h "
            "- check the speed (--speed-kmh / the speed column); speed_from_fastener = false keeps the given one"
        )
        return SpeedCheck(factor=factor, slip=slip, warning=warning, fastener=replace(line, spacing_m=line.spacing_m * factor))
    strong = [t for t in candidates if t.snr >= _UNEXPLAINED_SNR]
    if not strong:
        return SpeedCheck()
    t = strong[0]
    v_lo, v_hi = 3.6 * t.frequency_hz * lo, 3.6 * t.frequency_hz * hi
    warning = (
        f"speed: the record's strongest common line family ({t.frequency_hz:.1f} Hz with harmonics) is no fastener "
        f"line at the given {given_kmh:.1f} km/h (spacing {t.spacing_m:.3f} m, plausible {lo:g}-{hi:g} m); if it is "
        f"the track's, the speed is {v_lo:.0f}-{v_hi:.0f} km/h - check the speed; results read at the given speed"
    )
    return SpeedCheck(warning=warning)
