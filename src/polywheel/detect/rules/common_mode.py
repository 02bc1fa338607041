"""``common_mode``: a line every channel shows in phase *in time*: not a wheel's.

Why a round wheel makes it: mains hum, a pickup on the cabling or any source
outside the wheels puts one line on all channels, sampled together, with one
time phase and similar amplitudes; at a constant speed it may sit on an order
frequency. Polygons on several wheels have their own phases, a polygon's
cross-talk is far weaker than the line itself, and track lines lag from axle
to axle. With at least :data:`MIN_CHANNELS` channels of one record, a line
whose time-domain complex amplitudes on all of them lie within
``track_line_amplitude_ratio`` and ``track_line_phase_tolerance`` is excluded
on every channel.

Triggers: one 50 Hz-locked tone in phase on four channels. Does not: the same
tone on three channels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from polywheel._settings import Unmet
from polywheel.detect.evidence import (
    ChannelEvidence,
    RecordEvidence,
    exclude_order,
    in_phase_and_alike,
)
from polywheel.detect.findings import ChannelFindings
from polywheel.detect.orders import periodic_hann
from polywheel.detect.rules import track_fixed
from polywheel.detect.rules._rule import Rule
from polywheel.io.recording import WheelPosition

CODE = "common_mode"
#: Channels needed before a line common to all of them in time is judged not a wheel's.
MIN_CHANNELS = 4


def apply(results: list[ChannelFindings], evidence: RecordEvidence, cfg: track_fixed.Settings) -> list[ChannelFindings]:
    """Exclude, on every channel, each order line common to all of them in phase in time."""
    ev = evidence.channels
    names = [c.channel for c in results if c.channel in ev]
    if len(names) < MIN_CHANNELS:
        return results
    first = ev[names[0]]
    if any(ev[n].sample_count != first.sample_count or ev[n].fs != first.fs for n in names):
        return results  # records of different spans or rates: no common time axis
    fs = float(first.fs)
    size = int(first.sample_count)
    # each order once, at the refined order of the first channel reporting it
    lines: list[tuple[int, float, float]] = []
    for c in results:
        for o in c.orders:
            if all(o.order != order for order, _, _ in lines):
                refined = float(ev[c.channel].refined_orders.get(o.order, o.order))
                lines.append((o.order, refined, refined * float(ev[c.channel].rev_rate_hz)))
    if not lines:
        return results
    window = periodic_hann(size)  # np.hanning(size + 1)[:-1], kept for the next record of this length
    times = np.arange(size) / fs
    by_name = {c.channel: c for c in results}
    for order, refined, freq in lines:
        phasor = np.exp(-2j * math.pi * freq * times) * window
        # one channel's record at a time (the evidence rebuilds them)
        z = _amplitudes_alike(names, ev, phasor, cfg.amplitude_ratio)
        if z is None or not in_phase_and_alike(z, cfg.amplitude_ratio, cfg.phase_tolerance):
            continue
        reason = (
            f"common to all {len(names)} channels, in phase in time (electrical interference or a "
            "source outside the wheels)"
        )
        exclude_order(by_name, names, order, reason, rule=CODE, order_estimate=round(refined, 3),
                      frequency_hz=round(freq, 3))
    return [by_name[c.channel] for c in results]



def _amplitudes_alike(
    names: Sequence[str], ev: Mapping[str, ChannelEvidence], phasor: np.ndarray, amplitude_ratio: float
) -> np.ndarray | None:
    """Each channel's time-domain complex amplitude of the line (``phasor``), or ``None`` as soon as
    those read so far spread beyond ``amplitude_ratio`` (or one is zero): then so do all of them,
    and :func:`~polywheel.detect.evidence.in_phase_and_alike` is false."""
    z: list[complex] = []
    for n in names:
        z.append(np.dot(ev[n].time_samples(), phasor))
        amp = np.abs(np.array(z))
        if amplitude_ratio >= 0 and (float(amp.min()) <= 0 or float(amp.max()) > amplitude_ratio * float(amp.min())):
            return None
    return np.array(z)


def requires(names: Sequence[str], positions: Mapping[str, WheelPosition | None]) -> list[Unmet]:
    """At least :data:`MIN_CHANNELS` channels (a line common to fewer is not judged)."""
    if len(names) >= MIN_CHANNELS:
        return []
    return [Unmet(CODE, f"{len(names)} channel(s) analysed (needs {MIN_CHANNELS})")]


#: This rule's entry in the registry (:data:`polywheel.detect.rules.RULES`).
RULE = Rule(
    CODE, "record", apply, "a line in phase in time on every channel", order=120,
    settings=track_fixed.Settings, requires=requires,
)
