"""One measurement CSV reader: `calibrate --measured` and `fleet calibrate` give the same messages.

The two files differ only in how a row names its wheel (``recording,wheel`` against
``train,car,wheel,date``); the form, the values of each order and the duplicates are checked
by :func:`polywheel.calibration.measurements.read_measurement_table` for both.
"""

from __future__ import annotations

import pytest

from polywheel.calibration.measurements import read_measurements
from polywheel.fleet.calibration import read_fleet_measurements

RECORDING = ("recording,wheel", "run1.csv,1L")
FLEET = ("train,car,wheel,date", "T01,1,1L,2026-01-02")


def _message(tmp_path, keys: tuple[str, str], columns: str, rows: list[str]) -> str:
    (tmp_path / "run1.csv").write_text("t\n0\n")  # the reader only checks that the recording exists
    path = tmp_path / "m.csv"
    path.write_text("\n".join([f"{keys[0]},{columns}", *(f"{keys[1]},{r}" for r in rows)]) + "\n")
    reader = read_measurements if keys is RECORDING else read_fleet_measurements
    with pytest.raises(ValueError) as info:
        reader(path)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path))
    # the column lists name each file's own key columns
    return text[len(str(path)):].replace(keys[0].replace(",", ", "), "KEYS").replace(keys[0], "KEYS")


@pytest.mark.parametrize(
    ("columns", "rows", "expected"),
    [
        ("order,amplitude_mm,level_db", ["3,0.02,20"], ": mixed forms: give either"),
        ("order,amplitude_um", ["3,20"], ": unknown column 'amplitude_um' (known: KEYS,order,amplitude_mm; amplitudes in mm"),
        ("order", ["3"], ": missing column amplitude_mm (the header needs KEYS,order,amplitude_mm)"),
        ("order,amplitude_mm", [], ": no measurement rows"),
        ("order,amplitude_mm", ["41,0.02"], " line 2: order 41 out of range (an integer 1-40)"),
        ("order,amplitude_mm", ["3,-0.01"], " line 2: amplitude_mm must be > 0, was -0.01"),
        ("order,amplitude_mm", ["3,x"], " line 2: amplitude_mm must be a number, was 'x'"),
        ("order,amplitude_mm", ["3,"], " line 2: empty amplitude_mm"),
        ("order,amplitude_mm", ["3,0.02,9"], " line 2: more values than columns"),
        ("wavelength_m,level_db", ["0,20"], " line 2: wavelength_m must be > 0, was 0"),
    ],
)
def test_both_files_get_the_same_message(tmp_path, columns, rows, expected):
    recording = _message(tmp_path, RECORDING, columns, rows)
    fleet = _message(tmp_path, FLEET, columns, rows)
    assert recording.replace(",date,train,car;", ";").startswith(expected)  # optional for recordings, keys in the fleet
    assert fleet == recording.replace(",date,train,car;", ";")


def test_a_duplicate_row_names_the_wheel_each_file_knows_it_by(tmp_path):
    rows = ["3,0.02", "3,0.03"]
    assert _message(tmp_path, RECORDING, "order,amplitude_mm", rows) == (
        " line 3: duplicate row: recording run1.csv, wheel 1L, order 3 already on line 2")
    assert _message(tmp_path, FLEET, "order,amplitude_mm", rows) == (
        " line 3: duplicate row: wheel T01/1/1L on 2026-01-02, order 3 already on line 2")


def test_fleet_rows_keep_their_wheel_and_date(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("train,car,wheel,date,order,amplitude_mm\nT01,2,3r,2026-01-02T10:00:00Z,7,0.02\n")
    (m,), form = read_fleet_measurements(path)
    assert form == "amplitude" and m.wheel_id == "T01/2/3R" and (m.row.order, m.row.amplitude_mm) == (7, 0.02)
    assert m.measured_at.isoformat() == "2026-01-02T10:00:00+00:00"
    path.write_text("train,car,wheel,date,order,amplitude_mm\nT01,2,1L,yesterday,7,0.02\n")
    with pytest.raises(ValueError, match="line 2: date must be an ISO-8601 time, was 'yesterday'"):
        read_fleet_measurements(path)
