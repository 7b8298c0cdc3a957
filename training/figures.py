"""The result figures, drawn from data (nothing in them is typed by hand).

From the comparison of :mod:`wedge_env.training.evaluate` (``doc`` its document, ``episodes``
each row's episodes of per-step arrays: ``x``, ``y``, the controls, ``beta_seen``...):
returns.png (IQM and 95 % CI per policy, every episode's return), trajectories.png (one
episode's path per policy), control_functions.png (the controls applied, binned over β,
beside the paper's Eqs. 22–34), aggregate.png (performance profiles, probability of
improvement), and where the data is there, training_curves.png and generalisation.png.
The runs of a group (GROUP_sN) are drawn as one bold series with its seeds faint, every
series has a colour of its own, and every return axis carries the textbooks' mean returns.

``python -m wedge_env.training.figures`` redraws, from the committed files under ``--results``
and without the evaluation's rollouts, the comparison figures that need no episodes, the
randomised-task comparison (randomised.png), the Optuna studies (tuning/history.png), and,
from one episode of a built-in policy (a second's rollout), its reward components
(reward_components.png), its validity over time (validity.png) and the play window with its
key map (play_keys.png).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from wedge_env.control_functions import control_functions
from wedge_env.params import ControlParams
from wedge_env.training.cli import UserError, run_cli
from wedge_env.training.report import (
    LEFT_TURN_COLOR,
    RIGHT_TURN_COLOR,
    SERIES_COLORS,
    atomic_write_bytes,
    new_figure,
    save_figure,
    seeded_numpy,
    writable_folder,
)

COMMAND = "python -m wedge_env.training.figures"
BETA_BIN_DEG = 2.5
DEG = 180 / math.pi
CONTROLS = (("load_left", r"$A_N^{(l)}$ load share, left ski", 1.0),
            ("gamma_left", r"$\gamma^{(l)}$ attack, left [°]", DEG),
            ("gamma_right", r"$\gamma^{(r)}$ attack, right [°]", DEG),
            ("psi_left", r"$\Psi^{(l)}$ edge, left [°]", DEG),
            ("psi_right", r"$\Psi^{(r)}$ edge, right [°]", DEG))  # fmt: skip
#: The reference policies whose mean return is a line on every return axis, and its style.
REFERENCES = (("textbook", "--"), ("fitted", ":"))
#: Left out of the control figure: a uniform random policy's bin means are the action's
#: mean, a flat line that says nothing about control.
NOT_CONTROL = ("random",)
FAINT = {"alpha": 0.3, "lw": 0.8}


def colors(names: list[str]) -> dict[str, Any]:
    """One colour per name, no two alike: the textbook black, then the qualitative cycle (less
    its grey, which reads as the textbook's black or the paper's dashed grey), then tab20's
    light shades, then evenly spaced hues."""
    import matplotlib

    pool = [c for c in SERIES_COLORS if c != "tab:gray"]
    pool += [matplotlib.colormaps["tab20"](i) for i in range(1, 20, 2)]
    others = [n for n in names if n != "textbook"]
    hues = matplotlib.colormaps["hsv"](np.linspace(0, 1, max(len(others) - len(pool), 0) + 1))
    pool += list(hues[:-1])
    palette = dict(zip(others, pool, strict=False))
    return {n: "k" if n == "textbook" else palette[n] for n in names}


@dataclasses.dataclass(frozen=True)
class Series:
    """One thing a figure draws: a policy, or a group of runs (its ``members``, drawn faint)."""

    name: str
    members: tuple[str, ...]
    color: Any


def series(rows: dict[str, Any]) -> list[Series]:
    """The series of a comparison's rows, in their order: every policy that is not a member of
    a group, and every group; colours from :func:`colors`, the same in every figure."""
    grouped = {m for r in rows.values() if r["kind"] == "group" for m in r["members"]}
    names = [n for n in rows if n not in grouped]
    palette = colors(names)
    return [Series(n, tuple(rows[n].get("members", ())), palette[n]) for n in names]


def reference_lines(ax: Any, rows: dict[str, Any], *, vertical: bool = False) -> None:
    """The mean return of each of :data:`REFERENCES` present in ``rows``, as a labelled line."""
    palette = {s.name: s.color for s in series(rows)}
    for ref, style in REFERENCES:
        if ref in rows:
            value = rows[ref]["return_mean"]
            line = ax.axvline if vertical else ax.axhline
            line(value, color=palette[ref], ls=style, lw=1.2, label=f"{ref} (mean {value:.1f})")


def returns_panel(ax: Any, doc: dict[str, Any], title: str | None = None) -> None:
    """IQM and CI bar per series, its episodes as dots and, for a group, each seed's IQM as a
    faint tick; the reference lines."""
    rows = doc["policies"]
    shown = series(rows)
    for i, s in enumerate(shown):
        row = rows[s.name]
        mid, lo, hi = row["iqm"]
        ax.bar(i, mid, color=s.color, alpha=0.35, edgecolor=s.color, lw=1.5)
        ax.errorbar(i, mid, yerr=[[mid - lo], [hi - mid]], color="k", capsize=4)
        spread = np.linspace(-0.3, 0.3, len(row["returns"]))
        ax.plot(i + spread, row["returns"], ".", color=s.color, ms=3, alpha=0.6)
        for m in s.members:
            ax.plot([i - 0.38, i + 0.38], [rows[m]["iqm"][0]] * 2, color=s.color, lw=1.0)
    reference_lines(ax, rows)
    ax.set_xticks(range(len(shown)), [s.name for s in shown], rotation=20, ha="right")
    ax.set_ylabel("episode return")
    if title:
        ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="lower right")


def figure_returns(doc: dict[str, Any], path: Path) -> None:
    title = ("Return per policy: IQM with 95 % bootstrap CI (rliable), dots: the episodes, "
             "faint ticks: each seed's IQM")  # fmt: skip
    fig, axes = new_figure(1, 1, width=max(7.0, 1.1 * len(series(doc["policies"]))),
                           row_height=4.2, title=title)  # fmt: skip
    returns_panel(axes[0, 0], doc)
    save_figure(fig, path)


def figure_randomised(default: dict[str, Any], randomised: dict[str, Any], path: Path) -> None:
    """The same policies on the default task and on randomised tasks, side by side."""
    title = ("The default task against randomised tasks (drawn per episode): IQM with 95 % CI, "
             "dots: the episodes, faint ticks: each seed's IQM")  # fmt: skip
    width = max(12.0, 2.0 * len(series(default["policies"])))
    fig, axes = new_figure(1, 2, width=width, row_height=4.5, title=title)
    axes[0, 1].sharey(axes[0, 0])
    for ax, doc in zip(axes[0], (default, randomised), strict=True):
        returns_panel(ax, doc, task_title(doc["task"]))
    save_figure(fig, path)


def task_title(task: dict[str, Any]) -> str:
    """The task of a comparison in a few words ([low, high]: drawn per episode)."""

    def show(value: Any, unit: str) -> str:
        if isinstance(value, list):
            return f"{value[0]:g}–{value[1]:g}{unit}"
        return f"{value:g}{unit}"

    return (f"slope {show(task['slope'], '°')}, V* {show(task['target_speed'], ' m/s')}, "
            f"L* {show(task['target_turn_length'], ' m')}")  # fmt: skip


def representative(s: Series, episodes: dict[str, list]) -> tuple[str, dict[str, Any]]:
    """The policy and first episode that stand for ``s``: for a group, the seed whose first
    episode has the median return."""
    if not s.members:
        return s.name, episodes[s.name][0]
    ranked = sorted(s.members, key=lambda m: episodes[m][0]["return"])
    median = ranked[(len(ranked) - 1) // 2]
    return median, episodes[median][0]


def figure_trajectories(doc: dict[str, Any], episodes: dict[str, list], path: Path) -> None:
    shown = series(doc["policies"])
    title = (f"Paths of the first episode (seed {doc['seeds'][0]}), left turns blue, right red; "
             "a group: its seed with the median return")  # fmt: skip
    fig, axes = new_figure(len(shown), 1, width=12.0, row_height=1.9, sharex=True, title=title)
    for ax, s in zip(axes[:, 0], shown, strict=True):
        name, ep = representative(s, episodes)
        for sign, color in ((1, LEFT_TURN_COLOR), (-1, RIGHT_TURN_COLOR)):
            ax.plot(ep["x"], np.where(ep["direction_seen"] == sign, ep["y"], np.nan), color=color)
        ax.plot(ep["x"][-1], ep["y"][-1], "k|" if ep["end"] == "truncated" else "kx", ms=8)
        who = s.name if name == s.name else f"{s.name}, {name}"
        ax.set_title(f"{who}: return {ep['return']:.1f}, {ep['turns']} turns, end: {ep['end']}",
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
    every = series(doc["policies"])
    shown = [s for s in every if s.name not in NOT_CONTROL] or every
    first = episodes[shown[0].name][0]
    amp, slope = math.degrees(first["amplitude"]), first["slope"]
    title = (f"Controls against the β they were applied at (means over {BETA_BIN_DEG:g}° bins; "
             f"groups: all seeds, each seed faint); dashed grey: Eqs. 22–34 at β_m {amp:.0f}°, "
             f"slope {math.degrees(slope):.0f}°")  # fmt: skip
    left_out = [s.name for s in every if s not in shown]
    title += f"; {', '.join(left_out)} left out" if left_out else ""
    fig, axes = new_figure(len(CONTROLS), 2, width=11.0, row_height=2.2, sharex=True, title=title)
    edges, beta = np.arange(-amp - 10, amp + 10 + 1e-9, BETA_BIN_DEG), np.linspace(-amp, amp, 201)

    def curve(names: list[str], sign: int, key: str, scale: float) -> tuple[np.ndarray, ...]:
        pooled = {k: np.concatenate([e[k] for n in names for e in episodes[n]])
                  for k in ("beta_seen", "direction_seen", key)}  # fmt: skip
        on = pooled["direction_seen"] == sign
        return binned(pooled["beta_seen"][on] * DEG, pooled[key][on] * scale, edges)

    for col, sign in enumerate((1, -1)):
        paper = control_functions(np.radians(beta), sign, ControlParams.from_deg(amp), slope)
        for row, (key, label, scale) in enumerate(CONTROLS):
            ax = axes[row, col]
            ax.plot(beta, np.asarray(getattr(paper, key)) * scale, "--", color="0.5", lw=2.2,
                    label="Eqs. 22–34" if row == 0 else None)  # fmt: skip
            for s in shown:
                for m in s.members:
                    ax.plot(*curve([m], sign, key, scale), color=s.color, **FAINT)
                ax.plot(*curve(list(s.members) or [s.name], sign, key, scale), color=s.color,
                        label=s.name if row == 0 else None)  # fmt: skip
            ax.set_ylabel(label if col == 0 else "", fontsize=8)
        axes[0, col].set_title(("left turns (β increasing)", "right turns (β decreasing)")[col],
                               color=(LEFT_TURN_COLOR, RIGHT_TURN_COLOR)[col])  # fmt: skip
        axes[-1, col].set_xlabel("β the policy acted on [°]")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center",
               ncols=min(len(shown) + 1, 6), fontsize=8)  # rows of 6: the legend fits  # fmt: skip
    save_figure(fig, path)


def profile_range(returns: np.ndarray) -> np.ndarray:
    """The τ of a performance profile: from 0 (a return below it gains nothing; the range
    starts lower only when no return is above 0) to the highest return."""
    low = 0.0 if returns.max() > 0 else float(returns.min())
    return np.linspace(low, float(returns.max()), 80)


def figure_aggregate(doc: dict[str, Any], path: Path) -> None:
    """Performance profiles (share of returns above τ, with CIs) and P(X > reference)."""
    from rliable import library  # pandas, arch: only for this figure

    rows, n = doc["policies"], len(doc["seeds"])
    shown = series(rows)
    scores = {}
    for s in shown:  # one run: its episodes are the bootstrap's runs, as for the IQM
        r = np.reshape(rows[s.name]["returns"], (-1, n))
        scores[s.name] = r.T if len(r) == 1 else r
    taus = profile_range(np.concatenate([s.ravel() for s in scores.values()]))
    with seeded_numpy(0):  # rliable's bootstrap draws from the global generator
        profiles, cis = library.create_performance_profile(scores, taus, reps=200)
    title = "Aggregates over the episodes and seeds (rliable); a group's seeds faint"
    fig, axes = new_figure(1, 2, width=12.0, row_height=4.4, title=title)
    ax = axes[0, 0]
    for s in shown:
        for m in s.members:
            share = (np.asarray(rows[m]["returns"])[:, None] > taus).mean(axis=0)
            ax.plot(taus, share, color=s.color, **FAINT)
        ax.plot(taus, profiles[s.name], color=s.color, label=s.name)
        ax.fill_between(taus, *cis[s.name], color=s.color, alpha=0.15, lw=0)
    reference_lines(ax, rows, vertical=True)
    ax.set(xlabel=r"return $\tau$", ylabel=r"share of episodes with return $> \tau$",
           xlim=(taus[0], taus[-1]), ylim=(-0.03, 1.03),
           title="performance profiles (bands: 95 % CIs)")  # fmt: skip
    ax.legend(fontsize=7, loc="best")  # where it hides the fewest curves
    ax, ref = axes[0, 1], doc["reference"]
    poi = [s for s in shown if "p_improvement" in rows[s.name]]
    for i, s in enumerate(poi):
        mid, lo, hi = rows[s.name]["p_improvement"]
        ax.plot([lo, hi], [i, i], color=s.color, lw=6, alpha=0.4, solid_capstyle="butt")
        ax.plot(mid, i, "o", color=s.color, ms=6)
        for m in s.members:
            ax.plot(rows[m]["p_improvement"][0], i, "o", color=s.color, ms=4, alpha=0.35)
    ax.axvline(0.5, color="0.4", ls="--", lw=1.0)
    ax.set(xlim=(-0.03, 1.03), ylim=(len(poi) - 0.4, -0.6), yticks=range(len(poi)),
           yticklabels=[s.name for s in poi],
           title=f"probability of improvement over {ref}\n(bars: 95 % CIs)",
           xlabel=f"P(return > {ref}'s on the same episode)")  # fmt: skip
    save_figure(fig, path)


def mean_curve(curves: list[dict[str, Any]], key: str) -> tuple[np.ndarray, np.ndarray]:
    """The mean of several curves over ``key`` (steps or wall_s), interpolated on the range
    that all of them cover."""
    xs = [np.asarray(c[key], dtype=float) for c in curves]
    grid = np.linspace(max(x[0] for x in xs), min(x[-1] for x in xs), 100)
    ys = [np.interp(grid, x, c["returns"]) for x, c in zip(xs, curves, strict=True)]
    return grid, np.mean(ys, axis=0)


def figure_training_curves(doc: dict[str, Any], path: Path) -> bool:
    """Each run's periodic evaluations against env steps and wall time (a group: the mean over
    its seeds, each seed faint), with the reference lines."""
    rows = doc["policies"]
    curves = {n: r["curve"] for n, r in rows.items() if "curve" in r}
    if not curves:
        return False
    shown = [s for s in series(rows) if s.name in curves or set(s.members) & set(curves)]
    walls = all("wall_s" in c for c in curves.values())
    title = "Evaluations during training (mean of each evaluation's episodes)"
    fig, axes = new_figure(1, 1 + walls, width=12.0 if walls else 8.0, row_height=4.5, title=title)
    for col, key in enumerate(("steps", "wall_s")[: 1 + walls]):
        ax = axes[0, col]
        for s in shown:
            members = [curves[m] for m in s.members if m in curves] or [curves[s.name]]
            for c in members if len(members) > 1 else ():
                ax.plot(c[key], c["returns"], color=s.color, **FAINT)
            label = f"{s.name}: mean" if len(members) > 1 else s.name
            ax.plot(*mean_curve(members, key), color=s.color, lw=2.0, label=label)
        reference_lines(ax, rows)
        ax.set(xlabel="env steps" if key == "steps" else "wall time of the training [s]",
               ylabel="mean evaluation return")  # fmt: skip
        ax.legend(fontsize=7, loc="lower right")
    save_figure(fig, path)
    return True


def figure_generalisation(doc: dict[str, Any], path: Path) -> bool:
    """Return and speed RMSE against the slope for every policy (groups: mean, seeds faint)."""
    if "sweep" not in doc:
        return False
    sw, rows = doc["sweep"], doc["policies"]
    title = "Generalisation: every policy at each slope (groups: mean over the seeds, each faint)"
    fig, axes = new_figure(1, 2, width=12.0, row_height=4.2, title=title)
    for s in series(rows):
        for col, key in enumerate(("return_mean", "speed_rmse")):
            for m in s.members:
                axes[0, col].plot(sw["slopes_deg"], [c[key] for c in sw["policies"][m]],
                                  color=s.color, **FAINT)  # fmt: skip
            axes[0, col].plot(sw["slopes_deg"], [c[key] for c in sw["policies"][s.name]], "o-",
                              ms=3, color=s.color, label=s.name)  # fmt: skip
    axes[0, 0].set(xlabel="slope [°]", ylabel="mean return")
    axes[0, 1].set(xlabel="slope [°]", ylabel="speed RMSE [m/s]", yscale="log")
    axes[0, 0].legend(fontsize=7)
    save_figure(fig, path)
    return True


def write_figures(doc: dict[str, Any], episodes: dict[str, list], out_dir: Path) -> list[Path]:
    """Write every comparison figure into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    figure_trajectories(doc, episodes, out / "trajectories.png")
    figure_control_functions(doc, episodes, out / "control_functions.png")
    return [out / "trajectories.png", out / "control_functions.png", *document_figures(doc, out)]


