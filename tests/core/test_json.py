"""polywheel._json: one encoding for numpy values, paths, dataclasses and non-finite floats."""

from __future__ import annotations

import json
import math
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
