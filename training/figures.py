"""Figures of the learned-vs-textbook comparison (called by training.evaluate and training.demo).

Written into ``results/figures/`` by ``python -m training.evaluate`` (and ``make demo``):

    control_functions.png  the controls each policy applied against β, left and right turns
                           apart (the paper's Fig. 3 style): A_N^(l), γ^(l), γ^(r), Ψ^(l), Ψ^(r)
    trajectories.png       x down the fall line vs y across, same slope and seed (Fig. 6 style)
    kinematics.png         speed, β and μ_eff against x, same seed (Fig. 5 style)
    training_curves.png    evaluation return against env steps, mean and band over seeds

The data come from the evaluation rollouts (:class:`training.evaluate.Comparison`), nothing
is re-simulated here.  Figures show the textbook, the best seed of each trained algorithm
(by mean return) and, when no model was evaluated, the straight wedge.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from training.plotting import (
    LEFT_TURN_COLOR,
    RIGHT_TURN_COLOR,
    SERIES_COLORS,
    new_figure,
    save_figure,
)

if TYPE_CHECKING:
    from training.evaluate import Comparison, Episode

#: The textbook's colour in every comparison figure; learned policies take SERIES_COLORS.
TEXTBOOK_COLOR = "k"
#: Width of the β bins of the control-function figure [deg].
BETA_BIN_DEG = 2.5
#: At most this many policies per figure, so that the lines stay readable.
MAX_SHOWN = 5

CONTROLS = (
    ("load_left", r"$A_N^{(l)}$ (load share on the left ski) [–]", 1.0),
    ("gamma_left", r"$\gamma^{(l)}$ (left-ski attack, ≤ 0) [deg]", 180.0 / math.pi),
    ("gamma_right", r"$\gamma^{(r)}$ (right-ski attack, ≥ 0) [deg]", 180.0 / math.pi),
    ("psi_left", r"$\Psi^{(l)}$ (left-ski edge) [deg]", 180.0 / math.pi),
    ("psi_right", r"$\Psi^{(r)}$ (right-ski edge) [deg]", 180.0 / math.pi),
)


def shown_policies(comparison: Comparison) -> list[tuple[str, str]]:
    """(policy name, legend label) of the policies the figures show, textbook first."""
    from training.evaluate import group_of

    pols = comparison.document["policies"]
    evaluated = [n for n in comparison.episodes if n in pols]
    shown: list[tuple[str, str]] = []
    if "textbook" in evaluated:
        shown.append(("textbook", "textbook (paper, Eqs. 22–34)"))
    groups: dict[str, list[str]] = {}
    for name in evaluated:
        if pols[name]["kind"] == "sb3":
            groups.setdefault(group_of(name) or name, []).append(name)
    for members in groups.values():
        best = max(members, key=lambda n: pols[n]["return_mean"] or -math.inf)
        label = best if len(members) == 1 else f"{best} (best of {len(members)} seeds)"
        shown.append((best, label))
    if not groups and "straight_wedge" in evaluated:
        shown.append(("straight_wedge", "straight wedge (scripted)"))
    return shown[:MAX_SHOWN]


def _color(i: int, name: str) -> str:
    return TEXTBOOK_COLOR if name == "textbook" else SERIES_COLORS[(i - 1) % len(SERIES_COLORS)]


def _binned(beta_deg: np.ndarray, values: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, ...]:
    """Bin centres, mean and std of ``values`` per β bin (bins with < 3 samples dropped)."""
    idx = np.digitize(beta_deg, edges) - 1
    centres, means, stds = [], [], []
    for k in range(len(edges) - 1):
        v = values[idx == k]
        if len(v) >= 3:
            centres.append(0.5 * (edges[k] + edges[k + 1]))
            means.append(v.mean())
            stds.append(v.std())
    return np.array(centres), np.array(means), np.array(stds)


def _pooled(episodes: Sequence[Episode], key: str) -> np.ndarray:
    return np.concatenate([e.trace[key] for e in episodes])


def figure_control_functions(comparison: Comparison, path: Path) -> None:
    """Controls against the β the policy acted on, left turns | right turns (Fig. 3 style)."""
    shown = shown_policies(comparison)
    fig, axes = new_figure(
        len(CONTROLS),
        2,
        width=11.0,
        row_height=2.3,
        sharex=True,
        title="Controls against the traverse angle β: textbook vs learned "
        f"(binned mean ± std over {BETA_BIN_DEG:g}° bins, all evaluation steps)",
    )
    amp = math.degrees(comparison.episodes[shown[0][0]][0].target_amplitude) if shown else 40.0
    edges = np.arange(-amp - 10.0, amp + 10.0 + 1e-9, BETA_BIN_DEG)
    for i, (name, label) in enumerate(shown):
        eps = comparison.episodes[name]
        beta = np.degrees(_pooled(eps, "beta_seen"))
        direction = _pooled(eps, "direction_seen")
        for col, (sign, _) in enumerate(((1, "left"), (-1, "right"))):
            m = direction == sign
            for row, (key, _ylabel, scale) in enumerate(CONTROLS):
                ax = axes[row, col]
                c, mean, std = _binned(beta[m], _pooled(eps, key)[m] * scale, edges)
                if len(c) == 0:
                    continue
                color = _color(i, name)
                ax.plot(c, mean, color=color, label=label if row == 0 else None)
                ax.fill_between(c, mean - std, mean + std, color=color, alpha=0.15, lw=0)
    for col, (title, color) in enumerate(
        (("left turns (β increasing)", LEFT_TURN_COLOR), ("right turns (β decreasing)",
                                                          RIGHT_TURN_COLOR))
    ):  # fmt: skip
        axes[0, col].set_title(title, color=color)
        axes[-1, col].set_xlabel("traverse angle β the policy acted on [deg]")
        for row, (_key, ylabel, _scale) in enumerate(CONTROLS):
            ax = axes[row, col]
            if col == 0:
                ax.set_ylabel(ylabel, fontsize=8)
            for b in (-amp, amp):
                ax.axvline(b, color="0.6", lw=0.8, ls=":")
    # One y range per control, so left and right turns compare at a glance.
    for row in range(len(CONTROLS)):
        lows, highs = zip(*(axes[row, col].get_ylim() for col in range(2)), strict=True)
        for col in range(2):
            axes[row, col].set_ylim(min(lows), max(highs))
    if shown:
        axes[0, 0].legend(loc="best", fontsize=8)
    save_figure(fig, path)


def _first_episode(comparison: Comparison, name: str) -> Episode:
    return comparison.episodes[name][0]


def figure_trajectories(comparison: Comparison, path: Path) -> None:
    """Centre-of-mass paths of the first evaluation seed, one panel per policy (Fig. 6)."""
    shown = shown_policies(comparison)
    doc = comparison.document
    width = doc.get("corridor_half_width_m")
    seed = doc["seeds"][0]
    fig, axes = new_figure(
        max(len(shown), 1),
        1,
        width=12.0,
        row_height=2.0,
        sharex=True,
        title=f"Trajectories on the same slope and seed ({seed}): left turns blue, right turns "
        "red (equal axes)",
    )
    xmax = 1.0
    for row, (name, label) in enumerate(shown):
        ax = axes[row, 0]
        ep = _first_episode(comparison, name)
        x = np.concatenate([[0.0], ep.trace["x"]])
        y = np.concatenate([[0.0], ep.trace["y"]])
        d = np.concatenate([[ep.trace["direction_seen"][0]], ep.trace["direction_seen"]])
        xmax = max(xmax, float(x.max()))
        for sign, color in ((1, LEFT_TURN_COLOR), (-1, RIGHT_TURN_COLOR)):
            ax.plot(x, np.where(d == sign, y, np.nan), color=color, lw=1.4)
        ax.plot(0.0, 0.0, "ko", ms=4)
        end = ep.termination
        ax.plot(x[-1], y[-1], "kx" if end != "truncated" else "k|", ms=8)
        ax.set_title(
            f"{label}: return {ep.ret:.1f}, {ep.turns_completed} turns, end: {end}",
            fontsize=9,
            loc="left",
        )
        if width is not None:
            for w in (-width, width):
                ax.axhline(w, color="0.4", lw=1.0, ls="--")
            ax.set_ylim(-width * 1.15, width * 1.15)
        ax.set_aspect("equal", adjustable="datalim" if width is None else "box")
        ax.set_ylabel("y, across [m]")
    for ax in axes[:, 0]:
        ax.set_xlim(-1.0, xmax + 1.0)
    axes[-1, 0].set_xlabel("x, down the fall line [m]   (dashed: corridor edges)")
    save_figure(fig, path)


def figure_kinematics(comparison: Comparison, path: Path) -> None:
    """Speed, β and μ_eff (Eq. 37) against x on the first seed (Fig. 5 style)."""
    shown = shown_policies(comparison)
    seed = comparison.document["seeds"][0]
    fig, axes = new_figure(
        3,
        1,
        width=12.0,
        row_height=2.4,
        sharex=True,
        title=f"Kinematics against distance down the fall line, seed {seed}",
    )
    ax_v, ax_b, ax_mu = axes[:, 0]
    for i, (name, label) in enumerate(shown):
        ep = _first_episode(comparison, name)
        color = _color(i, name)
        x = ep.trace["x"]
        ax_v.plot(x, ep.trace["speed"], color=color, label=label)
        ax_b.plot(x, np.degrees(ep.trace["beta"]), color=color)
        ax_mu.plot(x, ep.trace["mu_eff"], color=color)
    if shown:
        ep = _first_episode(comparison, shown[0][0])
        ax_v.axhline(ep.target_speed, color="0.4", ls="--", lw=1.0, label="target speed")
        amp = math.degrees(ep.target_amplitude)
        for b in (-amp, amp):
            ax_b.axhline(b, color="0.4", ls="--", lw=1.0)
    ax_v.set(ylabel="V [m/s]", title="speed")
    ax_v.legend(loc="upper left", fontsize=8, ncols=3)
    ax_b.set(ylabel="β [deg]", title="traverse angle (dashed: ± target amplitude)")
    ax_mu.set(
        ylabel=r"$\mu_{\rm eff}$ [–]",
        title="effective friction coefficient, Eq. 37",
        xlabel="x, down the fall line [m]",
    )
    save_figure(fig, path)


def load_curve(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(timesteps, mean return per evaluation) of an EvalCallback ``evaluations.npz``."""
    with np.load(path) as data:
        steps = np.asarray(data["timesteps"], dtype=float)
        results = np.asarray(data["results"], dtype=float)
    return steps, results.reshape(len(steps), -1).mean(axis=1)


