"""`polywheel fleet ...`: batch analysis of many recordings and the per-wheel history.

- ``fleet analyze PATH...``: discover, group into car runs, analyse on a process pool or Dask, store
- ``fleet history WHEEL``: one wheel's amplitude over time, growth rate, forecast
- ``fleet status``: every wheel ranked for re-profiling
- ``fleet calibrate``: a vehicle's calibration from workshop measurements, joined with the store;
  the stored amplitudes of its trains re-read with it
- ``fleet simulate-fleet``: a synthetic fleet with known growth rates

The store is ``--store URL`` (``sqlite:///file.db``, ``postgresql://...`` or a
file path), else ``$POLYWHEEL_STORE``, else ``polywheel_fleet.db`` here.
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from polywheel._files import require_input_file
from polywheel.cli._common import (
    EXIT_ERROR,
    FLAT_VEHICLE_OPTION,
    QUIET_OPTION,
    SPEED_KMH_OPTION,
    ReaderFlags,
    echo_warnings,
    fail,
    flag_of,
    given_reader_options,
    guarded,
    option_field,
    option_group,
    print_json,
    state,
    with_reader_options,
)
from polywheel.cli._fleet_make import (  # noqa: E402 - the command group's other commands
    DEFAULT_STORE,
    JSON_DOCUMENT_OPTION,
    SEVERITY_OPTION,
    STORE_OPTION,
    THRESHOLD_DB_OPTION,
    _store_target,
    fleet_calibrate_command,
    fleet_simulate_command,
)

if TYPE_CHECKING:
    from polywheel.fleet.history import WheelHistory

__all__ = ["fleet_app", "register", "DEFAULT_STORE"]

fleet_app = typer.Typer(
    help="Batch analysis of many recordings and per-wheel history.",
    no_args_is_help=True,
    rich_markup_mode=None,  # plain help: "[env POLYWHEEL_STORE]" stays as written
)

def _echo_notes(store: Any) -> None:
    """Print a read-only store's notes (results it cannot show) as warnings on stderr."""
    for note in getattr(store, "notes", ()):
        typer.echo(f"warning: {note}", err=True)


#: The ``[fleet]`` settings of a config file (``POLYWHEEL_FLEET__<KEY>`` variables).
FLEET_DEFAULTS: dict[str, Any] = {"group_tolerance_s": 60.0}


def _load_fleet_config(
    path: Path | None, calibration: Path | None, group_tolerance: float | None, reader: ReaderFlags
) -> tuple[Any, Any]:
    """``(AnalysisConfig, EffectiveConfig)`` of ``fleet analyze``: the config file read once.

    The ``[analysis]``, ``[io]`` and ``[fleet]`` tables come from one
    :func:`polywheel.cli._analyze.load_analysis_config` (flat or nested keys;
    ``POLYWHEEL_CONFIG`` names the file when ``--config`` is not given): defaults < file <
    environment < ``--calibration``, ``--group-tolerance`` and the reader flags.
    """
    from polywheel.cli._analyze import analysis_workers, load_analysis_config

    overrides = None if calibration is None else {"calibration": str(calibration.resolve())}
    flags = {} if group_tolerance is None else {"fleet.group_tolerance_s": float(group_tolerance)}
    cfg, effective = load_analysis_config(path, overrides, reader.as_io_flags(), sections={"fleet": FLEET_DEFAULTS},
                                          flags=flags)
    analysis_workers(effective)  # not used here, but a bad value is refused as `analyze` refuses it
    return cfg, effective


def _group_tolerance(eff: Any, flag: float | None) -> float:
    """The car-run grouping tolerance (s): default < ``[fleet] group_tolerance_s`` < environment < flag.

    Raises
    ------
    ValueError
        If it is not a number >= 0 (the message names where it came from).
    """
    from polywheel.fleet.runs import check_tolerance

    value = eff.section("fleet")["group_tolerance_s"]
    try:
        return check_tolerance(value)
    except ValueError as exc:
        where = "--group-tolerance" if flag is not None else eff.sources.get("fleet.group_tolerance_s")
        raise ValueError(f"{where}: {exc}") from None


def _read_options_setting(eff: Any) -> dict[str, Any]:
    """``{"read_options": {...}}`` from ``[io]`` and the reader flags, or ``{}`` when none is set.

    Format-only options (``--decimal`` for CSV, ``--group`` for HDF5/TDMS) apply to
    the files of those formats (:func:`polywheel.io.loading.reader_options_for`).
    """
    options = given_reader_options(eff)
    return {"read_options": options} if options else {}


