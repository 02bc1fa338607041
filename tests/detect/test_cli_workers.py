"""`polywheel analyze --workers N` and ``[analysis] workers``: the same findings, a bad value is exit 2, one line."""

from __future__ import annotations

import json

import pytest
from tests.validation.independent_car import CarVehicle, car_recording
from typer.testing import CliRunner

import polywheel.detect
from polywheel.cli import app
from polywheel.io.formats import write_recording

runner = CliRunner()


@pytest.fixture(scope="module")
def car_file(tmp_path_factory):
    # a whole car (8 axle boxes) from the independent generator, polygons on two wheels
    rec, _ = car_recording(CarVehicle(), speed_kmh=200.0, duration_s=1.5, fs=5_000.0,
                           polygons={"1L": {12: 0.05}, "3R": {7: 0.05}}, seed=4)
    path = tmp_path_factory.mktemp("car") / "car.h5"
    write_recording(rec, path)
    return path


@pytest.fixture()
def workers_seen(monkeypatch):
    """The ``workers`` each CLI analysis handed to :func:`polywheel.detect.analyze`."""
    seen: list[int] = []
    real = polywheel.detect.analyze

    def spy(*args, **kwargs):
        seen.append(kwargs["workers"])
        return real(*args, **kwargs)

    monkeypatch.setattr(polywheel.detect, "analyze", spy)
    monkeypatch.delenv("POLYWHEEL_CONFIG", raising=False)
    return seen


def _json(*args: str, env: dict[str, str] | None = None) -> dict:
    res = runner.invoke(app, ["analyze", *args, "--json", "-", "-q"], env=env)
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_two_workers_give_the_json_of_one(car_file, workers_seen, tmp_path):
    one = _json(str(car_file), "--workers", "1")
    two = _json(str(car_file), "--workers", "2")
    assert workers_seen == [1, 2]
    assert len(one["channels"]) == 8 and {c["wheel_position"] for c in one["channels"] if c["orders"]} >= {"1L", "3R"}
    assert two == one  # byte for byte the same document: how it ran is not a setting of what it found
    cfg = tmp_path / "run.toml"
    cfg.write_text("[analysis]\nworkers = 3\n")
    from_file = _json(str(car_file), "--config", str(cfg))
    assert from_file["settings"]["effective_config"].pop("config_file") == str(cfg)  # the one difference
    one["settings"]["effective_config"].pop("config_file")
    assert from_file == one
    assert _json(str(car_file), env={"POLYWHEEL_ANALYSIS__WORKERS": "2"})["channels"] == one["channels"]
    assert _json(str(car_file), "--config", str(cfg), "--workers", "1")["channels"] == one["channels"]  # flag wins
    assert workers_seen == [1, 2, 3, 2, 1]
    assert _json(str(car_file))["channels"] == one["channels"] and workers_seen[-1] == 1  # the default


@pytest.mark.parametrize(
    ("args", "toml", "env", "message"),
    [
        (["--workers", "0"], None, None, "--workers must be an integer >= 1, was 0"),
        (["--workers", "-2"], None, None, "--workers must be an integer >= 1, was -2"),
        (["--workers", "two"], None, None, "--workers must be an integer >= 1, was 'two'"),
        (["--workers", "1.5"], None, None, "--workers must be an integer >= 1, was '1.5'"),
        ([], "[analysis]\nworkers = 0\n", None, "analysis.workers must be an integer >= 1, was 0"),
        ([], "[analysis]\nworkers = 2.0\n", None, "analysis.workers must be an integer, was 2.0"),
        ([], None, {"POLYWHEEL_ANALYSIS__WORKERS": "0"},
         "environment variable POLYWHEEL_ANALYSIS__WORKERS: analysis.workers must be an integer >= 1, was 0"),
        ([], None, {"POLYWHEEL_ANALYSIS__WORKERS": "many"}, "analysis.workers must be an integer, was 'many'"),
    ],
)
def test_a_bad_worker_count_is_exit_2_with_one_line(car_file, workers_seen, tmp_path, args, toml, env, message):
    extra = []
    if toml is not None:
        cfg = tmp_path / "bad.toml"
        cfg.write_text(toml)
        extra = ["--config", str(cfg)]
    out = tmp_path / "f.json"
    res = runner.invoke(app, ["analyze", str(car_file), *args, *extra, "--json", str(out)], env=env)
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.output
    if toml is not None:
        assert f"config file {cfg}" in lines[0]  # names where it was set
    assert workers_seen == [] and not out.exists()  # refused before any work
