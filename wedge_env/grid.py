"""The task distribution and the fixed evaluation grid: the one place every comparison reads.

``WedgeTurnRandomized-v2`` (:data:`DISTRIBUTION_ID`) is WedgeTurn-v2 whose episodes draw the
slope α, the target speed V* and the target turn size L* uniformly from the part of the box
:data:`RANGES` where the fitted textbook is feasible (``feasible_tasks=True``,
:mod:`wedge_env.region`), at every reset and autoreset that gives no reset option for them.
β* stays the paper's 40°: the fitted textbook's table (:mod:`wedge_env.fit_table`) and its
feasibility band are at β_m = 40°.

## Why these ranges

The fit depends on α and u = L*/V*² only (:mod:`wedge_env.fit`), so the feasibility of
(α, V*, L*) is read off the (α, u) map of results/feasibility/ (``python -m
wedge_env.training.feasibility``): there the zero-drift fit exists within the action limits
(γ_w ≤ max_attack, κγ_w ≤ max_edge, Eqs. 22, 29), its lean stays within max_lean, its edges
keep to the leg geometry and its smallest μ_eff (Eq. 37) is at least v2's cutting floor
min_cutting_mu = 0.04.  The floor rules out every slope below about 5.5° (μ_eff of a wedge
turn grows with the slope: 0.037 at 5°, 0.043 at 6°), so the slope range is 6–10°; V*
2.5–3.5 m/s and L* 4–5 m as before.  Per slope the feasible u is one band [u_min(α),
u_max(α)] (0.42–0.70 at 6°, 0.42–0.53 at 10°), shipped as ``wedge_env/feasible_region.json``
and drawn from by rejection: 32 candidate triples per reset, the first one inside the band
(the box's most central feasible task if none is).  The band's share of the box, the mean
number of candidates and the odds that all miss are measured in results/feasibility/ (65.4 %,
1.53 and 1.8e-15 for the shipped band); the draws are uniform over the band's part of the box.

## The grid

:data:`GRID` is the paper's task (7°, 3 m/s, 4.5 m) and, at each slope of (6, 8, 10)° and
each L* of (4, 4.5, 5) m, three speeds: the lowest and the highest V* in [2.5, 3.5] m/s that
the band allows (rounded inward to 0.05 m/s) and their middle (rounded to 0.05 m/s), so the
grid spans the feasible region to its edges (28 tasks; tests/env/test_grid.py regenerates
them from the band).  Each runs with the seeds :data:`GRID_SEEDS`: episode (task k, seed s)
is the reset ``reset(seed=s, options=GRID[k].options())``, on WedgeTurn-v2 or the
distribution id (the options override the drawn values; a grid task is not re-drawn).
:func:`grid_reset` gives the seeds and per-env option arrays of the whole grid for one native
vector env, so a policy's grid costs one batched rollout.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wedge_env.params import PAPER

#: The registered id of the task distribution.
DISTRIBUTION_ID = "WedgeTurnRandomized-v2"
#: The task version the distribution and the grid are defined on.
GRID_VERSION = "v2"
#: Episode quantity (its env kwarg) -> (low, high), drawn uniformly per episode.
RANGES: dict[str, tuple[float, float]] = {
    "slope_deg": (6.0, 10.0),
    "target_speed": (2.5, 3.5),
    "target_turn_length": (4.0, 5.0),
}


@dataclass(frozen=True)
class GridTask:
    """One task of the evaluation grid: slope α [°], V* [m/s], L* [m]."""

    slope_deg: float
    target_speed: float
    target_turn_length: float

    def options(self) -> dict[str, float]:
        """The reset options that set this task."""
        return {
            "slope_deg": self.slope_deg,
            "target_speed": self.target_speed,
            "target_turn_length": self.target_turn_length,
        }

    @property
    def name(self) -> str:
        return f"{self.slope_deg:g}°/{self.target_speed:g} m/s/{self.target_turn_length:g} m"


#: The paper's task: 7°, V0 = 3 m/s, 4.5 m per turn (Section 3, Fig. 6).
PAPER_TASK = GridTask(PAPER.slope_deg, PAPER.v0, 4.5)
#: Slope and L* levels of the grid.
LEVELS = {"slope_deg": (6.0, 8.0, 10.0), "target_turn_length": (4.0, 4.5, 5.0)}
#: (slope, L*) -> the grid's V* there: the band's lowest, middle and highest speed in
#: [2.5, 3.5] m/s, on 0.05 m/s (module docstring; tests/env/test_grid.py derives them).
GRID_SPEEDS: dict[tuple[float, float], tuple[float, float, float]] = {
    (6.0, 4.0): (2.5, 2.8, 3.05), (6.0, 4.5): (2.55, 2.9, 3.25), (6.0, 5.0): (2.7, 3.05, 3.4),
    (8.0, 4.0): (2.55, 2.85, 3.15), (8.0, 4.5): (2.7, 3.05, 3.35), (8.0, 5.0): (2.85, 3.15, 3.5),
    (10.0, 4.0): (2.75, 2.9, 3.05), (10.0, 4.5): (2.95, 3.1, 3.25), (10.0, 5.0): (3.1, 3.3, 3.45),
}  # fmt: skip
#: The evaluation grid: the paper's task, then slope-major, L*, V*.
GRID: tuple[GridTask, ...] = (
    PAPER_TASK,
    *(GridTask(s, v, L) for (s, L), speeds in GRID_SPEEDS.items() for v in speeds),
)
#: The grid tasks at which comparisons quote single-task figures (the audit's best-known
#: returns): the paper's task, the gentle slow corner and the steep fast corner of the grid.
AUDIT_TASKS: tuple[GridTask, ...] = (PAPER_TASK, GridTask(6.0, 2.5, 4.0), GridTask(10.0, 3.45, 5.0))
#: Seeds of every grid task (the official protocol's first seeds, never used for tuning).
GRID_SEEDS: tuple[int, ...] = (1000, 1001, 1002)
#: ``reward_threshold`` of the v2 specs: the fitted textbook's mean return, rounded down to an
#: integer, over the grid's episodes on WedgeTurn-v2 (the distribution id: all of them;
#: WedgeTurn-v2: those of :data:`PAPER_TASK`), as measured in results/grid/comparison.json
#: (results/README.md names the command; tests/env/test_grid.py checks these against it).
#: A policy solves the task when its mean return over the same episodes reaches it: it
#: skis as well as the paper's control functions fitted to each task.
REWARD_THRESHOLDS: dict[str, float] = {DISTRIBUTION_ID: 111, "WedgeTurn-v2": 112}


def distribution_kwargs() -> dict[str, Any]:
    """The env kwargs of :data:`DISTRIBUTION_ID`: the grid's task version and the ranges."""
    return {"task_version": GRID_VERSION, **{k: list(v) for k, v in RANGES.items()},
            "feasible_tasks": True}  # fmt: skip


