"""A calibration table is read between its speeds as its vehicle and track respond there.

A table is linear between its speeds, and at one order a speed step is the same step in frequency.
A track on the subgrade has antiresonances about a tenth of their frequency wide. The references:
the frequency-domain model evaluated at each speed read (for the fitted table, which is that model),
and the simulator run at a speed between two of the table's (for a simulated table, which carries the
model's shape between its speeds).
"""

from __future__ import annotations

import numpy as np
import pytest

from polywheel.calibration.fit import TABLE_ORDERS, TABLE_SPEEDS_KMH
from polywheel.calibration.model import Calibration, SpeedShape, default_calibration
from polywheel.calibration.receptance import TABLE_GRID, sensitivity_table
from polywheel.calibration.speed_grid import TABLE_SPEED_RATIO, ratio_speeds, speed_shape
from polywheel.params import default_parameters

#: The grid of the fitted tables until 2026-12-25 (20 km/h steps at 100-200 km/h, 25 above).
COARSE_KMH = (30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 120.0, 140.0, 160.0, 180.0, 200.0,
              225.0, 250.0, 275.0, 300.0, 325.0, 350.0, 375.0, 400.0)
ORDERS = (5, 12, 15, 17, 23)


def _worst_db(grid_kmh, read_kmh: np.ndarray, base: str) -> float:
    p = default_parameters()
    table, _, _ = sensitivity_table(TABLE_ORDERS, grid_kmh, p, track_base=base, **TABLE_GRID)
    cal = Calibration(orders=np.asarray(TABLE_ORDERS), speeds_kmh=np.asarray(grid_kmh), sensitivity=table,
                      wheel_radius_m=p.vehicle.wheel_radius)
    exact, _, _ = sensitivity_table(ORDERS, read_kmh, p, track_base=base, **TABLE_GRID)
    read = np.asarray([[cal.sensitivity_at(n, v) for v in read_kmh] for n in ORDERS])
    return float(np.max(np.abs(20 * np.log10(read / exact))))


def test_the_fitted_grid_steps_by_its_ratio_over_metro_to_high_speed():
    speeds = np.asarray(TABLE_SPEEDS_KMH)
    assert speeds[0] == 30.0 and speeds[-1] == 400.0
    assert np.all(speeds[1:] / speeds[:-1] <= TABLE_SPEED_RATIO * (1 + 1e-3))
    with pytest.raises(ValueError, match="ratio > 1"):
        ratio_speeds(30.0, 400.0, 1.0)


def test_the_fitted_grid_reads_the_subgrade_antiresonance_between_its_speeds():
    read = np.geomspace(30.0, 400.0, 211)
    assert _worst_db(TABLE_SPEEDS_KMH, read, "subgrade") < 1.0
    assert _worst_db(TABLE_SPEEDS_KMH, read, "rigid-foundation") < 0.1
    # the coarse grid the fitted tables had misses the antiresonance: the check above has teeth
    assert _worst_db(COARSE_KMH, read, "subgrade") > 5.0


def test_a_simulated_table_read_between_its_speeds_follows_the_simulator_there():
    from polywheel.calibration.build import build_calibration

    p = default_parameters()
    lo, mid, hi, orders = 100.0, 109.5, 120.0, tuple(range(1, 9))
    built = build_calibration(p, speeds_kmh=[lo, mid, hi], max_order=len(orders), track_base="subgrade")
    sim = built.sensitivity
    # the builder itself puts the shape on its table: 0 dB at its own three speeds
    assert built.speed_shape is not None and set(built.speed_shape.speeds_kmh) >= {lo, mid, hi}
    assert np.all(built.speed_shape.db[:, np.isin(built.speed_shape.speeds_kmh, [lo, mid, hi])] == 0.0)
    plain = Calibration(orders=np.asarray(orders), speeds_kmh=np.asarray([lo, hi]), sensitivity=sim[:, [0, 2]])
    shaped = Calibration(orders=np.asarray(orders), speeds_kmh=np.asarray([lo, hi]), sensitivity=sim[:, [0, 2]],
                         speed_shape=speed_shape(p, orders, [lo, hi], "subgrade"))
    plain_db = [20 * np.log10(plain.sensitivity_at(n, mid) / sim[n - 1, 1]) for n in orders]
    shaped_db = [20 * np.log10(shaped.sensitivity_at(n, mid) / sim[n - 1, 1]) for n in orders]
    assert max(map(abs, plain_db)) > 3.0  # orders 4-5 sit on the antiresonance at 50-60 Hz
    assert max(map(abs, shaped_db)) < 0.3
    # at the table's own speeds the shape is 0 dB: the simulated values are kept
    for n in orders:
        assert shaped.sensitivity_at(n, lo) == pytest.approx(sim[n - 1, 0], rel=1e-12)
        assert shaped.sensitivity_at(n, hi) == pytest.approx(sim[n - 1, 2], rel=1e-12)


def test_the_shipped_table_carries_its_shape_and_keeps_its_simulated_values():
    cal = default_calibration()
    assert cal.speed_shape is not None and cal.speed_shape.db.shape[0] == cal.orders.size
    j = int(np.searchsorted(cal.speeds_kmh, 120.0))
    for n in (1, 5, 17, 40):
        assert cal.sensitivity_at(n, 120.0) == pytest.approx(cal.sensitivity[n - 1, j], rel=1e-12)
    # between 30 and 40 km/h on the rigid foundation order 17 bends by about 1.9 dB
    bend = 20 * np.log10(cal.sensitivity_at(17, 34.64) / cal._interp(cal.sensitivity, 17, 34.64))
    assert 1.5 < bend < 2.3
    # the whole column at once reads as each order alone
    column = cal.sensitivity_column(34.64)
    assert column == pytest.approx([cal.sensitivity_at(n, 34.64) for n in cal.orders], rel=1e-12)


def test_the_shape_survives_the_file_and_is_checked():
    cal = default_calibration()
    again = Calibration.from_dict(cal.to_dict())
    assert again.speed_shape is not None
    assert again.sensitivity_at(17, 34.64) == pytest.approx(cal.sensitivity_at(17, 34.64), rel=1e-5)
    short = SpeedShape(speeds_kmh=np.asarray([30.0, 300.0]), db=np.zeros((cal.orders.size, 2)))
    with pytest.raises(ValueError, match="speed_shape must cover"):
        Calibration(cal.orders, cal.speeds_kmh, cal.sensitivity, speed_shape=short)
    with pytest.raises(ValueError, match="speed_shape db must be finite"):
        SpeedShape(speeds_kmh=np.asarray([30.0, 400.0]), db=np.full((2, 2), np.nan))
    doc = cal.to_dict()
    del doc["speed_shape"]["db"]
    with pytest.raises(ValueError, match="speed_shape lacks the field 'db'"):
        Calibration.from_dict(doc)
