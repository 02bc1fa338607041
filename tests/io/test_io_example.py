"""The shipped example recording."""

from __future__ import annotations

import numpy as np
import pytest

from polywheel.examples import EXAMPLE_SCENARIO, example_path, example_recording
from polywheel.io import WheelPosition, read_recording, write_recording


def test_example_is_small_and_reads_with_no_option():
    path = example_path()
    assert path.is_file() and path.stat().st_size < 300_000
    rec = example_recording()
    assert rec.fs == EXAMPLE_SCENARIO["fs"] and rec.duration == EXAMPLE_SCENARIO["duration"]
    assert rec.channel_names == ["axlebox_1L", "axlebox_1R"]
    assert rec.positions["axlebox_1L"] == WheelPosition(1, "L")
    assert rec.speed == pytest.approx(300 / 3.6, rel=1e-12)
    assert rec.metadata["polygons_mm"] == {"1L": {"20": 0.03, "7": 0.01}}
    q = EXAMPLE_SCENARIO["quantum_ms2"]
    for x in rec.channels.values():  # quantised to the stated 1e-4 m/s²
        np.testing.assert_allclose(np.round(x / q) * q, x, rtol=0, atol=1e-9)


def test_example_round_trips_through_hdf5(tmp_path):
    rec = example_recording()
    assert read_recording(write_recording(rec, tmp_path / "ex.h5")).equals(rec)


@pytest.mark.slow
def test_make_example_puts_the_polygon_on_1L(tmp_path):
    """Regenerating the example (the simulator may have changed since it was shipped) still gives
    a recording of the same layout whose 20th-order line stands out on 1L and not on 1R."""
    from polywheel.examples import make_example

    fresh = read_recording(make_example(tmp_path / "ex.csv"))
    shipped = example_recording()
    assert fresh.channel_names == shipped.channel_names and fresh.n_samples == shipped.n_samples
    f1 = fresh.speed / (2 * np.pi * fresh.wheel_radius["axlebox_1L"])
    freqs = np.fft.rfftfreq(fresh.n_samples, 1 / fresh.fs)
    band = np.abs(freqs - 20 * f1) < 3.0
    level = {
        n: np.abs(np.fft.rfft(x * np.hanning(x.size)))[band].max()
        for n, x in fresh.channels.items()
    }
    assert level["axlebox_1L"] > 3 * level["axlebox_1R"]


@pytest.mark.slow
def test_cli_analyze_example_with_report(tmp_path):
    """End to end: the CLI reads the example, finds order 20 on 1L and writes the report."""
    import json

    from typer.testing import CliRunner

    from polywheel.cli import app

    result = CliRunner().invoke(
        app,
        [
            "analyze",
            str(example_path()),
            "--report",
            str(tmp_path / "r"),
            "--json",
            str(tmp_path / "f.json"),
        ],
    )
    assert result.exit_code == 0, result.output
    doc = json.loads((tmp_path / "r" / "findings.json").read_text())
    orders = {c["channel"]: [o["order"] for o in c["orders"]] for c in doc["channels"]}
    assert 20 in orders["axlebox_1L"] and orders["axlebox_1R"] == []
    assert (tmp_path / "r" / "index.html").stat().st_size > 10_000


def test_shipped_example_shows_the_polygon_line_on_1L_only():
    rec = example_recording()
    f1 = rec.speed / (2 * np.pi * rec.wheel_radius["axlebox_1L"])
    freqs = np.fft.rfftfreq(rec.n_samples, 1 / rec.fs)
    band = np.abs(freqs - 20 * f1) < 3.0
    level = {
        n: np.abs(np.fft.rfft(x * np.hanning(x.size)))[band].max() for n, x in rec.channels.items()
    }
    assert level["axlebox_1L"] > 3 * level["axlebox_1R"]