def document_figures(doc: dict[str, Any], out: Path) -> list[Path]:
    """The comparison figures drawn from the document alone (no episodes); their paths."""
    figure_returns(doc, out / "returns.png")
    figure_aggregate(doc, out / "aggregate.png")
    names = ["returns", "aggregate"]
    if figure_training_curves(doc, out / "training_curves.png"):
        names.append("training_curves")
    if figure_generalisation(doc, out / "generalisation.png"):
        names.append("generalisation")
    return [out / f"{name}.png" for name in names]


# -- figures of the tuning and of one episode ---------------------------------------------------


def figure_tuning(studies: dict[str, dict[str, Any]], rows: dict[str, Any], path: Path) -> None:
    """Each Optuna study: every trial's objective (pruned ones hollow, failed ones as a cross
    on the axis), the best so far, and the reference lines of ``rows``."""
    title = "Optuna studies: each trial's objective (mean evaluation return) and the best so far"
    fig, axes = new_figure(1, len(studies), width=6.0 * len(studies), row_height=4.2, title=title)
    for ax, (algo, study) in zip(axes[0], studies.items(), strict=True):
        trials = study["trials"]
        done = [(t["trial"], t["objective"]) for t in trials if t.get("objective") is not None]
        for state, style in (("complete", {"color": "tab:blue"}),
                             ("pruned", {"mfc": "none", "color": "tab:orange"})):  # fmt: skip
            pts = [(t["trial"], t["objective"]) for t in trials
                   if t["state"] == state and t.get("objective") is not None]  # fmt: skip
            if pts:
                ax.plot(*zip(*pts, strict=True), "o", ls="", label=state, **style)
        failed = [t["trial"] for t in trials if t.get("objective") is None]
        if failed:  # no objective: a cross on the bottom edge
            ax.plot(failed, [0.03] * len(failed), "x", color="tab:red", ms=8, label="failed",
                    transform=ax.get_xaxis_transform())  # fmt: skip
        if done:
            x, y = zip(*sorted(done), strict=True)
            ax.step(x, np.maximum.accumulate(y), where="post", color="k", label="best so far")
        reference_lines(ax, rows)
        ax.set(xlabel="trial", ylabel="objective", title=f"{algo}: {len(trials)} trials")
        ax.legend(fontsize=7, loc="best")
    save_figure(fig, path)


