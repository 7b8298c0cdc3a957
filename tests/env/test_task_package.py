"""The task package's single definitions: the observation table, the settings, the versions."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wedge_env
from wedge_env.agents.scripted import StraightWedgePolicy
from wedge_env.agents.textbook import TextbookPolicy
from wedge_env.env import WedgeTurnEnv
from wedge_env.params import PAPER, ControlParams
from wedge_env.task import (
    OBS_NAMES,
    OBSERVATION,
    VERSIONS,
    TaskParams,
    kwarg_defaults,
    make_task_params,
    obs_entry,
    obs_names,
    observation_bounds,
    observation_table,
    range_obs_table,
)

WEDGE_ENV = Path(wedge_env.__file__).parent


def _docstring_rows() -> list[tuple[str, ...]]:
    section = WedgeTurnEnv.__doc__.split("## Observation Space")[1].split("##")[0]
    rows = [line.strip() for line in section.splitlines() if line.strip().startswith("|")]
    cells = [tuple(c.strip() for c in row.strip("|").split("|")) for row in rows]
    return [c for c in cells if c[0].isdigit()]


def test_the_docstring_observation_table_is_the_observation_table() -> None:
    # the section holds the observation table, then the range_obs table
    rows = _docstring_rows()
    n = len(OBSERVATION)
    assert rows[:n] == observation_table("v2")
    assert rows[n:] == range_obs_table()
    assert [r[:5] for r in rows[:n]] == observation_table("v1")
    assert len(observation_table("v0")) == len(obs_names(TaskParams(version="v0")))


@pytest.mark.parametrize("version", ["v1", "v0"])
def test_the_observation_space_comes_from_the_table(version: str) -> None:
    env = gym.make(f"WedgeTurn-{version}")
    params = env.unwrapped.params
    low, high = observation_bounds(params)
    n = VERSIONS[version].obs_size
    assert env.observation_space.shape == (n,) == low.shape
    assert env.unwrapped.obs_names == OBS_NAMES[:n]
    for i, entry in enumerate(OBSERVATION[:n]):
        assert low[i] == np.float32(entry.low(params)) and high[i] == np.float32(entry.high(params))


def test_observation_bounds_read_each_parameters_own_range() -> None:
    params = TaskParams()
    low, high = observation_bounds(params)
    for name in ("slope", "target_turn_length", "target_amplitude"):
        i = OBS_NAMES.index(name)
        assert high[i] == np.float32(params.bounds(name)[1])
    i = OBS_NAMES.index("target_turn_length")
    assert low[i] == np.float32(params.bounds("target_turn_length")[0])


def test_obs_entry_reads_one_observation_and_a_batch_by_name() -> None:
    env = gym.make("WedgeTurn-v1")
    obs, _ = env.reset(seed=0)
    batch = np.stack([obs, 2.0 * obs])
    for i, name in enumerate(OBS_NAMES):
        assert obs_entry(obs, name) == obs[i]
        np.testing.assert_array_equal(obs_entry(batch, name), batch[:, i])
    assert obs_entry(obs, "speed") == pytest.approx(env.unwrapped.state.phys.v, rel=1e-6)


def test_the_paper_set_up_is_read_not_retyped() -> None:
    defaults = kwarg_defaults()
    assert defaults["slope_deg"] == PAPER.slope_deg
    assert defaults["target_amplitude_deg"] == PAPER.beta_m_deg
    assert defaults["initial_speed"] == PAPER.v0
    assert defaults["wedge_deg"] == PAPER.gamma_w_deg
    assert defaults["leg_angle_deg"] == PAPER.kappa * PAPER.gamma_w_deg
    params = TaskParams()
    assert TextbookPolicy(params).control == ControlParams.from_deg()
    assert StraightWedgePolicy(params).kappa == PAPER.kappa


def test_a_range_is_kept_apart_from_the_episode_value() -> None:
    params = make_task_params(slope_deg=(5.0, 9.0))
    assert params.slope is None
    assert params.setting("slope") == (math.radians(5.0), math.radians(9.0))
    assert make_task_params(slope_deg=6.0).setting("slope") == math.radians(6.0)


def test_the_key_actions_follow_the_episodes_slope() -> None:
    env = gym.make("WedgeTurn-v1", slope_deg=(5.0, 9.0)).unwrapped
    env.reset(seed=1)
    drawn = math.degrees(env.state.episode.slope)
    fixed = gym.make("WedgeTurn-v1", slope_deg=drawn).unwrapped
    np.testing.assert_array_equal(env.noop, fixed.noop)
    assert not np.array_equal(env.noop, gym.make("WedgeTurn-v1", slope_deg=5.0).unwrapped.noop)


def test_v0_starts_from_its_named_settings() -> None:
    params = make_task_params(task_version="v0")
    assert params.rules is VERSIONS["v0"] and TaskParams().rules is VERSIONS["v1"]
    assert params.max_load_rate == params.max_attack_rate == params.max_edge_rate == math.inf
    assert params.min_attack == 0.0 and TaskParams().min_attack > 0.0
    assert make_task_params(task_version="v0", min_attack_deg=2.0).min_attack == math.radians(2.0)


def test_the_vector_env_does_not_reach_the_task_through_the_scalar_env() -> None:
    tree = ast.parse((WEDGE_ENV / "vector.py").read_text())
    modules = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert "wedge_env.env" not in modules and "wedge_env.task" in modules
