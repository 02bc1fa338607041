"""Which axle boxes looked at a line: the same frequency in the same order bin, whatever the wheel size.

The cross-box rules (the rail's pattern, both rails') compare one line over several boxes. A box is a
witness only where its order-``n`` bin holds that line's frequency: a worn wheel of another size at
one speed, or a box analysed at a slightly different speed, reads the line a fraction of a bin away
at low orders (a witness) and bins away at high ones (no witness: its silence says nothing).
"""

from __future__ import annotations

from polywheel.detect.evidence import RecordEvidence

__all__ = ["SAME_LINE_BINS", "line_witnesses", "rail_line_boxes"]

#: A box's order-``n`` bin within this many bins of a line's frequency holds that line: the Hann
#: window keeps 85 % of a line's amplitude half a bin off its bin (so "alike within a factor 2" holds).
SAME_LINE_BINS = 0.5


def line_witnesses(m: str, n: int, evidence: RecordEvidence) -> list[str]:
    """The other channels whose order-``n`` bin holds the frequency of ``m``'s order-``n`` line.

    A channel's lines sit on whole-revolution bins (``ChannelEvidence.lines``): order ``n`` of a box
    turning at ``rate_k`` reads frequency ``n rate_k``, so ``m``'s line at ``n rate_m`` lies
    ``n |rate_m / rate_k - 1| N_k`` bins off it (``N_k`` the box's revolutions). Within
    :data:`SAME_LINE_BINS` the box looked at the line, whatever its wheel size (worn wheels, one speed)
    or the speed it was analysed at; beyond it, its silence says nothing about the line.
    """
    rate = evidence.channels[m].rev_rate_hz
    out = []
    for k, e in evidence.channels.items():
        if k == m or n not in e.lines or e.rev_rate_hz <= 0 or e.fs <= 0:
            continue
        n_revs = e.sample_count / e.fs * e.rev_rate_hz
        if n * abs(rate / e.rev_rate_hz - 1.0) * n_revs <= SAME_LINE_BINS:
            out.append(k)
    return out


def rail_line_boxes(m: str, n: int, evidence: RecordEvidence) -> list[str]:
    """The other recorded axle boxes of ``m``'s rail that hold ``m``'s order-``n`` line's frequency."""
    pos = evidence.positions.get(m)
    if pos is None or m not in evidence.channels:
        return []
    return [k for k in line_witnesses(m, n, evidence) if (q := evidence.positions.get(k)) is not None
            and q.side == pos.side]
