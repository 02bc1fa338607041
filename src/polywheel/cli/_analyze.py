"""`polywheel analyze FILE`: find polygon orders and their severity in a recording."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from polywheel._files import require_input_file
from polywheel._names import short_name
from polywheel.cli._common import (
    EXIT_FAIL_ON,
    FLAT_VEHICLE_OPTION,
    QUIET_OPTION,
    SPEED_KMH_OPTION,
    ReaderFlags,
    check_json_output,
    check_reader_options_apply,
    echo_warnings,
    findings_warning_lines,
    guarded,
    output_errors,
    state,
    with_reader_options,
    write_json_output,
)

if TYPE_CHECKING:
    from polywheel.config import EffectiveConfig
    from polywheel.detect.config import AnalysisConfig
    from polywheel.detect.findings import Findings

__all__ = [
    "register",
    "load_analysis_config",
    "summary_lines",
    "read_options_of",
    "RUN_SETTINGS",
    "analysis_workers",
    "parse_workers",
    "recorded_config",
]


def load_analysis_config(
    path: Path | None,
    overrides: dict[str, Any] | None = None,
    io_flags: dict[str, Any] | None = None,
    *,
    sections: Mapping[str, Any] | None = None,
    flags: Mapping[str, Any] | None = None,
) -> tuple[AnalysisConfig, EffectiveConfig]:
    """``(AnalysisConfig, EffectiveConfig)``: defaults < file ``[analysis]`` < environment < flags.

    Uses :func:`polywheel.config.load_config` (``POLYWHEEL_ANALYSIS__<KEY>`` variables,
    ``POLYWHEEL_CONFIG`` for the file); ``overrides`` are flags (``{"calibration": path}``),
    ``io_flags`` reader flags as ``{"io.units": "g"}`` (:meth:`ReaderFlags.as_io_flags`).
    ``sections`` are more sections the command reads (``{"fleet": {...}}``) and ``flags``
    their flags (``{"fleet.group_tolerance_s": 30.0}``), so that one read of the file
    serves the whole command.
    Settings may be flat (``[analysis] max_order = 30``) or nested by stage as in
    :data:`polywheel.detect.config.SECTIONS` (``[analysis.lines] max_order = 30``,
    ``POLYWHEEL_ANALYSIS__LINES__MAX_ORDER``); values and sources are recorded
    under the flat names. ``polywheel fleet analyze`` reads its settings here too.

    Raises
    ------
    ValueError
        If the file is missing or invalid, or holds unknown/invalid settings
        (the message names the file and the key).
    """
    import polywheel.io  # noqa: F401  (it declares the [io] section)
    from polywheel.config import load_config
    from polywheel.detect import AnalysisConfig
    from polywheel.detect.config import SECTIONS
    from polywheel.detect.roughness import limit_curve_for

    nested = {f"{stage}.{leaf}": flat for stage, leaves in SECTIONS.items() for leaf, flat in leaves.items()}
    all_flags = {f"analysis.{k}": v for k, v in (overrides or {}).items()}
    all_flags.update(io_flags or {})
    all_flags.update(flags or {})
    defaults = {**AnalysisConfig().to_flat_dict(), "limit_curve": None, **RUN_SETTINGS}
    eff = load_config(path, sections={**(sections or {}), "analysis": defaults}, flags=all_flags,
                      aliases={"analysis": nested})
    values = {k: v for k, v in eff.section("analysis").items() if k not in RUN_SETTINGS}
    try:
        cfg = AnalysisConfig.from_dict(values)
        limit_curve_for(cfg.limit_curve)  # a bad limit curve is refused before any recording is read
    except ValueError as exc:
        where = f"config file {eff.config_file}: " if eff.config_file else ""
        raise ValueError(f"{where}{exc}{_set_by(eff, str(exc))}") from exc
    return cfg, eff


#: ``[analysis]`` settings of how ``polywheel analyze`` runs, not of what it finds (not in
#: :class:`~polywheel.detect.AnalysisConfig`, nor in the findings' recorded configuration):
#: ``workers``, the channels analysed at once (``polywheel.detect.analyze(..., workers=N)``).
RUN_SETTINGS: dict[str, Any] = {"workers": 1}


def parse_workers(text: str, where: str = "--workers") -> int:
    """``int(text)`` of a worker count (an integer >= 1), else a one-line ValueError naming ``where``."""
    try:
        value = int(text.strip())
    except ValueError:
        raise ValueError(f"{where} must be an integer >= 1, was {text!r}") from None
    return check_workers(value, where)


def check_workers(value: Any, where: str) -> int:
    """``value`` when it is an integer >= 1 (the number of workers), else a ValueError naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{where} must be an integer >= 1, was {value!r}")
    return value


