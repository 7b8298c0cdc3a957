"""The task distribution and the fixed evaluation grid: the one place every comparison reads.

``WedgeTurnRandomized-v2`` (:data:`DISTRIBUTION_ID`) is WedgeTurn-v2 whose episodes draw the
slope α, the target speed V* and the target turn size L* uniformly from :data:`RANGES`
(TaskParams' make-time ranges, ``TaskParams.randomize``), at every reset and autoreset that
gives no reset option for them.  β* stays the paper's 40°: the fitted textbook's table
(:mod:`wedge_env.fit_table`) and its feasibility map are at β_m = 40°.

## Why these ranges

The fit depends on α and u = L*/V*² only (:mod:`wedge_env.fit`), so the feasibility of
(α, V*, L*) is read off the (α, u) map of results/feasibility/ (``python -m
wedge_env.training.fit_map --feasibility``): there the zero-drift fit exists within the
action limits (γ_w ≤ max_attack, κγ_w ≤ max_edge, Eqs. 22, 29) and its lean stays within
max_lean.  The box of :data:`RANGES` spans u from L*_lo/V*_hi² to L*_hi/V*_lo²; its
corners and the share of it that is feasible are measured there (``feasible_share``).

## The grid

:data:`GRID` is (slope, V*, L*) at 3 × 3 × 3 levels over :data:`RANGES` (every corner, every
centre), each run with the seeds :data:`GRID_SEEDS`: episode (task k, seed s) is the reset
``reset(seed=s, options=GRID[k].options())``, on WedgeTurn-v2 or the distribution id (the
options override the drawn values).  It contains the paper's task (7°, 3 m/s, 4.5 m).
:func:`grid_reset` gives the seeds and per-env option arrays of the whole grid for one
native vector env, so a policy's grid costs one batched rollout.
"""

from __future__ import annotations

import itertools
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
    "slope_deg": (5.0, 10.0),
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
#: Slope, V* and L* levels of the grid: the ends of each range and the paper's value.
LEVELS = {
    "slope_deg": (RANGES["slope_deg"][0], PAPER_TASK.slope_deg, RANGES["slope_deg"][1]),
    "target_speed": (RANGES["target_speed"][0], PAPER_TASK.target_speed,
                     RANGES["target_speed"][1]),
    "target_turn_length": (RANGES["target_turn_length"][0], PAPER_TASK.target_turn_length,
                           RANGES["target_turn_length"][1]),
}  # fmt: skip
#: The evaluation grid: every combination of :data:`LEVELS`, slope-major.
GRID: tuple[GridTask, ...] = tuple(
    GridTask(*levels) for levels in itertools.product(*LEVELS.values())
)
#: The grid tasks at which comparisons quote single-task figures (the audit's best-known
#: returns): the paper's task and the two opposite corners of the ranges.
AUDIT_TASKS: tuple[GridTask, ...] = (PAPER_TASK, GridTask(5.0, 2.5, 4.0), GridTask(10.0, 3.5, 5.0))
#: Seeds of every grid task (the official protocol's first seeds, never used for tuning).
GRID_SEEDS: tuple[int, ...] = (1000, 1001, 1002)
#: ``reward_threshold`` of the v2 specs: the fitted textbook's mean return, rounded down to an
#: integer, over the grid's episodes on WedgeTurn-v2 (the distribution id: all of them;
#: WedgeTurn-v2: those of :data:`PAPER_TASK`), as measured in results/grid/comparison.json
#: (results/README.md names the command; tests/env/test_grid.py checks these against it).
#: A policy solves the task when its mean return over the same episodes reaches it: it
#: skis as well as the paper's control functions fitted to each task.
REWARD_THRESHOLDS: dict[str, float] = {DISTRIBUTION_ID: 88, "WedgeTurn-v2": 112}


def distribution_kwargs() -> dict[str, Any]:
    """The env kwargs of :data:`DISTRIBUTION_ID`: the grid's task version and the ranges."""
    return {"task_version": GRID_VERSION, **{k: list(v) for k, v in RANGES.items()}}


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
