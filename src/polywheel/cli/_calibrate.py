"""`polywheel calibrate`: rebuild the severity calibration for a vehicle's parameters."""

from __future__ import annotations

from pathlib import Path

import typer

from polywheel.cli._common import guarded

__all__ = ["register", "is_polywheel_calibration"]

#: Largest calibration file read to recognise it (a full large-amplitude table is a few MB).
_MAX_CALIBRATION_BYTES = 64 * 1024 * 1024


def is_polywheel_calibration(path: Path) -> bool:
    """True when ``path`` holds a calibration polywheel wrote (``Calibration.save``'s JSON).

    That document is an object whose ``format`` is ``polywheel-calibration/<version>``
    and which carries the table (``orders``, ``speeds_kmh``, ``sensitivity_ms2_per_mm``).
    """
    import json

    try:
        if path.stat().st_size > _MAX_CALIBRATION_BYTES:
            return False
        doc = json.loads(path.read_bytes())
    except (OSError, ValueError, RecursionError):
        return False
    return (
        isinstance(doc, dict)
        and isinstance(doc.get("format"), str)
        and doc["format"].startswith("polywheel-calibration/")
        and {"orders", "speeds_kmh", "sensitivity_ms2_per_mm"} <= set(doc)
    )


def register(app: typer.Typer) -> None:
    """Add the `calibrate` command to `app`."""

    @app.command("calibrate")
    @guarded
    def calibrate_command(
        params: Path | None = typer.Option(
            None, "--params", help="TOML parameter file (default: the seed's Table 1 vehicle)."
        ),
        out: Path = typer.Option(
            Path("calibration.json"), "--out", help="Calibration file to write (JSON)."
        ),
        workers: int = typer.Option(1, "--workers", help="Processes (one speed each)."),
        speeds: str | None = typer.Option(
            None, "--speeds", help="Comma-separated speeds in km/h (default 30,40,...,100,120,150,175,...,400)."
        ),
        max_order: int = typer.Option(
            40, "--max-order", help="Highest harmonic order (default 40: a 72 mm wavelength on a 0.46 m wheel)."
        ),
        model: str = typer.Option("full", "--model", help="Simulator model: full or wheelset (quick)."),
        large_amplitude: bool = typer.Option(
            False, "--large-amplitude",
            help="Also tabulate single-order curves past loss of contact (about 25 times the linear runs).",
        ),
        large_amplitudes: str | None = typer.Option(
            None, "--large-amplitudes",
            help="Comma-separated OOR amplitudes in mm of those curves (implies --large-amplitude; "
            "default 0.02,0.04,...,0.25).",
        ),
        extend: Path | None = typer.Option(
            None, "--extend",
            help="Add the large-amplitude curves to this existing calibration file instead of rebuilding "
            "it (its linear table, orders, speeds and model are kept); --params must be those it was built with.",
        ),
    ) -> None:
        """Simulate the axle-box acceleration per mm of OOR by order and speed (the seed's Table 2).

        Use the file with 'polywheel analyze --calibration FILE' (or the
        'calibration' setting of an analysis config). With --large-amplitude
        (or --extend FILE) the calibration also reads polygons past loss of
        wheel-rail contact instead of reporting a lower bound there.
        """
        from polywheel._files import atomic_output, check_file_replaceable
        from polywheel.detect.calibrate import (
            DEFAULT_LARGE_AMPLITUDES_MM,
            DEFAULT_SPEEDS_KMH,
            build_calibration,
            extend_large_amplitude,
        )
        from polywheel.detect.severity import load_calibration
        from polywheel.params import default_parameters, load_parameters

        if workers < 1:
            raise ValueError(f"--workers must be >= 1, was {workers}")
        if model not in ("full", "wheelset"):
            raise ValueError(f"--model must be 'full' or 'wheelset', was {model!r}")
        if speeds is None:
            speed_list = list(DEFAULT_SPEEDS_KMH)
        else:
            try:
                speed_list = [float(s) for s in speeds.split(",") if s.strip()]
            except ValueError as exc:
                raise ValueError(f"--speeds must be numbers separated by commas, was {speeds!r}") from exc
        amps: tuple[float, ...] | None = None
        if large_amplitudes is not None:
            try:
                amps = tuple(float(a) for a in large_amplitudes.split(",") if a.strip())
            except ValueError as exc:
                raise ValueError(
                    f"--large-amplitudes must be numbers (mm) separated by commas, was {large_amplitudes!r}"
                ) from exc
            if not amps:
                raise ValueError(f"--large-amplitudes must list at least one amplitude, was {large_amplitudes!r}")
        elif large_amplitude or extend is not None:
            amps = DEFAULT_LARGE_AMPLITUDES_MM
        if extend is not None and speeds is not None:
            raise ValueError("--speeds cannot be combined with --extend (the file's speeds are kept)")
        if extend is not None and not extend.is_file():
            raise FileNotFoundError(f"calibration file not found: {extend}")
        if params is not None and not params.is_file():
            raise FileNotFoundError(f"parameter file not found: {params}")
        p = load_parameters(params) if params is not None else default_parameters()
        out = Path(out)
        if not out.parent.exists():
            raise ValueError(f"--out {out}: folder {out.parent} does not exist")
        check_file_replaceable(out, is_polywheel_calibration)  # before the simulations, not after

        def progress(done: int, total: int) -> None:
            typer.echo(f"calibrate: speed {done}/{total}", err=True)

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
                p, speeds_kmh=speed_list, max_order=max_order, model=model, workers=workers, progress=progress,
                large_amplitudes_mm=amps,
            )
        if params is not None:
            cal.metadata["params_file"] = str(params)
        atomic_output(out, cal.save, replaceable=is_polywheel_calibration)
        la = cal.large_amplitude
        curves = "" if la is None else f", large-amplitude curves in {int(la.has_curve.sum())} cells"
        typer.echo(
            f"wrote {out}: orders 1-{cal.orders[-1]}, speeds {cal.speeds_kmh[0]:g}-{cal.speeds_kmh[-1]:g} km/h"
            + curves
        )
