"""The task distribution and the fixed evaluation grid (wedge_env/grid.py): the registered
id draws inside its ranges, passes both checkers with zero warnings, and the grid's batched
reset is each scalar episode's."""

from __future__ import annotations

import itertools
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import wedge_env
from wedge_env import grid
from wedge_env.region import inside, shipped_region
from wedge_env.task import TASK_VERSIONS

#: The distribution's version where it exists, else the latest (development before v2).
VERSION = grid.GRID_VERSION if grid.GRID_VERSION in TASK_VERSIONS else TASK_VERSIONS[-1]
KWARGS = {**grid.distribution_kwargs(), "task_version": VERSION}


def _make(**extra):
    if VERSION == grid.GRID_VERSION:
        return gym.make(wedge_env.DISTRIBUTION_ID, **extra)
    return gym.make(f"WedgeTurn-{VERSION}", **KWARGS, **extra)


def test_the_grid_holds_the_audit_tasks_inside_the_ranges_and_the_band():
    tasks = {(t.slope_deg, t.target_speed, t.target_turn_length) for t in grid.GRID}
    audit = {(7.0, 3.0, 4.5), (6.0, 2.5, 4.0), (10.0, 3.45, 5.0)}
    assert audit <= tasks
    assert {(t.slope_deg, t.target_speed, t.target_turn_length) for t in grid.AUDIT_TASKS} == audit
    assert grid.PAPER_TASK in grid.GRID and len(tasks) == len(grid.GRID)
    assert all(grid.in_ranges(t) for t in grid.GRID)
    s, v, L = (np.array([getattr(t, k) for t in grid.GRID]) for k in grid.RANGES)
    assert inside(np.radians(s), v, L, np).all()
    seeds, options = grid.grid_reset()
    assert len(seeds) == len(grid.GRID) * len(grid.GRID_SEEDS)
    assert all(v.shape == (len(seeds),) for v in options.values())
    assert set(options) == set(grid.RANGES)


def test_the_grid_speeds_are_the_bands_lowest_middle_and_highest():
    """GRID_SPEEDS, derived again from the shipped band: at each (slope, L*) the V* range
    [2.5, 3.5] ∩ [√(L*/u_max), √(L*/u_min)], its ends rounded inward to 0.05 m/s and the
    middle of those to the nearest 0.05 m/s."""
    r = shipped_region()
    v_lo, v_hi = grid.RANGES["target_speed"]
    expected = {}
    for slope, length in itertools.product(*grid.LEVELS.values()):
        u_lo, u_hi = (float(np.interp(slope, r.slopes_deg, b)) for b in (r.u_min, r.u_max))
        lo = math.ceil(max(v_lo, math.sqrt(length / u_hi)) / 0.05 - 1e-9) * 0.05
        hi = math.floor(min(v_hi, math.sqrt(length / u_lo)) / 0.05 + 1e-9) * 0.05
        mid = round((lo + hi) / 0.1) * 0.05
        expected[slope, length] = tuple(round(x, 2) for x in (lo, mid, hi))
    assert grid.GRID_SPEEDS == expected
    assert len(grid.GRID) == 1 + 3 * len(expected)


def test_the_distribution_is_registered_on_its_version():
    if grid.GRID_VERSION in TASK_VERSIONS:
        spec = gym.spec(wedge_env.DISTRIBUTION_ID)
        assert spec.kwargs == grid.distribution_kwargs()
        assert spec.vector_entry_point == "wedge_env.vector:WedgeTurnVectorEnv"
    else:
        assert wedge_env.DISTRIBUTION_ID not in gym.registry


def test_episodes_draw_slope_speed_and_size_inside_the_ranges_and_the_band():
    env = _make()
    drawn = []
    for seed in range(200):
        _, info = env.reset(seed=seed)
        drawn.append([info["slope"], info["target_speed"], info["target_turn_length"]])
    drawn = np.array(drawn)
    drawn[:, 0] = np.degrees(drawn[:, 0])
    for col, (lo, hi) in enumerate(grid.RANGES.values()):
        assert lo <= drawn[:, col].min() < drawn[:, col].max() <= hi
    assert inside(np.radians(drawn[:, 0]), drawn[:, 1], drawn[:, 2], np).all()
    # Every corner of the box that lies in the band is reached: 200 draws spread over it.
    assert drawn[:, 0].min() < 6.5 and drawn[:, 0].max() > 9.5
    u = drawn[:, 2] / drawn[:, 1] ** 2
    assert u.max() > 0.6 and u.min() < 0.42
    # A reset option overrides the draw (the grid's way to set a task).
    _, info = env.reset(seed=0, options=grid.PAPER_TASK.options())
    assert info["target_speed"] == 3.0 and info["target_turn_length"] == 4.5


@pytest.mark.parametrize("extra", [{}, {"range_obs": True}], ids=["scaled", "range_obs"])
def test_the_distribution_passes_both_checkers_with_zero_warnings(extra):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(_make(**extra).unwrapped, skip_render_check=True)
        sb3_check_env(_make(**extra).unwrapped)
    assert [str(w.message) for w in caught] == []


def test_the_grids_batched_reset_is_each_scalar_episode():
    seeds, options = grid.grid_reset()
    venv = gym.make_vec(f"WedgeTurn-{VERSION}", num_envs=len(seeds),
                        vectorization_mode="vector_entry_point", **KWARGS)  # fmt: skip
    obs, _ = venv.reset(seed=seeds, options=options)
    env = _make()
    for i in (0, 13, len(seeds) - 1):
        task, seed = grid.grid_episodes()[i]
        scalar, _ = env.reset(seed=seed, options=task.options())
        np.testing.assert_array_equal(obs[i], scalar)


@pytest.mark.parametrize("task", [grid.GRID[0], grid.GRID[-1]], ids=lambda t: t.name)
def test_a_grid_task_sets_what_the_observation_shows(task):
    obs, info = _make().reset(seed=0, options=task.options())
    assert np.degrees(info["slope"]) == pytest.approx(task.slope_deg)
    assert info["target_speed"] == task.target_speed
    assert obs.dtype == np.float32


def test_reward_thresholds_are_the_fitted_textbooks_measured_returns():
    """grid.REWARD_THRESHOLDS = floor(the fitted textbook's mean return) over the committed
    grid comparison (results/grid/comparison.json, on WedgeTurn-v2), and the specs carry them."""
    import json
    import math
    from pathlib import Path

    doc = json.loads((Path(__file__).parents[2] / "results/grid/comparison.json").read_text())
    fitted = doc["policies"]["fitted"]
    assert fitted["env_id"] == f"WedgeTurn-{grid.GRID_VERSION}" and fitted["env_kwargs"] == {}
    assert [(e["task"], e["seed"]) for e in doc["grid"]] == [
        (t.name, s) for t, s in grid.grid_episodes()
    ]
    returns = np.array(fitted["returns"])
    paper = [e["task"] == grid.PAPER_TASK.name for e in doc["grid"]]
    expected = {
        wedge_env.DISTRIBUTION_ID: math.floor(returns.mean()),
        f"WedgeTurn-{grid.GRID_VERSION}": math.floor(returns[paper].mean()),
    }
    assert grid.REWARD_THRESHOLDS == expected
    for env_id, threshold in expected.items():
        assert gym.spec(env_id).reward_threshold == threshold
    assert gym.spec("WedgeTurn-v1").reward_threshold is None  # v1, v0: as registered before
