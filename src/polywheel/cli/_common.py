"""Helpers shared by the CLI commands: logging, errors, exit codes, output, warnings, reader options."""

from __future__ import annotations

import contextlib
import functools
import inspect
import logging
import os
import re
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, TypeVar, get_type_hints

import typer

from polywheel._json import loads as json_loads

__all__ = [
    "state",
    "EXIT_OK",
    "EXIT_ERROR",
    "EXIT_BAD_INPUT",
    "EXIT_FAIL_ON",
    "guarded",
    "database_error_message",
    "fail",
    "print_json",
    "OutputWriteError",
    "output_errors",
    "write_json_output",
    "is_polywheel_json",
    "read_json_document",
    "cli_message",
    "QUIET_OPTION",
    "FLAT_VEHICLE_OPTION",
    "SPEED_KMH_OPTION",
    "echo_warnings",
    "findings_warning_lines",
    "ReaderFlags",
    "option_field",
    "option_group",
    "with_reader_options",
    "resolve_reader_options",
    "check_reader_options_apply",
    "given_reader_options",
    "missing_extra_hint",
    "reader_went_away",
]

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_BAD_INPUT = 2
EXIT_FAIL_ON = 3

F = TypeVar("F", bound=Callable[..., Any])


@dataclass
class _State:
    verbose: int = 0
    quiet: bool = False  # -q/--quiet: no warnings on stderr (JSON and reports keep them)
    #: channel names too long to print whole (the terminal shows them cut, polywheel._names)
    long_names: tuple[str, ...] = ()

    def remember_names(self, names: Iterable[str]) -> None:
        """Channel names the terminal lines show cut (those over ``MAX_SHOWN_NAME`` characters)."""
        from polywheel._names import MAX_SHOWN_NAME

        found = {str(n) for n in names if len(str(n)) > MAX_SHOWN_NAME}
        self.long_names = tuple(sorted(set(self.long_names) | found, key=len, reverse=True))

    def shorten(self, text: str) -> str:
        """``text`` with every remembered long name cut (:func:`polywheel._names.short_name`)."""
        from polywheel._names import short_name, shown_name

        for name in self.long_names:
            if name in text:
                text = text.replace(repr(name), shown_name(name)).replace(name, short_name(name))
        return text

    def configure_logging(self) -> None:
        level = logging.WARNING if self.verbose == 0 else logging.INFO if self.verbose == 1 else logging.DEBUG
        if self.quiet and self.verbose == 0:
            level = logging.ERROR
        root = logging.getLogger("polywheel")
        root.setLevel(level)
        if not root.handlers:
            handler = logging.StreamHandler(sys.stderr)
            handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
            root.addHandler(handler)


state = _State()


def fail(message: str, code: int = EXIT_BAD_INPUT) -> None:
    """Print ``error: message`` to stderr and exit with ``code``."""
    typer.echo(f"error: {state.shorten(message)}", err=True)
    raise typer.Exit(code)


#: Library option names (``read_recording(scale=...)``) -> the command-line flag that gives them.
OPTION_FLAGS: dict[str, str] = {
    "scale": "--scale",
    "decimal": "--decimal",
    "delimiter": "--delimiter",
    "format": "--format",
    "group": "--group",
    "variable": "--variable",
    "time_units": "--time-units",
    "time_column": "--time-column",
    "speed_units": "--speed-units",
    "units": "--units",
    "fs": "--fs",
    "speed_kmh": "--speed-kmh",
    "channel_map": "--channel-map",
}
# "give scale= (...)", "decimal=','", "units='g'"; not "fs=5000" (a value) nor "fs= / --fs"
_OPTION_IN_TEXT = re.compile(r"(?<![\w-])(" + "|".join(OPTION_FLAGS) + r")=(?![\d.+-])(?!\s*/)")
# "speed_kmh=83.333 overrides the file's speed": a value given, said as the flag that gave it
_VALUE_GIVEN = re.compile(r"(?<![\w-])(" + "|".join(OPTION_FLAGS) + r")=([-+]?[\d.]+(?:[eE][-+]?\d+)?)(?= (?:overrides|given))")
# "give one (fs= / --fs)", "time_column='Zeit' / --time-column Zeit": the keyword half goes, the flag stays
_KEYWORD_THEN_FLAG = re.compile(
    r"(?<![\w-])(?:" + "|".join(OPTION_FLAGS) + r")=(?:'[^']*'|\"[^\"]*\"|[^\s/;,()]*)\s*/\s*(?=--)"
)


