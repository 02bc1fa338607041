"""`polywheel params --template`: every key with unit and source, read back unchanged."""

from __future__ import annotations

import re
from dataclasses import fields

from typer.testing import CliRunner

from polywheel import params
from polywheel.cli import app
from polywheel.cli._params import UNITS

runner = CliRunner()


def test_template_round_trip(tmp_path):
    res = runner.invoke(app, ["params", "--template"])
    assert res.exit_code == 0, res.output
    path = tmp_path / "my-vehicle.toml"
    path.write_text(res.output, encoding="utf-8")
    assert params.load_parameters(path) == params.default_parameters()
    # an edited template is read with the edit
    path.write_text(res.output.replace("wheelset_mass = 1500.0", "wheelset_mass = 1800.0"), encoding="utf-8")
    assert params.load_parameters(path).vehicle.wheelset_mass == 1800.0


def test_every_key_has_unit_and_source():
    text = runner.invoke(app, ["params", "--template"]).output
    lines = text.splitlines()
    for section, cls in params._SECTIONS.items():
        for f in fields(cls):
            assert f"{section}.{f.name}" in UNITS
            i = next(k for k, line in enumerate(lines) if re.match(rf"{f.name} = ", line))
            comment = lines[i - 1]
            assert comment.startswith("# ") and ";" in comment and "no published" not in comment


def test_without_template_is_an_error():
    res = runner.invoke(app, ["params"])
    assert res.exit_code == 2 and "--template" in res.output
