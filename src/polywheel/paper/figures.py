"""The reproduction's figures (matplotlib, Agg backend, PNG).

Small self-contained plotting helpers; each takes the data it draws and a
path, and returns the path written.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "plot_vs_amplitude",
    "plot_vs_order",
    "plot_ratio_heatmap",
    "plot_time_history",
    "plot_pictures",
    "plot_peak_fit",
    "plot_table3",
]


def _plt() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def plot_vs_amplitude(
    path: Path,
    panels: list[dict[str, Any]],
) -> Path:
    """Acceleration against OOR amplitude, one panel per entry.

    Each panel: ``title``, ``amplitudes_mm``, ``curves`` = list of
    ``(label, ours (n_amp,), loss mask (n_amp,), published slope or None)``.
    The published slope is drawn as a dashed line through the origin
    (the paper gives slopes only, not its curves).
    """
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.2), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        amps = np.asarray(panel["amplitudes_mm"])
        grid = np.linspace(0, max(0.12, amps.max()), 20)
        for k, (label, ours, loss, slope) in enumerate(panel["curves"]):
            color = f"C{k % 10}"
            ours = np.asarray(ours)
            loss = np.asarray(loss, dtype=bool)
            ax.plot(amps, ours, "o-", color=color, label=f"{label} ours")
            if loss.any():
                ax.plot(amps[loss], ours[loss], "x", color="k", ms=9)
            if slope is not None:
                ax.plot(grid, slope * grid, "--", color=color, alpha=0.6, label=f"{label} paper slope")
        ax.set_xlabel("OOR amplitude (mm)")
        ax.set_ylabel("max vertical axle-box acceleration (m/s²)")
        ax.set_title(panel["title"], fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def plot_vs_order(path: Path, panels: list[dict[str, Any]]) -> Path:
    """Acceleration against harmonic order; each panel ``title``, ``orders``,
    ``curves`` = list of ``(label, ours (n_orders,), published (n_orders,) or None)``."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.2), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        orders = np.asarray(panel["orders"])
        for k, (label, ours, theirs) in enumerate(panel["curves"]):
            color = f"C{k % 10}"
            ax.plot(orders, ours, "o-", color=color, label=f"{label} ours")
            if theirs is not None:
                ax.plot(orders, theirs, "s--", color=color, alpha=0.6, mfc="none", label=f"{label} paper")
        ax.set_xlabel("harmonic order")
        ax.set_ylabel(panel.get("ylabel", "max vertical axle-box acceleration (m/s²)"))
        ax.set_title(panel["title"], fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def plot_ratio_heatmap(
    path: Path, ratio: np.ndarray, rows: list[str], cols: list[str], title: str
) -> Path:
    """Ours / published as a log-scaled heat map with the values written in."""
    plt = _plt()
    from matplotlib.colors import LogNorm

    fig, ax = plt.subplots(figsize=(1.0 + 0.9 * len(cols), 1.0 + 0.32 * len(rows)))
    finite = ratio[np.isfinite(ratio) & (ratio > 0)]
    span = float(np.max(np.abs(np.log10(finite)))) if finite.size else 1.0
    vmax = 10 ** min(3.0, max(float(np.log10(2.0)), span))
    im = ax.imshow(np.where(ratio > 0, ratio, np.nan), cmap="RdBu_r", aspect="auto",
                   norm=LogNorm(vmin=1 / vmax, vmax=vmax))
    for (i, j), v in np.ndenumerate(ratio):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.2g}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(cols)), cols)
    ax.set_yticks(range(len(rows)), rows)
    ax.set_title(title, fontsize=10)
    fig.colorbar(im, ax=ax, label="ours / paper")
    return _save(fig, path)