def cli_message(text: str) -> str:
    """``text`` with the library's option names (``scale=``) as the CLI flags (``--scale``).

    The library's messages name its keyword options; on the command line the
    user gives flags, so every message the CLI prints says the flag.
    """

    def flag(match: re.Match[str]) -> str:
        rest = text[match.end() : match.end() + 1]
        return OPTION_FLAGS[match.group(1)] + (" " if rest and (rest.isalnum() or rest in "'\"") else "")

    text = _KEYWORD_THEN_FLAG.sub("", text)
    text = _VALUE_GIVEN.sub(lambda m: f"{OPTION_FLAGS[m.group(1)]} {m.group(2)}", text)
    return _OPTION_IN_TEXT.sub(flag, text)


def _set_quiet(value: bool) -> None:
    if value:
        state.quiet = True
        state.configure_logging()


#: ``-q/--quiet`` for a command (also accepted before the command: ``polywheel -q analyze``).
QUIET_OPTION: Any = typer.Option(
    False,
    "-q",
    "--quiet",
    callback=_set_quiet,
    expose_value=False,
    is_eager=True,
    help="No warnings on stderr (JSON output and reports still hold them).",
)


#: ``--flat-vehicle FILE`` of ``analyze`` and ``fleet analyze``: one option, one help text (each
#: command reads the file into a :class:`polywheel.detect.flat_sizing.FlatVehicle`).
FLAT_VEHICLE_OPTION: Any = typer.Option(
    None, "--flat-vehicle", metavar="FILE",
    help="The vehicle and track wheel flats are sized for: a JSON object of unsprung_mass_kg, "
         "contact_stiffness_n_per_m, static_wheel_load_n, rail_ei_n_m2, rail_mass_kg_per_m, "
         "pad_stiffness_n_per_m, pad_damping_n_s_per_m, fastener_spacing_m, slab_mass_kg_per_m, "
         "slab_stiffness_n_per_m2, slab_damping_n_s_per_m2 (keys not given: the project's default "
         "vehicle); default: the project's default vehicle.",
)


#: ``--speed-kmh`` of ``analyze`` and ``fleet analyze``: the speed of a recording that has none.
SPEED_KMH_OPTION: Any = typer.Option(
    None, "--speed-kmh", help="Constant train speed (km/h) for records without a speed column."
)


def findings_warning_lines(findings: Any) -> list[str]:
    """The warnings of a :class:`~polywheel.detect.Findings`, one line each, grouped per channel.

    The recording's own warnings come first, then each channel's in channel order as
    ``<channel>: <warning>``; a warning that several channels share is one line naming
    them all (``axlebox_1L, axlebox_1R: ...``). Repeats are dropped, and so is a
    channel's copy of one of the recording's warnings (one fact, one line).
    """
    lines: list[str] = []
    for text in findings.warnings:
        line = " ".join(str(text).split())
        if line not in lines:
            lines.append(line)
    shared: dict[str, list[str]] = {}
    for ch in findings.channels:
        for text in ch.warnings:
            line = " ".join(str(text).split())
            if line in lines:
                continue  # the recording's own warning, already said once
            names = shared.setdefault(line, [])
            if ch.channel not in names:
                names.append(ch.channel)
    by_channel: dict[str, list[str]] = {}
    for text, names in shared.items():
        by_channel.setdefault(", ".join(names), []).append(text)
    for who, texts in by_channel.items():
        lines.extend(f"{who}: {text}" for text in texts)
    return lines


def echo_warnings(lines: Iterable[str]) -> None:
    """Print ``warning: <line>`` for each line on stderr, unless ``-q/--quiet``."""
    if state.quiet:
        return
    for line in lines:
        typer.echo(f"warning: {state.shorten(cli_message(line))}", err=True)


def option_field(help: str, default: Any = None, *, flag: str | None = None) -> Any:
    """A field of an option group (:func:`option_group`).

    ``help`` is its option's help, ``default`` its default, ``flag`` its flag where that is not
    :func:`flag_of` the field's name.
    """
    return field(default=default, metadata={"help": help, "flag": flag})


