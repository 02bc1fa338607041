"""Plotting helpers on matplotlib ``Axes`` (Agg canvas, no pyplot).

They draw; they do not compute findings. Frequencies in Hz, times in s.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.image import AxesImage
    from matplotlib.lines import Line2D
    from numpy.typing import ArrayLike

    from polywheel.io import Recording

__all__ = [
    "new_figure",
    "figure_png",
    "plot_time_frequency",
    "plot_order_spectrum",
    "plot_recording",
    "SEVERITY_PLOT_COLOURS",
]

#: Marker colour per severity class (as in the HTML table).
SEVERITY_PLOT_COLOURS = {
    "low": "#2e7d32",
    "medium": "#f9a825",
    "high": "#ef6c00",
    "critical": "#c62828",
}

_MAX_PIXELS = 1200


def new_figure(width_in: float = 8.0, height_in: float = 4.0, *, dpi: int = 100) -> Figure:
    """A matplotlib Figure on an Agg canvas (independent of the pyplot backend)."""
    fig = Figure(figsize=(width_in, height_in), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def figure_png(fig: Figure, *, dpi: int | None = None) -> bytes:
    """The figure rendered as PNG bytes."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def _thin(axis: np.ndarray, picture: np.ndarray, dim: int) -> tuple[np.ndarray, np.ndarray]:
    n = picture.shape[dim]
    if n <= _MAX_PIXELS:
        return axis, picture
    step = int(np.ceil(n / _MAX_PIXELS))
    index = np.arange(0, n, step)
    return axis[index], np.take(picture, index, axis=dim)


def plot_time_frequency(
    ax: Axes,
    t: ArrayLike,
    f: ArrayLike,
    W: ArrayLike,
    *,
    title: str | None = None,
    fmax: float | None = None,
    db: bool = False,
    dynamic_range_db: float = 40.0,
    cmap: str = "viridis",
    harmonics_hz: Sequence[float] | None = None,
    colorbar: bool = True,
    colorbar_label: str | None = None,
) -> AxesImage:
    """Draw a time-frequency picture ``W[f, t]`` (WVD, EEMD-WVD ...).

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    t : array (n_frames,)
        Times in s.
    f : array (n_bins,)
        Frequencies in Hz.
    W : array (n_bins, n_frames)
        The distribution; negative WVD interference terms are clipped at 0 for display.
    title : str, optional
        Axes title.
    fmax : float, optional
        Upper frequency shown (Hz).
    db : bool
        Show ``10 log10`` of the picture over ``dynamic_range_db``.
    dynamic_range_db : float
        Range below the maximum shown when ``db``.
    cmap : str
        Colour map.
    harmonics_hz : sequence of float, optional
        Frequencies to mark with thin dashed lines (e.g. ``f_n``, n = 1..25).
    colorbar : bool
        Add a colour bar.
    colorbar_label : str, optional
        What the colour shows; default ``"energy density ((m/s²)²/Hz)"`` (a
        WVD of an acceleration in m/s²), ``"dB re the picture's maximum"`` with ``db``.

    Returns
    -------
    matplotlib.image.AxesImage

    Raises
    ------
    ValueError
        If the shapes of ``t``, ``f`` and ``W`` do not agree.
    """
    t = np.asarray(t, dtype=np.float64)
    f = np.asarray(f, dtype=np.float64)
    picture = np.asarray(W, dtype=np.float64)
    if picture.ndim != 2 or picture.shape != (f.size, t.size):
        raise ValueError(
            f"W must have shape (len(f), len(t)) = ({f.size}, {t.size}), got {picture.shape}"
        )
    f, picture = _thin(f, picture, 0)
    t, picture = _thin(t, picture, 1)
    shown = np.clip(np.nan_to_num(picture, nan=0.0, posinf=0.0, neginf=0.0), 0.0, None)
    label = "energy density ((m/s²)²/Hz)"
    if db:
        peak = shown.max() if shown.size and shown.max() > 0 else 1.0
        shown = 10.0 * np.log10(np.maximum(shown / peak, 10 ** (-dynamic_range_db / 10)))
        label = "dB re the picture's maximum"
    label = label if colorbar_label is None else colorbar_label
    extent = (
        float(t[0]) if t.size else 0.0,
        float(t[-1]) if t.size > 1 else 1.0,
        float(f[0]) if f.size else 0.0,
        float(f[-1]) if f.size > 1 else 1.0,
    )
    image = ax.imshow(
        shown, origin="lower", aspect="auto", extent=extent, cmap=cmap, interpolation="nearest"
    )
    if harmonics_hz is not None:
        for fh in harmonics_hz:
            if fmax is None or fh <= fmax:
                ax.axhline(fh, color="white", lw=0.4, ls="--", alpha=0.5)
    if fmax is not None:
        ax.set_ylim(extent[2], min(fmax, extent[3]))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("frequency (Hz)")
    if title:
        ax.set_title(title)
    if colorbar:
        ax.figure.colorbar(image, ax=ax, label=label, shrink=0.9)
    return image


