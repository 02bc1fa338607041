"""``mains_hum``: a line on a harmonic of a supply frequency whose other harmonics are in the record too.

Why a round wheel makes it: the supply's field reaches the accelerometer, its cabling or the
traction converter, and puts a family of harmonics of one base frequency on the channel: the
public grids' 50 or 60 Hz and the railway grids' 16.7 Hz (16 2/3) and 25 Hz (:data:`MAINS_HZ`).
At a constant speed one harmonic may land on an integer order, and one channel cannot tell it
from a polygon by its order: the ``common_mode`` rule tells it across four channels or more, the
``fixed_frequency`` rule when the speed moves the line far enough.

Its family tells it (:func:`supply_harmonic`), read on the time spectrum (at a steady speed the
channel's order spectrum, scaled to Hz, is that spectrum). The line's peak there is harmonic
``k >= 2`` of a base ``f0`` within :data:`MAINS_TOLERANCE` of a supply frequency (EN 50160 holds
the 50 Hz public grids within 1 % for 99.5 % of a year; the railway grids keep a like band), and
another harmonic ``j`` of that same ``f0`` stands as a line (:data:`FAMILY_SNR` over its floor)
where the line puts it, ``j f / k``, within the two peaks' frequency errors. That harmonic must
be one the wheel could not make: were the line the wheel's (order ``n``), ``j f0`` would be its
order ``j n / k``, which must not be an integer. So a polygon's own harmonics never count (nor
does anything for a line on the supply frequency itself, ``k = 1``), nor does a family whose
base is a multiple of the rotation rate (hum at 50, 100, 150 Hz when 50 Hz is order 7: the
wheel's orders 7, 14, 21 sit there too, and one channel cannot tell them apart). A harmonic of a
higher supply frequency does not count for a lower base it is a multiple of: 50 Hz hum's lines
are no evidence of 25 Hz or 16.7 Hz hum.

The peak must also carry the line: at least :data:`STEADY_SHARE` of its order-spectrum amplitude
when the speed does not move it (there the two spectra read the same line; the share allows for
the spectra's different windows), and at least :data:`MOVING_RATIO` of it when the speed moves it
(a polygon then smears in the time spectrum, and under the three families' ramps read 0.15-0.91 of
its order-spectrum peak, 95 % under 0.74: ``benchmarks/history/2026-12-25-tones11.md``; a
stronger peak at a fixed frequency is ``fixed_frequency``'s at 1.5 and this rule's from 1 when it
is a supply's harmonic).

What it costs: a polygon whose line falls on a supply harmonic (``k f0`` to the precision of a
peak, a few hundredths of a bin) in a record that holds hum at another harmonic of that base.
With no hum the rule does not fire. Measured on the one-channel families
(``benchmarks/single_channel_families.py``): see ``benchmarks/RESULTS.md``, "mains hum".

Triggers: a line on order 15 at 100.0 Hz at a constant speed with a line at 50 or 150 Hz (orders
7.5, 22.5) in the record. Does not: the same without them; nor on order 14, where 50 and 150 Hz
are orders 7 and 21; nor with a line at 200 Hz alone (the line's own second harmonic); nor a line
at 175 Hz (7 x 25) beside a 50 Hz line.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from polywheel.detect.candidates import LineCandidate
from polywheel.detect.geometry.common_lines import higher_supply_multiples
from polywheel.detect.lines import refine_peak
from polywheel.detect.rules._rule import Rule
from polywheel.detect.rules.fixed_frequency import channel_time_spectrum, speed_moves_line

if TYPE_CHECKING:
    from polywheel.detect.evidence import ChannelContext

__all__ = ["CODE", "MAINS_HZ", "MAINS_TOLERANCE", "check", "supply_harmonic"]

CODE = "mains_hum"
#: Supply frequencies (Hz): public grids (60, 50 Hz) and railway grids (25, 16.7 Hz). Where a line
#: fits several (100 Hz: 2 x 50 or 6 x 16.7), the first with the most harmonics found is named.
MAINS_HZ = (60.0, 50.0, 25.0, 16.7)
#: A base within this fraction of a supply frequency is that supply's.
MAINS_TOLERANCE = 0.01
#: Harmonics of the base searched, for the line and for the rest of its family.
MAX_HARMONIC = 10
#: A harmonic of the family is a line this many times over the median of its neighbourhood.
FAMILY_SNR = 8.0
#: A refined peak's bias (bins) and its noise part (bins times the signal-to-floor ratio).
_PEAK_BIAS_BINS = 0.03
_PEAK_NOISE = 1.5
#: The base a harmonic reads, times ``k / j``, lies within this many bins of the line, however weak
#: the harmonic (the line's own peak is that close at a ratio of 9: :func:`peak_error_bins`): a
#: weak harmonic's base, multiplied up to a high ``k``, would otherwise fit any line near it.
MAX_MISMATCH_BINS = 0.25
#: The neighbourhood (bins each side) the floor is read over, less the peak's own :data:`_PEAK_BINS`.
_FLOOR_BINS = 32
_PEAK_BINS = 3
#: At a constant speed the time-spectrum peak carries at least this share of the line ...
STEADY_SHARE = 0.7
#: ... and when the speed moves the line, at least this ratio of its order-spectrum amplitude.
MOVING_RATIO = 1.0
#: ``ChannelContext.memo`` keys: what every line of a channel reads alike, computed once.
_ORDER_SPECTRUM_HZ = "mains_hum.order_spectrum_hz"
_RATE_RANGE_HZ = "mains_hum.rate_range_hz"


def _refined_peak(f: np.ndarray, a: np.ndarray, lo_hz: float, hi_hz: float) -> tuple[float, float, int] | None:
    """``(frequency, amplitude, bin)`` of the largest local maximum in ``[lo_hz, hi_hz]``, its
    frequency refined by a parabola through the log amplitudes; ``None`` without one."""
    df = float(f[1] - f[0])
    lo, hi = max(1, int(math.floor(lo_hz / df))), min(int(math.ceil(hi_hz / df)), f.size - 2)
    if hi < lo:
        return None
    i = lo + int(np.argmax(a[lo : hi + 1]))
    if not (a[i] >= a[i - 1] and a[i] >= a[i + 1] and a[i] > 0):
        return None
    return refine_peak(a, i, df), float(a[i]), i


def _snr(a: np.ndarray, i: int) -> float:
    """Bin ``i`` over the median of its neighbourhood (:data:`_FLOOR_BINS` each side, less :data:`_PEAK_BINS`)."""
    lo, hi = max(0, i - _FLOOR_BINS), min(a.size, i + _FLOOR_BINS + 1)
    around = np.concatenate([a[lo : max(lo, i - _PEAK_BINS)], a[min(hi, i + _PEAK_BINS + 1) : hi]])
    floor = float(np.median(around)) if around.size else 0.0
    return float(a[i]) / floor if floor > 0 else math.inf


def peak_error_bins(snr: float) -> float:
    """How far (bins) a refined peak of this signal-to-floor ratio may be from its line's frequency.

    The log-parabola through a Hann window's three top bins is biased by up to 0.024 bin; noise adds
    about 1 / snr (measured on 200 sines in white noise each: the 99th percentile was 0.19 bin at
    a ratio of 9, 0.066 at 26, 0.023 at 170). The bound is :data:`_PEAK_BIAS_BINS` + :data:`_PEAK_NOISE` / snr.
    """
    return _PEAK_BIAS_BINS + _PEAK_NOISE / max(snr, 1e-9)


def supply_harmonic(
    frequency_hz: float, order: int, spectrum: tuple[np.ndarray, np.ndarray]
) -> tuple[float, int, list[int]] | None:
    """``(f0, k, family)`` when the line at ``frequency_hz`` (integer order ``order``) is harmonic
    ``k`` of a supply base ``f0`` whose harmonics ``family`` stand as lines in ``spectrum``, off
    the wheel's orders; else ``None``.

    ``spectrum``: frequencies (uniform from 0, Hz) and amplitudes of the record's time spectrum, in
    which the line is a peak. A harmonic ``j`` counts when

    - were the line the wheel's, ``j f0`` would not be: ``j order / k`` is no integer (a wheel's
      own lines make a family of ``f0`` whenever ``f0`` is a multiple of its rotation rate; so a
      harmonic of the line, ``j`` a multiple of ``k``, never counts, nor does any for ``k = 1``);
    - it is no harmonic of a higher supply that ``f0`` divides (50 Hz hum's lines are harmonics 2j
      of 25 Hz and 3j of 16.7 Hz, and no evidence of those supplies);
    - its peak stands :data:`FAMILY_SNR` over its floor and reads the same base as the line:
      ``k f_j / j`` lies within both peaks' errors of ``f`` (:func:`peak_error_bins`, the harmonic's
      times ``k / j``), and within :data:`MAX_MISMATCH_BINS`.
    """
    f, a = spectrum
    df = float(f[1] - f[0])
    line = _refined_peak(f, a, frequency_hz - df, frequency_hz + df)
    if line is None:
        return None
    f_line, _, i_line = line
    line_error = peak_error_bins(_snr(a, i_line)) * df
    best: tuple[float, int, list[int]] | None = None
    for base in MAINS_HZ:
        k = round(f_line / base)
        if not 2 <= k <= MAX_HARMONIC:
            continue
        f0 = f_line / k
        if abs(f0 / base - 1.0) > MAINS_TOLERANCE:
            continue
        shared = higher_supply_multiples(base, MAINS_HZ, MAINS_TOLERANCE)
        family = []
        for j in range(1, MAX_HARMONIC + 1):
            if j == k or (j * order) % k == 0 or any(j % q == 0 for q in shared) or j * f0 >= f[-1] - 2 * df:
                continue
            peak = _refined_peak(f, a, j * f0 - df, j * f0 + df)
            if peak is None or (snr := _snr(a, peak[2])) < FAMILY_SNR:
                continue
            # the base the harmonic reads, put at harmonic k, against the line (both peaks' errors)
            mismatch = abs(k * peak[0] / j - f_line)
            if mismatch <= min(MAX_MISMATCH_BINS * df, line_error + k * peak_error_bins(snr) * df / j):
                family.append(j)
        if family and (best is None or len(family) > len(best[2])):
            best = (f0, k, family)
    return best


def _spectrum_in_hz(line: LineCandidate, ctx: ChannelContext, moving: bool) -> tuple[np.ndarray, np.ndarray]:
    """The spectrum the line's family is read on: where the speed does not move the line, the channel's
    order spectrum on an axis of ``order x`` the mean rotation rate (a whole number of revolutions, one
    bin ``1 / duration``: the time spectrum, with no second transform of the record); else, or for a
    line read from the track-cancelled record, the time spectrum."""
    if moving or line.signal is not None:
        return channel_time_spectrum(line, ctx)
    spec = ctx.table.spectrum
    return ctx.memo(_ORDER_SPECTRUM_HZ, lambda: (spec.orders * ctx.rev_rate_mean_hz, spec.amplitude))


def _rate_range_hz(ctx: ChannelContext) -> tuple[float, float]:
    """The least and the greatest rotation rate over the record (Hz)."""
    rate = ctx.rev_rate_hz
    return float(rate.min()), float(rate.max())


def check(line: LineCandidate, ctx: ChannelContext) -> str | None:
    """The reason when ``line``'s time-spectrum peak is a supply harmonic with its family in the record."""
    moving = speed_moves_line(line, ctx)
    spectrum = _spectrum_in_hz(line, ctx, moving)
    df = float(spectrum[0][1])
    rate_lo, rate_hi = ctx.memo(_RATE_RANGE_HZ, lambda: _rate_range_hz(ctx))
    peak = _refined_peak(*spectrum, line.order * rate_lo - df, line.order * rate_hi + df)
    if peak is None:
        return None
    if peak[1] < (MOVING_RATIO if moving else STEADY_SHARE) * line.amplitude:
        return None
    found = supply_harmonic(peak[0], line.nearest, spectrum)
    if found is None:
        return None
    f0, k, family = found
    others = ", ".join(f"{j * f0:.1f}" for j in family)
    return (
        f"electrical hum: {peak[0]:.2f} Hz is harmonic {k} of {f0:.3f} Hz, a supply frequency, and the base's "
        f"harmonics at {others} Hz (off the wheel's orders) are lines of this record too ({peak[1]:.3g} m/s² in "
        f"the time spectrum vs {line.amplitude:.3g} in the order spectrum{', the speed moving the line' if moving else ''})"
    )


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "line", check, "a supply harmonic (hum) with other harmonics of its base in the record", order=52,
)