class _Progress:
    """A rich progress bar on stderr with done / skipped / failed counts (terminals only)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.enabled = enabled
        self._progress: Any = None
        if enabled:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeRemainingColumn,
            )

            self._progress = Progress(
                TextColumn("[bold]fleet analyze"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[counts]}"),
                TimeRemainingColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            self._task = self._progress.add_task("analyse", total=total, counts="")
            self._progress.start()

    def __call__(self, event: Any) -> None:
        if not self.enabled:
            return
        s = event.summary
        counts = f"done {s.done} · skipped {s.skipped} · failed {s.failed}"
        self._progress.update(self._task, completed=s.done + s.skipped + s.failed, counts=counts)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()


class _WarningsSeen:
    """The warnings of each recording analysed now, from the batch's events (for the summary)."""

    _CHANNEL = re.compile(r"^(?:[\w.-]+: |channel '[^']*': )+")
    _NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")

    def __init__(self) -> None:
        self.by_source: dict[str, list[str]] = {}

    def __call__(self, event: Any) -> None:
        record = event.record or {}
        if event.kind == "done" and record.get("warnings"):
            self.by_source[str(event.source)] = [str(w) for w in record["warnings"]]

    def summary_lines(self, limit: int = 10) -> list[str]:
        """A few lines however many recordings: warnings grouped by kind, counted.

        A kind is the message without its recording and channel and with its numbers
        left out; each shows one example and how many recordings have it.
        """
        if not self.by_source:
            return []
        kinds: dict[str, tuple[str, set[str], set[str], list[int]]] = {}
        total = 0
        for source, warnings in self.by_source.items():
            for text in warnings:
                total += 1
                message = self._CHANNEL.sub("", text.replace(f"{source}: ", ""))
                example, sources, texts, count = kinds.setdefault(
                    self._NUMBER.sub("#", message), (message, set(), set(), [0])
                )
                sources.add(source)
                texts.add(message)
                count[0] += 1
        lines = [f"{total} warning(s) in {len(self.by_source)} recording(s), by kind:"]
        ranked = sorted(kinds.values(), key=lambda k: -k[3][0])
        for example, sources, texts, count in ranked[:limit]:
            varies = ", values vary" if len(texts) > 1 else ""
            lines.append(
                f"  {count[0]} x {example} ({len(sources)} recording(s){varies}; e.g. {min(sources)})"
            )
        if len(ranked) > limit:
            lines.append(f"  ... and {len(ranked) - limit} more kind(s)")
        return lines


@dataclass(frozen=True)
class PlaceRuleOptions:
    """The place-rule options of ``fleet analyze`` (an option group).

    The fields are :func:`polywheel.fleet.track_place.track_place_verdicts`' keywords.
    """

    window_days: float = option_field(
        "Place rule: judge the runs of this many days before the latest (runs need a section).", 30.0,
        flag="--track-window-days",
    )
    min_wheels: int = option_field(
        "Place rule: fewest wheels showing a line at one section only.", 3, flag="--track-min-wheels"
    )
    min_trains: int = option_field("Place rule: ... of at least this many trains.", 2, flag="--track-min-trains")