def analysis_workers(eff: EffectiveConfig) -> int:
    """The ``[analysis] workers`` in force (flag < ... as :func:`load_analysis_config` resolved it).

    Raises
    ------
    ValueError
        If it is not an integer >= 1 (the message names where it was set).
    """
    source = eff.sources.get("analysis.workers", "default")
    where = {"flag": "--workers", "default": "workers"}.get(source, f"{_source_place(source)}: analysis.workers")
    return check_workers(eff.get("analysis.workers"), where)


def _source_place(source: str) -> str:
    """``file:run.toml`` -> ``config file run.toml``; ``env:NAME`` -> ``environment variable NAME``."""
    kind, _, name = source.partition(":")
    return {"file": f"config file {name}", "env": f"environment variable {name}"}.get(kind, source)


def recorded_config(eff: EffectiveConfig) -> dict[str, Any]:
    """``eff.to_dict()`` without :data:`RUN_SETTINGS`: the findings of one analysis are the same JSON however it ran."""
    doc = eff.to_dict()
    doc["values"] = {**doc["values"], "analysis": {
        k: v for k, v in doc["values"].get("analysis", {}).items() if k not in RUN_SETTINGS}}
    run = {f"analysis.{k}" for k in RUN_SETTINGS}
    doc["sources"] = {k: v for k, v in doc["sources"].items() if k not in run}
    return doc


def _set_by(eff: EffectiveConfig, message: str) -> str:
    """`` (set by env:POLYWHEEL_ANALYSIS__MAX_ORDER)`` for the non-default setting a message names."""
    import re

    named = [
        source
        for key, source in eff.sources.items()
        if key.startswith("analysis.") and source != "default"
        and re.search(rf"\b{re.escape(key.split('.', 1)[1])}\b", message)
    ]
    return f" (set by {named[0]})" if named else ""


def read_options_of(effective: EffectiveConfig, file: Path) -> dict[str, Any]:
    """The reader options for ``file``: its ``[io]`` settings (file < environment < flags).

    Raises
    ------
    ValueError
        A bad ``[io]`` value, or a reader flag that ``file``'s format does not take.
    """
    from polywheel.io.loading import read_options_from_settings

    options = read_options_from_settings(effective.section("io"), effective.sources)
    return check_reader_options_apply(file, options, effective.sources)


def summary_lines(findings: Findings) -> list[str]:
    """One line per channel: ``wheel 1L: order 24, 0.020 mm, 23.0 dB (+-3.4 dB, ...), severity medium``.

    A round wheel reads ``no polygon``; a channel that could not be judged
    (``status == "not_judged"``, a dead sensor) reads ``not judged: <reason>``.
    Shown values agree with their class (:mod:`polywheel.report.text`). When the
    vehicle is not calibrated one line says so, once, after the channels. Cross-channel rules that could not run for
    lack of channels (``findings.skipped_rules``) add one line.
    """
    from polywheel.report.text import calibration_note, order_text

    thresholds = _thresholds(findings)
    lines = []
    for c in findings.channels:
        who = f"wheel {c.wheel_position}" if c.wheel_position else c.channel
        if getattr(c, "status", "judged") != "judged":
            lines.append(f"{who}: not judged: {c.status_reason} ({c.speed_kmh:.0f} km/h)")
            continue
        lines.extend(d.line(who) for d in getattr(c, "local_defects", ()))
        if not c.orders:
            lines.append(f"{who}: no polygon ({c.speed_kmh:.0f} km/h)")
            continue
        parts = [order_text(o, thresholds) for o in sorted(c.orders, key=lambda o: -o.amplitude_mm)]
        lines.append(f"{who}: " + "; ".join(parts))
    note = calibration_note(getattr(findings, "calibration", None))
    if note is not None and findings.polygon_detected:
        lines.append(note)
    from polywheel.detect.roughness import over_limit_line

    rough = over_limit_line(findings)
    if rough is not None:
        lines.extend(rough.splitlines())
    if any(getattr(c, "local_defects", ()) for c in findings.channels):
        from polywheel.detect.local_defects import SIZING_NOTE

        lines.append(SIZING_NOTE)
    skipped = getattr(findings, "skipped_rules", None) or {}
    if skipped:
        lines.append("rules not run for lack of channels: " + "; ".join(f"{k} ({v})" for k, v in skipped.items()))
    return lines