def plot_order_spectrum(
    ax: Axes,
    orders: ArrayLike,
    spectrum: ArrayLike,
    *,
    max_order: int = 25,
    found: Sequence[tuple[int, str]] = (),
    title: str | None = None,
    xlabel: str = "harmonic order",
    track_cancelled_order: float = 0.0,
) -> list[Line2D]:
    """Draw an order spectrum with markers at the harmonic orders 1..``max_order``.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    orders : array
        Order axis (or frequencies, with ``xlabel`` changed and markers given in that unit).
    spectrum : array
        Amplitude per bin (m/s²), same length as ``orders``.
    max_order : int
        Number of harmonic markers (the seed uses 25).
    found : sequence of (order, severity)
        Orders reported as polygons, marked in their severity colour.
    title : str, optional
        Axes title.
    track_cancelled_order : float
        Below this order the spectrum is that of the track-cancelled record
        (shaded and labelled); 0 for none.

    Returns
    -------
    list of matplotlib Line2D

    Raises
    ------
    ValueError
        If ``orders`` and ``spectrum`` differ in length.
    """
    x = np.asarray(orders, dtype=np.float64)
    y = np.asarray(spectrum, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(
            f"orders and spectrum must be 1-D of one length, got {x.shape} and {y.shape}"
        )
    lines = ax.plot(x, y, color="#1f4e79", lw=0.9)
    if track_cancelled_order > 0:
        ax.axvspan(0, track_cancelled_order, color="#dde8f3", zorder=0)
        ax.annotate("track cancelled", (0.1, 0.97), xycoords=("data", "axes fraction"),
                    va="top", fontsize=7, color="#1f4e79")
    for n in range(1, max_order + 1):
        ax.axvline(n, color="#999999", lw=0.5, ls=":", zorder=0)
    finite = y[np.isfinite(y)]
    top = float(finite.max()) if finite.size else 1.0
    bottom = float(min(0.0, finite.min())) if finite.size else 0.0
    if found:
        # room above the highest line for the order labels, inside the axes (not under the title)
        ax.set_ylim(bottom, top + 0.15 * (top - bottom or 1.0))
    for order, severity in found:
        colour = SEVERITY_PLOT_COLOURS.get(severity, "black")
        ax.axvline(order, color=colour, lw=1.5, alpha=0.8)
        ax.annotate(f"{order}", (order, top + 0.02 * (top - bottom or 1.0)), color=colour, ha="center",
                    va="bottom", fontsize=8)
    ax.set_xlim(0, max(max_order, *(o for o, _ in found), 0) + 1)
    ax.set_xticks(range(0, max_order + 1, 5))
    ax.set_xlabel(xlabel)
    ax.set_ylabel("amplitude (m/s²)")
    if title:
        ax.set_title(title)
    return lines


def plot_recording(fig: Figure, recording: Recording, *, max_points: int = 4000) -> None:
    """One panel per channel (acceleration in m/s²) and one for the speed (km/h)."""
    names = list(recording.channels)
    panels = len(names) + (1 if recording.speed is not None else 0)
    axes = fig.subplots(panels, 1, sharex=True, squeeze=False)[:, 0]
    t = recording.time
    step = max(1, int(np.ceil(t.size / max_points)))
    for ax, name in zip(axes, names, strict=False):
        x = recording.channels[name]
        if step > 1:  # min/max envelope keeps the peaks visible
            m = (x.size // step) * step
            blocks = x[:m].reshape(-1, step)
            tt = t[:m:step]
            ax.fill_between(tt, blocks.min(axis=1), blocks.max(axis=1), color="#1f4e79", lw=0)
        else:
            ax.plot(t, x, color="#1f4e79", lw=0.6)
        position = recording.positions.get(name)
        ax.set_ylabel(f"{name}\n{position or ''} (m/s²)", fontsize=8)
    if recording.speed is not None:
        ax = axes[-1]
        ax.plot(t[::step], recording.speed_series()[::step] * 3.6, color="#6a1b9a")
        ax.set_ylabel("speed (km/h)", fontsize=8)
    axes[-1].set_xlabel("time (s)")
