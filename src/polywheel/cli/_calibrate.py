"""`polywheel calibrate`: rebuild the severity calibration for a vehicle's parameters."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import typer

from polywheel._files import require_input_file
from polywheel.cli._common import (
    ReaderFlags,
    check_reader_options_apply,
    flag_of,
    guarded,
    option_field,
    option_group,
    read_json_document,
    resolve_reader_options,
    with_reader_options,
)
from polywheel.cli._kernels import announce_cold_kernels

__all__ = ["register", "is_polywheel_calibration", "is_fit_report", "SpeedProgress", "eta_text"]

#: Highest harmonic order of a simulated calibration by default (and of a fitted one).
DEFAULT_MAX_ORDER = 40


@dataclass(frozen=True)
class TableOptions:
    """The options of ``calibrate``'s simulated table, without ``--measured`` (an option group)."""

    speeds: str | None = option_field(
        "Comma-separated speeds in km/h (default 30,40,...,100,120,150,175,...,400)."
    )
    max_order: int | None = option_field(
        f"Highest harmonic order (default {DEFAULT_MAX_ORDER}: a 72 mm wavelength on a 0.46 m wheel)."
    )
    model: str = option_field("Simulator model: full or wheelset (quick).", "full")
    large_amplitude: bool = option_field(
        "Also tabulate single-order curves past loss of contact (about 25 times the linear runs).", False
    )
    large_amplitudes: str | None = option_field(
        "Comma-separated OOR amplitudes in mm of those curves (implies --large-amplitude; "
        "default 0.02,0.04,...,0.25)."
    )
    extend: Path | None = option_field(
        "Add the large-amplitude curves to this existing calibration file instead of rebuilding "
        "it (its linear table, orders, speeds and model are kept); --params must be those it was built with."
    )

    def speeds_kmh(self, default: Sequence[float]) -> list[float]:
        """The ``--speeds`` as numbers (``default`` when not given).

        Raises
        ------
        ValueError
            If they are not numbers separated by commas.
        """
        if self.speeds is None:
            return list(default)
        try:
            return [float(s) for s in self.speeds.split(",") if s.strip()]
        except ValueError as exc:
            raise ValueError(f"--speeds must be numbers separated by commas, was {self.speeds!r}") from exc

    def amplitudes_mm(self, default: tuple[float, ...]) -> tuple[float, ...] | None:
        """The large-amplitude curves' amplitudes: ``--large-amplitudes``, else ``default`` with
        ``--large-amplitude`` or ``--extend``, else None (no curves).

        Raises
        ------
        ValueError
            If ``--large-amplitudes`` is not one or more numbers separated by commas.
        """
        if self.large_amplitudes is None:
            return default if self.large_amplitude or self.extend is not None else None
        try:
            amps = tuple(float(a) for a in self.large_amplitudes.split(",") if a.strip())
        except ValueError as exc:
            raise ValueError(
                f"--large-amplitudes must be numbers (mm) separated by commas, was {self.large_amplitudes!r}"
            ) from exc
        if not amps:
            raise ValueError(f"--large-amplitudes must list at least one amplitude, was {self.large_amplitudes!r}")
        return amps


@dataclass(frozen=True)
class MeasuredOptions:
    """The options of ``calibrate`` that apply with ``--measured`` only (an option group)."""

    report_json: Path | None = option_field("With --measured: also write the fit report (JSON) here.")
    fitted_params: Path | None = option_field(
        "With --measured: also write the fitted vehicle as a parameter file (TOML) for --params."
    )
    check: bool = option_field(
        "With --measured: check the fitted table with the full simulator at the fitted parameters "
        "(3 speeds, about 6 runs of 0.6-3.5 s of signal; --workers in parallel).",
        False,
    )
    config: Path | None = option_field(
        "With --measured: TOML file with the [io] reader settings and the [analysis] settings "
        "the recordings are read and analysed with (as 'polywheel analyze --config')."
    )
    model_ratios: bool = option_field(
        "With --measured: keep the fitted model's cross-talk ratios everywhere instead of those the runs "
        "measure (a measured order no other wheel of its bogie has a row of is taken as a lone source: "
        "use this when the file does not list every measured order of a run's wheels).",
        False,
    )

    def given(self) -> list[str]:
        """The flags of the options given, in the order above."""
        return [flag_of(f.name) for f in fields(self) if getattr(self, f.name) not in (None, False)]


