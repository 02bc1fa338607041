"""The HTML report: ``index.html`` (self-contained), ``findings.json`` and PNGs in one folder."""

from __future__ import annotations

import base64
import datetime as _dt
import html
import math
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from polywheel._json import dumps as json_dumps
from polywheel.detect.config import DEFAULT_SEVERITY_THRESHOLDS_DB
from polywheel.detect.findings import SEVERITY_CLASSES
from polywheel.report.local_defects import (
    local_defects_html,
    local_defects_markdown,
    revolution_png,
)
from polywheel.report.markdown import md_code, md_text
from polywheel.report.plots import (
    figure_png,
    new_figure,
    plot_order_spectrum,
    plot_recording,
    plot_time_frequency,
)
from polywheel.report.roughness import roughness_html, roughness_markdown, roughness_png
from polywheel.report.text import (
    amplitude_text,
    attribution_text,
    calibration_note,
    class_bounds_mm,
    level_text,
    severity_text,
    uncertainty_text,
    unresolved_text,
    worst_finding,
)

if TYPE_CHECKING:
    from polywheel.detect.findings import ChannelAnalysis, ChannelFindings, Findings
    from polywheel.io import Recording
    from polywheel.report.progress import ProgressHandle

__all__ = ["write_report", "render_html", "render_markdown", "SEVERITY_COLOURS", "flatten_settings"]

#: Row background per severity class (and "none" for a round wheel).
SEVERITY_COLOURS = {
    "none": "#e8f5e9",
    "low": "#c8e6c9",
    "medium": "#fff59d",
    "high": "#ffcc80",
    "critical": "#ef9a9a",
}

_SEVERITY_MEANING = {
    "low": "within what fresh re-profiling leaves",
    "medium": "monitor it and watch the trend",
    "high": "plan re-profiling",
    "critical": "or loss of wheel-rail contact: re-profile before further high-speed service",
}


def _severity_legend(thresholds_db: tuple[float, float, float]) -> dict[str, str]:
    """Class -> its range in mm and dB (from the thresholds in force) and what to do."""
    mm = class_bounds_mm(thresholds_db)
    db = [f"{t:g}" for t in thresholds_db]
    ranges = {
        "low": f"below {mm[0]} mm (L < {db[0]} dB)",
        "medium": f"{mm[0]}-{mm[1]} mm ({db[0]} <= L < {db[1]} dB)",
        "high": f"{mm[1]}-{mm[2]} mm ({db[1]} <= L < {db[2]} dB)",
        "critical": f"{mm[2]} mm or more (L >= {db[2]} dB)",
    }
    return {k: f"{ranges[k]}: {_SEVERITY_MEANING[k]}" if k != "critical" else f"{ranges[k]}, {_SEVERITY_MEANING[k]}"
            for k in ranges}