def figure_training_curves(
    curves: dict[str, list[Path]], references: dict[str, float], path: Path
) -> None:
    """Evaluation return against env steps: mean over seeds, band min..max over seeds."""
    fig, axes = new_figure(
        1,
        1,
        width=9.0,
        row_height=4.5,
        title="Training curves: periodic evaluation return (EvalCallback, deterministic)",
    )
    ax = axes[0, 0]
    for i, (label, paths) in enumerate(curves.items()):
        runs = [load_curve(p) for p in paths]
        end = min(s[-1] for s, _ in runs)
        grid = np.unique(np.concatenate([s[s <= end] for s, _ in runs]))
        ys = np.array([np.interp(grid, s, r) for s, r in runs])
        color = SERIES_COLORS[i % len(SERIES_COLORS)]
        n = len(runs)
        name = f"{label} ({n} seed{'s' if n > 1 else ''})"
        ax.plot(grid, ys.mean(axis=0), color=color, label=name + (", mean" if n > 1 else ""))
        if n > 1:
            ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=color, alpha=0.2, lw=0)
    styles = ("--", ":", "-.")
    for j, (label, value) in enumerate(references.items()):
        ax.axhline(value, color="0.3", ls=styles[j % len(styles)], lw=1.2, label=label)
    ax.set(
        xlabel="env steps\n(band: min–max over seeds; horizontal lines: mean return of the "
        "baselines on the comparison seeds)",
        ylabel="mean episode return",
    )
    ax.legend(loc="best", fontsize=8)
    save_figure(fig, path)


def write_figures(comparison: Comparison, out_dir: Path) -> list[Path]:
    """Write every figure the comparison has data for; returns their paths."""
    out_dir = Path(out_dir)
    written = []
    if comparison.episodes:
        for name, fn in (
            ("control_functions.png", figure_control_functions),
            ("trajectories.png", figure_trajectories),
            ("kinematics.png", figure_kinematics),
        ):
            fn(comparison, out_dir / name)
            written.append(out_dir / name)
    if comparison.training_curves:
        pols: dict[str, Any] = comparison.document["policies"]
        references = {
            f"{n} (comparison)": pols[n]["return_mean"]
            for n in ("textbook", "straight_wedge")
            if n in pols and pols[n]["return_mean"] is not None
        }
        path = out_dir / "training_curves.png"
        figure_training_curves(comparison.training_curves, references, path)
        written.append(path)
    return written