def _clock(seconds: float) -> str:
    """``m:ss`` (``h:mm:ss`` from an hour)."""
    s = max(int(round(seconds)), 0)
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


def eta_text(done: int, total: int, elapsed_s: float, first_s: float | None = None, unit: str = "speeds") -> str:
    """``"3/20 speeds, 0:45 elapsed, about 4:15 left"``: the time left at the pace so far.

    ``first_s``: when the first item was done; from the second on, the pace leaves it
    out (it holds the one-off compilation of the simulator's kernels). ``unit``: what is
    counted (``"speeds"``, ``"runs"``).
    """
    text = f"{done}/{total} {unit}, {_clock(elapsed_s)} elapsed"
    if 0 < done < total:
        pace = (elapsed_s - first_s) / (done - 1) if first_s is not None and done >= 2 else elapsed_s / done
        text += f", about {_clock(pace * (total - done))} left"
    return text


class SpeedProgress:
    """How ``calibrate --params`` shows its progress: a rich bar with an ETA on a terminal,
    else one line per simulated item (``unit``: speeds, runs) with the time elapsed and left
    (``| tee log``; a line at most every ``every_s`` seconds, and the last).

    Called as ``progress(done, total)`` by the calibration builders.
    """

    def __init__(self, *, enabled: bool | None = None, stream: Any = None,
                 clock: Callable[[], float] = time.monotonic, unit: str = "speeds", every_s: float = 0.0) -> None:
        from polywheel.report.progress import progress_enabled

        self._stream = stream if stream is not None else sys.stderr
        self._bar_wanted = progress_enabled(self._stream) if enabled is None else enabled
        self._clock = clock
        self._unit = unit
        self._every_s = every_s
        self._last: float | None = None
        self._t0 = clock()
        self._first: float | None = None
        self._bar: Any = None
        self._context: Any = None

    def __call__(self, done: int, total: int) -> None:
        if self._bar_wanted:
            if self._bar is None:
                from polywheel.report.progress import progress

                self._context = progress(f"calibrate: simulating {self._unit}", total=total, enabled=True,
                                         stream=self._stream, delay_s=0.0)
                self._bar = self._context.__enter__()
            self._bar.update(completed=done, total=total)
            return
        elapsed = self._clock() - self._t0
        if done >= 1 and self._first is None:
            self._first = elapsed
        if 0 < done < total and self._last is not None and elapsed - self._last < self._every_s:
            return
        self._last = elapsed
        self._stream.write(f"calibrate: {eta_text(done, total, elapsed, self._first, self._unit)}\n")
        self._stream.flush()

    def close(self) -> None:
        """Remove the bar (nothing to do for lines)."""
        if self._context is not None:
            self._context.__exit__(None, None, None)
            self._context = self._bar = None


def is_polywheel_calibration(path: Path) -> bool:
    """True when ``path`` holds a calibration polywheel wrote (``Calibration.save``'s JSON).

    That document is an object whose ``format`` is ``polywheel-calibration/<version>``
    and which carries the table (``orders``, ``speeds_kmh``, ``sensitivity_ms2_per_mm``).
    """

    try:
        doc = read_json_document(path)
    except ValueError:
        return False
    return (
        isinstance(doc, dict)
        and isinstance(doc.get("format"), str)
        and doc["format"].startswith("polywheel-calibration/")
        and {"orders", "speeds_kmh", "sensitivity_ms2_per_mm"} <= set(doc)
    )


#: Keys of the fit report ``--report-json`` writes (:meth:`polywheel.calibration.fit.FitReport.to_dict`).
_FIT_REPORT_KEYS = frozenset({"parameters", "residuals", "rms_db", "cv_error_db", "n_pairs", "n_recordings"})


