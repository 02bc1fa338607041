"""Recordings and the files they come from.

:class:`Recording` is the one type that measured files and the simulator both
produce. ``read_recording`` / ``write_recording`` pick a format by suffix;
``load_for_analysis`` reads and checks a recording for an analysis in one call.
"""

from __future__ import annotations

from typing import Any

from polywheel.io.paths import require_regular_file
from polywheel.io.recording import Recording, WheelPosition, parse_wheel_position

__all__ = [
    "Recording",
    "WheelPosition",
    "parse_wheel_position",
    "read_recording",
    "write_recording",
    "load_for_analysis",
    "require_regular_file",
]


def __getattr__(name: str) -> Any:
    # The format readers pull in h5py/scipy; load them only when asked for.
    if name in ("read_recording", "write_recording"):
        from polywheel.io import formats

        return getattr(formats, name)
    if name == "load_for_analysis":
        from polywheel.io import loading

        return loading.load_for_analysis
    raise AttributeError(f"module 'polywheel.io' has no attribute {name!r}")
