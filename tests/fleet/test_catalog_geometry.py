"""A catalog's car geometry (``wheelbase_m``, ``bogie_distance_m``) reaches the analysis (issue 13 item 2).

Truth: the independent whole-car generator (:mod:`tests.validation.independent_car`, no
polywheel dynamics) with a hidden wheelbase of 2.0 m and bogie centres of 12 m, written one
file per axle box. A catalog giving the right geometry is used (``Findings.geometry`` source
``"metadata"``, no disagreement); one giving a wrong wheelbase (2.5 m) is warned about
through the real ``fleet analyze``, since the record's axle delays say 2.0 m.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from tests.validation.independent_car import CarVehicle, car_recording
from typer.testing import CliRunner

from polywheel.cli import app
from polywheel.detect import analyze
from polywheel.fleet.combine import RunPart, combine_recordings
from polywheel.fleet.discovery import GEOMETRY_RANGES_M, RecordingItem, read_catalog
from polywheel.fleet.runs import group_runs, run_hash
from polywheel.io import Recording, write_recording

runner = CliRunner()
WHEELS = tuple(f"{a}{s}" for a in (1, 2, 3, 4) for s in "LR")
#: rails rough enough (0.01 mm RMS) for the axle delays to be measured on a 3 s record
VEHICLE = CarVehicle(name="short-car", wheelbase=2.0, bogie_distance=12.0, roughness_rms_mm=0.01)
STAMP = "2026-01-01T08:00:00+00:00"


@pytest.fixture(scope="module")
def car_files(tmp_path_factory) -> Path:
    """One file per axle box of a 3 s car run at 200 km/h."""
    folder = tmp_path_factory.mktemp("car")
    rec, _truth = car_recording(VEHICLE, speed_kmh=200.0, duration_s=3.0, fs=5000.0, seed=3)
    for wheel in WHEELS:
        (name,) = [n for n, p in rec.positions.items() if p is not None and str(p) == wheel]
        write_recording(rec.select([name]), folder / f"T01_1_{wheel}.h5")
    return folder


def _catalog(folder: Path, name: str, **geometry: object) -> Path:
    path = folder / name
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(["train", "car", "wheel", "timestamp", "file", *geometry])
        for wheel in WHEELS:
            writer.writerow(["T01", "1", wheel, STAMP, f"T01_1_{wheel}.h5", *geometry.values()])
    return path


def _parts(folder: Path) -> list[RunPart]:
    from polywheel.io import read_recording

    return [RunPart(str(folder / f"T01_1_{w}.h5"), w, read_recording(folder / f"T01_1_{w}.h5")) for w in WHEELS]


# -- the catalog ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("column", "value", "expected"),
    [
        ("wheelbase_m", "0.25", "wheelbase_m must be a bogie's wheelbase in metres, 1.5-4, was '0.25'"),
        ("wheelbase_m", "\"2,5\"", "was '2,5'"),
        ("wheelbase_m", "nan", "was 'nan'"),
        ("bogie_distance_m", "175", "bogie_distance_m must be the distance of the bogie centres in metres, 4-30"),
        ("bogie_distance_m", "-12", "was '-12'"),
    ],
)
def test_an_implausible_geometry_names_the_catalog_line(tmp_path, column, value, expected):
    (tmp_path / "a.h5").write_bytes(b"")
    cat = tmp_path / "cat.csv"
    cat.write_text(f"file,{column}\na.h5,\na.h5,{value}\n", encoding="utf-8")
    with pytest.raises(ValueError, match="line 3") as err:
        read_catalog(cat)
    assert expected in str(err.value)
    # and through the command: exit 2, one line, nothing stored
    store = tmp_path / "s.db"
    res = runner.invoke(app, ["fleet", "analyze", str(cat), "--store", str(store)])
    assert res.exit_code == 2 and "line 3" in res.output and expected in res.output
    assert "Traceback" not in res.output


def test_catalog_geometry_is_read_and_carried_by_the_run(tmp_path, car_files):
    items = read_catalog(_catalog(car_files, "cat.csv", wheelbase_m="2.0", bogie_distance="12"))
    assert {(i.wheelbase_m, i.bogie_distance_m) for i in items} == {(2.0, 12.0)}
    (run,) = group_runs(items)
    assert run.geometry == {"wheelbase_m": 2.0, "bogie_distance_m": 12.0} and run.notes == ()
    files = [{"wheel": i.wheel, "content_hash": i.path} for i in run.items]
    # a corrected catalog is another analysis of the same files
    assert run_hash(files, run.geometry) != run_hash(files) != run_hash(files, {"wheelbase_m": 2.5})
    assert run_hash(files[:1], {}) == files[0]["content_hash"]  # no geometry: a file keeps its own hash
    assert run_hash(files[:1], run.geometry) != files[0]["content_hash"]
    assert GEOMETRY_RANGES_M["wheelbase_m"][0] <= 2.0 <= GEOMETRY_RANGES_M["wheelbase_m"][1]


def test_lines_that_disagree_are_noted():
    a = RecordingItem(path="/d/a.h5", train="T", car="1", wheel="1L", recorded_at=STAMP, wheelbase_m=2.5)
    b = RecordingItem(path="/d/b.h5", train="T", car="1", wheel="1R", recorded_at=STAMP, wheelbase_m=2.6)
    (run,) = group_runs([a, b])
    assert run.geometry == {"wheelbase_m": 2.5}
    assert any("wheelbase_m 2.6 m for /d/b.h5 but 2.5 m for /d/a.h5" in n for n in run.notes)


# -- the analysis -----------------------------------------------------------------------------
def test_the_combined_recording_carries_the_catalog_geometry(car_files):
    parts = _parts(car_files)
    combined = combine_recordings(parts, {"wheelbase_m": 2.0, "bogie_distance_m": 12.0})
    assert isinstance(combined.recording, Recording)
    assert combined.recording.metadata["wheelbase_m"] == 2.0
    f = analyze(combined.recording)
    for key, value in (("wheelbase_m", 2.0), ("bogie_distance_m", 12.0)):
        entry = f.geometry[key]
        assert entry["source"] == "metadata" and entry["value"] == value
        assert entry["measured"] == pytest.approx(value, abs=0.05)  # the record agrees
    assert not any(w.startswith("geometry:") for w in f.warnings)
    # one file alone carries it too
    alone = combine_recordings(parts[:1], {"wheelbase_m": 2.0})
    assert alone.recording is not None and alone.recording.metadata["wheelbase_m"] == 2.0


def test_fleet_analyze_warns_about_a_wrong_catalog_wheelbase(tmp_path, car_files):
    wrong = _catalog(car_files, "wrong.csv", wheelbase_m="2.5", bogie_distance_m="12")
    store = tmp_path / "wrong.db"
    res = runner.invoke(app, ["fleet", "analyze", str(wrong), "--store", str(store), "--workers", "1"])
    assert res.exit_code == 0, res.output
    assert "wheelbase 2.5 m (metadata) disagrees with the record's axle delays, 2.0" in res.output

    right = _catalog(car_files, "right.csv", wheelbase_m="2.0", bogie_distance_m="12")
    store2 = tmp_path / "right.db"
    res = runner.invoke(app, ["fleet", "analyze", str(right), "--store", str(store2), "--workers", "1"])
    assert res.exit_code == 0, res.output
    assert "disagrees with the record's axle delays" not in res.output