def is_fit_report(path: Path) -> bool:
    """True when ``path`` holds a fit report polywheel wrote (``--report-json``), or findings JSON.

    A rerun may replace its own report; anything else is refused (the rule of every output).
    """

    from polywheel.cli._common import is_polywheel_json

    try:
        doc = read_json_document(path)
    except ValueError:
        return False
    return (isinstance(doc, dict) and _FIT_REPORT_KEYS <= set(doc)) or is_polywheel_json(path)


def register(app: typer.Typer) -> None:
    """Add the `calibrate` command to `app`."""

    @app.command("calibrate")
    @guarded
    @option_group(TableOptions, "table")
    @option_group(MeasuredOptions, "measured_only")
    @with_reader_options
    def calibrate_command(
        params: Path | None = typer.Option(
            None, "--params", help="TOML parameter file (default: the seed's Table 1 vehicle)."
        ),
        out: Path = typer.Option(
            Path("calibration.json"), "--out", help="Calibration file to write (JSON)."
        ),
        workers: int | None = typer.Option(
            None, "--workers",
            help="Processes (one simulated run each; default: one per CPU this process may use).",
        ),
        track_base: str | None = typer.Option(
            None, "--track-base",
            help="What carries the slab, as 'simulate --track-base', in the simulated or fitted model: "
            "rigid-foundation (default), subgrade (a foundation beam on the subgrade: the [track] "
            "foundation_* and subgrade_* settings of --params) or rigid-slab (no slab).",
        ),
        *,
        table: TableOptions,
        measured: Path | None = typer.Option(
            None, "--measured",
            help="Fit the calibration to workshop measurements of wheels instead of simulating: a CSV "
            "recording,wheel,order,amplitude_mm (or recording,wheel,wavelength_m,level_db); --params is the start.",
        ),
        measured_only: MeasuredOptions,
        reader: ReaderFlags,
    ) -> None:
        """Simulate the axle-box acceleration per mm of OOR by order and speed (the seed's Table 2).

        Use the file with 'polywheel analyze --calibration FILE' (or the
        'calibration' setting of an analysis config). With --large-amplitude
        (or --extend FILE) the calibration also reads polygons past loss of
        wheel-rail contact instead of reporting a lower bound there. With
        --measured the recordings are read as 'polywheel analyze' reads them,
        with the same reader flags (--units, --fs, --decimal ...) and [io] settings.
        """
        from polywheel._files import atomic_output, check_file_replaceable
        from polywheel.calibration.build import (
            DEFAULT_LARGE_AMPLITUDES_MM,
            DEFAULT_SPEEDS_KMH,
            build_calibration,
            extend_large_amplitude,
            runs_per_speed,
        )
        from polywheel.calibration.model import load_calibration
        from polywheel.calibration.receptance import TRACK_BASES
        from polywheel.params import default_parameters, load_parameters

        if track_base is not None and track_base not in TRACK_BASES:
            raise ValueError(f"--track-base must be one of {', '.join(TRACK_BASES)}, was {track_base!r}")
        # [io] settings (file < environment < flags) are validated in both modes, and a bad one named
        resolve_reader_options(measured_only.config, reader)
        if measured is not None:
            given = [name for name, value in (
                ("--speeds", table.speeds), ("--extend", table.extend), ("--large-amplitudes", table.large_amplitudes),
                ("--max-order", table.max_order),
            ) if value is not None] + [name for name, on in (
                ("--large-amplitude", table.large_amplitude), ("--model", table.model != "full"),
            ) if on]
            if given:
                raise ValueError(f"--measured cannot be combined with {', '.join(given)} "
                                 f"(the fitted table covers orders 1-{DEFAULT_MAX_ORDER} at 30-400 km/h)")
            _calibrate_measured(measured, out, params, 1 if workers is None else workers, measured_only.report_json,
                                measured_only.fitted_params, measured_only.check, config=measured_only.config,
                                reader=reader, track_base=track_base or TRACK_BASES[0],
                                model_ratios=measured_only.model_ratios)
            return
        needs_measured = measured_only.given() + [flag_of(key.removeprefix("io.")) for key in reader.as_io_flags()]
        if needs_measured:
            raise ValueError(f"{needs_measured[0]} needs --measured (it is about the measured recordings; "
                             "the simulator mode reads none)")
        max_order = DEFAULT_MAX_ORDER if table.max_order is None else table.max_order
        model, extend = table.model, table.extend
        if track_base is not None and extend is not None:
            raise ValueError("--track-base cannot be combined with --extend (the file's track base is kept)")
        if workers is not None and workers < 1:
            raise ValueError(f"--workers must be >= 1, was {workers}")
        if model not in ("full", "wheelset"):
            raise ValueError(f"--model must be 'full' or 'wheelset', was {model!r}")
        speed_list = table.speeds_kmh(DEFAULT_SPEEDS_KMH)
        amps = table.amplitudes_mm(DEFAULT_LARGE_AMPLITUDES_MM)
        if extend is not None and table.speeds is not None:
            raise ValueError("--speeds cannot be combined with --extend (the file's speeds are kept)")
        if extend is not None:
            require_input_file(extend, "calibration file")
        if params is not None:
            require_input_file(params, "parameter file")
        p = load_parameters(params) if params is not None else default_parameters()
        out = Path(out)
        if not out.parent.exists():
            raise ValueError(f"--out {out}: folder {out.parent} does not exist")
        check_file_replaceable(out, is_polywheel_calibration)  # before the simulations, not after
        announce_cold_kernels()  # the first simulation compiles the simulator's kernels (~30 s)

        # the linear table: one step per simulated run; --extend: one per speed
        progress = SpeedProgress(unit="speeds" if extend is not None else "runs", every_s=5.0)
        if extend is None:
            progress(0, len(speed_list) * runs_per_speed(max_order, model))  # the bar (and its clock) from the start
        try:
            if extend is not None:
                try:
                    cal = extend_large_amplitude(
                        load_calibration(extend), p, amplitudes_mm=amps or DEFAULT_LARGE_AMPLITUDES_MM,
                        workers=workers, progress=progress,
                    )
                except ValueError as exc:
                    raise ValueError(f"--extend {extend}: {exc}") from exc
                cal.metadata["large_amplitude"]["extended_file"] = str(extend)
            else:
                cal = build_calibration(
                    p, speeds_kmh=speed_list, max_order=max_order, model=model, workers=workers,
                    progress=progress, large_amplitudes_mm=amps, track_base=track_base or TRACK_BASES[0],
                )
        finally:
            progress.close()
        if params is not None:
            cal.metadata["params_file"] = str(params)
        atomic_output(out, cal.save, replaceable=is_polywheel_calibration)
        la = cal.large_amplitude
        curves = "" if la is None else f", large-amplitude curves in {int(la.has_curve.sum())} cells"
        typer.echo(
            f"wrote {out}: orders 1-{cal.orders[-1]}, speeds {cal.speeds_kmh[0]:g}-{cal.speeds_kmh[-1]:g} km/h"
            + curves
        )


