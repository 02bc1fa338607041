"""`polywheel analyze FILE`: find polygon orders and their severity in a recording."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from polywheel.cli._common import (
    EXIT_FAIL_ON,
    check_json_output,
    guarded,
    output_errors,
    write_json_output,
)

if TYPE_CHECKING:
    from polywheel.config import EffectiveConfig
    from polywheel.detect.config import AnalysisConfig
    from polywheel.detect.findings import Findings
    from polywheel.io import Recording

__all__ = ["register", "load_analysis_config", "summary_lines"]

#: A clipped record at least this long (wheel revolutions) is analysed with a warning, not refused.
_MIN_REVOLUTIONS_CLIPPED = 32.0


def load_analysis_config(
    path: Path | None, overrides: dict[str, Any] | None = None
) -> tuple[AnalysisConfig, EffectiveConfig]:
    """``(AnalysisConfig, EffectiveConfig)``: defaults < file ``[analysis]`` < environment < flags.

    Uses :func:`polywheel.config.load_config` (``POLYWHEEL_ANALYSIS__<KEY>`` variables,
    ``POLYWHEEL_CONFIG`` for the file); ``overrides`` are flags (``{"calibration": path}``).

    Raises
    ------
    ValueError
        If the file is missing or invalid, or holds unknown/invalid settings
        (the message names the file and the key).
    """
    from polywheel.config import load_config
    from polywheel.detect.config import AnalysisConfig

    flags = {f"analysis.{k}": v for k, v in (overrides or {}).items()}
    eff = load_config(path, sections={"analysis": AnalysisConfig()}, flags=flags)
    try:
        return AnalysisConfig.from_dict(eff.section("analysis")), eff
    except ValueError as exc:
        where = f"config file {eff.config_file}: " if eff.config_file else ""
        raise ValueError(f"{where}{exc}") from exc


def summary_lines(findings: Findings) -> list[str]:
    """One line per channel: ``wheel 1L: order 24, 0.020 mm, 23 dB, severity medium``.

    A round wheel reads ``no polygon``; a channel that could not be judged
    (``status == "not_judged"``, a dead sensor) reads ``not judged: <reason>``.
    """
    lines = []
    for c in findings.channels:
        who = f"wheel {c.wheel_position}" if c.wheel_position else c.channel
        if getattr(c, "status", "judged") != "judged":
            lines.append(f"{who}: not judged: {c.status_reason} ({c.speed_kmh:.0f} km/h)")
            continue
        if not c.orders:
            lines.append(f"{who}: no polygon ({c.speed_kmh:.0f} km/h)")
            continue
        parts = [
            f"order {o.order}, {o.amplitude_mm:.3f} mm, {o.roughness_db:.0f} dB, severity {o.severity}"
            for o in sorted(c.orders, key=lambda o: -o.amplitude_mm)
        ]
        lines.append(f"{who}: " + "; ".join(parts))
    return lines


def _split_speed_column(rec: Recording, name: str) -> Recording:
    from polywheel.io import Recording

    if name not in rec.channels:
        if rec.speed is not None and name.lower().startswith(("speed", "velocity", "v")):
            return rec  # the reader already took it as the speed column
        raise ValueError(
            f"--speed-column {name!r}: no such column (columns: {', '.join(rec.channel_names)})"
        )
    values = rec.channels[name]
    low = name.lower().replace(" ", "")
    factor = 1.0 if (low.endswith(("_ms", "_m_s", "[m/s]", "mps"))) else 1.0 / 3.6
    rest = [n for n in rec.channel_names if n != name]
    if not rest:
        raise ValueError(f"--speed-column {name!r}: no acceleration channel left")
    return Recording(
        channels={n: rec.channels[n] for n in rest},
        fs=rec.fs,
        speed=values * factor,
        wheel_radius={n: rec.wheel_radius[n] for n in rest},  # type: ignore[index]
        positions={n: p for n, p in rec.positions.items() if n in rest and p is not None},
        metadata=rec.metadata,
        provenance=rec.provenance,
        start_time=rec.start_time,
    )


def _check_input(rec: Recording, cfg: AnalysisConfig, file: Path) -> list[str]:
    """:func:`polywheel.io.validate.check_for_analysis` on the recording read; its warnings.

    Refuses (``AnalysisInputError``, a ValueError: exit 2, nothing written) what
    cannot be analysed: an implausible speed (above ``MAX_PLAUSIBLE_SPEED_KMH``,
    a km/h column read as m/s), too low a sampling rate for ``max_order``, too
    short a record (the message also gives the number of wheel revolutions),
    clipping of a short record (a long clipped record is analysed with a
    warning: amplitudes are lower bounds), absurd units, no speed.
    """
    import math

    import numpy as np

    from polywheel.detect.analysis import MAX_PLAUSIBLE_SPEED_KMH
    from polywheel.io.errors import AnalysisInputError
    from polywheel.io.validate import check_for_analysis, clipping_fraction

    if rec.speed is not None:
        v_top = 3.6 * float(np.max(rec.speed_series()))
        if v_top > MAX_PLAUSIBLE_SPEED_KMH:
            raise AnalysisInputError(
                f"implausible speed {v_top:.0f} km/h (above {MAX_PLAUSIBLE_SPEED_KMH:g} km/h): a column in km/h "
                "read as m/s? Name it speed_kmh, or give --speed-column / --speed-kmh",
                source=str(file),
            )
    try:
        try:
            return check_for_analysis(rec, max_order=cfg.max_order, source=str(file))
        except AnalysisInputError:
            # clipping alone: a long record still gives the orders, the amplitudes as lower
            # bounds (the detector flags them critical); a short clipped excerpt is refused
            if rec.speed is None or rec.fs <= 0:
                raise
            warnings = check_for_analysis(rec, max_order=cfg.max_order, source=str(file), sensor_range=math.inf)
            v_mean = float(np.mean(rec.speed_series()))
            radius = max(float(r) for r in rec.wheel_radius.values())  # type: ignore[union-attr]
            revs = rec.duration * v_mean / (2.0 * math.pi * radius)
            if revs < _MIN_REVOLUTIONS_CLIPPED:
                raise
            for name, values in rec.channels.items():
                frac = clipping_fraction(values)
                if frac > 0:
                    warnings.append(
                        f"{file}: channel {name!r}: clipping, {100 * frac:.1f} % of samples sit flat at the "
                        "range: line amplitudes are lower bounds and harmonics of a clipped line may appear"
                    )
            return warnings
    except AnalysisInputError as exc:
        if "record too short" not in str(exc) or rec.speed is None:
            raise
        v_mean = float(np.mean(rec.speed_series()))
        radius = max(float(r) for r in rec.wheel_radius.values())  # type: ignore[union-attr]
        revs = rec.duration * v_mean / (2.0 * math.pi * radius)
        raise AnalysisInputError(
            f"{str(exc).removeprefix(f'{file}: ')} ({revs:.2f} wheel revolutions; at least 2 are needed)",
            source=str(file),
        ) from exc


def _inputs(file: Path, *others: Path | None) -> list[Path]:
    """The files an analysis reads (that no output may replace), with the channel-map sidecar."""
    paths = [file, *(p for p in others if p is not None)]
    sidecar = file.with_name(file.name + ".channels.toml")
    if sidecar.exists():
        paths.append(sidecar)
    return paths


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
    def analyze_command(
        file: Path = typer.Argument(..., help="Recording (CSV/TSV, HDF5, MAT, TDMS, WAV, Parquet)."),
        speed_kmh: float | None = typer.Option(
            None, "--speed-kmh", help="Constant train speed (km/h) for records without a speed column."
        ),
        speed_column: str | None = typer.Option(
            None, "--speed-column", help="Column holding the speed (km/h; m/s if named *_ms)."
        ),
        wheel_radius: float | None = typer.Option(
            None, "--wheel-radius", help="Rolling radius in m (default: the file's, else 0.46)."
        ),
        channel: list[str] | None = typer.Option(
            None, "--channel", help="Analyse only this channel (repeatable)."
        ),
        fs: float | None = typer.Option(
            None, "--fs", help="Sampling rate in Hz, for files without a time column or rate attribute."
        ),
        units: str | None = typer.Option(
            None, "--units", help="Acceleration units of the channels when the file does not say: m/s^2 or g."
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
            None, "--config", help="TOML file with analysis settings ([analysis] table)."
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
            help="Line extractor: order-spectrum (default) or eemd-wvd (the seed paper's EEMD-WVD ridge lines).",
        ),
    ) -> None:
        """Find polygon orders and their severity in a recording.

        A CSV with columns time_s, speed_kmh and acceleration columns in m/s²
        needs no other option.
        """
        from polywheel.detect import analyze
        from polywheel.detect.findings import SEVERITY_CLASSES
        from polywheel.io import read_recording

        if speed_kmh is not None and speed_column is not None:
            raise ValueError("give --speed-kmh or --speed-column, not both")
        if speed_kmh is not None and not (speed_kmh > 0):
            raise ValueError(f"--speed-kmh must be > 0, was {speed_kmh!r}")
        if wheel_radius is not None and not (wheel_radius > 0):
            raise ValueError(f"--wheel-radius must be > 0 m, was {wheel_radius!r}")
        if fail_on is not None and fail_on not in SEVERITY_CLASSES:
            raise ValueError(f"--fail-on must be one of {', '.join(SEVERITY_CLASSES)}, was {fail_on!r}")
        overrides: dict[str, Any] = {}
        if calibration is not None:
            if not calibration.is_file():
                raise FileNotFoundError(f"calibration file not found: {calibration}")
            overrides["calibration"] = str(calibration)
        if method is not None:
            from polywheel.detect.extractors import EXTRACTORS

            if method not in EXTRACTORS:
                raise ValueError(f"--method must be one of {', '.join(EXTRACTORS)}, was {method!r}")
            overrides["line_method"] = method
        cfg, effective = load_analysis_config(config, overrides)
        inputs = _inputs(file, channel_map, config, calibration)
        if json_out is not None:
            check_json_output(json_out, inputs)
        if report is not None:
            _check_report_folder(report, inputs)

        options: dict[str, Any] = {}
        if speed_kmh is not None:
            options["speed_kmh"] = speed_kmh
        if wheel_radius is not None:
            options["wheel_radius"] = wheel_radius
        if fs is not None:
            options["fs"] = fs
        if units is not None:
            options["units"] = units
        if channel_map is not None:
            options["channel_map"] = channel_map
        rec = read_recording(file, **options)
        if speed_column is not None:
            rec = _split_speed_column(rec, speed_column)
        if rec.speed is None:
            raise ValueError(
                f"{file}: no speed in the file; give --speed-kmh V or --speed-column NAME"
            )
        input_warnings = _check_input(rec, cfg, file)
        names = list(channel) if channel else None
        from dataclasses import replace

        from polywheel.report.progress import progress

        n_ch = len(names) if names else len(rec.channel_names)
        with progress("analysing channels", total=n_ch, enabled=None if json_out != "-" else False) as bar:
            result = analyze(
                rec,
                config=cfg,
                channels=names,
                pictures=report is not None,
                progress=lambda done, total, name: bar.advance(),
            )
        findings, details = result, (dict(result.pictures) if report is not None else None)
        findings = replace(
            findings,
            settings={**findings.settings, "effective_config": effective.to_dict()},
            warnings=(*findings.warnings, *(w for w in input_warnings if w not in findings.warnings)),
        )

        if json_out is not None:
            write_json_output(findings.to_dict(), json_out, inputs)
        if report is not None:
            from polywheel.report import write_report

            with output_errors(f"report folder {report}"):
                path = write_report(report, findings, recording=rec, details=details, settings=cfg.to_flat_dict())
            typer.echo(f"report: {path}", err=json_out == "-")
        if json_out != "-":
            for line in summary_lines(findings):
                typer.echo(line)
        if fail_on is not None:
            rank = SEVERITY_CLASSES.index(fail_on)
            worst = [c.worst_severity for c in findings.channels if c.worst_severity is not None]
            if any(SEVERITY_CLASSES.index(w) >= rank for w in worst):
                typer.echo(f"a finding reaches severity {fail_on!r}", err=True)
                raise typer.Exit(EXIT_FAIL_ON)
            unjudged = [c for c in findings.channels if c.status != "judged"]
            if unjudged:
                which = ", ".join(f"{c.channel} ({c.status_reason})" for c in unjudged)
                typer.echo(f"not judged: {which}; cannot tell whether it reaches severity {fail_on!r}", err=True)
                raise typer.Exit(EXIT_FAIL_ON)
        sys.stdout.flush()

