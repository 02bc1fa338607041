"""`polywheel paper`: regenerate the seed's Tables 2-3 and Figures 4-11 beside the published numbers."""

from __future__ import annotations

from pathlib import Path

import typer

from polywheel.cli._common import guarded, print_json


@guarded
def paper_command(
    quick: bool = typer.Option(
        False, "--quick", help="A few orders and speeds, short records (minutes on 2 cores)."
    ),
    out: Path = typer.Option(
        Path("paper-report"), "--out", "-o", help="Report directory (paper.md, CSV, PNG)."
    ),
    workers: int = typer.Option(
        0, "--workers", "-j", help="Worker processes (0: one per available CPU; 1: no pool)."
    ),
    cache: Path = typer.Option(
        None, "--cache", help="Cell cache directory (default OUT/cache); a rerun computes only what is missing."
    ),
    six_amplitudes: bool = typer.Option(
        False, "--six-amplitudes",
        help="Full run at 6 of the seed's 12 amplitudes (1050 sweep cells instead of 2100).",
    ),
    no_figures: bool = typer.Option(False, "--no-figures", help="Skip the PNG figures."),
    json_out: bool = typer.Option(
        False, "--json", help="Print the headline numbers as JSON on stdout (no progress bar)."
    ),
) -> None:
    """Reproduce the seed paper's Tables 2-3 and Figures 4-11 and compare with its numbers.

    Runs the sweep (orders x speeds x amplitudes) in parallel with a cache, the
    time-frequency cases of Figs. 7-11, and writes OUT/paper.md with the tables
    side by side (ratios, trend agreement, explanations), CSV files and PNG figures.
    """
    if workers < 0:
        raise ValueError(f"--workers must be >= 0, was {workers}")
    if quick and six_amplitudes:
        raise ValueError("--six-amplitudes applies to the full run, not with --quick")
    from polywheel.paper.report import headline_numbers
    from polywheel.paper.reproduce import SIX_AMPLITUDES_MM, full_plan, reproduce

    plan = full_plan(amplitudes_mm=SIX_AMPLITUDES_MM) if six_amplitudes else None
    summary = reproduce(
        out,
        plan=plan,
        quick=quick,
        workers=workers or None,
        cache_dir=cache,
        progress=False if json_out else None,
        figures=not no_figures,
    )
    head = headline_numbers(summary)
    if json_out:
        print_json({**head, "report": summary["paths"]["markdown"]})
        return
    stats = summary["stats"]
    r2 = head["table2_ratio"]
    typer.echo(
        f"wrote {summary['paths']['markdown']} ({stats.computed} cells computed, {stats.cached} cached, "
        f"{summary['wall_s']:.1f} s); Table 2 ours/paper median {r2['median']:.2f} "
        f"(range {r2['min']:.2f}-{r2['max']:.2f})",
        err=True,
    )


def register(app: typer.Typer) -> None:
    """Add the `paper` command to `app`."""
    app.command("paper")(paper_command)
