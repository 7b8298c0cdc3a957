"""The generalist report: how controllers trained on the task distribution
(``WedgeTurnRandomized-v2``) ski the fixed evaluation grid, the paper's task and three slopes.

    python -m wedge_env.training.generalist --results results/generalist

It reads what ``python -m wedge_env.training.evaluate`` wrote (results/README.md names the
commands): the grid comparison ``RESULTS/comparison.json`` (28 tasks × 3 seeds of
:mod:`wedge_env.grid`), and, where present, the paper-task comparisons
``RESULTS/paper_v2/comparison.json`` (the generalists, both textbooks and the audit's best rules
on WedgeTurn-v2) and ``RESULTS/paper_v1/comparison.json`` (the v1 specialists on their own
id).  It writes into RESULTS:

    report.md, report.json   per seed and per group: the IQM normalised score with its CI, the
                             probability of beating the fitted textbook on the same episode with
                             a bootstrap CI, validity, the worst grid cell; the paper-task table;
                             the learned controls' summary per slope and speed
    figures/heatmaps.png     mean normalised score per cell over (slope × L*) and (slope × V*)
    figures/aggregate.png    performance profiles of the score and P(score > 1) (rliable)
    figures/controls.png     the learned controls against β at three slopes beside Eqs. 22–34
                             and the fitted textbook (``--no-controls``: skip the rollouts)

The score of an episode is (R − R_straight)/(R_fitted − R_straight) on the same task and seed
(``evaluate``'s ``scores``): 0 is the straight wedge, 1 the fitted textbook, so the fitted
textbook's heatmap is 1 everywhere by definition.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from wedge_env import grid
from wedge_env.physics import SkiControls, ski_terms
from wedge_env.training.cli import UserError, run_cli
from wedge_env.training.report import (
    fmt,
    markdown_table,
    new_figure,
    rounded,
    save_figure,
    seeded_numpy,
    write_json,
    write_text,
)

COMMAND = "python -m wedge_env.training.generalist"
#: The score a generalist should reach in every grid cell (issue 20's goal).
CELL_GOAL = 0.9
#: The heatmaps' two views: (row quantity, column quantity), each averaged over the third.
#: ``speed_level`` is the rank of a task's V* among the grid's speeds at its (slope, L*): the
#: grid's speeds may follow the feasible band, so V* itself differs from cell to cell.
VIEWS = (("slope_deg", "target_turn_length"), ("slope_deg", "speed_level"))
SPEED_LEVELS = ("lowest", "middle", "highest")
LABELS = {"slope_deg": "slope [°]", "speed_level": "V* of the cell's (slope, L*)",
          "target_turn_length": "L* [m]"}  # fmt: skip
#: The reference rows beside the generalists: both textbooks and the score's zero.
REFERENCE_ROWS = ("fitted", "textbook", "straight")
#: The slopes of the controls figure and the control summary, and its speeds: the grid's
#: levels (at the paper's turn size, L* 4.5 m).
CONTROL_SLOPES = grid.LEVELS["slope_deg"]
DEG = 180 / math.pi
#: The controls of :class:`~wedge_env.physics.SkiControls`, an episode's step keys too.
SKI_CONTROL_FIELDS = SkiControls._fields
#: |β| below this counts as "at the fall line" in the control summary [°].
FALL_LINE_DEG = 5.0


def read_doc(path: Path) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise UserError(f"{path}: {exc}") from None


def shown_rows(doc: dict[str, Any]) -> list[str]:
    """The rows a figure draws: each group, each run that is in no group, and the references."""
    rows = doc["policies"]
    grouped = {m for r in rows.values() if r["kind"] == "group" for m in r["members"]}
    runs = [n for n, r in rows.items() if r["kind"] != "builtin" and n not in grouped]
    return runs + [n for n in REFERENCE_ROWS if n in rows]


def score_matrix(doc: dict[str, Any], name: str) -> np.ndarray:
    """(runs × episodes) normalised scores of a row (a group: one row per member)."""
    row = doc["policies"][name]
    members = row.get("members") or [name]
    return np.array([doc["policies"][m]["scores"] for m in members], dtype=float)


def cell_means(
    doc: dict[str, Any], name: str, rows_key: str, cols_key: str
) -> tuple[list[float], list[float], np.ndarray]:
    """Levels of the two quantities and the mean score of ``name`` in each (row, column)
    cell, over the seeds (and a group's runs) and the third quantity; tasks off the grid's
    slope levels (the paper's 7° beside 6/8/10°) are left out."""
    episodes = [{**e, "speed_level": speed_level(doc["grid"], e)} for e in doc["grid"]]
    scores = score_matrix(doc, name)
    on_levels = [k for k, e in enumerate(episodes) if e["slope_deg"] in grid.LEVELS["slope_deg"]]
    a = sorted({episodes[k][rows_key] for k in on_levels})
    b = sorted({episodes[k][cols_key] for k in on_levels})
    out = np.full((len(a), len(b)), math.nan)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            on = [k for k in on_levels if (episodes[k][rows_key], episodes[k][cols_key]) == (x, y)]
            out[i, j] = scores[:, on].mean() if on else math.nan
    return a, b, out


def speed_level(episodes: list[dict[str, Any]], e: dict[str, Any]) -> int:
    """The rank (0 lowest) of episode ``e``'s V* among the grid's V* at its slope and L*."""
    speeds = sorted({x["target_speed"] for x in episodes
                     if (x["slope_deg"], x["target_turn_length"])
                     == (e["slope_deg"], e["target_turn_length"])})  # fmt: skip
    return speeds.index(e["target_speed"])


def task_means(doc: dict[str, Any], name: str) -> dict[str, float]:
    """Mean score of ``name`` per grid task (over its seeds and a group's runs)."""
    scores, grid = score_matrix(doc, name), doc["grid"]
    tasks = list(dict.fromkeys(e["task"] for e in grid))
    return {t: float(scores[:, [k for k, e in enumerate(grid) if e["task"] == t]].mean())
            for t in tasks}  # fmt: skip


def p_beat_fitted(scores: np.ndarray, reps: int = 2000) -> list[float]:
    """P(score > 1): the chance to beat the fitted textbook on the same episode (ties count
    half), with a 95 % percentile-bootstrap CI over the episodes (a group: its runs' scores of
    a resampled episode together)."""
    wins = (scores > 1.0) + 0.5 * (scores == 1.0)
    per_episode = wins.mean(axis=0)
    rng = np.random.default_rng(0)
    draws = rng.integers(0, len(per_episode), (reps, len(per_episode)))
    boot = per_episode[draws].mean(axis=1)
    return [float(per_episode.mean()), *map(float, np.percentile(boot, [2.5, 97.5]))]


def summary_rows(doc: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Per group, seed and reference: score IQM [CI], P(> fitted) [CI], valid share, the worst
    grid cell and how many cells reach :data:`CELL_GOAL`."""
    rows, out = doc["policies"], {}
    names = [n for n in rows if rows[n]["kind"] != "builtin"] + [
        n for n in REFERENCE_ROWS if n in rows
    ]
    for name in names:
        row, cells = rows[name], task_means(doc, name)
        worst = min(cells, key=cells.get)
        out[name] = {
            "kind": row["kind"],
            "score_iqm": row["score_iqm"],
            "return_iqm": row["iqm"],
            "p_beat_fitted": p_beat_fitted(score_matrix(doc, name)),
            "valid_share": row["valid_share"],
            "worst_cell": [worst, cells[worst]],
            "cells_at_goal": sum(v >= CELL_GOAL for v in cells.values()),
            "cells": len(cells),
            "terminations": row["terminations"],
        }
    return out


def ci(values: list[float]) -> str:
    return f"{fmt(values[0])} [{fmt(values[1])}, {fmt(values[2])}]"


def summary_table(summary: dict[str, dict[str, Any]]) -> str:
    header = ["policy", "score IQM [95 % CI]", "P(> fitted) [95 % CI]", "return IQM [95 % CI]",
              "valid", f"cells ≥ {CELL_GOAL:g}", "worst cell (mean score)",
              "episodes end"]  # fmt: skip
    body = []
    for name, s in summary.items():
        bold = f"**{name}**" if s["kind"] == "group" else name
        ends = ", ".join(f"{k} {v}" for k, v in s["terminations"].items())
        body.append([bold, ci(s["score_iqm"]), ci(s["p_beat_fitted"]), ci(s["return_iqm"]),
                     f"{100 * s['valid_share']:.1f} %", f"{s['cells_at_goal']}/{s['cells']}",
                     f"{s['worst_cell'][0]} ({fmt(s['worst_cell'][1])})", ends])  # fmt: skip
    return markdown_table(header, body, "lrrrrrll")


def figure_heatmaps(doc: dict[str, Any], path: Path) -> Path:
    """One row per shown policy, one column per view: the mean score per cell, annotated."""
    names = shown_rows(doc)
    title = ("Mean normalised score per grid cell (0 straight wedge, 1 fitted textbook, per "
             "episode; over the 3 seeds, a group's runs and the third quantity); fitted is 1 "
             "by definition")  # fmt: skip
    fig, axes = new_figure(len(names), len(VIEWS), width=8.0, row_height=2.4, title=title)
    for i, name in enumerate(names):
        for j, (rk, ck) in enumerate(VIEWS):
            a, b, m = cell_means(doc, name, rk, ck)
            ax = axes[i, j]
            ax.grid(False)
            image = ax.imshow(m, origin="lower", cmap="RdYlGn", vmin=0.0, vmax=1.2, aspect="auto")
            for (r, c), v in np.ndenumerate(m):
                ax.text(c, r, f"{v:.2f}", ha="center", va="center", fontsize=8)
            names_b = SPEED_LEVELS if ck == "speed_level" else [f"{x:g}" for x in b]
            ax.set(xticks=range(len(b)), xticklabels=names_b,
                   yticks=range(len(a)), yticklabels=[f"{x:g}" for x in a],
                   xlabel=LABELS[ck], ylabel=LABELS[rk], title=name)  # fmt: skip
    fig.colorbar(image, ax=axes[:, -1].tolist(), shrink=0.6, label="score")
    return save_figure(fig, path)


def figure_aggregate(doc: dict[str, Any], path: Path) -> Path:
    """rliable's performance profiles of the score, and P(score > 1) with its CI."""
    from rliable import library  # pandas, arch: only for this figure

    from wedge_env.training.figures import FAINT, colors

    names = shown_rows(doc)
    palette = colors(names)
    scores = {n: score_matrix(doc, n) for n in names}
    taus = np.linspace(-0.5, 1.5, 81)
    with seeded_numpy(0):  # rliable's bootstrap draws from the global generator
        profiles, cis = library.create_performance_profile(
            {n: (s if len(s) > 1 else s.T) for n, s in scores.items()}, taus, reps=200
        )
    title = (f"The grid's episodes ({len(grid.GRID)} tasks × {len(grid.GRID_SEEDS)} seeds) by "
             "normalised score; a group's seeds faint")  # fmt: skip
    fig, axes = new_figure(1, 2, width=12.0, row_height=4.4, title=title)
    ax = axes[0, 0]
    for n in names:
        if len(scores[n]) > 1:
            for member in scores[n]:
                ax.plot(taus, (member[:, None] > taus).mean(axis=0), color=palette[n], **FAINT)
        ax.plot(taus, profiles[n], color=palette[n], label=n)
        ax.fill_between(taus, *cis[n], color=palette[n], alpha=0.15, lw=0)
    ax.axvline(1.0, color="0.4", ls=":", lw=1.0)
    ax.set(xlabel=r"score $\tau$", ylabel=r"share of episodes with score $> \tau$",
           xlim=(taus[0], taus[-1]), ylim=(-0.03, 1.03),
           title="performance profiles (bands: 95 % CIs)")  # fmt: skip
    ax.legend(fontsize=7, loc="lower left")
    ax = axes[0, 1]
    shown = [n for n in names if n != "fitted"]
    for i, n in enumerate(shown):
        mid, lo, hi = p_beat_fitted(scores[n])
        ax.plot([lo, hi], [i, i], color=palette[n], lw=6, alpha=0.4, solid_capstyle="butt")
        ax.plot(mid, i, "o", color=palette[n], ms=6)
    ax.axvline(0.5, color="0.4", ls="--", lw=1.0)
    ax.set(xlim=(-0.03, 1.03), ylim=(len(shown) - 0.4, -0.6), yticks=range(len(shown)),
           yticklabels=shown, xlabel="P(score > 1): beats the fitted textbook on the episode",
           title="probability of improvement over the fitted textbook\n"
                 "(bars: 95 % bootstrap CIs over the episodes)")  # fmt: skip
    return save_figure(fig, path)


def paper_rows(v2: dict[str, Any] | None, v1: dict[str, Any] | None) -> list[list[Any]]:
    """The paper-task table: every row of the two paper-task comparisons (v2: generalists,
    textbooks, the audit's best rules; v1: the specialists on their own id, with v1's
    textbooks beside them)."""
    out = []
    for doc, version in ((v2, "WedgeTurn-v2"), (v1, "WedgeTurn-v1")):
        if doc is None:
            continue
        for name, row in doc["policies"].items():
            kind = "group" if row["kind"] == "group" else row["kind"]
            env = row.get("env_id", version) if kind != "group" else version
            score = row.get("score_iqm", [math.nan] * 3)
            out.append([f"**{name}**" if kind == "group" else name, env, ci(row["iqm"]),
                        ci(score) if math.isfinite(score[0] or math.nan) else "–",
                        f"{100 * row['valid_share']:.1f} %"])  # fmt: skip
    return out


def paper_table(v2: dict[str, Any] | None, v1: dict[str, Any] | None) -> str:
    header = ["policy", "env", "return IQM [95 % CI]", "score IQM [95 % CI]", "valid"]
    return markdown_table(header, paper_rows(v2, v1), "llrrr")


def control_tasks() -> tuple[Any, ...]:
    """The tasks of the controls figure and summary: the grid's tasks at the paper's turn
    size on :data:`CONTROL_SLOPES` (three speeds each)."""
    length = grid.PAPER_TASK.target_turn_length
    return tuple(t for t in grid.GRID
                 if t.target_turn_length == length and t.slope_deg in CONTROL_SLOPES)  # fmt: skip


def middle_speed(slope: float) -> float:
    """The middle V* of the control tasks at ``slope`` (the figure's speed there)."""
    speeds = sorted(t.target_speed for t in control_tasks() if t.slope_deg == slope)
    return speeds[len(speeds) // 2]


def control_policies(doc: dict[str, Any]) -> dict[str, list[tuple[Any, dict[str, Any]]]]:
    """name -> (agent, env kwargs) of each member for the controls rollouts: the fitted
    textbook, and each group (its members) or lone run of the grid comparison, loaded from
    its folder and acting on the registered task as the comparison's runs do (its own env
    kwargs, ``range_obs`` included, but its reward weights; a run trained at a longer dt
    acting every k steps)."""
    from wedge_env.agents import builtin_policy
    from wedge_env.agents.run import DecisionInterval, load_run
    from wedge_env.training.evaluate import make_env

    params = make_env(grid.DISTRIBUTION_ID, {}).unwrapped.params
    rows = doc["policies"]
    out: dict[str, list[tuple[Any, dict[str, Any]]]] = {
        "fitted": [(builtin_policy("fitted", params), {})]
    }
    for name in shown_rows(doc):
        members = rows[name].get("members") or [name]
        if all(rows[m].get("path") for m in members):
            runs = [load_run(rows[m]["path"], which=doc.get("which", "final")) for m in members]
            out[name] = [DecisionInterval.for_default_task(r, grid.DISTRIBUTION_ID) for r in runs]
    return out


def control_episodes(
    member: tuple[Any, dict[str, Any]], seeds: tuple[int, ...]
) -> list[dict[str, Any]]:
    """The episodes of ``member`` (an agent and its env kwargs) on :func:`control_tasks` ×
    ``seeds`` (one batched rollout), each tagged with its task."""
    from wedge_env.training.evaluate import rollout

    agent, kwargs = member
    tasks = control_tasks()
    plan = grid.grid_reset(tasks, seeds)
    labels = [t for t, _ in grid.grid_episodes(tasks, seeds)]
    episodes = rollout(agent, grid.DISTRIBUTION_ID, kwargs, *plan)
    return [{**e, "task": task} for task, e in zip(labels, episodes, strict=True)]


def right_cut_share(controls: Any) -> Any:
    """The right ski's share of the cut A_N tanΨ of :func:`~wedge_env.physics.ski_terms`
    (the outside ski in a left turn) for :class:`~wedge_env.physics.SkiControls` of arrays;
    nan where neither ski cuts."""
    terms = ski_terms(SkiControls(*(np.asarray(c, float) for c in controls)))
    total = terms.cut_left + terms.cut_right
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(total > 0, terms.cut_right / total, np.nan)


def control_summary(episodes: list[dict[str, Any]]) -> dict[str, float]:
    """Mean wedge γ^(r) − γ^(l) and edge sum Ψ^(l) + Ψ^(r) [°], their ratio (the effective
    κ of Eq. 29), and at the fall line (|β| < 5°) the outside ski's load share (A0 of Eqs.
    33–34: the right ski in a left turn; pooled, and in left and right turns apart) and its
    share of the cut Σ A_N tanΨ, pooled over ``episodes``.

    A ski's load and edge act on the skier only through its cut A_N tanΨ (Eqs. 3, 10, 12, 37
    and the balance), so a load on a flat ski (Ψ ≈ 0) does nothing in the model: the cut share
    is the part of the load split that the physics sees.
    """
    pool = {k: np.concatenate([e[k] for e in episodes])
            for k in ("gamma_left", "gamma_right", "psi_left", "psi_right", "load_left",
                      "beta_seen", "direction_seen")}  # fmt: skip
    wedge = (pool["gamma_right"] - pool["gamma_left"]) * DEG
    edges = (pool["psi_left"] + pool["psi_right"]) * DEG
    left_turn = pool["direction_seen"] > 0
    load_l = pool["load_left"]
    outside = np.where(left_turn, 1 - load_l, load_l)
    right_share = right_cut_share(tuple(pool[f] for f in SKI_CONTROL_FIELDS))
    cut_share = np.where(left_turn, right_share, 1 - right_share)
    near = np.abs(pool["beta_seen"] * DEG) < FALL_LINE_DEG
    with warnings.catch_warnings():  # a policy without a fall-line step: nan, not a warning
        warnings.simplefilter("ignore", RuntimeWarning)
        return {"wedge_deg": float(np.nanmean(wedge)), "edge_sum_deg": float(np.nanmean(edges)),
                "kappa": float(np.nanmean(edges) / np.nanmean(wedge)),
                "outside_load": float(np.nanmean(outside[near])),
                "outside_load_left_turns": float(np.nanmean(outside[near & left_turn])),
                "outside_load_right_turns": float(np.nanmean(outside[near & ~left_turn])),
                "outside_cut_share": float(np.nanmean(cut_share[near]))}  # fmt: skip


#: What the control table's load columns mean (the report prints it above the table).
CONTROL_NOTE = (
    "Means over the episodes' steps (a group: its seeds pooled); at the fall line: |β| < "
    f"{FALL_LINE_DEG:g}°, both turn directions pooled, then left and right turns apart. A ski's "
    "load and edge act on the skier only through its cut A_N tanΨ (Eqs. 3, 10, 12, 37 and the "
    "balance), so load on a flat inside ski does nothing in the model: the outside share of "
    "the cut is the part of the load split that the physics sees, and the load share can "
    "differ between the two turn directions of one policy where the cut share does not.\n"
)


#: Per policy name: one list of episodes per agent (a group's members, or the one policy).
ByPolicy = dict[str, list[list[dict[str, Any]]]]


def control_table(by_policy: ByPolicy) -> tuple[dict[str, Any], str]:
    """The control summary of every policy per (slope, V*) task (a group: its seeds pooled),
    as data and as a table."""
    data, body = {}, []
    for name, per_agent in by_policy.items():
        for task in control_tasks():
            s = control_summary([e for eps in per_agent for e in eps if e["task"] == task])
            data.setdefault(name, {})[task.name] = s
            loads = f"{s['outside_load_left_turns']:.2f} / {s['outside_load_right_turns']:.2f}"
            body.append([name, f"{task.slope_deg:g}", f"{task.target_speed:g}", s["wedge_deg"],
                         s["edge_sum_deg"], s["kappa"], s["outside_load"], loads,
                         s["outside_cut_share"]])  # fmt: skip
    header = ["policy", "slope [°]", "V* [m/s]", "wedge γ^(r) − γ^(l) [°]",
              "edge sum Ψ^(l) + Ψ^(r) [°]", "edge sum / wedge", "outside load at fall line",
              "the same, left / right turns", "outside share of the cut A_N tanΨ"]  # fmt: skip
    return data, markdown_table(header, body, "lrrrrrrrr")


def figure_controls(by_policy: ByPolicy, path: Path) -> Path:
    """The controls applied in left turns against β, binned, at :data:`CONTROL_SLOPES` (each
    at its middle grid speed, L* 4.5 m), beside Eqs. 22–34 with the paper's constants."""
    from wedge_env.control_functions import control_functions
    from wedge_env.params import ControlParams
    from wedge_env.training.figures import BETA_BIN_DEG, CONTROLS, FAINT, colors

    rows = (*CONTROLS, CUT_ROW)
    title = ("Controls applied in left turns (β increasing) against the β acted on, means over "
             f"{BETA_BIN_DEG:g}° bins, at L* 4.5 m; dashed grey: Eqs. 22–34 with the "
             "paper's constants; a group: all its seeds, each seed faint; bottom row: the "
             "right (outside) ski's share of the cut, which the physics sees of the load "
             "split")  # fmt: skip
    fig, axes = new_figure(len(rows), len(CONTROL_SLOPES), width=12.0, row_height=2.0,
                           sharex=True, title=title)  # fmt: skip
    palette = colors([n if n != "fitted" else "textbook" for n in by_policy])
    palette["fitted"] = palette.pop("textbook", "k")
    amp = 40.0
    edges, beta = np.arange(-amp - 10, amp + 10 + 1e-9, BETA_BIN_DEG), np.linspace(-amp, amp, 201)
    for col, slope in enumerate(CONTROL_SLOPES):
        paper = control_functions(np.radians(beta), 1, ControlParams.from_deg(amp),
                                  math.radians(slope))  # fmt: skip
        for row, (key, label, scale) in enumerate(rows):
            ax = axes[row, col]
            ax.plot(beta, np.asarray(_control_value(paper, key)) * scale, "--", color="0.5", lw=2.0,
                    label="Eqs. 22–34" if row == col == 0 else None)  # fmt: skip
            for name, per_agent in by_policy.items():
                here = [[e for e in eps if (e["task"].slope_deg, e["task"].target_speed)
                         == (slope, middle_speed(slope))] for eps in per_agent]  # fmt: skip
                for eps in here if len(here) > 1 else ():
                    ax.plot(*_left_curve(eps, key, scale, edges), color=palette[name], **FAINT)
                pooled = [e for eps in here for e in eps]
                ax.plot(*_left_curve(pooled, key, scale, edges), color=palette[name],
                        ls=":" if name == "fitted" else "-",
                        label=name if row == col == 0 else None)  # fmt: skip
            ax.set_ylabel(label if col == 0 else "", fontsize=8)
        axes[0, col].set_title(f"slope {slope:g}°, V* {middle_speed(slope):g} m/s")
        axes[-1, col].set_xlabel("β the policy acted on [°]")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center",
               ncols=min(len(by_policy) + 1, 6), fontsize=8)  # fmt: skip
    return save_figure(fig, path)


#: The controls figure's last row: what the physics sees of the load split (control_summary).
CUT_ROW = ("right_cut_share", "right ski's share\nof the cut $A_N \\tan\\Psi$", 1.0)


def _control_value(source: Any, key: str) -> Any:
    """``key`` of an episode dict or of :class:`~wedge_env.physics.SkiControls`, the derived
    :data:`CUT_ROW` included."""
    get = source.get if isinstance(source, dict) else lambda k: getattr(source, k)
    if key == CUT_ROW[0]:
        return right_cut_share(tuple(get(f) for f in SKI_CONTROL_FIELDS))
    return get(key)


def _left_curve(episodes: list[dict[str, Any]], key: str, scale: float,
                edges: np.ndarray) -> tuple[np.ndarray, ...]:  # fmt: skip
    from wedge_env.training.figures import binned

    beta = np.concatenate([e["beta_seen"] for e in episodes])
    on = np.concatenate([e["direction_seen"] for e in episodes]) == 1
    values = np.concatenate([_control_value(e, key) for e in episodes])
    on &= np.isfinite(values)  # the cut share of a step where neither ski cuts
    return binned(beta[on] * DEG, values[on] * scale, edges)


@dataclasses.dataclass
class Args:
    """Write the generalist report (report.md, report.json, figures/) from the comparisons
    that ``evaluate`` wrote into --results."""

    results: Path = Path("results/generalist")
    """folder with comparison.json (the grid), and optionally paper_v2/ and paper_v1/"""
    controls: bool = True
    """roll out the generalists and the fitted textbook for the controls figure and summary"""
    control_seeds: tuple[int, ...] = (1000, 1001, 1002)


def main(args: Args) -> list[Path]:
    doc = read_doc(args.results / "comparison.json")
    if doc is None or "grid" not in doc:
        raise UserError(f"{args.results}/comparison.json: no grid comparison (evaluate --grid)")
    v2, v1 = (read_doc(args.results / f"paper_{v}" / "comparison.json") for v in ("v2", "v1"))
    summary = summary_rows(doc)
    report = {"command": COMMAND + f" --results {args.results}", "grid": doc["command"],
              "summary": summary}  # fmt: skip
    figures = args.results / "figures"
    written = [figure_heatmaps(doc, figures / "heatmaps.png"),
               figure_aggregate(doc, figures / "aggregate.png")]  # fmt: skip
    controls = ""
    if args.controls:
        by_policy = {name: [control_episodes(a, args.control_seeds) for a in agents]
                     for name, agents in control_policies(doc).items()}  # fmt: skip
        report["controls"], controls = control_table(by_policy)
        report["control_seeds"] = list(args.control_seeds)
        written.append(figure_controls(by_policy, figures / "controls.png"))
    text = markdown_report(report, doc, v2, v1, controls)
    written += [write_json(args.results / "report.json", rounded(report)),
                write_text(args.results / "report.md", text)]  # fmt: skip
    print("\n".join(f"wrote {p}" for p in written))
    return written


def markdown_report(report: dict[str, Any], doc: dict[str, Any], v2: Any, v1: Any,
                    controls: str) -> str:  # fmt: skip
    parts = [
        "# Generalists on the evaluation grid\n",
        f"Generated by `{report['command']}` from `{doc['command']}`; do not edit by hand.\n",
        "Score: the return normalised per episode, 0 for the straight wedge and 1 for the fitted "
        "textbook on the same task and seed; IQM with rliable's 95 % CI (a bold group: "
        "stratified over its seeds). P(> fitted): the share of episodes whose score exceeds 1 "
        "(a group: over its seeds), with a 95 % bootstrap CI over the episodes. A cell is one "
        f"grid task (its 3 seeds); the goal is a score ≥ {CELL_GOAL:g} in every cell. Figures: "
        "`figures/heatmaps.png`, `figures/aggregate.png`"
        + (", `figures/controls.png`" if controls else "")
        + ".\n",
        summary_table(report["summary"]),
    ]
    if v2 is not None or v1 is not None:
        parts += ["## Specialist against generalist at the paper task (7°, 3 m/s, 4.5 m)\n",
                  "Seeds 1000–1019. The v1 specialists (results/models/ppo_s*) observe v1's "
                  "observation and ski v1's rules, so they run on their own id, WedgeTurn-v1, "
                  "beside v1's textbooks; their returns compare with the v1 rows only. "
                  "best:bang_bang and best:free_textbook are the audit's best rules "
                  "(agents/best_known.json), the best-known ceiling.\n",
                  paper_table(v2, v1)]  # fmt: skip
    if controls:
        parts += [
            "## What the controls do per slope and speed (L* 4.5 m, seeds "
            f"{', '.join(map(str, report['control_seeds']))})\n",
            CONTROL_NOTE,
            controls,
        ]
    return "\n".join(parts)


def cli() -> None:
    run_cli(main, Args, COMMAND, description=__doc__)


if __name__ == "__main__":
    cli()


__all__ = [
    "CELL_GOAL",
    "cell_means",
    "figure_aggregate",
    "figure_heatmaps",
    "p_beat_fitted",
    "score_matrix",
    "summary_rows",
    "task_means",
]
