"""``track_period``: a harmonic of the track's long period (slab length, rail-joint spacing).

Why a round wheel makes it: a slab joint every ``L`` m (CRTS II 6.45 m) or a
rail joint (12.5 m) excites every wheel at ``k v / L``, i.e. the orders ``k 2 pi
R / L`` (every 0.45 order for 6.45 m on a 0.46 m wheel): a comb of lines, and a
harmonic of it that falls near an integer order looks like a low-order
polygon. The period is measured on the record from the lines every axle box
shares (:mod:`polywheel.detect.geometry.period`) or given (``[analysis.geometry]
track_period_m``, recording metadata ``track_period_m``).

A line is the comb's when it sits on a harmonic ``m`` within the measurement's
resolution (:data:`~polywheel.detect.geometry.period.TOLERANCE_BINS` bins of the order spectrum and the
period's relative resolution :data:`~polywheel.detect.geometry.period.PERIOD_RESOLUTION` times the harmonic's
order, in quadrature) **and** does not stand :data:`MARGIN_DB` above the mean
amplitude of its neighbouring harmonics ``m - 1`` and ``m + 1`` on this
channel. The comb's envelope is smooth over one harmonic step: the joint's
shape gives ``|sinc|``-like harmonics (a dip of length ``l`` changes by a few dB
from one harmonic to the next except next to its zeros, at ``m = 2 L / l``, where
one neighbour is the larger) and the vehicle's response changes little over
0.45 order; a line that is 6 dB (twice) over the mean of its two neighbours is
above the larger neighbour too, which the comb alone does not give. The
neighbours are read outside the line's own main lobe (:data:`MAIN_LOBE_BINS`
bins of the Hann window): within it the line's skirt is read (-6 dB one bin
off), and a pure line then stands at most 6 dB over "its neighbours" however
strong it is. Where a neighbour harmonic lies wholly inside the main lobe the
comb is not resolved beside this line and that neighbour is not read; with
neither read the rule does not judge the line. Measured
on the simulator and the independent generator (benchmarks/RESULTS.md, "track
period"), a round wheel's comb harmonics stand at most a few dB over their
neighbours' mean, and a 0.05 mm polygon on a harmonic of a 0.2 mm joint comb
15 dB or more. A polygon on top of a comb line therefore survives.

Lines read from the track-cancelled record are not judged: the rail's common
track (the comb with it) is removed there.

Triggers: a round wheel's line at order 4.03 on a 6.45 m slab track (harmonic
9, as strong as harmonics 8 and 10). Does not: a 0.05 mm order-4 polygon there
(far stronger than harmonics 8 and 10), nor any line when no period is known, nor a
line whose neighbouring harmonics lie within its own main lobe (a comb two bins apart).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from polywheel.detect.candidates import LineCandidate
from polywheel.detect.geometry.period import comb_harmonic
from polywheel.detect.rules._rule import Rule

if TYPE_CHECKING:
    from polywheel.detect.evidence import ChannelContext
    from polywheel.detect.orders import OrderSpectrum

__all__ = ["CODE", "MARGIN_DB", "check", "comb_neighbours", "comb_reason"]

CODE = "track_period"
#: A line this far (dB) over the mean of its neighbouring comb harmonics is not the comb's.
MARGIN_DB = 6.0
#: Half-width (bins) of the Hann window's main lobe: the neighbours are read outside it.
MAIN_LOBE_BINS = 2.0


def comb_neighbours(spec: OrderSpectrum, step: float, m: int, tol: float, order: float) -> float | None:
    """Mean of the peak amplitudes at harmonics ``m - 1`` and ``m + 1`` (those inside the spectrum),
    each read outside the main lobe of the line at ``order``; ``None`` when neither can be read."""
    values = []
    outside = np.abs(spec.orders - order) >= (MAIN_LOBE_BINS - 1e-6) * spec.resolution
    for j in (m - 1, m + 1):
        if j < 1:
            continue
        sel = (np.abs(spec.orders - j * step) <= max(tol, spec.resolution)) & outside
        if sel.any():
            values.append(float(np.max(spec.amplitude[sel])))
    return float(np.mean(values)) if values else None


def comb_reason(order: float, amplitude: float, ctx: ChannelContext, period_m: float | None) -> str | None:
    """The reason when a line (``order``, ``amplitude`` m/s²) is a harmonic of the track period, else ``None``."""
    if period_m is None or not period_m > 0:
        return None
    spec = ctx.table.spectrum
    hit = comb_harmonic(order, ctx.radius_m, period_m, spec.n_revs)
    if hit is None:
        return None
    m, o_m, tol = hit
    step = o_m / m
    if abs(order - o_m) + max(tol, spec.resolution) >= step:
        return None  # the harmonics m - 1 and m + 1 would be read on this very line: the comb is not resolved
    around = comb_neighbours(spec, step, m, tol, order)
    if around is None or not around > 0:
        return None
    over_db = 20.0 * math.log10(max(amplitude, 1e-300) / around)
    if over_db > MARGIN_DB:
        return None  # stands clearly above the comb: not explained by it
    return (
        f"track period: harmonic {m} of the {period_m:.3f} m track period (slab or rail joints) at order "
        f"{o_m:.3f} (every {step:.4f} order, within {tol:.3f}); {over_db:+.1f} dB over its neighbouring "
        f"harmonics {m - 1} and {m + 1} (a polygon there would stand more than {MARGIN_DB:g} dB above them)"
    )


def check(line: LineCandidate, ctx: ChannelContext, *, track_period_m: float | None) -> str | None:
    """The reason when the candidate is a harmonic of the track period not clearly above its neighbours."""
    if line.signal is not None:
        return None  # read from the track-cancelled record: the rail's common track is removed there
    return comb_reason(line.order, line.amplitude, ctx, track_period_m)


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "line", check, "a harmonic of the track's long period (slab or rail joints) not clearly above its neighbours", order=40,
    needs=("track_period_m",),
)
