"""``corrugation_stretch``: a line present over a stretch of the record only.

Why a round wheel makes it: rail corrugation is fixed to the track, so a
wheel sees it only while it runs over the corrugated stretch; a polygon is
fixed to the wheel and present all the time. A line present in fewer than
``persistence_threshold`` of the record's segments is corrugation. The
reason says where (the stretch of the record, in m from its start, where the
line's envelope along the distance run holds it) and at which wavelength,
so that recordings of other wheels can be matched to the same place.

The stretch must show in the line's own segment amplitudes (:func:`steady_in_segments`). The
presence test can fail a steady line: a neighbour the segments cannot tell from it (inside their
Hann window's main lobe, two segment bins) beats with it, and a line by the segments' floor probes
(a quarter to half an order off) raises their floor. A steady line of amplitude ``A`` reads
between ``A - L`` and ``A + L`` in every segment, ``L`` the neighbour's leak, plus the segments'
noise; when no segment reads under the 90th percentile by more than ``2 L`` and two noise
amplitudes, the line is steady and the rule does not judge it. Order 1 at 36.3 Hz beside 33.3 and
50 Hz hum read present in 67 % of 8-revolution segments (its floor raised by the 50 Hz line, its
amplitude beating with the 33.3 Hz one between 1.75 and 2.63 m/s²).

Triggers: a 0.1 m corrugation over 40 % of the run, beside a steady line or not. Does not: a
polygon, beside a steady line or not.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from polywheel._settings import at_least, in_interval, part_settings, positive_number, setting
from polywheel.detect.candidates import LineCandidate
from polywheel.detect.orders import AngleSignal, OrderSpectrum, segment_amplitudes
from polywheel.detect.rules._rule import Rule
from polywheel.detect.sizing import MIN_SEGMENTS, PRESENT_FRACTION_OF_P90, segment_revolutions

if TYPE_CHECKING:
    from polywheel.detect.evidence import ChannelContext

CODE = "corrugation_stretch"


@part_settings("rules.corrugation_stretch")
class Settings:
    """``[analysis.rules.corrugation_stretch]``."""

    persistence_threshold: float = setting(
        0.75, flat="persistence_threshold", check=in_interval(0.0, 1.0, high_open=False),
        doc="Minimum fraction of the record's segments in which a line must be present to be a polygon "
        "(a polygon is fixed to the wheel; corrugation to the track, present over a stretch).",
    )
    segment_revolutions: int = setting(8, flat="segment_revolutions", check=at_least(2),
                                       doc="Length of one persistence segment in wheel revolutions.")
    segment_snr: float = setting(2.0, flat="segment_snr", check=positive_number,
                                 doc="Per-segment presence threshold relative to the segment's noise floor.")


def present_stretch(
    sig: AngleSignal, line: LineCandidate, radius_m: float, cfg: Settings
) -> tuple[float, float, float] | None:
    """``(start_m, stop_m, record_m)``: the longest run of segments holding the line, along the distance run.

    Distances are the wheel's revolutions times ``2 pi radius_m`` from the
    start of the analysed record (segments as in the persistence measure of
    :mod:`polywheel.detect.sizing`; present: at least half the 90th
    percentile of the segment amplitudes and ``segment_snr`` over their floor).
    ``None`` when the record holds fewer than ``MIN_SEGMENTS`` segments.
    """
    m = segment_revolutions(sig.n_revs, line.snr, cfg.segment_revolutions)
    if sig.n_revs // m < MIN_SEGMENTS:
        return None
    amp, floor, _, _ = segment_amplitudes(sig, line.order, segment_revs=m)
    return _longest_run(amp, floor, m, sig.n_revs, radius_m, cfg)


def _longest_run(amp: np.ndarray, floor: np.ndarray, m: int, n_revs: int, radius_m: float,
                 cfg: Settings) -> tuple[float, float, float] | None:
    """:func:`present_stretch` from the segment amplitudes and floors (segments of ``m`` revolutions)."""
    present = (amp >= PRESENT_FRACTION_OF_P90 * float(np.percentile(amp, 90))) & (amp >= cfg.segment_snr * floor)
    if not present.any():
        return None
    edges = np.flatnonzero(np.diff(np.concatenate(([0], present.astype(np.int8), [0]))))
    runs = edges.reshape(-1, 2)
    a, b = runs[int(np.argmax(runs[:, 1] - runs[:, 0]))]
    per_segment = m * 2.0 * math.pi * radius_m
    return float(a * per_segment), float(b * per_segment), float(n_revs * 2.0 * math.pi * radius_m)


def hann_response(x: np.ndarray) -> np.ndarray:
    """|Hann window's spectrum| at ``x`` bins from its peak, over its peak (0.5 at one bin)."""
    x = np.abs(np.asarray(x, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.abs(np.sinc(x) / (1.0 - x**2))
    return np.where(np.isclose(x, 1.0), 0.5, out)


def neighbour_leak(spectrum: OrderSpectrum, order: float, segment_revs: int) -> float:
    """The largest amplitude (m/s²) another line of ``spectrum`` puts into segments of
    ``segment_revs`` revolutions read at ``order``: a peak's amplitude times :func:`hann_response` at
    its distance in segment bins (``Δorder x segment_revs``), over the local maxima of ``spectrum``
    off the line's own (two of its bins either side); 0 without one."""
    orders, amp = spectrum.orders, spectrum.amplitude
    near = np.flatnonzero((np.abs(orders - order) < 2.0 / segment_revs) & (np.abs(orders - order) > 2.0 * spectrum.resolution))
    near = near[(near > 0) & (near < amp.size - 1)]
    peaks = near[(amp[near] >= amp[near - 1]) & (amp[near] >= amp[near + 1])]
    if peaks.size == 0:
        return 0.0
    return float(np.max(amp[peaks] * hann_response((orders[peaks] - order) * segment_revs)))


def steady_in_segments(segments: np.ndarray, leak: float, noise: float) -> bool:
    """Whether segment amplitudes (m/s²) are those of one steady line: none under the 90th percentile
    by more than a neighbour's beat (``2 leak``: the line swings between ``A - leak`` and ``A + leak``)
    and two noise amplitudes (``noise`` m/s² per segment). Under a changing speed a polygon's own
    acceleration changes from segment to segment too and counts against it: the rule then judges
    the line as before."""
    return bool(segments.size) and float(segments.min()) >= float(np.percentile(segments, 90)) - 2.0 * leak - 2.0 * noise


def check(line: LineCandidate, ctx: ChannelContext, cfg: Settings) -> str | None:
    """The reason when the (sized) line's persistence is below ``persistence_threshold``, unless its
    segments read a steady line (:func:`steady_in_segments`)."""
    if line.persistence >= cfg.persistence_threshold:
        return None
    sig = ctx.table.signal if line.signal is None else line.signal
    cancelled = ctx.table.cancelled
    spectrum = cancelled.spectrum if line.signal is not None and cancelled is not None else ctx.table.spectrum
    m = segment_revolutions(sig.n_revs, line.snr, cfg.segment_revolutions)
    stretch = None
    if sig.n_revs // m >= MIN_SEGMENTS:
        amp, floor, _, _ = segment_amplitudes(sig, line.order, segment_revs=m)
        # a segment's noise amplitude: the record's floor, over sqrt(the segment's share of the record)
        if steady_in_segments(amp, neighbour_leak(spectrum, line.order, m), line.floor * math.sqrt(sig.n_revs / m)):
            return None  # the presence test failed on a neighbour's beat or its leak into the floor
        stretch = _longest_run(amp, floor, m, sig.n_revs, ctx.radius_m, cfg)
    where = ""
    if stretch is not None:
        x0, x1, total = stretch
        wavelength_mm = 1e3 * 2.0 * math.pi * ctx.radius_m / line.order
        where = (
            f"; seen from about {x0:.0f} to {x1:.0f} m of the {total:.0f} m recorded, wavelength "
            f"{wavelength_mm:.1f} mm: the same place and wavelength on other wheels confirm it"
        )
    return (
        f"rail corrugation (present in {100 * line.persistence:.0f}% of the record only; "
        f"a polygon is present all the time{where})"
    )


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "sized_line", check, "a line present over a stretch of the record only", order=70,
    settings=Settings,
)
