"""The coordinate diagram of the README: ``python -m wedge_env.training.diagram`` →
results/coordinates.png.

Seen from above the slope (k̂ towards the viewer, Eq. 5): x down the fall line, y to the
skier's left, β the direction of motion from the fall line and γ each ski's angle from the
direction of motion, both counter-clockwise; the wedge's tips are together, γ^(l) < 0 < γ^(r).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from wedge_env.training.config import parse_args

COMMAND = "python -m wedge_env.training.diagram"


@dataclasses.dataclass
class Args:
    """Draw the coordinate diagram."""

    out: Path = Path("results")
    """output folder (relative to the working directory)"""


def draw(path: Path) -> None:
    from wedge_env.training.plotting import new_figure, save_figure

    fig, axes = new_figure(1, 1, width=6.4, row_height=5.6)
    ax = axes[0, 0]

    def to_plot(x: float, y: float) -> tuple[float, float]:
        return y, -x  # x runs down the page, y to the right (the skier's left)

    def arrow(x0, y0, x1, y1, colour, width=0.02):
        (px, py), (qx, qy) = to_plot(x0, y0), to_plot(x1, y1)
        ax.annotate("", (qx, qy), (px, py), arrowprops={"arrowstyle": "-|>", "color": colour,
                                                       "lw": 1.8})  # fmt: skip

    beta, gamma, ski, gap = math.radians(25.0), math.radians(14.0), 1.0, 0.16
    arrow(-0.4, 0.0, 2.6, 0.0, "0.45")
    ax.text(*to_plot(2.75, -0.3), "x: fall line", color="0.3")
    arrow(0.0, -0.4, 0.0, 2.2, "0.45")
    ax.text(*to_plot(-0.25, 1.7), "y (skier's left)", color="0.3")
    mx, my = 2.3 * math.cos(beta), 2.3 * math.sin(beta)
    arrow(0.0, 0.0, mx, my, "tab:blue")
    ax.text(*to_plot(mx + 0.15, my + 0.05), "motion m̂", color="tab:blue")
    ax.text(*to_plot(1.45, 0.2), "β", color="tab:blue", fontsize=14)
    for label, side, g, colour in (("left ski, γ⁽ˡ⁾ < 0", 1.0, -gamma, "tab:green"),
                                   ("right ski, γ⁽ʳ⁾ > 0", -1.0, gamma, "tab:red")):  # fmt: skip
        heading = beta + g
        tip = (0.55 * math.cos(beta), 0.55 * math.sin(beta))
        tail = (tip[0] - ski * math.cos(heading), tip[1] - ski * math.sin(heading))
        tail = (tail[0] - side * gap * math.sin(beta), tail[1] + side * gap * math.cos(beta))
        (ax_, ay_), (bx_, by_) = to_plot(*tail), to_plot(*tip)
        ax.plot([ax_, bx_], [ay_, by_], color=colour, lw=6, solid_capstyle="round")
        ax.text(ax_ + (0.12 if side > 0 else -1.55), ay_ + 0.1, label, color=colour)
    ax.text(-2.1, -3.55,
            "Loading, edging and side-slipping the RIGHT ski turns you LEFT\n"
            "(β increases, Eq. 12); the left ski turns you right.  Attack and\n"
            "edge angles brake: μ_eff = Σ A_N |sin γ| tan Ψ (Eq. 37).", fontsize=9)  # fmt: skip
    ax.set_xlim(-2.2, 2.6)
    ax.set_ylim(-3.7, 0.8)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("WedgeTurn coordinates, seen from above the slope")
    save_figure(fig, path)


def main(args: Args) -> Path:
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "coordinates.png"
    draw(path)
    return path


def cli() -> None:
    print(main(parse_args(Args, COMMAND)))


if __name__ == "__main__":
    cli()