def episode(policy: str, seed: int, env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """One episode of the built-in ``policy`` on the scalar env: the per-step ``info`` as
    arrays, the task parameters and the final frame with the play key map."""
    import gymnasium as gym

    import wedge_env
    from wedge_env.agents import builtin_policy

    env = gym.make(wedge_env.ENV_ID, **(env_kwargs or {}))
    params = env.unwrapped.params
    agent = builtin_policy(policy, params, seed)
    obs, _ = env.reset(seed=seed)
    steps: list[dict[str, Any]] = []
    done = False
    while not done:
        action = agent.predict(obs[None], deterministic=True)[0][0]
        obs, reward, terminated, truncated, info = env.step(action)
        steps.append({**info, "reward": reward})
        done = terminated or truncated
    keys = [
        k for k, v in steps[0].items() if isinstance(v, float | int | bool | np.number | np.bool_)
    ]
    arrays = {k: np.array([s.get(k, np.nan) for s in steps], dtype=float) for k in keys}
    end = steps[-1].get("termination_reason", "truncated") if terminated else "truncated"
    return {"policy": policy, "seed": seed, "params": params, "end": end, **arrays}


def episode_title(ep: dict[str, Any]) -> str:
    return f"{ep['policy']}, seed {ep['seed']}, end: {ep['end']}"


def moving_sum(values: np.ndarray, window: int) -> np.ndarray:
    """The sum of each ``window`` steps that end at a step (fewer at the start)."""
    total = np.cumsum(values)
    return total - np.concatenate([np.zeros(window), total[:-window]])[: len(total)]


def figure_reward_components(episodes: list[dict[str, Any]], path: Path) -> None:
    """The reward's components over each episode (one column each): per second (sums over the
    last second, so the turn bonus that one step pays reads beside the per-step terms), and
    summed up to each time."""
    names = sorted({k for ep in episodes for k in ep if k.startswith("reward_")})
    title = "Reward components over one episode: per second (moving 1-s sums), and summed so far"
    fig, axes = new_figure(2, len(episodes), width=6.5 * len(episodes), row_height=3.2,
                           sharex="col", title=title)  # fmt: skip
    palette = colors(names)
    for col, ep in enumerate(episodes):
        t, window = ep["t"], max(1, round(1.0 / ep["params"].dt))
        for name in names:
            label = name.removeprefix("reward_")
            axes[0, col].plot(t, moving_sum(ep[name], window), color=palette[name], lw=1.0)
            axes[1, col].plot(t, np.cumsum(ep[name]), color=palette[name], label=label)
        axes[1, col].plot(t, np.cumsum(ep["reward"]), color="k", lw=2.0, label="return")
        axes[0, col].set_title(episode_title(ep), fontsize=10)
        axes[1, col].set(xlabel="t [s]")
    axes[0, 0].set(ylabel="reward per second")
    axes[1, 0].set(ylabel="sum so far")
    axes[1, 0].legend(fontsize=7, ncols=4, loc="upper left")
    save_figure(fig, path)


def figure_validity(episodes: list[dict[str, Any]], path: Path) -> None:
    """The model-validity measures over each episode (one column each) against their limits;
    the invalid steps shaded."""
    title = "Model validity over one episode; red bands: invalid steps"
    fig, axes = new_figure(2, len(episodes), width=6.5 * len(episodes), row_height=3.0,
                           sharex="col", title=title)  # fmt: skip
    for col, ep in enumerate(episodes):
        p, t = ep["params"], ep["t"]
        panels = (
            (axes[0, col], "reversed_slip", p.max_reversed_slip, "upper limit"),
            (axes[1, col], "turn_radius", p.ski_length, "lower limit: ski length"),
        )
        for ax, key, limit, what in panels:
            ax.plot(t, ep[key], color="tab:blue", lw=1.0)
            ax.axhline(limit, color="tab:red", ls="--", lw=1.2, label=f"{what} ({limit:g})")
            ax.fill_between(t, 0, 1, where=ep["valid"] == 0, color="tab:red", alpha=0.15,
                            transform=ax.get_xaxis_transform(), lw=0)  # fmt: skip
            ax.legend(fontsize=7, loc="upper right")
        share = 100 * np.mean(ep["valid"])
        axes[0, col].set_title(f"{episode_title(ep)}: {share:.0f} % of the steps valid",
                               fontsize=10)  # fmt: skip
        axes[1, col].set(yscale="log", xlabel="t [s]")
    axes[0, 0].set(ylabel="reversed slip share")
    axes[1, 0].set(ylabel="turn radius R = V/|ω| [m]")
    save_figure(fig, path)


def play_frame(seed: int) -> np.ndarray:
    """The keyboard-play window as a player sees it a second into an episode, key map and all."""
    from wedge_env.play import make_env

    env = make_env()
    env.reset(seed=seed)
    for _ in range(50):
        env.step(env.unwrapped.noop)
    return env.render()


def save_image(frame: np.ndarray, path: Path) -> Path:
    """An RGB frame as a PNG, atomically and without metadata."""
    import io

    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(frame).save(buffer, format="png")
    return atomic_write_bytes(path, buffer.getvalue())


# -- the command ----------------------------------------------------------------------------------


@dataclasses.dataclass
class Args:
    """Redraw the figures that the committed result files hold the data of, without the
    evaluation's rollouts (trajectories.png and control_functions.png need those: the
    evaluate command draws them)."""

    results: Path = Path("results")
    """the results folder: reads comparison.json, randomised/comparison.json, tuning/*.json;
    writes into its figures/ (and tuning/history.png)"""
    policies: tuple[str, ...] = ("fitted", "exploit:carving")
    """the built-in policies of the episode figures (reward components, validity), one column
    each: by default the best scripted one and an exploit that leaves the model's validity"""
    seed: int | None = None
    """the episode's seed (default: the comparison's first seed)"""


def read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        raise UserError(f"{path}: cannot read it ({exc})") from None


def main(args: Args) -> list[Path]:
    """Write every figure the files under ``args.results`` allow; returns their paths."""
    doc = read_json(args.results / "comparison.json")
    if doc is None:
        raise UserError(f"{args.results}/comparison.json: no such file (run evaluate first)")
    out = writable_folder(args.results / "figures", "--results")
    written = document_figures(doc, out)
    if (randomised := read_json(args.results / "randomised" / "comparison.json")) is not None:
        figure_randomised(doc, randomised, out / "randomised.png")
        written.append(out / "randomised.png")
    studies = {p.stem: read_json(p) for p in sorted(args.results.glob("tuning/*.json"))}
    if studies:
        figure_tuning(studies, doc["policies"], args.results / "tuning" / "history.png")
        written.append(args.results / "tuning" / "history.png")
    seed = doc["seeds"][0] if args.seed is None else args.seed
    try:
        eps = [episode(policy, seed) for policy in args.policies]
    except ValueError as exc:
        raise UserError(f"--policies: {exc}") from None
    figure_reward_components(eps, out / "reward_components.png")
    figure_validity(eps, out / "validity.png")
    written += [out / "reward_components.png", out / "validity.png"]
    try:
        written.append(save_image(play_frame(seed), out / "play_keys.png"))
    except DependencyNotInstalled as exc:  # no pygame (wedge-env[render]): the rest stands
        print(f"play_keys.png: not drawn ({exc})")
    print("\n".join(f"wrote {path}" for path in written))
    return written


def cli() -> None:
    run_cli(main, Args, COMMAND)


if __name__ == "__main__":
    cli()
