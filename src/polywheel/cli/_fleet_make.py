"""`polywheel fleet calibrate` and `fleet simulate-fleet`, and where the fleet's store is.

Registered on the ``fleet`` command group by :mod:`polywheel.cli._fleet`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer

from polywheel._files import require_input_file
from polywheel.cli._common import fail, guarded, option_field, option_group, print_json

__all__ = [
    "DEFAULT_STORE",
    "fleet_calibrate_command",
    "fleet_simulate_command",
    "STORE_OPTION",
    "JSON_SUMMARY_OPTION",
    "JSON_DOCUMENT_OPTION",
    "SEVERITY_OPTION",
    "THRESHOLD_DB_OPTION",
]

#: Store used when neither ``--store`` nor ``$POLYWHEEL_STORE`` is given.
DEFAULT_STORE = "polywheel_fleet.db"

_STORE_HELP = "Results store: sqlite:///file.db, postgresql://user:pw@host/db or a file path [env POLYWHEEL_STORE]."

# Options several fleet commands share (one definition, the same help everywhere).
#: ``--store`` of every fleet command.
STORE_OPTION: Any = typer.Option(None, "--store", help=_STORE_HELP)
#: ``--json`` of a command that prints one summary of what it did.
JSON_SUMMARY_OPTION: Any = typer.Option(False, "--json", help="Print one JSON summary.")
#: ``--severity`` and ``--threshold-db``: the threshold of ``fleet history`` and ``fleet status``.
SEVERITY_OPTION: Any = typer.Option("high", "--severity", help="Class whose start is the threshold.")
THRESHOLD_DB_OPTION: Any = typer.Option(None, "--threshold-db", help="Threshold level (dB re 1 µm) instead.")
#: ``--json`` of a command that prints what it read.
JSON_DOCUMENT_OPTION: Any = typer.Option(False, "--json", help="Print one JSON document.")


def _store_target(store: str | None) -> str:
    return store or os.environ.get("POLYWHEEL_STORE") or DEFAULT_STORE



@guarded
def fleet_calibrate_command(
    measured: Path = typer.Option(
        ..., "--measured",
        help="Workshop measurements: CSV train,car,wheel,date,order,amplitude_mm (or "
        "train,car,wheel,date,wavelength_m,level_db).",
    ),
    store: str | None = STORE_OPTION,
    window_days: float = typer.Option(
        14.0, "--window-days", help="Join a measurement with the nearest recording within this many days."
    ),
    vehicle: str | None = typer.Option(
        None, "--vehicle",
        help="Name of the vehicle (type) the calibration is for (default: the one train measured).",
    ),
    trains: str | None = typer.Option(
        None, "--trains", help="Comma-separated trains the calibration applies to (default: those measured)."
    ),
    params: Path | None = typer.Option(
        None, "--params", help="TOML parameter file to start the fit from (default: the seed's Table 1)."
    ),
    workers: int = typer.Option(1, "--workers", help="Processes for the fit's cross-validation."),
    track_base: str = typer.Option(
        "rigid-foundation", "--track-base",
        help="What carries the slab in the fitted model, as 'calibrate --measured --track-base': "
        "rigid-foundation, subgrade or rigid-slab.",
    ),
    json_output: bool = JSON_SUMMARY_OPTION,
) -> None:
    """Fit a vehicle's calibration to measured wheels from the store's lines; re-read its stored amplitudes.

    Each measured wheel (train, car, wheel) is joined with its nearest stored
    recording within --window-days of the date; the pair uses the line
    acceleration the store kept, so no recording is read again. The
    calibration is stored for the vehicle's trains (fleet analyze uses it from
    then on) and every stored amplitude of those trains is re-read with it.
    """
    from polywheel.calibration.receptance import TRACK_BASES
    from polywheel.fleet import open_store
    from polywheel.fleet.calibration import fleet_calibrate, read_fleet_measurements
    from polywheel.params import default_parameters, load_parameters

    if workers < 1:
        fail(f"--workers must be >= 1, was {workers}")
    if track_base not in TRACK_BASES:
        fail(f"--track-base must be one of {', '.join(TRACK_BASES)}, was {track_base!r}")
    if not (math.isfinite(window_days) and window_days > 0):
        fail(f"--window-days must be a number > 0, was {window_days:g}")
    if vehicle is not None and not vehicle.strip():
        fail("--vehicle must not be empty")
    train_list = None if trains is None else [t.strip() for t in trains.split(",") if t.strip()]
    if train_list is not None and not train_list:
        fail(f"--trains must name at least one train, was {trains!r}")
    if params is not None:
        require_input_file(params, "parameter file")
    p = load_parameters(params) if params is not None else default_parameters()
    rows, form = read_fleet_measurements(measured)
    warnings: list[str] = []

    def warn(message: str) -> None:
        warnings.append(message)
        typer.echo(f"warning: {message}", err=True)

    with open_store(_store_target(store), create=False) as st:
        result = fleet_calibrate(st, rows, params=p, window_days=window_days, vehicle=vehicle,
                                 trains=train_list, workers=workers, source=measured, warn=warn,
                                 track_base=track_base)
        url = st.url
    cal, report = result.calibration, result.report
    if json_output:
        print_json({
            "store": url, "calibration_id": result.calibration_id, "vehicle": result.vehicle,
            "trains": result.trains, "form": form, "measurements": len(rows), "pairs": len(result.join.pairs),
            "unmatched": result.join.unmatched, "left_out": result.join.left_out,
            "uncertainty_db": cal.metadata["uncertainty_db"], "cv_error_db": report.cv_error_db,
            "reread": result.reread.to_dict(), "warnings": result.warnings,
        })
        return
    for line in report.lines():
        typer.echo(line)
    for w in result.warnings:
        typer.echo(f"warning: {w}", err=True)
    typer.echo(
        f"stored calibration #{result.calibration_id} for vehicle {result.vehicle} (train(s) "
        f"{', '.join(result.trains)}) in {url}: {len(result.join.pairs)} pairs of {len(rows)} measured orders"
        + (f" ({len(warnings)} left out or not matched)" if warnings else "")
        + f", uncertainty {cal.metadata['uncertainty_db']:.2f} dB (leave-one-recording-out {report.cv_error_db:.2f} dB)"
    )
    for line in result.reread.lines():
        typer.echo(line)


@dataclass(frozen=True)
class RouteOptions:
    """The route options of ``fleet simulate-fleet`` (an option group).

    Its sections and the one whose rails carry a corrugation.
    """

    sections: str | None = option_field(
        "Comma-separated route sections, e.g. A,B: each train-day records one run per section."
    )
    corrugated_section: str | None = option_field(
        "The section whose rails carry a corrugation (one of --sections)."
    )
    corrugation_order: float | None = option_field(
        "The corrugation's order on the nominal wheel (2 pi R / wavelength; with --corrugated-section) "
        "[default: 17.03]."
    )

    def simulate_fleet_keywords(self, default_order: float) -> dict[str, Any]:
        """The route as :func:`polywheel.fleet.simulate_fleet`'s keywords.

        ``default_order`` is the corrugation's order when ``--corrugation-order`` is not given.
        """
        return {
            "sections": None if self.sections is None else [x.strip() for x in self.sections.split(",")],
            "corrugated_section": self.corrugated_section,
            "corrugation_order": default_order if self.corrugation_order is None else self.corrugation_order,
        }


@guarded
@option_group(RouteOptions, "route")
def fleet_simulate_command(
    out: Path = typer.Option(..., "--out", help="Output directory."),
    trains: int = typer.Option(
        ..., "--trains", help="Number of trains (one car, 8 axle boxes each)."
    ),
    days: int = typer.Option(..., "--days", help="Days of daily recordings."),
    seed: int = typer.Option(0, "--seed", help="Seed of the fleet and of every simulation."),
    duration: float | None = typer.Option(
        None, "--duration",
        help="Seconds per recording [default: 40 wheel revolutions at --speed-kmh, 1.4 s at "
        "300 km/h: enough for the persistence test].",
    ),
    fs: float = typer.Option(5000.0, "--fs", help="Sampling rate (Hz)."),
    speed_kmh: float = typer.Option(300.0, "--speed-kmh", help="Running speed."),
    file_format: str = typer.Option("h5", "--format", help="h5 or csv."),
    layout: str = typer.Option(
        "car",
        "--layout",
        help="car: one file per car and day with all 8 channels (as on-board systems write); "
        "axlebox: one file per axle box and day.",
    ),
    model: str = typer.Option("full", "--model", help="full (coupled car) or wheelset (quicker, per wheel)."),
    wheels: str | None = typer.Option(
        None, "--wheels", help="Comma-separated axle boxes recorded, e.g. 1L,1R (default all eight)."
    ),
    *,
    route: RouteOptions,
    json_output: bool = JSON_SUMMARY_OPTION,
) -> None:
    """Write a synthetic fleet (catalog.csv + truth.json + one file per car, or per axle box, per day)."""
    from polywheel.fleet import simulate_fleet
    from polywheel.fleet.simulate import DEFAULT_CORRUGATION_ORDER, fair_duration_s

    if route.corrugation_order is not None and route.corrugated_section is None:
        fail("--corrugation-order needs --corrugated-section (the section whose rails carry the corrugation)")

    if duration is None:
        duration = fair_duration_s(speed_kmh)
    result = simulate_fleet(
        out,
        trains=trains,
        days=days,
        seed=seed,
        duration=duration,
        fs=fs,
        speed_kmh=speed_kmh,
        file_format=file_format,
        layout=layout,
        model=model,
        wheels=None if wheels is None else [w.strip() for w in wheels.split(",")],
        **route.simulate_fleet_keywords(DEFAULT_CORRUGATION_ORDER),
    )
    if json_output:
        print_json({k: result[k] for k in ("catalog", "truth", "n_recordings", "n_runs", "layout")})
        return
    typer.echo(
        f"wrote {result['n_recordings']} recording file(s) of {result['n_runs']} car run(s) "
        f"({result['layout']} layout); catalog {result['catalog']}, truth {result['truth']}"
    )
