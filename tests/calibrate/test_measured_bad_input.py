"""`polywheel calibrate --measured`: each bad input is a one-line error, exit 2, nothing written."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from polywheel.cli import app
from polywheel.io import Recording
from polywheel.io.formats import write_recording

runner = CliRunner()
WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")
HEADER = "recording,wheel,order,amplitude_mm"


@pytest.fixture()
def folder(tmp_path):
    rng = np.random.default_rng(0)
    rec = Recording(
        channels={f"axlebox_{w}": rng.normal(0, 1, 5000) for w in WHEELS},
        fs=5000.0, speed=200 / 3.6, wheel_radius=0.46,
    )
    write_recording(rec, tmp_path / "run1.csv")
    return tmp_path


def _rows(n: int = 12) -> list[str]:
    return [f"run1.csv,{WHEELS[i % 8]},{i // 8 + 3},0.02" for i in range(n)]


def _run(folder, lines):
    meas = folder / "meas.csv"
    meas.write_text("\n".join(lines) + "\n", encoding="utf-8")
    out = folder / "cal.json"
    res = runner.invoke(app, ["calibrate", "--measured", str(meas), "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert not out.exists()
    assert "Traceback" not in res.output
    return res.output.strip().splitlines()[-1]


@pytest.mark.parametrize(
    ("lines", "expected"),
    [
        (["recording,wheel,amplitude_mm", "run1.csv,1L,0.02"], "missing column order"),
        ([HEADER, *_rows()[:-1], "run1.csv,5L,3,0.02"], "unknown wheel '5L'"),
        ([HEADER, *_rows()[:-1], "nothere.csv,1L,3,0.02"], "recording not found"),
        ([HEADER, "run1.csv,1L,41,0.02"], "order 41 out of range"),
        ([HEADER, "run1.csv,1L,0,0.02"], "order 0 out of range"),
        ([HEADER, "run1.csv,1L,3,-0.01"], "amplitude_mm must be > 0"),
        (["recording,wheel,order,amplitude_mm,level_db", "run1.csv,1L,3,0.02,20"], "mixed forms"),
        (["recording,wheel,order,amplitude_um", "run1.csv,1L,3,20"], "unknown column 'amplitude_um'"),
        ([HEADER, "run1.csv,1L,3,0.02", "run1.csv,1L,3,0.03"], "duplicate row"),
        ([HEADER, *_rows()[:-1], "run1.csv,axlebox_1L,3,0.02"], "duplicate row"),
        ([HEADER, *_rows(5)], "too few measurements: 5 rows"),
        (["recording,wheel,order,amplitude_mm,train,car", "run1.csv,1L,3,0.02,T1,1", "run1.csv,1R,3,0.02,T2,1"],
         "inconsistent"),
    ],
)
def test_bad_input(folder, lines, expected):
    assert expected in _run(folder, lines)


def test_spectrum_wavelength_not_an_order(folder):
    lines = ["recording,wheel,wavelength_m,level_db"] + [
        f"run1.csv,{w},{2 * np.pi * 0.46 / 7.5:.5f},25" for w in WHEELS
    ] + [f"run1.csv,{w},{2 * np.pi * 0.46 / 5:.5f},25" for w in WHEELS]
    assert "not an integer order" in _run(folder, lines)


def test_missing_file(tmp_path):
    res = runner.invoke(app, ["calibrate", "--measured", str(tmp_path / "no.csv"), "--out", str(tmp_path / "c.json")])
    assert res.exit_code == 2 and "measurement file not found" in res.output


def test_simulator_options_refused(folder):
    meas = folder / "meas.csv"
    meas.write_text(HEADER + "\n" + "\n".join(_rows()) + "\n", encoding="utf-8")
    res = runner.invoke(app, ["calibrate", "--measured", str(meas), "--speeds", "100,200"])
    assert res.exit_code == 2 and "cannot be combined with --speeds" in res.output


def test_unknown_track_base_is_named(folder):
    meas = folder / "meas.csv"
    meas.write_text(HEADER + "\n" + "\n".join(_rows()) + "\n", encoding="utf-8")
    out = folder / "cal.json"
    res = runner.invoke(app, ["calibrate", "--measured", str(meas), "--out", str(out), "--track-base", "ballast"])
    assert res.exit_code == 2 and "--track-base must be one of rigid-foundation, subgrade, rigid-slab" in res.output
    assert not out.exists()


def test_track_base_of_the_simulated_table_is_checked_before_any_run(tmp_path):
    out = tmp_path / "c.json"
    res = runner.invoke(app, ["calibrate", "--out", str(out), "--track-base", "ballast"])
    assert res.exit_code == 2 and "--track-base must be one of" in res.output
    res = runner.invoke(app, ["calibrate", "--out", str(out), "--track-base", "subgrade", "--extend", str(out)])
    assert res.exit_code == 2 and "cannot be combined with --extend" in res.output
    assert not out.exists()
