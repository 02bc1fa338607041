"""Small file checks of the fleet: refuse what is not a regular file, quote user data briefly.

# TODO(merge): use polywheel.io.require_regular_file (added on another branch; same behaviour).
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

__all__ = ["require_regular_file", "short_repr", "EXCERPT_CHARS"]

#: Most characters of a file's content (or any user value) quoted in a message that is printed or stored.
EXCERPT_CHARS = 24

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def require_regular_file(path: str | os.PathLike[str], *, what: str = "file") -> Path:
    """``path`` if it is a regular file (after following symlinks); checked without opening it.

    Parameters
    ----------
    path : str or path
        The file.
    what : str
        What the file is, for the message (``"recording"``, ``"catalog"``).

    Returns
    -------
    pathlib.Path
        ``path`` as given.

    Raises
    ------
    FileNotFoundError
        If nothing is there (or a symlink points nowhere).
    ValueError
        If it is a directory, FIFO, device, socket or a symlink loop:
        ``"catalog 'x': is a FIFO, not a regular file"``.
    PermissionError
        If its folder cannot be searched.
    """
    p = Path(path)
    try:
        info = os.stat(p)
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} {str(p)!r}: no such file") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ValueError(f"{what} {str(p)!r}: is a symlink loop, not a regular file") from None
        if isinstance(exc, PermissionError):
            raise PermissionError(f"{what} {str(p)!r}: permission denied") from None
        raise ValueError(f"{what} {str(p)!r}: cannot be read ({exc.strerror})") from None
    if stat.S_ISREG(info.st_mode):
        return p
    kind = next((name for test, name in _KINDS if test(info.st_mode)), "not a plain file")
    raise ValueError(f"{what} {str(p)!r}: is {kind}, not a regular file")


def short_repr(value: object, limit: int = EXCERPT_CHARS) -> str:
    """``repr`` of ``str(value)`` cut to ``limit`` characters of content (``'abc…'``), escapes kept."""
    text = str(value)
    if len(text) <= limit:
        return repr(text)
    return repr(text[:limit]) + "…"