#: Page width (CSS px) at or below which the findings table leaves out the channel, frequency,
#: acceleration and confidence columns (the wheel, order, severity and amplitude always show).
FINDINGS_NARROW_PX = 1000

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em;color:#222;max-width:1200px}
h1{font-size:1.6em}h2{font-size:1.25em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.5em 0}th,td{border:1px solid #bbb;padding:3px 8px;text-align:left}
th{background:#f0f0f0}td.num{text-align:right;font-variant-numeric:tabular-nums}
.verdict{font-size:1.2em;padding:.5em 1em;border-radius:4px;display:inline-block}
img{max-width:100%;height:auto}.pair{display:flex;gap:1em;flex-wrap:wrap}
.warn{color:#8a4b00}code{background:#f4f4f4;padding:0 3px}
.calibration{color:#444}.calibration.other-vehicle{color:#8a4b00;font-weight:600}
tr.not-judged{background:#e0e0e0;font-style:italic}tr.over-limit{background:#ffcdd2}
.table-box{max-width:100%;overflow-x:auto}
@media (max-width:FINDINGS_NARROW_PXpx){body{margin:1em}#findings-table .wide{display:none}}
""".replace("FINDINGS_NARROW_PX", str(FINDINGS_NARROW_PX))

#: Background of the verdict and rows of a channel that could not be judged (dead sensor, ...).
NOT_JUDGED_COLOUR = "#e0e0e0"


def _e(value: Any) -> str:
    return html.escape("" if value is None else str(value), quote=True)


def _num(value: Any, fmt: str) -> str:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return _e(value)
    return format(v, fmt) if math.isfinite(v) else _e(v)


def flatten_settings(settings: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """``{"a": {"b": 1}}`` -> ``[("a.b", 1)]`` (sorted within each level as given)."""
    out: list[tuple[str, Any]] = []
    for key, value in settings.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.extend(flatten_settings(value, name + "."))
        else:
            out.append((name, value))
    return out


def _setting(flat_name: str, *sources: Mapping[str, Any] | None) -> Any:
    """A detector setting from the first source that has it, under its flat name
    (``"max_order"``, as ``AnalysisConfig.to_flat_dict`` writes) or its place by stage
    (``["lines"]["max_order"]``, as ``to_dict`` and ``Findings.settings`` hold it); else ``None``."""
    path = _NESTED_PATHS.get(flat_name, (flat_name,))
    for source in sources:
        if not source:
            continue
        if flat_name in source:
            return source[flat_name]
        node: Any = source
        for part in path:
            node = node.get(part) if isinstance(node, Mapping) else None
        if node is not None:
            return node
    return None


def _nested_paths() -> dict[str, tuple[str, ...]]:
    from polywheel.detect.config import SECTIONS

    return {
        flat: (*section.split("."), leaf)
        for section, names in SECTIONS.items()
        for leaf, flat in names.items()
    }


#: Flat setting name -> its keys in the nested settings.
_NESTED_PATHS = _nested_paths()


def _data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "channel"


def _tf_png(detail: ChannelAnalysis, channel: ChannelFindings, dpi: int) -> bytes | None:
    eemd = getattr(detail, "eemd_wvd", None)
    if eemd is None:
        return None
    wvd = getattr(detail, "wvd", None)
    pictures = [("WVD", wvd)] if wvd is not None else []
    pictures.append(("EEMD-WVD", eemd))
    fig = new_figure(5.5 * len(pictures), 4.0, dpi=dpi)
    axes = fig.subplots(1, len(pictures), squeeze=False)[0]
    harmonics = getattr(detail, "harmonic_frequencies_hz", None)
    f = np.asarray(detail.frequencies, dtype=np.float64)
    fmax = None
    if harmonics is not None and len(harmonics):
        fmax = min(float(f[-1]), 1.1 * float(np.max(harmonics)))
    for ax, (label, picture) in zip(axes, pictures, strict=True):
        plot_time_frequency(
            ax,
            detail.times,
            f,
            picture,
            title=f"{label} — {channel.channel}",
            fmax=fmax,
            harmonics_hz=None
            if harmonics is None
            else list(np.asarray(harmonics, dtype=np.float64)),
        )
    return figure_png(fig)


def _order_png(detail: ChannelAnalysis, channel: ChannelFindings, max_order: int | None, dpi: int) -> bytes | None:
    if max_order is None:  # the channel's own order range (the default follows the wheel radius)
        harmonics = getattr(detail, "harmonic_frequencies_hz", None)
        max_order = len(harmonics) if harmonics is not None and len(harmonics) else 25
    found = [(o.order, o.severity) for o in channel.orders]
    if (
        getattr(detail, "order_axis", None) is not None
        and getattr(detail, "order_spectrum", None) is not None
    ):
        x = np.asarray(detail.order_axis, dtype=np.float64)
        y = np.asarray(detail.order_spectrum, dtype=np.float64)
        label = "harmonic order"
    elif getattr(detail, "eemd_wvd", None) is not None:
        harmonics = getattr(detail, "harmonic_frequencies_hz", None)
        if harmonics is not None and len(harmonics):
            f1 = float(np.asarray(harmonics, dtype=np.float64)[0])
        else:
            f1 = channel.speed_kmh / 3.6 / (2 * math.pi * channel.wheel_radius_m)
        if not f1 > 0:
            return None
        x = np.asarray(detail.frequencies, dtype=np.float64) / f1
        y = np.sqrt(
            np.clip(np.mean(np.asarray(detail.eemd_wvd, dtype=np.float64), axis=1), 0, None)
        )
        label = "harmonic order (frequency / f1, from the EEMD-WVD marginal)"
    else:
        return None
    fig = new_figure(8.0, 3.2, dpi=dpi)
    ax = fig.subplots()
    plot_order_spectrum(
        ax,
        x,
        y,
        max_order=max_order,
        found=found,
        title=f"order spectrum — {channel.channel}",
        xlabel=label,
        track_cancelled_order=float(getattr(detail, "track_cancelled_order", 0.0) or 0.0)
        if label == "harmonic order"
        else 0.0,
    )
    return figure_png(fig)


def render_html(
    findings: Findings,
    *,
    images: Mapping[str, str] | None = None,
    recording: Recording | None = None,
    settings: Mapping[str, Any] | None = None,
    version: str | None = None,
    generated: str | None = None,
) -> str:
    """The report page as a string; ``images`` maps a role (``"summary"``, ``"tf:<channel>"``,
    ``"orders:<channel>"``) to an ``src`` (a data URI or a file name)."""
    images = dict(images or {})
    settings = dict(settings if settings is not None else getattr(findings, "settings", {}) or {})
    version = version or getattr(findings, "version", "") or _package_version()
    parts: list[str] = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>polywheel report — {_e(getattr(findings, 'source', None) or 'recording')}</title>",
        f"<style>{_CSS}{''.join(f'tr.sev-{k}{{background:{v}}}' for k, v in SEVERITY_COLOURS.items())}</style>",
        "</head><body>",
        "<h1>Wheel polygon report</h1>",
    ]
    worst = _worst(findings)
    thresholds = _thresholds(settings, getattr(findings, "settings", None))
    verdict = _verdict(findings, thresholds=thresholds)
    colour = NOT_JUDGED_COLOUR if worst is None and _not_judged(findings) else SEVERITY_COLOURS[worst or "none"]
    parts.append(f'<p id="verdict" class="verdict" style="background:{colour}">{_e(verdict)}</p>')
    note = calibration_note(getattr(findings, "calibration", None))
    if note is not None and findings.polygon_detected:
        cal = getattr(findings, "calibration", None) or {}
        other = cal.get("kind") == "shipped-default" and not cal.get("recorded_vehicle")  # stands out only then
        parts.append(f'<p id="calibration-note" class="calibration{" other-vehicle" if other else ""}">{_e(note)}</p>')
    source = source_text(findings, recording)
    parts.append(
        "<p>" + (f"Source: <code>{_e(source)}</code>. " if source else "")
        + f"polywheel {_e(version)}. Generated {_e(generated or '')}.</p>"
    )

    # findings table
    parts.append('<h2 id="findings">Findings</h2>')
    # what decides comes first (wheel, order, severity, amplitude); on a narrow page (FINDINGS_NARROW_PX) the
    # channel, frequency, acceleration and confidence columns give way, and the table scrolls in its own box
    parts.append(
        '<div class="table-box"><table id="findings-table"><thead><tr><th>wheel</th><th class="wide">channel</th>'
        '<th>speed (km/h)</th><th>order</th><th>severity</th><th>amplitude (mm)</th>'
        '<th>roughness (dB re 1 µm)</th><th>uncertainty</th><th class="wide">frequency (Hz)</th>'
        '<th class="wide">acceleration (m/s²)</th><th class="wide">confidence</th>'
        "<th>attribution</th><th>state</th></tr></thead><tbody>"
    )
    for c in findings.channels:
        common = (
            f"<td>{_e(c.wheel_position or c.channel)}</td><td class=wide>{_e(c.channel)}</td>"
            f"<td class=num>{_num(c.speed_kmh, '.1f')}</td>"
        )
        if not _judged(c):
            parts.append(
                f'<tr class="not-judged" data-channel="{_e(c.channel)}" data-status="not_judged">{common}'
                f'<td colspan="10">not judged: {_e(c.status_reason)}</td></tr>'
            )
            continue
        if not c.orders:
            parts.append(
                f'<tr class="sev-none" data-channel="{_e(c.channel)}" data-severity="none">{common}'
                '<td colspan="10">no polygon</td></tr>'
            )
            continue
        for o in sorted(c.orders, key=lambda o: o.order):
            parts.append(
                f'<tr class="sev-{_e(o.severity)}" data-channel="{_e(c.channel)}" data-order="{int(o.order)}" '
                f'data-severity="{_e(o.severity)}" data-attribution="{_e(o.attribution)}">{common}'
                f"<td class=num>{int(o.order)}</td>"
                f"<td>{_e(severity_text(o))}</td>"
                f"<td class=num>{_e(amplitude_text(o.amplitude_mm, o.severity, thresholds, 4))}</td>"
                f"<td class=num>{_e(level_text(o.roughness_db, o.severity, thresholds))}</td>"
                f"<td>{_e(uncertainty_text(o) or '-')}</td>"
                f"<td class='num wide'>{_num(o.frequency_hz, '.1f')}</td>"
                f"<td class='num wide'>{_num(o.acceleration_ms2, '.3g')}</td>"
                f"<td class='num wide'>{_num(o.confidence, '.2f')}</td>"
                f"<td>{_e(_attribution_cell(o))}</td><td>{_e(o.state)}</td></tr>"
            )
    parts.append("</tbody></table></div>")
    parts.append(local_defects_html(findings, images))
    parts.append(
        '<table id="severity-legend"><tr><th>severity</th><th>meaning</th></tr>'
        + "".join(
            f'<tr class="sev-{k}"><td>{k}</td><td>{_e(v)}</td></tr>'
            for k, v in _severity_legend(thresholds).items()
        )
        + "</table>"
    )
    given = _setting("severity_thresholds_db", settings, getattr(findings, "settings", None))
    if given is not None:
        parts.append(
            f"<p>Classes by roughness level, thresholds {_e(given)} dB re 1 µm "
            "(low | medium | high | critical). The uncertainty is the calibration's RMS error; "
            "the class is stated with the others its amplitude range reaches.</p>"
        )

    warnings = list(getattr(findings, "warnings", ()) or ())
    for c in findings.channels:
        warnings.extend(f"{c.channel}: {w}" for w in getattr(c, "warnings", ()) or ())
    if warnings:
        parts.append(
            '<h2 id="warnings">Warnings</h2><ul id="warnings-list">'
            + "".join(f'<li class="warn">{_e(w)}</li>' for w in warnings)
            + "</ul>"
        )

    # recording summary
    parts.append('<h2 id="recording">Recording</h2>')
    if recording is not None:
        speed = (
            "unknown"
            if recording.speed is None
            else (
                f"{3.6 * float(np.min(recording.speed_series())):.1f}–{3.6 * float(np.max(recording.speed_series())):.1f}"
                if isinstance(recording.speed, np.ndarray)
                else f"{3.6 * float(recording.speed):.1f}"
            )
        )
        rows = [
            ("sampling rate", f"{recording.fs:g} Hz"),
            ("duration", f"{recording.duration:.4g} s ({recording.n_samples} samples)"),
            ("speed", f"{speed} km/h"),
            ("channels", str(len(recording.channels))),
        ]
        parts.append(
            '<table id="recording-summary">'
            + "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows)
            + "</table>"
        )
        parts.append(
            "<table><tr><th>channel</th><th>wheel</th><th>radius (m)</th><th>RMS (m/s²)</th>"
            "<th>peak (m/s²)</th></tr>"
        )
        radii: Mapping[str, float] = recording.wheel_radius  # type: ignore[assignment]  # a dict once built
        for name, values in recording.channels.items():
            parts.append(
                f"<tr><td>{_e(name)}</td><td>{_e(recording.positions.get(name) or '')}</td>"
                f"<td class=num>{_num(radii[name], '.4g')}</td>"
                f"<td class=num>{_num(np.sqrt(np.mean(np.square(values))), '.4g')}</td>"
                f"<td class=num>{_num(np.max(np.abs(values)), '.4g')}</td></tr>"
            )
        parts.append("</table>")
        if "summary" in images:
            parts.append(
                f'<img id="img-summary" alt="recording summary" src="{_e(images["summary"])}">'
            )
    else:
        parts.append("<p>(recording not given)</p>")

    # per channel pictures
    for c in findings.channels:
        tf, orders = images.get(f"tf:{c.channel}"), images.get(f"orders:{c.channel}")
        excluded = list(getattr(c, "excluded", ()) or ())
        if tf is None and orders is None and not excluded:
            continue
        parts.append(
            f'<h2 id="channel-{_e(_safe(c.channel))}">Channel {_e(c.channel)}'
            f"{' — wheel ' + _e(c.wheel_position) if c.wheel_position else ''}</h2>"
        )
        if tf is not None:
            parts.append(
                f'<div class="pair"><img alt="WVD and EEMD-WVD of {_e(c.channel)}" src="{_e(tf)}"></div>'
            )
        if orders is not None:
            parts.append(f'<img alt="order spectrum of {_e(c.channel)}" src="{_e(orders)}">')
        if excluded:
            parts.append(
                "<details><summary>lines seen but not reported as polygons "
                f"({len(excluded)})</summary><table><tr><th>frequency (Hz)</th><th>acceleration (m/s²)</th>"
                "<th>order estimate</th><th>rule</th><th>reason</th></tr>"
                + "".join(
                    f"<tr><td class=num>{_num(x.frequency_hz, '.1f')}</td>"
                    f"<td class=num>{_num(x.acceleration_ms2, '.3g')}</td>"
                    f"<td class=num>{_num(x.order_estimate, '.2f') if x.order_estimate is not None else ''}"
                    f"</td><td><code>{_e(x.rule)}</code></td><td>{_e(x.reason)}</td></tr>"
                    for x in excluded
                )
                + "</table></details>"
            )

    parts.extend(roughness_html(findings, images))
    parts.append(
        '<h2 id="settings">Settings</h2><table id="settings-table"><tr><th>setting</th><th>value</th></tr>'
    )
    parts.extend(
        f"<tr><td><code>{_e(k)}</code></td><td>{_e(json_dumps(v))}</td></tr>"
        for k, v in flatten_settings(settings)
    )
    parts.append(f"<tr><td><code>polywheel_version</code></td><td>{_e(version)}</td></tr></table>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def render_markdown(findings: Findings, *, settings: Mapping[str, Any] | None = None) -> str:
    """A plain-text (Markdown) summary of the findings, for an e-mail or a ticket."""
    thresholds = _thresholds(settings, getattr(findings, "settings", None))
    note = calibration_note(getattr(findings, "calibration", None))
    lines = [
        "# Wheel polygon report",
        "",
        (f"Source: {md_code(source_text(findings))}; " if source_text(findings) else "")
        + f"polywheel {getattr(findings, 'version', '') or _package_version()}.",
        "",
        f"**{md_text(_capitalised(_verdict(findings, sep=', ', thresholds=thresholds)))}**",
        "",
        *([md_text(note), ""] if note is not None and findings.polygon_detected else []),
        "| channel | wheel | speed (km/h) | order | amplitude (mm) | roughness (dB) | uncertainty | severity "
        "| confidence | attribution | state |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in findings.channels:
        name, wheel = md_text(c.channel), md_text(c.wheel_position or "")
        if not _judged(c):
            lines.append(
                f"| {name} | {wheel} | {c.speed_kmh:.1f} | — | — | — | — | "
                f"not judged: {md_text(c.status_reason)} |"
            )
        elif not c.orders:
            lines.append(f"| {name} | {wheel} | {c.speed_kmh:.1f} | — | — | — | — | none | — | — | — |")
        for o in sorted(c.orders, key=lambda o: o.order):
            lines.append(
                f"| {name} | {wheel} | {c.speed_kmh:.1f} | {o.order} | "
                f"{amplitude_text(o.amplitude_mm, o.severity, thresholds, 4)} | "
                f"{level_text(o.roughness_db, o.severity, thresholds)} | {uncertainty_text(o) or '—'} | "
                f"{severity_text(o)} | {o.confidence:.2f} | {md_text(_attribution_cell(o))} | {md_text(o.state)} |"
            )
    lines.extend(local_defects_markdown(findings))
    warnings = list(getattr(findings, "warnings", ()) or ())
    for c in findings.channels:
        warnings.extend(f"{c.channel}: {w}" for w in getattr(c, "warnings", ()) or ())
    if warnings:
        lines += ["", "Warnings:", ""] + [f"- {md_text(w)}" for w in warnings]
    excluded = [(c.channel, x) for c in findings.channels for x in c.excluded]
    if excluded:
        lines += [
            "",
            "Lines seen but not reported as polygons:",
            "",
            "| channel | frequency (Hz) | order estimate | rule | reason |",
            "|---|---|---|---|---|",
        ]
        lines += [
            f"| {md_text(channel)} | {x.frequency_hz:.1f} | "
            f"{'' if x.order_estimate is None else format(x.order_estimate, '.2f')} | "
            f"{md_code(x.rule) if x.rule else '—'} | {md_text(x.reason)} |"
            for channel, x in excluded
        ]
    lines += roughness_markdown(findings)
    lines += [
        "",
        "Settings: "
        + ", ".join(
            md_code(f"{k}={v!r}")
            for k, v in flatten_settings(
                dict(settings if settings is not None else getattr(findings, "settings", {}) or {})
            )
        ),
    ]
    return "\n".join(lines) + "\n"


def source_text(findings: Findings, recording: Recording | None = None) -> str | None:
    """Where the recording came from: its file, else what made it (a polywheel simulation), else ``None``.

    ``None`` leaves the "Source" out rather than printing a placeholder.
    """
    source = getattr(findings, "source", None)
    if source:
        return str(source)
    if recording is None:
        return None
    sim = (recording.provenance or {}).get("simulation")
    if isinstance(sim, Mapping):
        seed = sim.get("seed")
        return "a polywheel simulation" + (f" (seed {seed})" if seed is not None else "")
    made_by = (recording.metadata or {}).get("source")
    return str(made_by) if made_by else None


def _package_version() -> str:
    from polywheel import __version__

    return __version__


def _capitalised(text: str) -> str:
    return text[:1].upper() + text[1:]


def _attribution_cell(o: Any) -> str:
    """``wheel``, or ``unresolved: 1L / 2L / 2R`` (the candidates, this wheel first)."""
    if getattr(o, "attribution", "wheel") == "wheel":
        return "wheel"
    wheels = tuple(getattr(o, "possible_wheels", ()) or ())
    why = unresolved_text(o)
    return "unresolved: " + (" / ".join(wheels) if wheels else "any wheel (no position)") + (f" ({why})" if why else "")


def _judged(channel: ChannelFindings) -> bool:
    return getattr(channel, "status", "judged") == "judged"


def _not_judged(findings: Findings) -> list[ChannelFindings]:
    return [c for c in findings.channels if not _judged(c)]


def _verdict(
    findings: Findings, sep: str = " — ", thresholds: tuple[float, float, float] = DEFAULT_SEVERITY_THRESHOLDS_DB
) -> str:
    """``polygon found — worst severity: medium, possibly high — wheel 1L (axlebox_1L), order 24, ...``.

    Names the worst wheel, order, amplitude and level with its uncertainty; says
    when channels could not be judged.
    """
    worst = worst_finding(findings)
    skipped = _not_judged(findings)
    if worst is not None:
        c, o = worst
        who = f"wheel {c.wheel_position} ({c.channel})" if c.wheel_position else c.channel
        unc = uncertainty_text(o)
        verdict = (
            f"polygon found{sep}worst severity: {severity_text(o)}{sep}{who}, order {o.order}, "
            f"{amplitude_text(o.amplitude_mm, o.severity, thresholds)} mm, "
            f"{level_text(o.roughness_db, o.severity, thresholds)} dB" + (f" ({unc})" if unc else "")
            + attribution_text(o)  # a tentative or unresolved worst line is not stated as the wheel's
        )
    elif skipped and len(skipped) == len(findings.channels):
        return "not judged: " + "; ".join(f"{c.channel}: {c.status_reason}" for c in skipped)
    else:
        verdict = "no polygon found"
    if skipped:
        verdict += f" ({len(skipped)} channel(s) not judged: " + ", ".join(c.channel for c in skipped) + ")"
    return verdict


def _thresholds(*sources: Mapping[str, Any] | None) -> tuple[float, float, float]:
    """The severity thresholds in force (the default when no source has valid ones)."""
    given = _setting("severity_thresholds_db", *sources)
    try:
        lo, mid, hi = (float(t) for t in given)
    except (TypeError, ValueError):
        return DEFAULT_SEVERITY_THRESHOLDS_DB
    return (lo, mid, hi) if lo < mid < hi else DEFAULT_SEVERITY_THRESHOLDS_DB


def _worst(findings: Findings) -> str | None:
    worst = [c.worst_severity for c in findings.channels if c.worst_severity is not None]
    return max(worst, key=SEVERITY_CLASSES.index) if worst else None


def _write_images(
    tmp: Path,
    findings: Findings,
    recording: Recording | None,
    details: Mapping[str, ChannelAnalysis],
    max_order: int | None,
    dpi: int,
    bar: ProgressHandle,
) -> dict[str, str]:
    images: dict[str, str] = {}
    if recording is not None:
        fig = new_figure(9.0, 1.6 * (len(recording.channels) + 1) + 0.6, dpi=dpi)
        plot_recording(fig, recording)
        summary_png = figure_png(fig)
        (tmp / "recording.png").write_bytes(summary_png)
        images["summary"] = _data_uri(summary_png)
    bar.advance()
    for i, c in enumerate(findings.channels):
        rs = getattr(c, "roughness_spectrum", None)
        if rs is not None and rs.wavelength_m:
            rough = roughness_png(rs, title=f"roughness spectrum — {c.channel}", dpi=dpi)
            (tmp / f"{i:02d}_{_safe(c.channel)}_roughness.png").write_bytes(rough)
            images[f"roughness:{c.channel}"] = _data_uri(rough)
        for d in getattr(c, "local_defects", ()) or ():
            rev = revolution_png(d, f"revolution average — {c.wheel_position or c.channel}", dpi=dpi)
            if rev is not None:
                (tmp / f"{i:02d}_{_safe(c.channel)}_revolution.png").write_bytes(rev)
                images[f"revolution:{c.channel}"] = _data_uri(rev)
        detail = details.get(c.channel)
        if detail is None:
            continue
        stem = f"{i:02d}_{_safe(c.channel)}"
        png = _tf_png(detail, c, dpi)
        if png is not None:
            (tmp / f"{stem}_wvd_eemd-wvd.png").write_bytes(png)
            images[f"tf:{c.channel}"] = _data_uri(png)
        png = _order_png(detail, c, max_order, dpi)
        if png is not None:
            (tmp / f"{stem}_order-spectrum.png").write_bytes(png)
            images[f"orders:{c.channel}"] = _data_uri(png)
        bar.advance()
    return images


def write_report(
    out_dir: str | os.PathLike[str],
    findings: Findings,
    *,
    recording: Recording | None = None,
    details: Mapping[str, ChannelAnalysis] | None = None,
    settings: Mapping[str, Any] | None = None,
    max_order: int | None = None,
    dpi: int = 100,
) -> Path:
    """Write the report folder: ``index.html``, ``findings.json`` and the PNGs.

    Parameters
    ----------
    out_dir : path
        Folder to create. An existing folder is replaced as a whole, but only if it
        is empty or holds nothing but an earlier polywheel report (its
        ``.polywheel-report`` marker lists the files); never the current folder
        or a mount point (:func:`polywheel._files.atomic_folder`). Everything is
        written into a temporary folder beside it and renamed at the end, so an
        error leaves neither a half-written report nor a changed old one.
    findings : Findings
        What the analysis found (:class:`polywheel.detect.findings.Findings`).
    recording : Recording, optional
        For the recording summary (table and traces).
    details : dict of str to ChannelAnalysis, optional
        Per channel pictures: WVD / EEMD-WVD side by side, order spectrum.
    settings : dict, optional
        Effective settings to show and store (default: ``findings.settings``).
    max_order : int, optional
        Harmonic markers in the order spectrum (default: the ``max_order`` of ``settings``,
        else of ``findings.settings``, flat or by stage (``["lines"]["max_order"]``); else each
        channel's own range, ``len(harmonic_frequencies_hz)`` of its pictures).
    dpi : int
        Resolution of the PNGs.

    Returns
    -------
    Path
        The ``index.html`` written.

    Raises
    ------
    ValueError
        If ``out_dir`` is an existing file or a folder that may not be replaced
        (:class:`polywheel._files.OutputRefusedError`), or ``details`` names a
        channel without findings.
    TypeError
        If the findings or settings hold a value with no JSON form (nothing is written).
    OSError
        What writing raises (disk full, read-only file system); nothing is left behind.
    """
    from polywheel._files import check_folder_replaceable

    out = Path(out_dir)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"report folder {out}: parent folder {parent} does not exist")
    check_folder_replaceable(out, "report folder")  # before the figures are drawn
    names = [c.channel for c in findings.channels]
    details = dict(details or {})
    unknown = [k for k in details if k not in names]
    if unknown:
        raise ValueError(f"details given for channel(s) without findings: {unknown}")
    effective = dict(settings if settings is not None else getattr(findings, "settings", {}) or {})
    if max_order is None:
        mo = _setting("max_order", effective, getattr(findings, "settings", None))
        max_order = (
            int(mo) if isinstance(mo, int | float) and not isinstance(mo, bool) and mo >= 1 else None
        )
    version = getattr(findings, "version", "") or _package_version()
    generated = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")

    from polywheel._files import atomic_folder
    from polywheel.report.progress import progress

    doc = findings.to_dict()
    doc["settings"] = effective
    doc["polywheel_version"] = _package_version()
    # strict JSON (NaN and infinities as null); a value with no JSON form fails here, before the figures
    findings_json = json_dumps(doc, indent=2) + "\n"

    def write(tmp: Path) -> None:
        with progress("writing report", total=1 + len(details)) as bar:
            images = _write_images(tmp, findings, recording, details, max_order, dpi, bar)
        (tmp / "findings.json").write_text(findings_json, encoding="utf-8")
        page = render_html(
            findings,
            images=images,
            recording=recording,
            settings=effective,
            version=version,
            generated=generated,
        )
        (tmp / "index.html").write_text(page, encoding="utf-8")
        (tmp / "report.md").write_text(
            render_markdown(findings, settings=effective), encoding="utf-8"
        )

    atomic_folder(out, write, what="report folder")
    return out / "index.html"
