"""Shared figure style and output helpers for the repo's plot commands.

Generic on purpose: the paper reproduction uses them, and so can later comparison figures
(textbook policy vs trained agents).  Matplotlib runs on the non-interactive Agg backend,
and figures and text files are written atomically (temporary file, then ``os.replace``), so
an interrupted run never leaves a half-written result behind.  PNGs carry no timestamp or
version metadata, so regenerating an unchanged figure gives no diff.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from wedge_env.training.report import atomic_write_bytes, write_json, write_text  # noqa: F401  (re-exported)

#: Colours of the two turn directions, used by every figure that tells them apart.
LEFT_TURN_COLOR = "tab:blue"
RIGHT_TURN_COLOR = "tab:red"
#: A qualitative cycle for comparing several runs (policies, parameter sets).
SERIES_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")

_STYLE = {
    "figure.dpi": 100,
    "savefig.dpi": 130,
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "legend.fontsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.6,
}


def new_figure(
    nrows: int = 1,
    ncols: int = 1,
    *,
    width: float = 7.0,
    row_height: float = 2.6,
    sharex: bool | str = False,
    title: str | None = None,
) -> tuple[Figure, np.ndarray]:
    """A figure in the project style and its axes as a 2-D array (``squeeze=False``)."""
    with plt.rc_context(_STYLE):
        fig, axes = plt.subplots(
            nrows,
            ncols,
            figsize=(width, row_height * nrows),
            sharex=sharex,
            squeeze=False,
            layout="constrained",
        )
        if title:
            fig.suptitle(title)
        for ax in axes.flat:
            ax.grid(True, alpha=_STYLE["grid.alpha"])
    return fig, axes


def add_direction_arrows(
    ax: Axes,
    x: Sequence[float] | np.ndarray,
    y: Sequence[float] | np.ndarray,
    *,
    n: int = 3,
    color: str = "k",
    size: float = 14.0,
) -> None:
    """Draw ``n`` arrowheads along the polyline (x, y), pointing from its start to its end."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) < 3:
        return
    for frac in np.linspace(0.0, 1.0, n + 2)[1:-1]:
        i = min(int(frac * (len(x) - 1)), len(x) - 2)
        ax.annotate(
            "",
            xy=(x[i + 1], y[i + 1]),
            xytext=(x[i], y[i]),
            arrowprops={"arrowstyle": "-|>", "color": color, "lw": 0, "mutation_scale": size},
        )


def save_figure(fig: Figure, path: Path) -> None:
    """Save ``fig`` as PNG atomically, without metadata (reproducible bytes), and close it."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