@fleet_app.command("analyze")
@guarded
@option_group(PlaceRuleOptions, "place_rule")
@with_reader_options
def fleet_analyze_command(
    paths: list[str] = typer.Argument(
        ..., help="Recording files, directories, glob patterns or catalog CSVs."
    ),
    glob: str | None = typer.Option(
        None, "--glob", help="Pattern used inside directories, e.g. '**/*.h5'."
    ),
    engine: str = typer.Option("local", "--engine", help="local (process pool) or dask."),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        help="Dask scheduler address (tcp://host:8786); default a LocalCluster.",
    ),
    workers: int | None = typer.Option(
        None,
        "--workers",
        help="Worker processes, each analysing one car run at a time (default: all cores); the channels "
        "of a run go one after the other (analyze's per-channel --workers and [analysis] workers are not used here).",
    ),
    store: str | None = STORE_OPTION,
    retries: int = typer.Option(
        2, "--retries", help="Extra attempts for a task whose worker failed."
    ),
    retry_failed: bool = typer.Option(
        False,
        "--retry-failed",
        help="Analyse again recordings stored as failed with these settings.",
    ),
    config: Path | None = typer.Option(
        None,
        "--config",
        help="TOML file with an [analysis] table [env POLYWHEEL_CONFIG; POLYWHEEL_ANALYSIS__<KEY> override it].",
    ),
    allow_outside: bool = typer.Option(
        False,
        "--allow-outside",
        help="Accept catalog entries outside the catalog's folder (refused by default).",
    ),
    speed_kmh: float | None = SPEED_KMH_OPTION,
    group_tolerance: float | None = typer.Option(
        None,
        "--group-tolerance",
        help="Files of one train and car whose times differ by at most this many seconds are one "
        "car run, analysed together [default 60; config [fleet] group_tolerance_s].",
    ),
    json_output: bool = typer.Option(
        False, "--json", help="Print one JSON summary; no progress bar."
    ),
    calibration: Path | None = typer.Option(
        None,
        "--calibration",
        help="Calibration file for every recording; default the store's calibration of each train "
        "(fleet calibrate), else the [analysis] calibration setting, else the shipped one.",
    ),
    *,
    place_rule: PlaceRuleOptions,
    flat_vehicle: Path | None = FLAT_VEHICLE_OPTION,
    quiet: bool = QUIET_OPTION,
    reader: ReaderFlags,
) -> None:
    """Analyse many recordings on workers and write the findings to the store.

    The unit of analysis is a car run: the files of one car recorded together
    (same train and car from the catalog or the files, times within
    --group-tolerance) are analysed as one multi-channel recording, so that the
    cross-channel rules (cross-talk, track lines) see every axle box; results are
    stored per wheel. A file with all of a car's channels is a run by itself.

    Idempotent and resumable: a run already stored with the same files and
    settings (content hashes + settings hash) is skipped, and each result is
    written as it arrives. A file that cannot be read is recorded and its run
    analysed without it; a run with no readable file is stored as failed.
    """
    from polywheel.detect.flat_sizing import load_flat_vehicle
    from polywheel.fleet import analyze_fleet, default_settings, discover, make_engine, open_store

    sizing_vehicle = load_flat_vehicle(flat_vehicle) if flat_vehicle is not None else None  # before any analysis
    if workers is not None and workers < 1:
        fail(f"--workers must be >= 1, was {workers}")
    if engine not in ("local", "dask"):
        fail(f"--engine must be 'local' or 'dask', was {engine!r}")
    run_engine = make_engine(
        engine, scheduler=scheduler, workers=workers, retries=retries
    )  # validates
    cfg, effective = _load_fleet_config(config, calibration, group_tolerance, reader)
    tolerance = _group_tolerance(effective, group_tolerance)
    from polywheel.fleet.track_place import apply_track_place, track_place_verdicts

    place_options: dict[str, Any] = asdict(place_rule)
    for f in fields(place_rule):
        try:  # checks the options before any analysis
            track_place_verdicts([], **{f.name: place_options[f.name]})
        except ValueError as exc:
            fail(f"{f.metadata['flag'] or flag_of(f.name)}: {exc}")
    items = discover(paths, glob=glob, allow_outside=allow_outside)
    if calibration is not None:
        try:
            require_input_file(calibration, "calibration file")
        except (OSError, ValueError) as exc:
            fail(f"--calibration: {exc}")
    settings = default_settings(cfg.to_flat_dict(), speed_kmh=speed_kmh, flat_vehicle=sizing_vehicle)
    settings.update(_read_options_setting(effective))
    from polywheel.fleet.runs import group_runs

    n_runs = len(group_runs(items, tolerance_s=tolerance))  # the bar's total (the batch groups again)
    progress = _Progress(n_runs, enabled=not json_output and sys.stderr.isatty())
    seen = _WarningsSeen()

    def on_event(event: Any) -> None:
        progress(event)
        seen(event)

    with open_store(_store_target(store)) as st:
        store_cals = {} if settings["config"].get("calibration") else st.calibrations_by_train(with_document=True)
        if store_cals:
            from polywheel.fleet.worker import STORE_CALIBRATIONS_KEY, store_calibration_settings

            settings[STORE_CALIBRATIONS_KEY] = store_calibration_settings(store_cals)
            if not json_output and not state.quiet:
                typer.echo(
                    "calibration from the store for train(s) "
                    + ", ".join(f"{t} ({row['vehicle']}, #{row['id']}, {row['kind']}, +-{row['uncertainty_db']:.1f} dB)"
                                for t, row in sorted(store_cals.items())),
                    err=True,
                )
        try:
            summary = analyze_fleet(
                items,
                st,
                settings=settings,
                engine=run_engine,
                retry_failed=retry_failed,
                on_event=on_event,
                group_tolerance_s=tolerance,
            )
        finally:
            progress.close()
            run_engine.close()
        places = apply_track_place(st, settings_hash=summary.settings_hash, **place_options)
        url = st.url
    sys.stdout.flush()  # stderr's blocks after what stdout holds, and stdout's after stderr's
    echo_warnings(seen.summary_lines())
    sys.stderr.flush()
    if json_output:
        print_json({**summary.to_dict(), "store": url, "track_place": places.to_dict()})
        return
    typer.echo(
        f"{summary.total} car run(s) from {summary.files} file(s): {summary.done} analysed, "
        f"{summary.skipped} skipped (already stored), {summary.failed} failed -> {url} "
        f"(run {summary.run_id})"
    )
    from polywheel.fleet.batch import correction_lines

    for line in correction_lines(summary.corrections):
        typer.echo(line)
    for line in places.lines():
        typer.echo(line)
    sys.stdout.flush()
    failures = [f"  failed: {err['source']}: {err['error']}" for err in summary.errors[:20]]
    if len(summary.errors) > 20:
        failures.append(f"  ... and {len(summary.errors) - 20} more failure(s)")
    _echo_stderr_block(failures)
    if state.quiet:  # -q: the warning-like lists go where the warnings go (the store and --json keep them)
        return
    for block in _analyze_warning_blocks(summary):
        _echo_stderr_block(block)