@dataclass(frozen=True)
class ReaderFlags:
    """The reader options given on the command line (``None``: not given).

    Each is also an ``[io]`` setting (:data:`polywheel.io.loading.IO_SETTINGS`):
    :meth:`as_io_flags` gives them as ``load_config`` flags, so that a flag beats
    the file and the environment and its source is recorded. The fields are the
    options :func:`with_reader_options` gives a command (an :func:`option_group`).
    """

    format: str | None = option_field("Read the file as this format (csv, tsv, h5, mat, tdms, wav, parquet) whatever its suffix.")
    fs: float | None = option_field("Sampling rate in Hz, for files without a time column or rate attribute.")
    units: str | None = option_field("Acceleration units of the channels when the file does not say: m/s^2, g or mg.")
    speed_units: str | None = option_field("Unit of the file's speed column when its name does not say: km/h, m/s or mph.")
    scale: float | None = option_field("Multiply the raw values by this (WAV: the full-scale value; ADC counts: one count) in --units.")
    time_units: str | None = option_field("Unit of the file's time stamps (s, ms, us, ns) when it does not say.")
    time_column: str | None = option_field("The column holding the time stamps when its name does not say "
                                           "(e.g. Zeit; names polywheel knows: time, t, time_s, time_ms, timestamp ...).")
    decimal: str | None = option_field("Decimal mark of a CSV/TSV file: '.' or ',' (a ',' needs a ';' or tab delimiter).")
    delimiter: str | None = option_field("Field delimiter of a CSV/TSV file (default: sniffed, or an Excel sep= line).")
    group: str | None = option_field("HDF5 group or TDMS group holding the channels.")
    variable: str | None = option_field("MAT-file struct variable holding the channels.")

    def as_io_flags(self) -> dict[str, Any]:
        """``{"io.<setting>": value}`` for the flags given."""
        return {f"io.{f.name}": getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None}


def option_group(group: type, parameter: str, *, panel: str | None = None) -> Callable[[F], F]:
    """A decorator giving a command the fields of the dataclass ``group`` as options.

    They stand in place of the command's keyword-only parameter ``parameter``, and the command
    is called with them as one ``group`` there.

    A field's option has the field's default, its ``metadata["help"]`` and as flag its
    ``metadata["flag"]`` or else :func:`flag_of` its name (fields made by :func:`option_field`);
    ``panel`` is the options' ``rich_help_panel``. They stand where ``parameter`` stands, so
    ``--help`` lists them in that place.
    """
    group_fields = fields(group)
    kinds = get_type_hints(group)

    def decorate(func: F) -> F:
        sig = inspect.signature(func)
        if parameter not in sig.parameters:
            raise TypeError(f"{func.__name__} needs a '{parameter}' parameter for its {group.__name__} options")

        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            given = {f.name: kwargs.pop(f.name) for f in group_fields if f.name in kwargs}
            return func(*args, **{parameter: group(**given)}, **kwargs)

        options = [
            inspect.Parameter(
                f.name,
                inspect.Parameter.KEYWORD_ONLY,
                default=typer.Option(
                    f.default, f.metadata["flag"] or flag_of(f.name), help=f.metadata["help"], rich_help_panel=panel
                ),
                annotation=kinds[f.name],
            )
            for f in group_fields
        ]
        params: list[inspect.Parameter] = []
        for p in sig.parameters.values():
            params += options if p.name == parameter else [p]
        annotations = {k: v for k, v in getattr(func, "__annotations__", {}).items() if k != parameter}
        annotations.update({f.name: kinds[f.name] for f in group_fields})
        wrapper.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
        wrapper.__annotations__ = annotations
        return wrapper  # type: ignore[return-value]

    return decorate


def with_reader_options(func: F) -> F:
    """Give a command every reader flag (``--format --fs --units --speed-units --scale --time-units
    --decimal --delimiter --group --variable``) as one :class:`ReaderFlags` argument.

    The command declares a parameter ``reader: ReaderFlags`` (no default needed) and
    is decorated with ``@with_reader_options`` below ``@guarded``::

        @app.command("calibrate")
        @guarded
        @with_reader_options
        def calibrate_command(..., reader: ReaderFlags) -> None:
            io = resolve_reader_options(config, reader)   # [io] < environment < flags

    """
    return option_group(ReaderFlags, "reader", panel="Reading the file")(func)


