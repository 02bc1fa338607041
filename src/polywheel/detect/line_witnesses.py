"""Which axle boxes looked at a line, and what each shows at its frequency, whatever the wheel size.

The cross-box rules (the rail's pattern, both rails') compare one line over several boxes. A box
reads the frequency ``n rate_m`` of ``m``'s order-``n`` line at its own order ``n rate_m / rate_k``:
within half a bin of its order-``n`` bin (equal wheels, or worn ones at low orders) its stored line
is that frequency's; bins away (a worn wheel 1 % larger at order 20, a box analysed at another
speed) the stored line says nothing of it, and the box's angle signal is read at that order
instead (:mod:`polywheel.detect.signal_reads`), as ``track_fixed`` reads a track wavelength on
wheels of unequal radii. The noise floor is the box's at the whole order nearest that one. Orders the track-cancelled view covers are not read
again (the stored lines come from the cancelled record there): such a box is no witness.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

from polywheel.detect.evidence import ChannelEvidence, RecordEvidence
from polywheel.detect.signal_reads import read_lines

__all__ = ["SAME_LINE_BINS", "rail_line_boxes", "read_witness_lines", "wheels_by_line", "witness_lines",
           "witness_orders"]

#: A box's order-``n`` bin within this many bins of a line's frequency holds that line: the Hann
#: window keeps 85 % of a line's amplitude half a bin off its bin (so "alike within a factor 2" holds).
SAME_LINE_BINS = 0.5


def _order_on(n: int, rate: float, e: ChannelEvidence) -> tuple[float, bool] | None:
    """The order at which box ``e`` reads frequency ``n rate``, and whether its order-``n`` bin holds it;
    None where the box cannot say (no speed, the order outside its lines, or a track-cancelled one)."""
    if e.rev_rate_hz <= 0 or e.fs <= 0:
        return None
    at = n * rate / e.rev_rate_hz
    if abs(at - n) * e.n_revolutions <= SAME_LINE_BINS:
        return (float(n), True) if n in e.lines else None
    near = round(at)
    if near not in e.lines or near <= e.cancelled_max_order:
        return None
    return at, False


def _wanted(m: str, n: int, evidence: RecordEvidence) -> dict[str, tuple[float, bool]]:
    """Box -> (the order it reads ``m``'s order-``n`` line at, whether its order-``n`` bin holds it)."""
    own = evidence.channels[m]
    if own.rev_rate_hz <= 0:
        return {}
    cancelled = n <= own.cancelled_max_order  # m's line from the cancelled view: only a bin holding it compares
    return {k: got for k, e in evidence.channels.items()
            if k != m and (got := _order_on(n, own.rev_rate_hz, e)) is not None and (got[1] or not cancelled)}


def witness_orders(evidence: RecordEvidence, lines: Iterable[tuple[str, int]]) -> dict[str, set[float]]:
    """Box -> the orders off its bins at which the cross-box rules will look for ``lines`` (channel, order)."""
    todo: dict[str, set[float]] = {}
    for m, n in lines:
        if m not in evidence.channels:
            continue
        for k, (at, in_bin) in _wanted(m, n, evidence).items():
            if not in_bin:
                todo.setdefault(k, set()).add(at)
    return todo


def read_witness_lines(evidence: RecordEvidence, lines: Iterable[tuple[str, int]]) -> None:
    """Read, once per box, every order at which the cross-box rules will look for ``lines`` (channel,
    order) off the box's bins (:func:`witness_orders`, :func:`polywheel.detect.signal_reads.read_lines`:
    each box's angle signal built once, the reads kept on the box)."""
    read_lines(evidence, witness_orders(evidence, lines))


def witness_lines(m: str, n: int, evidence: RecordEvidence) -> dict[str, tuple[complex, float]]:
    """The other channels that looked at the frequency of ``m``'s order-``n`` line, and what each shows
    there: ``(complex line, noise floor)``, its stored order-``n`` line where that bin holds the
    frequency, else its angle signal read at that frequency's order (:func:`read_witness_lines`; read
    here where it was not) and the floor at the whole order nearest it."""
    if m not in evidence.channels:
        return {}
    wanted = _wanted(m, n, evidence)
    missing = [(k, at) for k, (at, in_bin) in wanted.items() if not in_bin
               and at not in evidence.channels[k].off_bin_lines]
    if missing:
        read_witness_lines(evidence, [(m, n)])
    out: dict[str, tuple[complex, float]] = {}
    for k, (at, in_bin) in wanted.items():
        e = evidence.channels[k]
        out[k] = e.lines[n] if in_bin else (e.off_bin_lines[at], e.lines[round(at)][1])
    return out


def rail_line_boxes(m: str, n: int, evidence: RecordEvidence) -> dict[str, tuple[complex, float]]:
    """The other recorded axle boxes of ``m``'s rail that looked at ``m``'s order-``n`` line's
    frequency, with what each shows there (:func:`witness_lines`)."""
    pos = evidence.positions.get(m)
    if pos is None or m not in evidence.channels:
        return {}
    return {k: line for k, line in witness_lines(m, n, evidence).items()
            if (q := evidence.positions.get(k)) is not None and q.side == pos.side}


def wheels_by_line(lines: Mapping[str, tuple[complex, float]], evidence: RecordEvidence,
                   keep: Callable[[complex, float], bool]) -> list[str]:
    """The wheels (or channels) of ``lines`` (box: its line, floor) whose line passes ``keep``, the strongest first."""
    found = [(abs(z), str(evidence.positions.get(k) or k)) for k, (z, fl) in lines.items() if keep(z, fl)]
    return [w for _, w in sorted(found, reverse=True)]
