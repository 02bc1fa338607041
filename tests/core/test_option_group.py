"""`option_group`: a dataclass's fields as a command's options, where its parameter stands."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
import typer
from typer.testing import CliRunner

from polywheel.cli._common import option_field, option_group


@dataclass(frozen=True)
class _Window:
    days: float = option_field("Days judged.", 30.0, flag="--window-days")
    min_count: int = option_field("Fewest sightings.", 3)
    label: str | None = option_field("A label.")


def _app(seen: list) -> typer.Typer:
    app = typer.Typer(rich_markup_mode=None)

    @app.command()
    @option_group(_Window, "window")
    def main(
        before: str = typer.Option("b", "--before", help="Before the group."),
        *,
        window: _Window,
        after: bool = typer.Option(False, "--after", help="After the group."),
    ) -> None:
        seen.append((before, window, after))

    return app


def test_the_fields_are_options_in_the_parameters_place():
    out = CliRunner().invoke(_app([]), ["--help"], env={"COLUMNS": "200"}).output
    positions = [out.index(flag) for flag in ("--before", "--window-days", "--min-count", "--label", "--after")]
    assert positions == sorted(positions)


def test_the_command_gets_one_instance_with_the_given_values_and_the_defaults():
    seen: list = []
    res = CliRunner().invoke(_app(seen), ["--window-days", "7.5", "--after"])
    assert res.exit_code == 0, res.output
    assert seen == [("b", _Window(days=7.5, min_count=3, label=None), True)]


def test_a_bad_value_is_refused_by_its_flag():
    res = CliRunner().invoke(_app([]), ["--min-count", "many"])
    assert res.exit_code == 2 and "--min-count" in res.output


def test_a_command_without_the_parameter_is_refused():
    def command(before: str = "b") -> None:
        pass

    with pytest.raises(TypeError, match="'window' parameter"):
        option_group(_Window, "window")(command)
