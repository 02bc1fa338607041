"""Numbers and tables as the reproduction report writes them (shared by ``report`` and ``explain``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["format_number", "markdown_table"]


def format_number(v: Any, digits: int = 3) -> str:
    """A table cell: ``digits`` significant digits, whole numbers from 100 up, ``–`` for none / NaN.

    Booleans read ``yes`` / ``no``; integers are written in full.

    Examples
    --------
    >>> format_number(0.012345), format_number(1234.4), format_number(float("nan")), format_number(True)
    ('0.0123', '1234', '–', 'yes')
    """
    if v is None:
        return "–"
    if isinstance(v, bool | np.bool_):
        return "yes" if v else "no"
    if isinstance(v, int | np.integer):
        return str(int(v))
    v = float(v)
    if not math.isfinite(v):
        return "–"
    if abs(v) >= 100:
        return f"{v:.0f}"
    return f"{v:.{digits}g}"


def markdown_table(header: list[str], rows: list[list[Any]]) -> str:
    """A GitHub-flavoured Markdown table (values formatted with 3 significant digits)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(v if isinstance(v, str) else format_number(v) for v in row) + " |")
    return "\n".join(lines)
