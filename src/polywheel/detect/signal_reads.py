"""Lines read off the axle boxes' angle signals at orders of the reader's choosing, each signal built once.

Some record rules and the attribution read a box's complex line at an order that is not one of its
stored whole-order lines: ``track_fixed`` at a refined order or at the order of one track wavelength on
a worn wheel, the cross-box rules at another box's line frequency on a wheel of another size
(:mod:`polywheel.detect.line_witnesses`). A box's angle signal may be rebuilt on each call (one alive at
a time, :class:`~polywheel.detect.evidence.ChannelEvidence`), so :func:`read_lines` reads every order
asked of a box on one build and keeps the reads on the box (``ChannelEvidence.off_bin_lines``, by the
exact order asked). Before the record rules, :func:`read_planned` reads what each record rule declares
it will read (``Rule.reads``) on the findings as they stand and, on those boxes, what the attribution
will (``attribution.planned_reads``): the rules only take lines out, so that covers every later read of
those boxes; the attribution reads the other boxes itself, each once. A box's signal is so built at most
once per analysis for these reads. An order not planned is still read when asked.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from polywheel.detect.evidence import RecordEvidence
from polywheel.detect.orders import dft_complex_grid

if TYPE_CHECKING:
    from polywheel.detect.findings import ChannelFindings

#: ``reads(results, evidence) -> {box: orders}``: what a reader will read off the boxes' signals.
Reads = Callable[[Sequence["ChannelFindings"], RecordEvidence], Mapping[str, Iterable[float]]]

__all__ = ["Reads", "add_reads", "lines_at", "read_lines", "read_planned"]


def add_reads(into: dict[str, set[float]], more: Mapping[str, Iterable[float]]) -> dict[str, set[float]]:
    """Merge ``more`` (box: orders) into ``into``; returns ``into``."""
    for k, orders in more.items():
        into.setdefault(k, set()).update(float(o) for o in orders)
    return into


def read_lines(evidence: RecordEvidence, wanted: Mapping[str, Iterable[float]]) -> None:
    """Read each box of ``wanted`` (box: orders) at those of its orders not read yet, on one build of its signal.

    The Hann DFT of :func:`~polywheel.detect.orders.dft_complex_grid` (each value equal, bit for bit,
    to :func:`~polywheel.detect.orders.dft_complex` at that order), kept in the box's
    ``off_bin_lines`` by the order. A box without an order to read is not built; one signal at a time.

    Raises
    ------
    KeyError
        A box of ``wanted`` that has no evidence.
    """
    for k, orders in wanted.items():
        e = evidence.channels[k]
        todo = sorted({float(o) for o in orders} - e.off_bin_lines.keys())
        if not todo:
            continue
        grid = np.array(todo, dtype=np.float64)
        sig = e.angle_signal()
        e.off_bin_lines.update(zip(todo, dft_complex_grid(sig, grid).tolist(), strict=True))
        del sig


def lines_at(evidence: RecordEvidence, wanted: Mapping[str, Iterable[float]]) -> dict[str, dict[float, complex]]:
    """Box -> order -> its complex line there, for ``wanted`` (box: orders), read where not yet (:func:`read_lines`)."""
    wanted = {k: [float(o) for o in orders] for k, orders in wanted.items()}
    read_lines(evidence, wanted)
    return {k: {o: evidence.channels[k].off_bin_lines[o] for o in orders} for k, orders in wanted.items()}


def read_planned(results: Sequence[ChannelFindings], evidence: RecordEvidence, readers: Iterable[Reads],
                 riders: Iterable[Reads] = ()) -> None:
    """Read, on one build of each box's signal, what every one of ``readers`` will read on ``results``
    and, on the boxes those read, what ``riders`` will.

    A rider (the attribution) plans on the findings before the rules take lines out, so it asks for more
    than it will read; on a box no reader reads it reads what it then asks, once (nothing else builds
    that box's signal), and a box none of its remaining lines needs is not built.
    """
    wanted: dict[str, set[float]] = {}
    for reads in readers:
        add_reads(wanted, reads(results, evidence))
    wanted = {k: orders for k, orders in wanted.items() if orders}
    for reads in riders:
        add_reads(wanted, {k: orders for k, orders in reads(results, evidence).items() if k in wanted})
    read_lines(evidence, wanted)
