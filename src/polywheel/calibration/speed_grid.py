"""How far apart a calibration table's speeds may be: read between two of them, is the table right?

A table is linear between its speeds (:meth:`polywheel.calibration.model.Calibration.sensitivity_at`),
and at one order a speed step is the same step in frequency. A track on the subgrade has an
antiresonance about a tenth of its frequency wide at 50-60 Hz: 10-25 km/h steps read it up to 10 dB
off between two speeds (the default vehicle's frequency-domain model against itself), and a drawn
simulator vehicle's order 5 at 111 km/h was read 5.6 dB low from a table fitted to its runs (1.2 dB
with speeds 3 % apart). Speeds :data:`TABLE_SPEED_RATIO` apart read the same model within 0.6-0.9 dB
on the subgrade and 0.05 dB on the rigid bases.

:func:`ratio_speeds` gives such a grid (the fitted tables'). :func:`between_speeds_error` reads the
frequency-domain model of a vehicle and track through a table on given speeds, between them, against
the model at each speed read: the error a table built on those speeds has from its grid alone. The
simulator's table has the same: the shipped table (the simulator, rigid foundation, 10-25 km/h steps)
read at 34.6 km/h is off the simulator run there by up to -1.9 dB (order 17), and at 110 km/h by
-0.65 dB (order 5), where this check says -1.9 dB at order 17; the model's shape between the two
speeds, put on the shipped table, leaves 0.02 dB.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from polywheel.calibration.receptance import TABLE_GRID, sensitivity_table
from polywheel.params import ParameterSet

__all__ = ["TABLE_SPEED_RATIO", "GridError", "ratio_speeds", "between_speeds_error", "grid_error_text"]

#: Adjacent speeds of a fitted table are this ratio apart.
TABLE_SPEED_RATIO = 1.03
#: Speeds read between two adjacent table speeds.
_READS_PER_STEP = 8


def ratio_speeds(lowest_kmh: float, highest_kmh: float, ratio: float = TABLE_SPEED_RATIO) -> tuple[float, ...]:
    """Speeds from ``lowest_kmh`` to ``highest_kmh`` (both included), adjacent ones at most ``ratio``
    apart (geometric, rounded to 0.01 km/h).

    Examples
    --------
    >>> ratio_speeds(30.0, 40.0, 1.1)
    (30.0, 32.24, 34.64, 37.22, 40.0)
    """
    if not (0 < lowest_kmh < highest_kmh and ratio > 1):
        raise ValueError(f"speeds need 0 < lowest < highest and a ratio > 1, were {lowest_kmh}, {highest_kmh}, {ratio}")
    steps = math.ceil(math.log(highest_kmh / lowest_kmh) / math.log(ratio) - 1e-9)
    return tuple(round(float(v), 2) for v in np.geomspace(lowest_kmh, highest_kmh, steps + 1))


@dataclass(frozen=True)
class GridError:
    """The largest error a table on a speed grid has between its speeds (``worst_db``, signed: read
    over the model), at ``order`` and ``speed_kmh``, between the table's speeds ``between_kmh``."""

    worst_db: float
    order: int
    speed_kmh: float
    between_kmh: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (a calibration's ``metadata["between_speeds"]``)."""
        return {"worst_db": round(self.worst_db, 2), "order": self.order, "speed_kmh": round(self.speed_kmh, 1),
                "between_kmh": list(self.between_kmh)}


def between_speeds_error(
    params: ParameterSet, orders: Sequence[int], speeds_kmh: Sequence[float], track_base: str = "rigid-foundation",
) -> GridError | None:
    """The frequency-domain model of ``params`` on ``track_base`` read through a table on ``speeds_kmh``
    between them, against the model at each speed read; ``None`` for a table of one speed.

    Parameters
    ----------
    params : ParameterSet
        The vehicle and track.
    orders : sequence of int
        The table's orders.
    speeds_kmh : sequence of float
        The table's speeds, increasing.
    track_base : str
        What carries the slab (:data:`~polywheel.calibration.receptance.TRACK_BASES`).

    Returns
    -------
    GridError or None
    """
    grid = np.asarray(speeds_kmh, dtype=np.float64)
    if grid.size < 2:
        return None
    o = np.asarray(orders, dtype=np.int64)
    frac = np.arange(1, _READS_PER_STEP) / _READS_PER_STEP
    read = (grid[:-1, None] * (grid[1:, None] / grid[:-1, None]) ** frac[None, :]).ravel()
    at_grid, _, _ = sensitivity_table(o, grid, params, track_base=track_base, **TABLE_GRID)
    exact, _, _ = sensitivity_table(o, read, params, track_base=track_base, **TABLE_GRID)
    linear = np.stack([np.interp(read, grid, row) for row in at_grid])
    err = 20 * np.log10(linear / exact)
    i, j = np.unravel_index(int(np.argmax(np.abs(err))), err.shape)
    k = int(np.searchsorted(grid, read[j]))
    return GridError(worst_db=float(err[i, j]), order=int(o[i]), speed_kmh=float(read[j]),
                     between_kmh=(float(grid[k - 1]), float(grid[k])))


def grid_error_text(error: GridError) -> str:
    """One line for the user: where a table on these speeds is read off between them, and what to do."""
    lo, hi = error.between_kmh
    return (f"between the table's speeds {lo:g} and {hi:g} km/h the response changes faster than a straight line: "
            f"order {error.order} at {error.speed_kmh:.0f} km/h would be read {error.worst_db:+.1f} dB off (the "
            "frequency-domain model of these parameters read through a table on these speeds); give --speeds "
            f"closer together there (the fitted tables' are {100 * (TABLE_SPEED_RATIO - 1):.0f} % apart)")