def _thresholds(findings: Findings) -> tuple[float, float, float]:
    """The severity thresholds the findings were classed with (the default when not recorded)."""
    from polywheel.detect.config import DEFAULT_SEVERITY_THRESHOLDS_DB

    sev = (findings.settings or {}).get("severity")
    given = sev.get("thresholds_db") if isinstance(sev, dict) else None
    given = given if given is not None else (findings.settings or {}).get("severity_thresholds_db")
    try:
        lo, mid, hi = (float(t) for t in given)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        return DEFAULT_SEVERITY_THRESHOLDS_DB
    return (lo, mid, hi)


def _announce_kernels(cfg: AnalysisConfig) -> None:
    """The compile message when the chosen line extractor's kernels were never compiled."""
    if getattr(cfg, "line_method", None) == "eemd-wvd":
        from polywheel.cli._kernels import announce_cold_kernels

        announce_cold_kernels(("polywheel.signal._emd_kernels", "polywheel.signal._tf_kernels"))


def geometry_line(findings: Findings) -> str | None:
    """``geometry: wheelbase 2.50 m (measured), bogie centres 10.0 m (measured), axle 1 leading``.

    Only what the record measured or the user gave (config, recording metadata, a fleet
    catalog), and a default the record disagrees with: a given value whose measured
    one differs by more than its uncertainty (or 1 %) shows it
    (``wheelbase 2.50 m (metadata; record 2.01 m)``). ``None`` when every value is a
    default the record does not contradict (nothing to tell), or the findings carry
    no geometry (older JSON). The measured fastener spacing is shown when the speed
    was corrected from the fastener line (``geometry["speed_check"]``).
    """
    g = getattr(findings, "geometry", None) or {}
    parts = []
    for key, label, fmt in (
        ("wheelbase_m", "wheelbase", "{:.2f}"),
        ("bogie_distance_m", "bogie centres", "{:.1f}"),
        ("fastener_spacing_m", "fasteners", "{:.2f}"),
        ("track_period_m", "track period", "{:.2f}"),
    ):
        entry = g.get(key)
        if not entry:
            continue
        value, source = float(entry["value"]), str(entry["source"])
        measured = entry.get("measured")
        differs = measured is not None and abs(float(measured) - value) > max(
            float(entry.get("uncertainty") or 0.0), 0.01 * value
        )
        if source == "default" and not differs:
            if key == "fastener_spacing_m" and measured is not None and "speed_check" in g:
                # the speed was corrected from this line: say what it was read against
                parts.append(f"{label} {fmt.format(float(measured))} m (measured)")
            continue
        note = f"; record {fmt.format(float(measured))} m" if differs else ""
        parts.append(f"{label} {fmt.format(value)} m ({source}{note})")
    lead = g.get("leading_axle")
    if lead and parts:  # the direction is read from the axle delays: only beside a measured geometry
        parts.append(f"axle {lead['value']} leading")
    return "geometry: " + ", ".join(parts) if parts else None


def _inputs(file: Path, *others: Path | None) -> list[Path]:
    """The files an analysis reads (that no output may replace), with the channel-map sidecar."""
    paths = [file, *(p for p in others if p is not None)]
    sidecar = file.with_name(file.name + ".channels.toml")
    if sidecar.exists():
        paths.append(sidecar)
    return paths


def _curve_file(spec: str | None) -> Path | None:
    """The limit curve's CSV file (an input no output may replace), ``None`` for a shipped curve."""
    return Path(spec) if spec and Path(spec).is_file() else None


def _check_report_folder(report: Path, inputs: list[Path]) -> None:
    """Refuse a report folder that holds an input, or that may not be replaced (before any work)."""
    from polywheel._files import OutputRefusedError, check_folder_replaceable, resolve_output

    folder = resolve_output(report).resolve()
    for source in inputs:
        real = source.resolve()
        if folder == real or folder in real.parents:
            raise OutputRefusedError(f"report folder {report}: holds the input {source}; give another folder")
    parent = report.parent if str(report.parent) else Path(".")
    if not parent.is_dir():
        raise OutputRefusedError(f"report folder {report}: parent folder {parent} does not exist")
    check_folder_replaceable(report, "report folder")


