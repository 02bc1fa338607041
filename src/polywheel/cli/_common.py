"""Helpers shared by the CLI commands: logging, errors, exit codes, output."""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import typer

__all__ = [
    "state",
    "EXIT_OK",
    "EXIT_ERROR",
    "EXIT_BAD_INPUT",
    "EXIT_FAIL_ON",
    "guarded",
    "fail",
    "print_json",
    "OutputWriteError",
    "output_errors",
    "write_json_output",
    "is_polywheel_json",
]

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_BAD_INPUT = 2
EXIT_FAIL_ON = 3

F = TypeVar("F", bound=Callable[..., Any])


@dataclass
class _State:
    verbose: int = 0

    def configure_logging(self) -> None:
        level = logging.WARNING if self.verbose == 0 else logging.INFO if self.verbose == 1 else logging.DEBUG
        root = logging.getLogger("polywheel")
        root.setLevel(level)
        if not root.handlers:
            handler = logging.StreamHandler(sys.stderr)
            handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
            root.addHandler(handler)


state = _State()


def fail(message: str, code: int = EXIT_BAD_INPUT) -> None:
    """Print ``error: message`` to stderr and exit with ``code``."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def guarded(func: F) -> F:
    """Turn bad-input exceptions into a one-line message and exit code 2 (no traceback).

    ``ValueError``, ``ImportError`` (a missing optional extra) and every
    ``OSError`` (a missing file, no permission, disk full, read-only file
    system, a busy mount point) are bad input or set-up; anything else is a
    bug and keeps its traceback. ``-vv`` logs the traceback of those too.
    """
    from polywheel._files import describe_os_error

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except typer.Exit:
            raise
        except (ValueError, OSError, ImportError) as exc:
            if state.verbose >= 2:
                logging.getLogger("polywheel").exception("bad input")
            message = describe_os_error(exc) if isinstance(exc, OSError) else str(exc)
            fail(" ".join(message.split()) or type(exc).__name__, EXIT_BAD_INPUT)
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def print_json(document: Any) -> None:
    """Write one JSON document to stdout."""
    from polywheel._json import dumps

    sys.stdout.write(dumps(document, indent=2) + "\n")
    sys.stdout.flush()


class OutputWriteError(ValueError):
    """Writing an output failed (disk full, read-only file system, ...); nothing half-written is left."""


@contextlib.contextmanager
def output_errors(what: str) -> Iterator[None]:
    """Turn an ``OSError`` while writing ``what`` into an :class:`OutputWriteError` naming it."""
    from polywheel._files import describe_os_error

    try:
        yield
    except (OutputWriteError, IsADirectoryError, FileNotFoundError):
        raise
    except OSError as exc:
        raise OutputWriteError(f"cannot write {what}: {describe_os_error(exc)}") from exc


#: A findings document (``Findings.to_dict``) has these keys; such a file may be replaced.
_FINDINGS_KEYS = frozenset({"channels", "settings", "version"})
_MAX_REPLACED_JSON_BYTES = 64 * 1024 * 1024


def is_polywheel_json(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` holds a JSON document polywheel writes (findings), or is empty."""
    try:
        size = os.path.getsize(path)
        if size == 0:
            return True
        if size > _MAX_REPLACED_JSON_BYTES:
            return False
        with open(path, "rb") as fh:
            doc = json.loads(fh.read())
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and _FINDINGS_KEYS <= set(doc)


def check_json_output(json_out: str, inputs: Iterable[str | os.PathLike[str]], option: str = "--json") -> None:
    """Refuse a ``--json`` path that is an input, or an existing file polywheel did not write.

    An existing file may be replaced when :func:`is_polywheel_json` recognises it
    (:func:`polywheel._files.check_file_replaceable`, the rule every output file follows).

    ``-`` (stdout) and targets that are not regular files (``/dev/stdout``, a FIFO) are always fine;
    a symlink is judged by its target.

    Raises
    ------
    OutputRefusedError
        With the reason.
    """
    from polywheel._files import (
        OutputRefusedError,
        check_file_replaceable,
        check_not_an_input,
        resolve_output,
    )

    if json_out == "-":
        return
    path = Path(json_out)
    check_not_an_input(path, inputs, option)
    target = resolve_output(path)
    if target.is_dir():
        raise OutputRefusedError(f"{option} {json_out}: is a folder; give a file name")
    check_file_replaceable(path, is_polywheel_json)  # before the analysis; atomic_output checks again
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise OutputRefusedError(f"{option} {json_out}: folder {parent} does not exist")


def write_json_output(
    document: Any, json_out: str, inputs: Iterable[str | os.PathLike[str]] = (), option: str = "--json"
) -> None:
    """Write ``document`` as JSON to ``json_out`` (``-``: stdout), atomically, after :func:`check_json_output`.

    Raises
    ------
    OutputRefusedError
        See :func:`check_json_output`.
    OutputWriteError
        If writing fails (disk full ...); an existing file is left as it was.
    """
    from polywheel._files import atomic_output

    check_json_output(json_out, inputs, option)
    with output_errors(f"{option} {json_out}"):
        if json_out == "-":
            print_json(document)
            return
        from polywheel._json import dumps

        text = dumps(document, indent=2) + "\n"
        atomic_output(
            Path(json_out), lambda tmp: tmp.write_text(text, encoding="utf-8"), replaceable=is_polywheel_json
        )
