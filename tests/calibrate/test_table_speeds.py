"""A calibration table is read between its speeds as the model it was built from would give it.

The table is linear between its speeds, and at a given order a speed step is the same step in
frequency. A track on the subgrade has an antiresonance about a tenth of its frequency wide at
50-60 Hz (the frequency-domain model of :mod:`polywheel.calibration.receptance`, the default vehicle):
a 10-20 km/h grid reads it up to 10 dB off between its speeds, at orders 12-17 near 35 km/h. The
reference here is the model itself evaluated at each speed read, not the table. ``calibrate
--params`` (a table of the speeds the user gives) warns before simulating where its speeds are too
far apart for the track.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from polywheel.calibration.fit import TABLE_ORDERS, TABLE_SPEEDS_KMH
from polywheel.calibration.model import Calibration
from polywheel.calibration.receptance import TABLE_GRID, sensitivity_table
from polywheel.calibration.speed_grid import TABLE_SPEED_RATIO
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


def test_the_grid_steps_by_its_ratio_over_metro_to_high_speed():
    speeds = np.asarray(TABLE_SPEEDS_KMH)
    assert speeds[0] == 30.0 and speeds[-1] == 400.0
    assert np.all(speeds[1:] / speeds[:-1] <= TABLE_SPEED_RATIO * (1 + 1e-3))


def test_the_subgrade_antiresonance_is_read_between_the_speeds():
    read = np.geomspace(30.0, 400.0, 211)
    assert _worst_db(TABLE_SPEEDS_KMH, read, "subgrade") < 1.0
    assert _worst_db(TABLE_SPEEDS_KMH, read, "rigid-foundation") < 0.1
    # the coarse grid the fitted tables had misses the antiresonance: the check above has teeth
    assert _worst_db(COARSE_KMH, read, "subgrade") > 5.0



def test_between_speeds_error_finds_what_the_table_reads():
    """The grid check's worst against the table read through :class:`Calibration` (an independent read)."""
    from polywheel.calibration.speed_grid import between_speeds_error

    err = between_speeds_error(default_parameters(), TABLE_ORDERS, COARSE_KMH, "subgrade")
    assert err is not None and err.between_kmh[0] < err.speed_kmh < err.between_kmh[1]
    read = np.geomspace(err.between_kmh[0], err.between_kmh[1], 41)[1:-1]
    p = default_parameters()
    table, _, _ = sensitivity_table(TABLE_ORDERS, COARSE_KMH, p, track_base="subgrade", **TABLE_GRID)
    cal = Calibration(orders=np.asarray(TABLE_ORDERS), speeds_kmh=np.asarray(COARSE_KMH), sensitivity=table)
    exact, _, _ = sensitivity_table([err.order], read, p, track_base="subgrade", **TABLE_GRID)
    worst = np.max(np.abs(20 * np.log10([cal.sensitivity_at(err.order, v) for v in read] / exact[0])))
    assert abs(err.worst_db) == pytest.approx(worst, abs=0.3)
    assert between_speeds_error(p, TABLE_ORDERS, [120.0], "subgrade") is None


def test_calibrate_warns_of_speeds_too_far_apart_before_simulating(tmp_path):
    from typer.testing import CliRunner

    from polywheel.cli import app

    runner = CliRunner()
    out = tmp_path / "cal.json"
    res = runner.invoke(app, ["calibrate", "--out", str(out), "--speeds", "100,120", "--max-order", "6",
                              "--model", "wheelset", "--track-base", "subgrade"])
    assert res.exit_code == 0, res.output
    assert "between the table's speeds 100 and 120 km/h" in res.output and "order 5" in res.output
    assert res.output.index("warning: between") < res.output.index("wrote")
    meta = json.loads(out.read_text())["metadata"]["between_speeds"]
    assert meta["order"] == 5 and meta["between_kmh"] == [100.0, 120.0] and meta["worst_db"] > 2.0
    # closer speeds on a rigid base: no warning
    res = runner.invoke(app, ["calibrate", "--out", str(tmp_path / "b.json"), "--speeds", "250,260", "--max-order",
                              "3", "--model", "wheelset"])
    assert res.exit_code == 0 and "warning" not in res.output, res.output
