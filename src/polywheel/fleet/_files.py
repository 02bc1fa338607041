"""Small file helpers of the fleet: the io's regular-file check, user data quoted briefly."""

from __future__ import annotations

from polywheel.io.paths import require_regular_file

__all__ = ["require_regular_file", "short_repr", "EXCERPT_CHARS"]

#: Most characters of a file's content (or any user value) quoted in a message that is printed or stored.
EXCERPT_CHARS = 24


def short_repr(value: object, limit: int = EXCERPT_CHARS) -> str:
    """``repr`` of ``str(value)`` cut to ``limit`` characters of content (``'abc…'``), escapes kept."""
    text = str(value)
    if len(text) <= limit:
        return repr(text)
    return repr(text[:limit]) + "…"