def plot_time_history(path: Path, t: np.ndarray, a: np.ndarray, ramp_s: float, title: str) -> Path:
    """Fig. 7: the axle-box acceleration against time, the ramp-in shaded."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(t, a, lw=0.6)
    ax.axvspan(t[0], ramp_s, color="0.85", label="ramp-in (left out)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("vertical axle-box acceleration (m/s²)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_pictures(
    path: Path,
    pictures: list[dict[str, Any]],
    *,
    marks_hz: list[float] | None = None,
    ncols: int | None = None,
    fmax: float | None = None,
    energy: bool = False,
) -> Path:
    """Time-frequency pictures side by side; each ``title``, ``t``, ``f``, ``W``.

    Stubs at both edges mark ``marks_hz`` (the theoretical characteristic
    frequencies). ``energy=True`` draws the positive part only (an energy
    picture, like the seed's Figs. 9 and 11b); otherwise the signed values,
    where the WVD's cross-terms show as alternating bands.
    """
    plt = _plt()
    n = len(pictures)
    ncols = ncols or n
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.6 * nrows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax, pic in zip(axes.flat, pictures, strict=False):
        t, f, W = (np.asarray(pic[k], dtype=np.float64) for k in ("t", "f", "W"))
        if energy:
            mesh = ax.pcolormesh(t, f, np.maximum(W, 0.0), shading="nearest", cmap="magma")
        else:
            lim = float(np.max(np.abs(W))) or 1.0
            mesh = ax.pcolormesh(t, f, W, shading="nearest", cmap="RdBu_r", vmin=-lim, vmax=lim)
        fig.colorbar(mesh, ax=ax)
        for m in marks_hz or []:
            # short stubs at both edges, so the line itself stays visible
            ax.axhline(m, xmin=0.0, xmax=0.05, color="m", lw=2.0)
            ax.axhline(m, xmin=0.95, xmax=1.0, color="m", lw=2.0)
            ax.text(t[0] + 0.06 * (t[-1] - t[0]), m, f"{m:.1f} Hz (theory)", color="m", va="bottom",
                    fontsize=7)
        if fmax is not None:
            ax.set_ylim(0, fmax)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("frequency (Hz)")
        ax.set_title(pic["title"], fontsize=9)
    return _save(fig, path)


def plot_peak_fit(
    path: Path,
    amplitudes_mm: np.ndarray,
    peak: np.ndarray,
    fits: dict[str, Any],
    lost: np.ndarray | None = None,
) -> Path:
    """Fig. 10: peak power against OOR amplitude, with the linear fits (x: contact lost, not fitted)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    x = np.asarray(amplitudes_mm)
    grid = np.linspace(0, x.max() * 1.05, 50)
    for ax, (label, y, fit) in zip(
        axes,
        [("peak power (EEMD-WVD units)", peak, fits.get("power")),
         ("sqrt(peak power)", np.sqrt(np.maximum(peak, 0)), fits.get("sqrt"))],
        strict=True,
    ):
        ax.plot(x, y, "o", label="ours")
        if lost is not None and np.any(lost):
            ax.plot(x[lost], y[lost], "x", color="k", ms=10, label="loss of contact (not fitted)")
        if fit is not None:
            ax.plot(grid, fit.slope * grid + fit.intercept, "-",
                    label=f"linear fit, R² = {fit.r2:.4f}")
        ax.set_xlabel("OOR amplitude (mm)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_title("24th order, 300 km/h", fontsize=10)
    return _save(fig, path)


def plot_table3(
    path: Path, amplitudes_mm: np.ndarray, speeds: list[int], ours: np.ndarray, theirs: np.ndarray
) -> Path:
    """Table 3, ours and the paper's: growth per order against amplitude for each speed."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for j, s in enumerate(speeds):
        ax.plot(amplitudes_mm, ours[:, j], "o-", color=f"C{j}", label=f"{s} km/h ours")
        ax.plot(amplitudes_mm, theirs[:, j], "s--", color=f"C{j}", mfc="none", alpha=0.6,
                label=f"{s} km/h paper")
    ax.set_xlabel("OOR amplitude (mm)")
    ax.set_ylabel("growth per harmonic order (m·s⁻²/order)")
    ax.set_title("Table 3: ours vs paper", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)
