"""One JSON encoding for everything polywheel writes (results, reports, records).

:func:`to_jsonable` turns a value into plain JSON types; :func:`dumps` writes it.

- NumPy scalars become Python numbers, NumPy arrays nested lists.
- ``pathlib`` paths become strings; sets and tuples lists; mapping keys strings.
- Dataclass instances become dicts: their ``to_dict()`` if they have one
  (the object's own record), otherwise their fields.
- **Non-finite floats (NaN, ±inf) become ``null``.** JSON has no NaN; the
  ``NaN`` token that :func:`json.dumps` writes by default is refused by strict
  parsers (browsers' ``JSON.parse``, ``jq``), and a made-up string would be
  read back as text. ``null`` reads back as ``None``: "no value".
- Anything else raises ``TypeError`` naming the type, instead of being written
  as its ``str()`` (which would read back as something it is not).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "dumps"]


def to_jsonable(value: Any) -> Any:
    """A copy of ``value`` made of ``dict``, ``list``, ``str``, ``int``, ``float``, ``bool`` and ``None``.

    Raises
    ------
    TypeError
        For a value of a type with no JSON form (the message names the type).

    Examples
    --------
    >>> to_jsonable({"a": np.float64(1.5), 2: np.array([1.0, np.nan]), "p": PurePath("x/y")})
    {'a': 1.5, '2': [1.0, None], 'p': 'x/y'}
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, int):
        return value
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        items = sorted(value, key=repr) if isinstance(value, set | frozenset) else value
        return [to_jsonable(v) for v in items]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        to_dict = getattr(value, "to_dict", None)
        if callable(to_dict):
            return to_jsonable(to_dict())
        return to_jsonable({f.name: getattr(value, f.name) for f in dataclasses.fields(value)})
    raise TypeError(f"cannot write {type(value).__name__} as JSON: {value!r:.80}")


def dumps(value: Any, **kwargs: Any) -> str:
    """``json.dumps(to_jsonable(value), allow_nan=False, **kwargs)``: strict JSON text.

    Raises
    ------
    TypeError
        For a value with no JSON form (see :func:`to_jsonable`).
    """
    kwargs.setdefault("allow_nan", False)
    return json.dumps(to_jsonable(value), **kwargs)
