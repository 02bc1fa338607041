"""``fixed_frequency``: a line that does not move with the speed (a resonance, hum).

Why a round wheel makes it: the vehicle's and track's resonances (P2,
pinned-pinned, contact) and electrical hum sit at fixed frequencies; a
polygon's line moves with the speed. Decidable only when the speed moves an
order's line by at least ``MIN_SMEAR_BINS`` frequency bins over the record:
then a fixed line is sharper in the time-domain spectrum than in the order
spectrum.

Triggers: a 700 Hz tone on a 250-350 km/h ramp that lands on an order.
Does not: a polygon on the same ramp (sharp in the order spectrum).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from polywheel._settings import part_settings, positive_number, setting
from polywheel.detect.candidates import LineCandidate
from polywheel.detect.rules._rule import Rule

if TYPE_CHECKING:
    from polywheel.detect.evidence import ChannelContext

CODE = "fixed_frequency"


@part_settings("rules.fixed_frequency")
class Settings:
    """``[analysis.rules.fixed_frequency]``."""

    ratio: float = setting(
        1.5, flat="fixed_line_ratio", check=positive_number,
        doc="When the speed varies enough to tell, a line whose time-domain spectrum peak is this many "
        "times more concentrated than its order-spectrum peak is a fixed-frequency line (resonance, hum).",
    )
#: The speed must move the line by this many frequency bins (1 / duration) to tell.
MIN_SMEAR_BINS = 4.0
#: The time-spectrum band searched extends this many bins beyond the line's travel.
BAND_MARGIN_BINS = 2.0


def _duration_s(line: LineCandidate, ctx: ChannelContext) -> float:
    return (ctx.sample_count if line.samples is None else line.samples.size) / ctx.fs


def speed_moves_line(line: LineCandidate, ctx: ChannelContext) -> bool:
    """True when the speed moves ``line``'s order over enough bins to tell a fixed line."""
    f_rev = ctx.rev_rate_hz
    smear_hz = line.nearest * (f_rev.max() - f_rev.min())
    return bool(smear_hz * _duration_s(line, ctx) >= MIN_SMEAR_BINS)


def time_spectrum(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Hann-windowed amplitude spectrum of the whole record (frequencies, amplitudes)."""
    w = np.hanning(x.size + 1)[:-1]
    amp = 2.0 * np.abs(np.fft.rfft(x * w)) / w.sum()
    return np.fft.rfftfreq(x.size, 1.0 / fs), amp


def channel_time_spectrum(line: LineCandidate, ctx: ChannelContext) -> tuple[np.ndarray, np.ndarray]:
    """The time spectrum of the record ``line`` was read from (the channel's, or its track-cancelled
    one), computed once per channel and record."""
    cancelled_record = line.samples is not None
    if cancelled_record not in ctx.time_spectra:
        ctx.time_spectra[cancelled_record] = time_spectrum(
            ctx.time_samples() if line.samples is None else line.samples, ctx.fs
        )
    return ctx.time_spectra[cancelled_record]


def _band_max(spec: tuple[np.ndarray, np.ndarray], f_lo: float, f_hi: float) -> float:
    f, a = spec
    sel = (f >= f_lo) & (f <= f_hi)
    return float(a[sel].max()) if sel.any() else 0.0


def check(line: LineCandidate, ctx: ChannelContext, cfg: Settings) -> str | None:
    """The reason when ``line`` is ``fixed_line_ratio`` stronger in the time spectrum, else ``None``."""
    if not speed_moves_line(line, ctx):
        return None
    duration = _duration_s(line, ctx)
    f_rev = ctx.rev_rate_hz
    a_f = _band_max(
        channel_time_spectrum(line, ctx),
        line.nearest * f_rev.min() - BAND_MARGIN_BINS / duration,
        line.nearest * f_rev.max() + BAND_MARGIN_BINS / duration,
    )
    if a_f < cfg.ratio * line.amplitude:
        return None
    return (
        "fixed-frequency resonance (does not move with speed: "
        f"{a_f:.3g} m/s² in the time spectrum vs {line.amplitude:.3g} in the order spectrum)"
    )


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "line", check, "a line that does not move with the speed", order=50,
    settings=Settings,
)