def grid_episodes(
    tasks: tuple[GridTask, ...] = GRID, seeds: tuple[int, ...] = GRID_SEEDS
) -> list[tuple[GridTask, int]]:
    """(task, seed) of every grid episode, task-major."""
    return [(task, seed) for task in tasks for seed in seeds]


def grid_reset(
    tasks: tuple[GridTask, ...] = GRID, seeds: tuple[int, ...] = GRID_SEEDS
) -> tuple[list[int], dict[str, np.ndarray]]:
    """(seeds, options) resetting one native vector env of ``len(tasks) * len(seeds)`` envs
    to every grid episode (env i: :func:`grid_episodes`' i-th)."""
    episodes = grid_episodes(tasks, seeds)
    options = {k: np.array([getattr(t, k) for t, _ in episodes]) for k in RANGES}
    return [s for _, s in episodes], options


def in_ranges(task: GridTask) -> bool:
    return all(lo <= getattr(task, k) <= hi for k, (lo, hi) in RANGES.items())


__all__ = [
    "AUDIT_TASKS",
    "DISTRIBUTION_ID",
    "GRID",
    "GRID_SEEDS",
    "GRID_SPEEDS",
    "GRID_VERSION",
    "LEVELS",
    "PAPER_TASK",
    "RANGES",
    "REWARD_THRESHOLDS",
    "GridTask",
    "distribution_kwargs",
    "grid_episodes",
    "grid_reset",
    "in_ranges",
]