def resolve_reader_options(
    config: Path | None, reader: ReaderFlags, *, path_hint: str | None = None
) -> tuple[dict[str, Any], Any]:
    """The reader options of a command: ``[io]`` defaults < file < ``POLYWHEEL_IO__*`` < flags.

    Returns
    -------
    (dict, EffectiveConfig)
        Options for :func:`polywheel.io.read_recording` (unset ones left out) and the settings read.

    Raises
    ------
    ValueError
        A bad config file or ``[io]`` value (the message names it and where it came from).
    """
    from polywheel.config import load_config
    from polywheel.io.loading import read_options_from_settings

    eff = load_config(config, flags=reader.as_io_flags())
    return read_options_from_settings(eff.section("io"), eff.sources), eff


def given_reader_options(effective: Any) -> dict[str, Any]:
    """The reader options of the ``[io]`` settings that were set (file, environment or flag).

    Defaults are left out, so that a batch's settings (and their hash) stay as they were
    for a user who sets none.
    """
    from polywheel.io.loading import read_options_from_settings

    io = {k: v for k, v in effective.section("io").items() if effective.sources.get(f"io.{k}") != "default"}
    return read_options_from_settings(io, effective.sources)


def flag_of(option: str) -> str:
    """The CLI flag of a library option name (``"group"`` -> ``"--group"``)."""
    return OPTION_FLAGS.get(option, "--" + option.replace("_", "-"))


def check_reader_options_apply(path: Path, options: Mapping[str, Any], sources: Mapping[str, str]) -> dict[str, Any]:
    """The options that ``path``'s reader takes; a flag for another format is refused.

    A format-only setting from a config file or the environment (``[io] decimal``)
    applies to the files of that format and is left out for others.

    Raises
    ------
    ValueError
        A flag that the file's format does not take (``--group`` for a CSV file).
    """
    from polywheel.io.loading import IO_SETTINGS, format_of_option, reader_options_for

    kept, left_out = reader_options_for(path, options)
    setting = {option: key for key, option in IO_SETTINGS.items()}
    for name in left_out:
        if sources.get(f"io.{setting[name]}") == "flag":
            raise ValueError(
                f"{flag_of(name)} applies to {format_of_option(name)} files, not to {path.name}"
            )
    return kept


#: Exit code when the reader of stdout went away (``| head -1``): 128 + SIGPIPE, as a shell reports it.
EXIT_BROKEN_PIPE = 141


def reader_went_away() -> None:
    """Exit quietly because stdout's reader closed the pipe (``polywheel analyze ... | head -1``).

    stdout is pointed at the null device first, so that Python's flush at exit
    does not report the broken pipe a second time.
    """
    silence_stdout()
    raise typer.Exit(EXIT_BROKEN_PIPE)


