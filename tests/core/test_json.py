"""polywheel._json: one encoding for numpy values, paths, dataclasses and non-finite floats."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from polywheel._json import dumps, to_jsonable


@dataclass(frozen=True)
class _Plain:
    x: float
    where: Path


@dataclass(frozen=True)
class _OwnRecord:
    x: float

    def to_dict(self) -> dict[str, float]:
        return {"x_mm": self.x * 1e3}


def test_numpy_values_become_python_values():
    out = to_jsonable({"i": np.int64(3), "f": np.float32(0.5), "b": np.bool_(True), "a": np.arange(3)})
    assert out == {"i": 3, "f": 0.5, "b": True, "a": [0, 1, 2]}
    assert type(out["i"]) is int and type(out["b"]) is bool and type(out["a"][0]) is int


def test_non_finite_floats_are_null_everywhere():
    text = dumps({"nan": float("nan"), "arr": np.array([1.0, np.inf, -np.inf]), "np": np.float64("nan")})
    assert json.loads(text) == {"nan": None, "arr": [1.0, None, None], "np": None}
    assert "NaN" not in text and "Infinity" not in text


def test_paths_keys_tuples_sets():
    out = to_jsonable({1: (Path("a") / "b.csv", {"z", "y"})})
    assert out == {"1": [str(Path("a") / "b.csv"), ["y", "z"]]}


def test_dataclasses_use_their_own_record_when_they_have_one():
    assert to_jsonable(_Plain(x=2.0, where=Path("f"))) == {"x": 2.0, "where": "f"}
    assert to_jsonable([_OwnRecord(x=0.02)]) == [{"x_mm": pytest.approx(20.0)}]


def test_unknown_types_are_refused_not_stringified():
    with pytest.raises(TypeError, match="cannot write object as JSON"):
        dumps({"x": object()})
    with pytest.raises(TypeError, match="complex"):
        to_jsonable(1j)


def test_round_trip_of_finite_values_is_exact():
    values = {"a": [0.1, 1e-300, -2.5e12], "s": "ü \"q\"", "n": None}
    back = json.loads(dumps(values))
    assert back == values and all(math.isfinite(v) for v in back["a"])


def test_non_finite_kept_on_request_so_that_a_strict_writer_refuses_it():
    assert math.isnan(to_jsonable({"x": np.float64("nan")}, non_finite="keep")["x"])
    with pytest.raises(ValueError, match="non_finite"):
        to_jsonable(1.0, non_finite="drop")


def test_default_hook_comes_before_paths_and_dataclasses():
    def as_text(value):
        return "x" if isinstance(value, _Plain) else NotImplemented

    out = to_jsonable([_Plain(1.0, Path("p")), Path("q"), _OwnRecord(0.001)], default=as_text)
    assert out == ["x", "q", {"x_mm": pytest.approx(1.0)}]
    with pytest.raises(TypeError, match="complex"):
        to_jsonable(1j, default=as_text)  # NotImplemented: refused as without a hook


def test_recording_metadata_keeps_its_text_forms_and_refuses_nan():
    from polywheel.io.formats._common import dumps as record_dumps
    from polywheel.io.formats._common import json_safe
    from polywheel.io.recording import WheelPosition

    assert json_safe({"raw": b"caf\xc3\xa9", "pos": WheelPosition(2, "L"), "n": np.int16(4)}) == {
        "raw": "café",
        "pos": "2L",
        "n": 4,
    }
    with pytest.raises(ValueError, match="Out of range float"):
        record_dumps({"bad": float("nan")})  # a record that must read back exactly


def _refuse_constant(token):
    raise ValueError(f"not strict JSON: {token}")


def test_cli_json_output_is_strict_json(tmp_path, capsys):
    """``--json FILE`` and ``--json -``: NaN as null, readable by json.loads(strict) and jq."""
    from polywheel.cli._common import write_json_output

    document = {"speed_kmh": np.float64("nan"), "orders": [{"roughness_db": -np.inf, "order": np.int64(3)}]}
    write_json_output(document, str(tmp_path / "out.json"))
    text = (tmp_path / "out.json").read_text(encoding="utf-8")
    write_json_output(document, "-")
    assert capsys.readouterr().out == text
    expected = {"speed_kmh": None, "orders": [{"roughness_db": None, "order": 3}]}
    assert json.loads(text, parse_constant=_refuse_constant) == expected
    if shutil.which("jq"):
        jq = subprocess.run(["jq", "-c", "."], input=text, capture_output=True, text=True, check=False)
        assert jq.returncode == 0, jq.stderr
        assert json.loads(jq.stdout) == expected
