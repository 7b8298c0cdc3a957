"""The comparison figures of :mod:`wedge_env.training.evaluate`, drawn from its data (nothing
re-simulated):
returns.png (IQM and 95 % CI per policy, every episode's return), trajectories.png (the first
episode's path), control_functions.png (the controls applied, binned over β, with the paper's
Eqs. 22–34), aggregate.png (rliable: performance profiles, probability of improvement) and, for
runs with RUN/evaluations.npz, training_curves.png (against env steps and wall time), and with
a slope sweep, generalisation.png.  ``doc`` is the comparison document,
``episodes`` each row's episodes (per-step arrays: ``x``, ``y``, the controls, ``beta_seen``...).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from wedge_env.control_functions import control_functions
from wedge_env.params import ControlParams
from wedge_env.training.report import (
    LEFT_TURN_COLOR,
    RIGHT_TURN_COLOR,
    SERIES_COLORS,
    new_figure,
    save_figure,
    seeded_numpy,
)

#: At most this many policies in the trajectory and control figures (the first ones).
MAX_SHOWN = 10
BETA_BIN_DEG = 2.5
DEG = 180 / math.pi
CONTROLS = (("load_left", r"$A_N^{(l)}$ load share, left ski", 1.0),
            ("gamma_left", r"$\gamma^{(l)}$ attack, left [°]", DEG),
            ("gamma_right", r"$\gamma^{(r)}$ attack, right [°]", DEG),
            ("psi_left", r"$\Psi^{(l)}$ edge, left [°]", DEG),
            ("psi_right", r"$\Psi^{(r)}$ edge, right [°]", DEG))  # fmt: skip


def colors(names: list[str]) -> dict[str, Any]:
    """One colour per policy, the textbook black in every figure."""
    others = iter(SERIES_COLORS * (1 + len(names) // len(SERIES_COLORS)))
    return {n: "k" if n == "textbook" else next(others) for n in names}


def figure_returns(doc: dict[str, Any], path: Path) -> None:
    rows = doc["policies"]
    title = "Return per policy: IQM with 95 % bootstrap CI (rliable); dots: the episodes"
    fig, axes = new_figure(1, 1, width=max(6.0, 1.1 * len(rows)), row_height=4.0, title=title)
    ax = axes[0, 0]
    for i, row in enumerate(rows.values()):
        mid, lo, hi = row["iqm"]
        ax.bar(i, mid, color="0.6" if row["kind"] == "group" else "0.85", edgecolor="k")
        ax.errorbar(i, mid, yerr=[[mid - lo], [hi - mid]], color="k", capsize=4)
        spread = np.linspace(-0.3, 0.3, len(row["returns"]))
        ax.plot(i + spread, row["returns"], ".", color="tab:blue", ms=3, alpha=0.5)
    ax.set_xticks(range(len(rows)), list(rows), rotation=30, ha="right")
    ax.set_ylabel("episode return")
    save_figure(fig, path)


def shown(doc: dict[str, Any]) -> tuple[list[str], str]:
    """The policies a per-policy figure draws (not groups, at most MAX_SHOWN), and a title
    note naming how many were left out."""
    names = [n for n, r in doc["policies"].items() if r["kind"] != "group"]
    left_out = f" (the first {MAX_SHOWN} of {len(names)} policies)" * (len(names) > MAX_SHOWN)
    return names[:MAX_SHOWN], left_out


def figure_trajectories(doc: dict[str, Any], episodes: dict[str, list], path: Path) -> None:
    shown_names, left_out = shown(doc)
    title = f"Paths of the first episode (seed {doc['seeds'][0]}): left turns blue, right red"
    title += left_out
    fig, axes = new_figure(len(shown_names), 1, width=12.0, row_height=1.9, sharex=True,
                           title=title)  # fmt: skip
    for ax, name in zip(axes[:, 0], shown_names, strict=True):
        ep = episodes[name][0]
        for sign, color in ((1, LEFT_TURN_COLOR), (-1, RIGHT_TURN_COLOR)):
            ax.plot(ep["x"], np.where(ep["direction_seen"] == sign, ep["y"], np.nan), color=color)
        ax.plot(ep["x"][-1], ep["y"][-1], "k|" if ep["end"] == "truncated" else "kx", ms=8)
        ax.set_title(f"{name}: return {ep['return']:.1f}, {ep['turns']} turns, end: {ep['end']}",
                     loc="left", fontsize=9)  # fmt: skip
        ax.set(ylabel="y [m]", aspect="equal", adjustable="datalim")
    axes[-1, 0].set_xlabel("x, down the fall line [m]")
    save_figure(fig, path)


def binned(beta_deg: np.ndarray, values: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, ...]:
    """Bin centres and means of ``values`` over β (bins with fewer than 3 samples dropped)."""
    idx = np.digitize(beta_deg, edges) - 1
    keep = [k for k in range(len(edges) - 1) if np.count_nonzero(idx == k) >= 3]
    centres = np.array([(edges[k] + edges[k + 1]) / 2 for k in keep])
    return centres, np.array([values[idx == k].mean() for k in keep])


def figure_control_functions(doc: dict[str, Any], episodes: dict[str, list], path: Path) -> None:
    names, left_out = shown(doc)
    amp, slope = math.degrees(episodes[names[0]][0]["amplitude"]), episodes[names[0]][0]["slope"]
    title = (f"Controls against the β they were applied at (means over {BETA_BIN_DEG:g}° bins); "
             f"dashed: Eqs. 22–34, β_m {amp:.0f}°, slope {math.degrees(slope):.0f}°"
             + left_out)  # fmt: skip
    fig, axes = new_figure(len(CONTROLS), 2, width=11.0, row_height=2.2, sharex=True, title=title)
    edges, beta = np.arange(-amp - 10, amp + 10 + 1e-9, BETA_BIN_DEG), np.linspace(-amp, amp, 201)
    palette = colors(names)
    for col, sign in enumerate((1, -1)):
        paper = control_functions(np.radians(beta), sign, ControlParams.from_deg(amp), slope)
        for row, (key, label, scale) in enumerate(CONTROLS):
            ax = axes[row, col]
            ax.plot(beta, np.asarray(getattr(paper, key)) * scale, "--", color="0.4", lw=2.2,
                    label="Eqs. 22–34" if row == 0 else None)  # fmt: skip
            for name in names:
                pooled = {k: np.concatenate([e[k] for e in episodes[name]])
                          for k in ("beta_seen", "direction_seen", key)}  # fmt: skip
                on = pooled["direction_seen"] == sign
                ax.plot(*binned(pooled["beta_seen"][on] * DEG, pooled[key][on] * scale, edges),
                        color=palette[name], label=name if row == 0 else None)  # fmt: skip
            ax.set_ylabel(label if col == 0 else "", fontsize=8)
        axes[0, col].set_title(("left turns (β increasing)", "right turns (β decreasing)")[col],
                               color=(LEFT_TURN_COLOR, RIGHT_TURN_COLOR)[col])  # fmt: skip
        axes[-1, col].set_xlabel("β the policy acted on [°]")
    axes[0, 0].legend(fontsize=7, ncols=2)
    save_figure(fig, path)


def figure_aggregate(doc: dict[str, Any], path: Path) -> None:
    """Performance profiles (share of returns above τ, with CIs) and P(X > reference)."""
    from rliable import library, plot_utils  # pandas, arch, seaborn: only for this figure

    rows, n = doc["policies"], len(doc["seeds"])
    scores = {}
    for name, r in rows.items():  # one run: its episodes are the bootstrap's runs, as for the IQM
        s = np.reshape(r["returns"], (-1, n))
        scores[name] = s.T if len(s) == 1 else s
    pooled = np.concatenate([s.ravel() for s in scores.values()])
    taus = np.linspace(pooled.min(), pooled.max(), 60)
    with seeded_numpy(0):  # rliable's bootstrap draws from the global generator
        profiles, cis = library.create_performance_profile(scores, taus, reps=200)
    title = "Aggregates over the episodes and seeds (rliable)"
    fig, axes = new_figure(1, 2, width=12.0, row_height=4.2, title=title)
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, ax=axes[0, 0],
                                         colors=colors(list(rows)), xlabel=r"return $\tau$",
                                         ylabel=r"share of episodes with return $> \tau$",
                                         labelsize="medium", ticklabelsize="small")  # fmt: skip
    axes[0, 0].legend(fontsize=7)
    poi = {name: r["p_improvement"] for name, r in rows.items() if "p_improvement" in r}
    ax, ref = axes[0, 1], doc["reference"]
    for i, (mid, lo, hi) in enumerate(poi.values()):
        ax.plot([lo, hi], [i, i], color="tab:blue", lw=6, alpha=0.4, solid_capstyle="butt")
        ax.plot(mid, i, "ko", ms=5)
    ax.axvline(0.5, color="0.4", ls="--", lw=1.0)
    ax.set(xlim=(-0.03, 1.03), yticks=range(len(poi)), yticklabels=list(poi),
           title=f"probability of improvement over {ref} (bars: 95 % CIs)",
           xlabel=f"P(return > {ref}'s on the same episode)")  # fmt: skip
    save_figure(fig, path)


def figure_training_curves(doc: dict[str, Any], path: Path) -> bool:
    """Each run's periodic evaluations against env steps and wall time, with the textbooks'
    mean returns; the runs of a group (GROUP_sN) share a colour."""
    rows = doc["policies"]
    curves = {n: r["curve"] for n, r in rows.items() if "curve" in r}
    if not curves:
        return False
    group_of = {m: g for g, r in rows.items() if r["kind"] == "group" for m in r["members"]}
    palette = colors(list(dict.fromkeys(group_of.get(n, n) for n in curves)))
    walls = all("wall_s" in c for c in curves.values())
    title = "Evaluations during training (mean of 5 deterministic episodes)"
    fig, axes = new_figure(1, 1 + walls, width=12.0 if walls else 8.0, row_height=4.5, title=title)
    for col, key in enumerate(("steps", "wall_s")[: 1 + walls]):
        ax, labelled = axes[0, col], set()
        for name, curve in curves.items():
            label = group_of.get(name, name)
            ax.plot(curve[key], curve["returns"], color=palette[label], lw=1.2,
                    label=None if label in labelled else label)  # fmt: skip
            labelled.add(label)
        for ref, style in (("textbook", "--"), ("fitted", ":")):
            if ref in rows:
                ax.axhline(rows[ref]["return_mean"], color="k", ls=style, label=f"{ref} (mean)")
        ax.set(xlabel="env steps" if key == "steps" else "wall time [s] (2-core machine)",
               ylabel="mean evaluation return")  # fmt: skip
        ax.legend(fontsize=7)
    save_figure(fig, path)
    return True


def figure_generalisation(doc: dict[str, Any], path: Path) -> bool:
    """Return and speed RMSE against the slope for every policy (groups: mean, range band)."""
    if "sweep" not in doc:
        return False
    sw, rows = doc["sweep"], doc["policies"]
    grouped = {m for r in rows.values() if r["kind"] == "group" for m in r["members"]}
    shown = [n for n in sw["policies"] if n not in grouped]
    title = "Generalisation: every policy at each slope (groups: mean over seeds, band: range)"
    fig, axes = new_figure(1, 2, width=12.0, row_height=4.2, title=title)
    palette = colors(shown)
    for name in shown:
        cells = sw["policies"][name]
        for col, key in enumerate(("return_mean", "speed_rmse")):
            axes[0, col].plot(sw["slopes_deg"], [c[key] for c in cells], "o-", ms=3,
                              color=palette[name], label=name)  # fmt: skip
        if "return_range" in cells[0]:
            lo, hi = zip(*(c["return_range"] for c in cells), strict=True)
            axes[0, 0].fill_between(sw["slopes_deg"], lo, hi, color=palette[name], alpha=0.2)
    axes[0, 0].set(xlabel="slope [°]", ylabel="mean return")
    axes[0, 1].set(xlabel="slope [°]", ylabel="speed RMSE [m/s]", yscale="log")
    axes[0, 0].legend(fontsize=7)
    save_figure(fig, path)
    return True


def write_figures(doc: dict[str, Any], episodes: dict[str, list], out_dir: Path) -> list[Path]:
    """Write every figure into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    figure_returns(doc, out / "returns.png")
    figure_trajectories(doc, episodes, out / "trajectories.png")
    figure_control_functions(doc, episodes, out / "control_functions.png")
    figure_aggregate(doc, out / "aggregate.png")
    names = ["returns", "trajectories", "control_functions", "aggregate"]
    if figure_training_curves(doc, out / "training_curves.png"):
        names.append("training_curves")
    if figure_generalisation(doc, out / "generalisation.png"):
        names.append("generalisation")
    return [out / f"{name}.png" for name in names]