def silence_stdout() -> None:
    """Point stdout at the null device (its reader closed the pipe; nothing more can reach it)."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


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
        except BrokenPipeError:
            reader_went_away()
        except (ValueError, OSError, ImportError) as exc:
            if state.verbose >= 2:
                logging.getLogger("polywheel").exception("bad input")
            message = describe_os_error(exc) if isinstance(exc, OSError) else str(exc)
            if isinstance(exc, ImportError):
                message += missing_extra_hint(exc)
            fail(cli_message(" ".join(message.split())) or type(exc).__name__, EXIT_BAD_INPUT)
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None
        except Exception as exc:
            db_message = database_error_message(exc)
            if db_message is None:
                raise
            if state.verbose >= 2:
                logging.getLogger("polywheel").exception("store error")
            fail(cli_message(db_message), EXIT_BAD_INPUT)

    return wrapper  # type: ignore[return-value]


#: What the database says (lower case) -> what the user can do about it.
_DATABASE_HINTS = (
    ("disk is full", "free some space"),
    ("disk i/o error", "the disk may be full, or the store's file larger than this process may write"),
    ("readonly database", "the store's file or folder is read-only"),
    ("database is locked", "another process holds the store; try again when it is done"),
    ("unable to open database file", "the store's folder is not writable or does not exist"),
)


def database_error_message(exc: BaseException) -> str | None:
    """One line for the store's database failing (disk full, I/O error, server gone), else ``None``.

    Only SQLAlchemy's ``OperationalError`` (the environment failed: SQLite's
    "database or disk is full", a lost server connection): anything else
    from the database is a bug and keeps its traceback. Each store write is one
    transaction, so what was stored before the error is kept.
    """
    sa_exc = sys.modules.get("sqlalchemy.exc")
    if sa_exc is None or not isinstance(exc, sa_exc.OperationalError):
        return None
    orig = getattr(exc, "orig", None) or exc
    text = " ".join(str(orig).split()) or type(orig).__name__
    hint = next((h for fragment, h in _DATABASE_HINTS if fragment in text.lower()), None)
    return (
        f"store: the database failed: {text}" + (f" ({hint})" if hint else "")
        + "; what was stored before is kept"
    )


#: Optional packages -> the extra of pyproject.toml that installs them.
EXTRA_OF_PACKAGE: dict[str, str] = {
    "sqlalchemy": "fleet",
    "dask": "fleet",
    "distributed": "fleet",
    "psycopg": "fleet",
    "fastapi": "web",
    "uvicorn": "web",
    "plotly": "web",
    "jinja2": "web",
    "httpx": "web",
    "pyarrow": "formats",
    "nptdms": "formats",
}


def missing_extra_hint(exc: ImportError) -> str:
    """``"; install the fleet extra: pip install 'polywheel[fleet]'"`` for a missing optional package.

    Empty when the missing module is not one of an extra's (or the message already says the extra).
    """
    name = (getattr(exc, "name", None) or "").split(".")[0].lower()
    extra = EXTRA_OF_PACKAGE.get(name)
    if extra is None or f"polywheel[{extra}]" in str(exc):
        return ""
    return f"; install the {extra} extra: pip install 'polywheel[{extra}]'"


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
#: Largest JSON file read to recognise it as one polywheel wrote (a large-amplitude calibration is a few MB).
_MAX_RECOGNISED_JSON_BYTES = 64 * 1024 * 1024


def read_json_document(path: str | os.PathLike[str]) -> Any:
    """The JSON document in ``path``, read to recognise a file polywheel wrote.

    Raises
    ------
    ValueError
        If the file cannot be read, is larger than 64 MiB or is not JSON.
    """
    try:
        size = os.path.getsize(path)
        if size > _MAX_RECOGNISED_JSON_BYTES:
            raise ValueError(f"{path}: {size} bytes, more than are read to recognise a file")
        with open(path, "rb") as fh:
            return json_loads(fh.read())
    except OSError as exc:
        raise ValueError(f"{path}: {exc}") from exc


def is_polywheel_json(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` holds a JSON document polywheel writes (findings), or is empty."""
    try:
        if os.path.getsize(path) == 0:
            return True
        doc = read_json_document(path)
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and _FINDINGS_KEYS <= set(doc)


def check_json_output(
    json_out: str, inputs: Iterable[str | os.PathLike[str]], option: str = "--json",
    replaceable: Callable[[Path], bool] | None = None,
) -> None:
    """Refuse a ``--json`` path that is an input, or an existing file polywheel did not write.

    An existing file may be replaced when ``replaceable`` (default :func:`is_polywheel_json`,
    findings) recognises it (:func:`polywheel._files.check_file_replaceable`, the rule every
    output file follows).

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
    check_file_replaceable(path, replaceable or is_polywheel_json)  # before the analysis; atomic_output checks again
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise OutputRefusedError(f"{option} {json_out}: folder {parent} does not exist")


def write_json_output(
    document: Any, json_out: str, inputs: Iterable[str | os.PathLike[str]] = (), option: str = "--json",
    replaceable: Callable[[Path], bool] | None = None,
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

    check_json_output(json_out, inputs, option, replaceable)
    with output_errors(f"{option} {json_out}"):
        if json_out == "-":
            print_json(document)
            return
        from polywheel._json import dumps

        text = dumps(document, indent=2) + "\n"
        atomic_output(
            Path(json_out), lambda tmp: tmp.write_text(text, encoding="utf-8"),
            replaceable=replaceable or is_polywheel_json,
        )