def _echo_stderr_block(lines: list[str]) -> None:
    """``lines`` on stderr in one piece, after what stdout holds and before what it gets next."""
    if not lines:
        return
    sys.stdout.flush()
    for line in lines:
        typer.echo(line, err=True)
    sys.stderr.flush()


def _analyze_warning_blocks(summary: Any) -> list[list[str]]:
    """``fleet analyze``'s lists of files not used, partial car runs and wheels not judged (one block each)."""
    blocks: list[list[str]] = []
    if summary.file_errors:
        blocks.append(
            [f"warning: {len(summary.file_errors)} file(s) could not be used; their runs were analysed without them:"]
            + [f"  not used: {err['source']}: {err['error']}" for err in summary.file_errors[:20]]
        )
    if summary.partial_runs:
        blocks.append(
            [f"warning: {len(summary.partial_runs)} car run(s) lack axle boxes; rules that could not "
             "run there (a wheel's order may be a neighbour's):"]
            + [f"  {run['source']}: {', '.join(run['skipped_rules'])}" for run in summary.partial_runs[:20]]
        )
    if summary.not_judged:
        blocks.append(
            [f"warning: {len(summary.not_judged)} wheel channel(s) not judged (no verdict either way):"]
            + [f"  not judged: {item['source']}: {item['channel']}: {item['reason']}"
               for item in summary.not_judged[:20]]
            + ([f"  ... and {len(summary.not_judged) - 20} more"] if len(summary.not_judged) > 20 else [])
        )
    return blocks


