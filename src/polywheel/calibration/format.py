"""The calibration file: ``polywheel-calibration/1``, a JSON document.

One object with

- ``format``: ``"polywheel-calibration/1"`` (:data:`FORMAT`);
- ``quantity``: what the table holds, in words;
- ``wheel_radius_m``: the rolling radius the table was built for (default 0.46 when absent);
- ``orders`` (integers, increasing) and ``speeds_kmh`` (increasing): the table's rows and columns;
- ``sensitivity_ms2_per_mm``: rows of m/s² of line amplitude per mm of OOR amplitude;
- ``contact_loss_ms2``: rows of the line amplitude (m/s²) where contact loss starts, or ``null``;
- ``metadata``: how it was built (provenance, uncertainty, parameters, cross-talk ratios);
- ``large_amplitude`` (optional, added within ``/1``): the curves past loss of contact
  (:meth:`polywheel.calibration.model.LargeAmplitudeTable.to_dict`);
- ``speed_shape`` (optional, added within ``/1``): how the line per mm bends between the table's
  speeds (``speeds_kmh``, finer, and ``db`` rows; :class:`polywheel.calibration.model.SpeedShape`).
  A file without it is linear between its speeds, as before.

Files written by any earlier polywheel read unchanged: a field added since is optional.
This module holds the document's name, its layout on disk (:func:`dumps`: one line per table
row) and the checked read of a file into a document (:func:`read_document`); the table object
it encodes is :class:`polywheel.calibration.model.Calibration`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from polywheel._files import refuse_oversized, require_input_file
from polywheel._json import loads as json_loads

__all__ = ["FORMAT", "dumps", "read_document"]

#: The document's ``format`` field (the large-amplitude table is an optional field of /1).
FORMAT = "polywheel-calibration/1"


def dumps(obj: Any, indent: int = 0) -> str:
    """JSON with one line per list of numbers (a table row): readable and small.

    Examples
    --------
    >>> print(dumps({"orders": [1, 2], "sensitivity_ms2_per_mm": [[1.5, 2.0], [3.0, 4.0]]}))
    {
     "orders": [1, 2],
     "sensitivity_ms2_per_mm": [
      [1.5, 2.0],
      [3.0, 4.0]
     ]
    }
    """
    pad = " " * (indent + 1)
    if isinstance(obj, dict) and obj:
        items = [f"{pad}{json.dumps(k)}: {dumps(v, indent + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * indent + "}"
    if isinstance(obj, list) and any(isinstance(x, list | dict) for x in obj):
        items = [pad + dumps(v, indent + 1) for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + " " * indent + "]"
    return json.dumps(obj)


#: A calibration file larger than this (bytes) is refused unread (the shipped one is ~0.3 MB).
MAX_CALIBRATION_BYTES = 64 << 20


def read_document(path: str | Path) -> Any:
    """The JSON document of the calibration file at ``path`` (not yet checked to be a calibration).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is not a regular file, not UTF-8 or not JSON (the message names the file).
    """
    path = Path(path)
    require_input_file(path, "calibration file")  # a FIFO would block the read, /dev/zero never end
    # read whole before parsing
    refuse_oversized(path, MAX_CALIBRATION_BYTES, f"{path}", "a calibration file", "not a calibration?")
    try:
        return json_loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not a JSON calibration file ({exc})") from exc
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a JSON calibration file (not UTF-8 text)") from exc