def register(app: typer.Typer) -> None:
    """Add the `analyze` command to `app`."""

    @app.command("analyze")
    @guarded
    @with_reader_options
    def analyze_command(
        file: Path = typer.Argument(..., help="Recording (CSV/TSV, HDF5, MAT, TDMS, WAV, Parquet)."),
        speed_kmh: float | None = SPEED_KMH_OPTION,
        speed_column: str | None = typer.Option(
            None, "--speed-column", help="Column holding the speed (km/h; m/s if named *_ms)."
        ),
        wheel_radius: float | None = typer.Option(
            None, "--wheel-radius", help="Rolling radius in m (default: the file's, else 0.46)."
        ),
        channel: list[str] | None = typer.Option(
            None, "--channel",
            help="Report only this channel (repeatable); every other channel of the file is still analysed as evidence.",
        ),
        channel_map: Path | None = typer.Option(
            None,
            "--channel-map",
            help="TOML/JSON file saying which column is which axle box (default: a <file>.channels.toml sidecar).",
        ),
        json_out: str | None = typer.Option(
            None, "--json", help="Write the findings as JSON to this file ('-' = stdout)."
        ),
        report: Path | None = typer.Option(None, "--report", help="Write an HTML report into this folder."),
        config: Path | None = typer.Option(
            None, "--config", help="TOML file with analysis settings ([analysis] table, or nested by stage: [analysis.lines] ...)."
        ),
        calibration: Path | None = typer.Option(
            None, "--calibration", help="Calibration file from 'polywheel calibrate' (default: shipped)."
        ),
        fail_on: str | None = typer.Option(
            None,
            "--fail-on",
            help="Exit 3 when a finding reaches this severity (low, medium, high, critical) "
            "or a channel cannot be judged (dead sensor).",
        ),
        method: str | None = typer.Option(
            None,
            "--method",
            help="Line extractor: order-spectrum (default) or eemd-wvd (the seed paper's EEMD-WVD ridge lines; "
            "it searches orders up to 0.2 fs, the default range is cut there with a warning, an explicit "
            "max_order above it is refused).",
        ),
        limit_curve: str | None = typer.Option(
            None,
            "--limit-curve",
            metavar="CSV|NAME",
            help="Limit of the roughness spectrum: a CSV with columns wavelength_m,level_db (read linearly "
            "in log wavelength) or a shipped curve (iso3095, tsi-2007); default ISO 3095:2013 "
            "[config [analysis] limit_curve].",
        ),
        workers: str | None = typer.Option(
            None,
            "--workers",
            metavar="N",
            help="Channels analysed at once, in threads (an integer >= 1; default 1) [config [analysis] "
            "workers; env POLYWHEEL_ANALYSIS__WORKERS]. The findings are the same for any N.",
        ),
        flat_limits: str | None = typer.Option(
            None, "--flat-limits", metavar="NAME|FILE",
            help="Limits wheel flats are graded against: 49cfr215 (default; 63.5 mm, 50.8 mm adjoining, 200 kN), "
                 "tbt1335 (30 mm or 1 mm deep, 200 kN), or a JSON file of max_length_mm, adjoining_length_mm, "
                 "max_depth_mm, max_impact_kn.",
        ),
        flat_vehicle: Path | None = FLAT_VEHICLE_OPTION,
        quiet: bool = QUIET_OPTION,
        *,
        reader: ReaderFlags,
    ) -> None:
        """Find polygon orders and their severity in a recording.

        A CSV with columns time_s, speed_kmh and acceleration columns in m/s²
        needs no other option.
        """
        from polywheel.detect import SEVERITY_CLASSES, analyze
        from polywheel.io import load_for_analysis, require_regular_file

        if speed_kmh is not None and speed_column is not None:
            raise ValueError("give --speed-kmh or --speed-column, not both")
        if speed_kmh is not None and not (speed_kmh > 0):
            raise ValueError(f"--speed-kmh must be > 0, was {speed_kmh!r}")
        if wheel_radius is not None and not (wheel_radius > 0):
            raise ValueError(f"--wheel-radius must be > 0 m, was {wheel_radius!r}")
        if fail_on is not None and fail_on not in SEVERITY_CLASSES:
            raise ValueError(f"--fail-on must be one of {', '.join(SEVERITY_CLASSES)}, was {fail_on!r}")
        from polywheel.detect.local_defects import load_limits, regrade

        limits = load_limits(flat_limits) if flat_limits is not None else None
        from polywheel.detect.flat_sizing import load_flat_vehicle
        from polywheel.detect.local_defects import resize_flats

        sizing_vehicle = load_flat_vehicle(flat_vehicle) if flat_vehicle is not None else None
        overrides: dict[str, Any] = {}
        if calibration is not None:
            require_input_file(calibration, "calibration file")
            overrides["calibration"] = str(calibration)
        if method is not None:
            from polywheel.detect.extractors import EXTRACTORS

            if method not in EXTRACTORS:
                raise ValueError(f"--method must be one of {', '.join(EXTRACTORS)}, was {method!r}")
            overrides["line_method"] = method
        if workers is not None:
            overrides["workers"] = parse_workers(workers)
        if limit_curve is not None:
            overrides["limit_curve"] = limit_curve  # checked by load_analysis_config
        io_flags = reader.as_io_flags()
        if wheel_radius is not None:
            io_flags["io.wheel_radius_m"] = wheel_radius
        cfg, effective = load_analysis_config(config, overrides, io_flags)
        n_workers = analysis_workers(effective)
        # a FIFO, a directory or a symlink loop is refused before any output is looked at
        require_regular_file(file, what="recording")
        inputs = _inputs(file, channel_map, config, calibration, _curve_file(cfg.limit_curve))
        from polywheel._files import check_distinct_outputs

        check_distinct_outputs([("--report", report, True), ("--json", json_out, False)])
        if json_out is not None:
            check_json_output(json_out, inputs)
        if report is not None:
            _check_report_folder(report, inputs)

        options = read_options_of(effective, file)
        if speed_kmh is not None:
            options["speed_kmh"] = speed_kmh
        if channel_map is not None:
            options["channel_map"] = channel_map
        # refuses (exit 2, nothing written) what cannot be analysed; a long clipped record
        # is analysed with a warning (amplitudes are lower bounds)
        if cfg.max_order is not None:  # an explicit order range must be reachable; the default is cut to the band
            options["max_order"] = cfg.max_order
        rec, input_warnings = load_for_analysis(file, speed_column=speed_column, **options)
        state.remember_names(rec.channel_names)
        names = list(channel) if channel else None
        from dataclasses import replace

        from polywheel.report.progress import progress

        _announce_kernels(cfg)
        from polywheel.detect.attribution import evidence_channels

        # every axle box of the file is analysed (the evidence), whichever are reported
        n_ch = len(evidence_channels(rec, names, cfg.reference_channel if cfg.preprocess == "anc" else None)) \
            if names else len(rec.channel_names)
        with progress("analysing channels", total=n_ch, enabled=None if json_out != "-" else False) as bar:
            result = analyze(
                rec,
                config=cfg,
                channels=names,
                pictures=report is not None,
                progress=lambda done, total, name: bar.advance(),
                workers=n_workers,
            )
        findings, details = result, (dict(result.pictures) if report is not None else None)
        if sizing_vehicle is not None:
            findings = resize_flats(findings, sizing_vehicle, limits)
        elif limits is not None:
            findings = regrade(findings, limits)
        findings = replace(
            findings,
            settings={**findings.settings, "effective_config": recorded_config(effective)},
            warnings=(*findings.warnings, *(w for w in input_warnings if w not in findings.warnings)),
        )

        if json_out is not None:
            write_json_output(findings.to_dict(), json_out, inputs)
        if report is not None:
            from polywheel.report import write_report

            with output_errors(f"report folder {report}"):
                path = write_report(report, findings, recording=rec, details=details, settings=cfg.to_flat_dict())
        # the findings first (stdout), then why some may be doubtful (stderr), then where the report is:
        # stdout is flushed before each stderr block so that a terminal shows them in that order
        if json_out != "-":
            for line in summary_lines(findings):
                typer.echo(state.shorten(line))
            geometry = geometry_line(findings)
            if geometry is not None:
                typer.echo(state.shorten(geometry))
        sys.stdout.flush()
        echo_warnings(findings_warning_lines(findings))
        sys.stderr.flush()
        if report is not None:
            typer.echo(f"report: {path}", err=json_out == "-")
        if fail_on is not None:
            rank = SEVERITY_CLASSES.index(fail_on)
            worst = [c.worst_severity for c in findings.channels if c.worst_severity is not None]
            if any(SEVERITY_CLASSES.index(w) >= rank for w in worst):
                typer.echo(f"a finding reaches severity {fail_on!r}", err=True)
                raise typer.Exit(EXIT_FAIL_ON)
            unjudged = [c for c in findings.channels if c.status != "judged"]
            if unjudged:
                which = ", ".join(f"{short_name(c.channel)} ({c.status_reason})" for c in unjudged)
                typer.echo(f"not judged: {which}; cannot tell whether it reaches severity {fail_on!r}", err=True)
                raise typer.Exit(EXIT_FAIL_ON)
        sys.stdout.flush()