def _fmt(value: float | None, spec: str) -> str:
    """``value`` formatted, or ``-`` when unknown (None, or nan: a rate from two points has no error)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return format(value, spec)


def _unc(value: float | None) -> str:
    return "-" if value is None else f"+-{value:.1f}"


def _date(text: str | None) -> str:
    return "-" if text is None else text[:10]


def _excluded_line(hist: WheelHistory) -> str:
    """``excluded (latest, 2026-01-06): fastener 6, sideband 2``: lines each rule excluded."""
    when = f", {_date(hist.latest_recorded_at.isoformat())}" if hist.latest_recorded_at else ""
    head = f"excluded (latest recording{when}): "
    if hist.latest_excluded is None:
        return head + "not stored (analysed before the store kept excluded lines)"
    if not hist.latest_excluded:
        return head + "none"
    return head + ", ".join(
        f"{rule or 'uncoded'} {n}" for rule, n in hist.latest_excluded.items()
    )


@fleet_app.command("history")
@guarded
def fleet_history_command(
    wheel: str = typer.Argument(..., help="Wheel as TRAIN/CAR/POSITION, e.g. T01/1/2L."),
    store: str | None = STORE_OPTION,
    severity: str = SEVERITY_OPTION,
    threshold_db: float | None = THRESHOLD_DB_OPTION,
    png: Path | None = typer.Option(None, "--png", help="Also draw the history into this PNG."),
    json_output: bool = JSON_DOCUMENT_OPTION,
    table_format: str = typer.Option(
        "auto", "--format", help="auto (a table on a terminal, plain text when piped), text, or csv."
    ),
) -> None:
    """One wheel's amplitude over time per order, growth rate ± standard error, predicted crossing.

    The wheel's flats follow: an alarm when first seen in the latest recording, then each sighting's
    length and impact with its growth.
    """
    from polywheel.cli._fleet_table import (
        TABLE_FORMATS,
        history_columns,
        history_csv,
        history_rows,
        render_table,
        trend_line,
    )
    from polywheel.fleet.history import plot_history, wheel_history
    from polywheel.fleet.readonly import open_store_readonly
    from polywheel.report.history_plot import check_png_target

    if table_format not in TABLE_FORMATS:
        fail(f"--format must be one of {', '.join(TABLE_FORMATS)}, was {table_format!r}")
    if png is not None:
        check_png_target(png)  # before the store is read: a picture polywheel did not write is refused
    with open_store_readonly(_store_target(store)) as st:
        _echo_notes(st)
        hist = wheel_history(st, wheel, severity=severity, threshold_db=threshold_db)
        from polywheel.fleet.flats import flat_lines, wheel_flats

        flats = wheel_flats(st, hist.wheel)
    if png is not None:
        plot_history([hist], str(png), flats={hist.wheel: flats} if flats else None)
    if json_output:
        print_json({**hist.to_dict(), "flats": flats})
        return
    if table_format == "csv":  # one CSV of every measured point, nothing else on stdout
        history_csv(hist)
        return
    from rich.console import Console

    console = Console(soft_wrap=True)
    console.print(
        f"[bold]{hist.wheel}[/bold]: {hist.n_recordings} judged recording(s)"
        + (f", {hist.n_untimed} without a time" if hist.n_untimed else "")
        + (f", {hist.n_not_judged} not judged" if hist.n_not_judged else ""),
        markup=True,
        highlight=False,
    )
    if hist.n_not_judged:
        console.print(
            f"not judged in {hist.n_not_judged} recording(s): " + "; ".join(hist.not_judged_reasons),
            markup=False,
            highlight=False,
        )
    for text in flat_lines(flats) if flats else ():
        console.print(text, markup=False, highlight=False, soft_wrap=True)
    if hist.judged:
        console.print(_excluded_line(hist), markup=False, highlight=False, soft_wrap=True)
    if hist.n_without_neighbours:
        console.print(
            f"judged without some neighbours in {hist.n_without_neighbours} recording(s) (an order may "
            "be a neighbour's): rules not run: " + "; ".join(hist.rules_not_run),
            markup=False,
            highlight=False,
            soft_wrap=True,
        )
    for place in hist.track_places:
        console.print(
            f"track on section {place['section']}: order {place['order']} in {place['n_findings']} "
            f"finding(s), not ranked ({place['reason']})",
            markup=False, highlight=False, soft_wrap=True,
        )
    if not hist.judged:
        console.print("no judged recording: nothing is known about this wheel", markup=False)
    elif not hist.trends:
        console.print("no polygon order found in any judged recording"
                      + (" (a flat, above, but no polygon)" if flats else " (round wheel)"))
    for order in sorted(hist.trends):
        tr = hist.trends[order]
        render_table(f"order {order} (measured)", history_columns(), history_rows(tr), fmt=table_format)
        console.print(trend_line(tr), markup=False, highlight=False)
    if png is not None:
        console.print(f"wrote {png}")


def _without_neighbours_note(wheel: dict[str, Any]) -> str:
    """`` (judged without some neighbours in N run(s))`` for a wheel a cross-channel rule could not
    judge in every run (its tentative orders may be a neighbour's), else ``""``."""
    n = wheel.get("n_judged_without_neighbours") or 0
    return f" (judged without some neighbours in {n} run(s))" if n else ""


@fleet_app.command("status")
@guarded
def fleet_status_command(
    store: str | None = STORE_OPTION,
    severity: str = SEVERITY_OPTION,
    threshold_db: float | None = THRESHOLD_DB_OPTION,
    top: int | None = typer.Option(None, "--top", help="Show only the first N wheels."),
    png: Path | None = typer.Option(
        None, "--png", help="Draw the first wheels' histories into this PNG."
    ),
    json_output: bool = JSON_DOCUMENT_OPTION,
    table_format: str = typer.Option(
        "auto", "--format",
        help="auto (a table on a terminal, plain aligned text when piped), text, or csv (every column).",
    ),
) -> None:
    """Every wheel ranked for re-profiling: soonest predicted threshold crossing first."""
    from polywheel.cli._fleet_table import TABLE_FORMATS
    from polywheel.fleet.flats import flat_status
    from polywheel.fleet.history import fleet_histories, fleet_status, plot_history
    from polywheel.fleet.readonly import open_store_readonly
    from polywheel.report.history_plot import check_png_target

    if table_format not in TABLE_FORMATS:
        fail(f"--format must be one of {', '.join(TABLE_FORMATS)}, was {table_format!r}")
    if png is not None:
        check_png_target(png)
    with open_store_readonly(_store_target(store)) as st:
        _echo_notes(st)
        status = fleet_status(st, top=top, severity=severity, threshold_db=threshold_db)
        status["flats"] = flat_status(st)  # a flat alarms on first sight, its growth shown
        if png is not None:
            histories = fleet_histories(st, severity=severity, threshold_db=threshold_db)
            chosen = [histories[e["wheel"]] for e in status["ranking"][:12]]
            if not chosen:
                fail("no wheel with a polygon order to plot", EXIT_ERROR)
            plot_history(chosen, str(png))
    if json_output:
        print_json(status)
        return
    from rich.console import Console

    from polywheel.cli._fleet_table import render_table, status_columns

    render_table(
        f"re-profiling ranking ({status['n_wheels']} wheel(s); threshold {status['threshold_db']:.1f} dB = "
        f"{status['threshold_mm']:.4g} mm; as of {status['now'][:16]})\n"
        "measured: the latest recording's amplitude and class; fitted now: the growth fit's value",
        status_columns(status), status["ranking"], fmt=table_format,
    )
    if table_format == "csv":
        return
    console = Console(soft_wrap=True)
    partial = [e for e in status["ranking"] if e.get("n_judged_without_neighbours")]
    if partial:
        console.print(
            f"{len(partial)} ranked wheel(s) judged without some neighbours (a cross-channel rule could "
            "not run; the order may be a neighbour's): "
            + ", ".join(f"{e['wheel']} ({e['n_judged_without_neighbours']} run(s))" for e in partial),
            markup=False,
            highlight=False,
            soft_wrap=True,
        )
    if status.get("track_place_wheels"):
        moved = status["track_place_wheels"]
        console.print(
            f"{sum(w['n_findings'] for w in moved)} finding(s) on {len(moved)} wheel(s) are the track's "
            "(a line at one section only; not ranked): "
            + "; ".join(f"{w['wheel']}: {', '.join(w['flags'])}" for w in moved),
            markup=False, highlight=False, soft_wrap=True,
        )
    for flat in status.get("flats") or ():
        grew = f", grew {flat['growth_mm']:+.0f} mm since {flat['first_seen'][:10]}" if flat["growth_mm"] is not None else ""
        size = f"{flat['length_mm']:.0f} mm" if flat["length_mm"] is not None else "length not told"
        console.print(
            f"{'NEW ' if flat['new'] else ''}wheel flat on {flat['wheel']}: {size}, {flat['severity'].upper()}"
            f"{' (' + flat['exceeded'] + ')' if flat['exceeded'] else ''}{grew} (last seen {flat['last_seen'][:16]})",
            markup=False, highlight=False, soft_wrap=True,
        )
    if status.get("tentative_wheels"):
        tent = status["tentative_wheels"]
        console.print(
            f"{len(tent)} wheel(s) with tentative orders only (stated firmly in fewer than half of the runs "
            "that found them; not ranked): "
            + "; ".join(f"{w['wheel']}: " + ", ".join(
                f"order {o['order']} ({o['n_confirmed_runs']} firm / {o['n_tentative_runs']} tentative run(s))"
                for o in w["orders"]) + _without_neighbours_note(w) for w in tent),
            markup=False, highlight=False, soft_wrap=True,
        )
    if status["round_wheels"]:
        console.print(f"{len(status['round_wheels'])} wheel(s) without any polygon order")
    if status["not_judged_wheels"]:
        console.print(
            f"{len(status['not_judged_wheels'])} wheel(s) not judged in any recording "
            "(not counted as round):",
            markup=False,
        )
        for entry in status["not_judged_wheels"]:
            console.print(
                f"  {entry['wheel']}: not judged: {'; '.join(entry['reasons'])}",
                markup=False,
                highlight=False,
            )
    if png is not None:
        console.print(f"wrote {png}")


fleet_app.command("calibrate")(fleet_calibrate_command)
fleet_app.command("simulate-fleet")(fleet_simulate_command)


def register(app: typer.Typer) -> None:
    """Add the `fleet` command group to `app`."""
    app.add_typer(fleet_app, name="fleet")
