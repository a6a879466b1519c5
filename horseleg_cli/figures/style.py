"""The look shared by every figure: size and resolution, run colours, stance shading, legends,
and saving (a temporary name, then a rename)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never open a window, never need a display

import numpy as np  # noqa: E402
from matplotlib import colormaps  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from horseleg_cli.io.outputs import published  # noqa: E402

DPI = 110  # a 6.4 in wide figure is 704 px: sharp on a page, a few tens of kB as PNG
STANCE_GREY = "0.82"

matplotlib.rcParams.update(
    {
        "font.size": 9,
        "axes.titlesize": 10,
        "axes.labelsize": 9,
        "legend.fontsize": 8,
        "legend.framealpha": 0.85,
        "xtick.labelsize": 8,
        "ytick.labelsize": 8,
        "axes.grid": True,
        "grid.color": "0.9",
        "grid.linewidth": 0.6,
        "axes.axisbelow": True,
        "svg.hashsalt": "horseleg",  # reproducible SVG ids
        "path.simplify": True,
        "hatch.color": "0.4",
        "hatch.linewidth": 0.7,
    }
)


def new_figure(width: float, height: float, nrows: int = 1, ncols: int = 1, **kw) -> tuple[Figure, np.ndarray]:
    """A figure (no pyplot, so nothing global) and its axes as a 2-D array."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def run_colors(n: int) -> list:
    """Distinct colours for up to ten runs; a dark-to-light ramp in sweep order beyond that."""
    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    ramp = colormaps["viridis"]
    return [ramp(0.9 * i / (n - 1)) for i in range(n)]


def shade_stance(ax, spans, color=STANCE_GREY, alpha: float = 1.0, label: str | None = "stance") -> None:
    """Shade the stance spans [start, end] (s) of one run on an axis against time."""
    for k, (a, b) in enumerate(spans):
        ax.axvspan(a, b, color=color, alpha=alpha, lw=0, zorder=0, label=label if k == 0 else None)


def save(fig: Figure, path: Path, force: bool) -> Path:
    """Write the figure to ``path`` (format from its suffix) through a temporary name."""
    fmt = path.suffix.lstrip(".").lower() or "png"
    metadata = {"Date": None} if fmt in ("svg", "pdf") else None  # byte-reproducible files
    with published(path, force) as tmp:
        fig.savefig(tmp, format=fmt, dpi=DPI, metadata=metadata)
    return path


def legend_outside(fig: Figure, ax, ncol: int | None = None) -> None:
    """One legend under the axes, so it never covers data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=ncol or min(len(handles), 3), frameon=False)