def _calibrate_measured(measured: Path, out: Path, params: Path | None, workers: int,
                        report_json: Path | None, fitted_params: Path | None = None, check: bool = False,
                        *, config: Path | None = None, reader: ReaderFlags | None = None,
                        track_base: str = "rigid-foundation", model_ratios: bool = False) -> None:
    """``polywheel calibrate --measured``: pairs from the recordings, the fit, the files.

    The recordings are read with the reader flags and ``[io]`` settings of ``config``
    (file < environment < flags), as ``polywheel analyze`` reads them.
    """
    from polywheel._files import atomic_output, check_distinct_outputs, check_file_replaceable
    from polywheel.calibration.fit import DEFAULT_FIT_PARAMETERS, min_pairs
    from polywheel.calibration.measurements import read_measurements
    from polywheel.calibration.workflow import calibrate_measured, save_fitted_parameters
    from polywheel.cli._analyze import load_analysis_config
    from polywheel.cli._common import check_json_output, write_json_output
    from polywheel.io.loading import read_options_from_settings
    from polywheel.params import default_parameters, is_polywheel_parameters, load_parameters

    if workers < 1:
        raise ValueError(f"--workers must be >= 1, was {workers}")
    require_input_file(measured, "measurement file")
    if params is not None:
        require_input_file(params, "parameter file")
    p = load_parameters(params) if params is not None else default_parameters()
    out = Path(out)
    # every output before any work: no two the same file (--report-json equal to --out)
    check_distinct_outputs([("--out", out, False), ("--report-json", report_json, False),
                            ("--fitted-params", fitted_params, False)])
    if not out.parent.exists():
        raise ValueError(f"--out {out}: folder {out.parent} does not exist")
    check_file_replaceable(out, is_polywheel_calibration)
    if report_json is not None:
        check_json_output(str(report_json), [measured], option="--report-json", replaceable=is_fit_report)
    if fitted_params is not None:
        fitted_params = Path(fitted_params)
        if not fitted_params.parent.exists():
            raise ValueError(f"--fitted-params {fitted_params}: folder {fitted_params.parent} does not exist")
        if params is not None and fitted_params.resolve() == params.resolve():
            raise ValueError(f"--fitted-params {fitted_params} is the --params file it starts from; name another")
        check_file_replaceable(fitted_params, is_polywheel_parameters)
    rows, form = read_measurements(measured)
    need = min_pairs(len(DEFAULT_FIT_PARAMETERS))
    if len(rows) < need:
        raise ValueError(
            f"too few measurements: {len(rows)} rows in {measured}, {need} measured orders needed to fit "
            f"{len(DEFAULT_FIT_PARAMETERS)} parameters ({', '.join(DEFAULT_FIT_PARAMETERS)})"
        )
    cfg, effective = load_analysis_config(config, {}, (reader or ReaderFlags()).as_io_flags())
    read_options = read_options_from_settings(effective.section("io"), effective.sources)
    for recording in dict.fromkeys(r.recording for r in rows):  # a flag for another format: refused now
        try:
            check_reader_options_apply(recording, read_options, effective.sources)
        except ValueError as exc:
            raise ValueError(f"{measured}: recording {recording.name}: {exc}") from None
    if check:
        announce_cold_kernels()  # --check runs the simulator
    left_out: list[str] = []

    def warn(message: str) -> None:
        left_out.append(message)
        typer.echo(f"warning: {message}", err=True)

    def progress(stage: str, done: int, total: int) -> None:
        what = {"analyse": "analysed recording", "re-read": "re-read with the fitted cross-talk, recording",
                "check": "simulator check, speed"}[stage]
        typer.echo(f"calibrate: {what} {done}/{total}", err=True)

    result = calibrate_measured(rows, p, config=cfg, source=measured, workers=workers,
                                vehicle=params.stem if params is not None else "", check=check, warn=warn,
                                progress=progress, read_options=read_options,
                                fit_options={"track_base": track_base}, measured_ratios=not model_ratios)
    cal, report = result.calibration, result.report
    report.warnings[:0] = left_out
    cal.metadata["measurements"] = {"file": str(measured), "form": form, "rows": len(rows),
                                    "pairs_used": report.n_pairs, "left_out": left_out}
    cal.metadata["fit"] = report.to_dict()
    if params is not None:
        cal.metadata["params_file"] = str(params)
    if fitted_params is not None:
        cal.metadata["fitted_params_file"] = str(fitted_params)
    atomic_output(out, cal.save, replaceable=is_polywheel_calibration)
    if fitted_params is not None:
        save_fitted_parameters(fitted_params, result.fitted_params, report, measured)
    if report_json is not None:
        write_json_output(report.to_dict(), str(report_json), [measured], option="--report-json",
                          replaceable=is_fit_report)
    for line in report.lines():
        typer.echo(line)
    for w in report.warnings[len(left_out):]:
        typer.echo(f"warning: {w}", err=True)
    typer.echo(
        f"wrote {out}: orders 1-{cal.orders[-1]}, speeds {cal.speeds_kmh[0]:g}-{cal.speeds_kmh[-1]:g} km/h, "
        f"measured calibration, uncertainty {cal.metadata['uncertainty_db']:.2f} dB "
        f"(leave-one-recording-out {report.cv_error_db:.2f} dB, not below the model's own error)"
    )
    if fitted_params is not None:
        typer.echo(f"wrote {fitted_params}: the fitted vehicle (use with --params)")
