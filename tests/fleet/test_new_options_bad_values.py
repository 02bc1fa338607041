"""Bad values for the options that landed with route sections and the track period.

Each CLI case asserts exit 2, one ``error:`` line naming the option and that nothing was
written; the library cases pin what used to go wrong (a traceback after the analysis, a
finding silently dropped).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from polywheel.cli import app

EXAMPLE = Path(__file__).resolve().parents[2] / "src" / "polywheel" / "data" / "example_polygon.csv"
runner = CliRunner()


def _one_error_line(result, *fragments: str) -> str:
    assert result.exit_code == 2, result.output
    text = result.stderr if result.stderr else result.output
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), text
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


_SIM = ["fleet", "simulate-fleet", "--trains", "1", "--days", "1", "--duration", "0.5", "--fs", "2000",
        "--model", "wheelset", "--wheels", "1L"]


@pytest.mark.parametrize(
    ("extra", "fragments"),
    [
        # an empty item was dropped: "A,,B" simulated sections A and B without a word
        (["--sections", "A,,B"], ["sections", "''"]),
        (["--wheels", "1L,"], ["wheels", "''"]),
        (["--sections", "A" * 500], ["sections", "1-32 letters", "..."]),
        # the corrugation order was ignored when no section carries the corrugation
        (["--corrugation-order", "20"], ["--corrugation-order", "--corrugated-section"]),
        # order 40 at 300 km/h on a 0.46 m wheel: 40 * 83.3 m/s / (2 pi 0.46 m) = 1153 Hz > fs/2 = 1000 Hz
        (["--sections", "A,B", "--corrugated-section", "B", "--corrugation-order", "40"], ["Nyquist", "1153 Hz"]),
        (["--sections", "A,B", "--corrugated-section", "B", "--corrugation-order", "1e9"], ["Nyquist"]),
    ],
)
def test_simulate_fleet_refuses_and_writes_nothing(tmp_path, extra, fragments):
    out = tmp_path / "fleet"
    result = runner.invoke(app, [*_SIM, "--out", str(out), *extra])
    _one_error_line(result, *fragments)
    assert not out.exists()


@pytest.mark.parametrize(
    ("extra", "flag"),
    [
        (["--track-window-days", "0"], "--track-window-days"),
        (["--track-window-days", "-1"], "--track-window-days"),
        (["--track-min-wheels", "0"], "--track-min-wheels"),
        (["--track-min-trains", "0"], "--track-min-trains"),
    ],
)
def test_fleet_analyze_place_options_name_the_flag(tmp_path, extra, flag):
    store = tmp_path / "fleet.db"
    result = runner.invoke(app, ["fleet", "analyze", str(EXAMPLE), "--store", f"sqlite:///{store}", *extra])
    _one_error_line(result, flag)
    assert not store.exists()


def test_a_window_longer_than_any_date_takes_every_run():
    from datetime import UTC, datetime, timedelta

    from polywheel.fleet.track_place import track_place_verdicts

    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    rows = [{"recording_id": i + 1, "recorded_at": t0 + timedelta(days=100 * i), "train": "T01", "car": "1",
             "wheel_position": "1L", "section": "A", "status": "judged", "speed_kmh": 300.0, "orders": []}
            for i in range(2)]
    # timedelta(days=1e300) overflows: the rule raised OverflowError after the whole fleet was analysed
    result, _ = track_place_verdicts(rows, window_days=1e300)
    assert result.window is not None
    assert datetime.fromisoformat(result.window[0]) <= t0


def test_an_unresolvable_track_period_drops_no_finding(tmp_path):
    """A 1e9 m period puts a comb harmonic every 3e-9 order: every line sat "on" one and was compared
    with itself as its own neighbours (0 dB < 6 dB), so every polygon vanished without a warning."""
    plain = runner.invoke(app, ["analyze", str(EXAMPLE), "--json", "-"])
    assert plain.exit_code == 0, plain.output
    config = tmp_path / "period.toml"
    config.write_text("[analysis.geometry]\ntrack_period_m = 1e9\n", encoding="utf-8")
    given = runner.invoke(app, ["analyze", str(EXAMPLE), "--config", str(config), "--json", "-"])
    assert given.exit_code == 0, given.output

    def orders(result) -> dict[str, list[int]]:
        doc = json.loads(result.stdout)
        return {ch["wheel_position"]: sorted(o["order"] for o in ch["orders"]) for ch in doc["channels"]}

    assert orders(plain)["1L"], "the example's polygon must be found without a period"
    assert orders(given) == orders(plain)


@pytest.mark.parametrize("name", ["track_period_m", "wheelbase_m"])
def test_infinite_metadata_length_names_the_recording(name):
    from polywheel.detect.config import AnalysisConfig

    # inf passed the "> 0" test and failed later with a message that did not say where it came from
    with pytest.raises(ValueError, match=rf"^recording metadata {name} must be a number > 0 \(m\) and finite"):
        AnalysisConfig().with_geometry({name: float("inf")})


@pytest.mark.parametrize(("version", "fragment"), [(7, "polywheel fleet analyze"), (99, "upgrade polywheel")])
def test_a_store_of_another_schema_says_what_to_do(tmp_path, version, fragment):
    import sqlalchemy as sa

    from polywheel.fleet import open_store

    path = tmp_path / "fleet.db"
    with open_store(f"sqlite:///{path}"):
        pass
    engine = sa.create_engine(f"sqlite:///{path}")
    with engine.begin() as conn:  # what a store made before schema 8 (or by a newer polywheel) holds
        conn.execute(sa.text("UPDATE schema_version SET version = :v"), {"v": version})
    engine.dispose()
    before = path.read_bytes()
    result = runner.invoke(app, ["fleet", "status", "--store", f"sqlite:///{path}"])
    _one_error_line(result, f"schema version {version}", fragment)
    assert path.read_bytes() == before


_SIMULATE = ["simulate", "--model", "wheelset", "--order", "20", "--amplitude-mm", "0.05", "--duration", "2",
             "--fs", "5000"]


@pytest.mark.parametrize(
    ("extra", "fragments"),
    [
        (["--joint-spacing", "6.45"], ["--joint-spacing", "--joint-depth-mm"]),
        (["--joint-depth-mm", "0.2"], ["--joint-spacing", "--joint-depth-mm"]),
        (["--joint-spacing", "0", "--joint-depth-mm", "0.2"], ["--joint-spacing", "> 0"]),
        (["--joint-spacing", "6.45", "--joint-depth-mm", "-1"], ["--joint-depth-mm", ">= 0"]),
        (["--joint-spacing", "0.5", "--joint-depth-mm", "0.2"], ["--joint-length", "--joint-spacing"]),
    ],
)
def test_simulate_joint_options_refuse_and_write_nothing(tmp_path, extra, fragments):
    out = tmp_path / "run.h5"
    result = runner.invoke(app, [*_SIMULATE, "--out", str(out), *extra])
    _one_error_line(result, *fragments)
    assert not out.exists()


def test_simulated_joints_give_the_measured_track_period(tmp_path):
    """A dip every 6.45 m (the CRTS II slab) is what the analysis measures as the track period."""
    out = tmp_path / "run.h5"
    sim = runner.invoke(app, [*_SIMULATE, "--out", str(out), "--joint-spacing", "6.45", "--joint-depth-mm", "0.2"])
    assert sim.exit_code == 0, sim.output
    result = runner.invoke(app, ["analyze", str(out), "--json", "-"])
    assert result.exit_code == 0, result.output
    entry = json.loads(result.stdout)["geometry"]["track_period_m"]
    assert entry["source"] == "measured"
    assert entry["value"] == pytest.approx(6.45, abs=max(3 * entry["uncertainty"], 0.01))


def test_fleet_analyze_refuses_a_bad_analysis_workers_as_analyze_does(tmp_path):
    config = tmp_path / "c.toml"
    config.write_text("[analysis]\nworkers = 0\n", encoding="utf-8")
    store = tmp_path / "fleet.db"
    for args in (["analyze", str(EXAMPLE)], ["fleet", "analyze", str(EXAMPLE), "--store", f"sqlite:///{store}"]):
        result = runner.invoke(app, [*args, "--config", str(config)])
        _one_error_line(result, "analysis.workers", ">= 1")
    assert not store.exists()
