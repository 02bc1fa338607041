"""A calibration table's speeds: how far apart, and how the table bends between them.

A table is simulated or fitted at some speeds, and at one order a speed step is the same step in
frequency. A track on the subgrade has antiresonances about a tenth of their frequency wide: read
as a straight line between speeds 10-25 km/h apart (the shipped grid), the simulator's own table is
off the simulator run between them by up to 9.9 dB (order 15 at 34.6 km/h, between 30 and 40), and
a fitted table put a drawn simulator vehicle's order 5 at 111 km/h 5.6 dB low. On the rigid
foundation the shipped table is off by up to 1.9 dB (order 17 at 34.6 km/h).

Two remedies, one for each kind of table:

- a table fitted to measured wheels is the frequency-domain model (with its correction), cheap to
  evaluate: it is built on speeds :data:`TABLE_SPEED_RATIO` apart (:func:`ratio_speeds`), between
  which the model is read within 0.6-0.9 dB on the subgrade and 0.05 dB on the rigid bases;
- a table simulated at a few speeds keeps them, and carries the frequency-domain model's shape
  between them (:func:`speed_shape`, a :class:`~polywheel.calibration.model.SpeedShape`): the model of
  the same vehicle and track over its own straight line between the speeds. The simulator and the
  model differ by 0.25-0.55 dB (:data:`polywheel.calibration.fit.MODEL_ERROR_DB`,
  ``tests/calibrate/test_receptance_bases.py``), but bend alike: the simulator's table at 34.6, 69.3
  and 109.5 km/h read from its neighbours with the shape is within 0.64 dB of the simulator run
  there on the subgrade (was 9.9) and 0.02 dB on the rigid foundation (was 1.9).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from polywheel.calibration.model import SpeedShape
from polywheel.calibration.receptance import TABLE_GRID, sensitivity_table
from polywheel.params import ParameterSet

__all__ = ["TABLE_SPEED_RATIO", "ratio_speeds", "speed_shape"]

#: Adjacent speeds of a fitted table are this ratio apart.
TABLE_SPEED_RATIO = 1.03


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


def speed_shape(
    params: ParameterSet, orders: Sequence[int], speeds_kmh: Sequence[float], track_base: str = "rigid-foundation",
    ratio: float = TABLE_SPEED_RATIO,
) -> SpeedShape | None:
    """How a table on ``speeds_kmh`` bends between them: the frequency-domain model of ``params`` on
    ``track_base`` over its own straight line between the speeds (dB), on the speeds and speeds
    ``ratio`` apart between them; ``None`` for a table of one speed.

    Parameters
    ----------
    params : ParameterSet
        The table's vehicle and track.
    orders : sequence of int
        The table's orders.
    speeds_kmh : sequence of float
        The table's speeds, increasing.
    track_base : str
        What carries the slab (:data:`~polywheel.calibration.receptance.TRACK_BASES`).
    ratio : float
        Adjacent speeds of the shape at most this ratio apart.

    Returns
    -------
    SpeedShape or None
        0 dB at each of ``speeds_kmh``.
    """
    grid = np.asarray(speeds_kmh, dtype=np.float64)
    if grid.size < 2:
        return None
    finer = np.asarray(ratio_speeds(float(grid[0]), float(grid[-1]), ratio))
    dense = np.unique(np.concatenate([grid, finer[(finer > grid[0]) & (finer < grid[-1])]]))
    dense = dense[np.concatenate(([True], np.diff(dense) > 1e-6 * dense[1:]))]
    o = np.asarray(orders, dtype=np.int64)
    at_grid, _, _ = sensitivity_table(o, grid, params, track_base=track_base, **TABLE_GRID)
    at_dense, _, _ = sensitivity_table(o, dense, params, track_base=track_base, **TABLE_GRID)
    linear = np.stack([np.interp(dense, grid, row) for row in at_grid])
    db = 20 * np.log10(at_dense / linear)
    db[:, np.isin(dense, grid)] = 0.0  # the table's own speeds keep the simulated values
    return SpeedShape(speeds_kmh=dense, db=db)
