"""Inputs the envs refuse or handle (issue 21, findings 1 and 7): each case failed before."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from wedge_env.task import make_task_params
from wedge_env.vector import WedgeTurnVectorEnv


def _scalar_rollout(seed: int, actions: np.ndarray, **kwargs) -> list[np.ndarray]:
    env = gym.make("WedgeTurn-v1", **{k: v for k, v in kwargs.items() if k != "options"})
    obs, _ = env.reset(seed=seed, options=kwargs.get("options"))
    out = [obs]
    for a in actions:
        out.append(env.step(a)[0])
    return out


@pytest.mark.parametrize("how", ["kwarg", "option"])
def test_the_vector_env_takes_a_fixed_initial_beta(how: str) -> None:
    n, seed = 3, 7
    kwargs = {"initial_beta_deg": 10.0} if how == "kwarg" else {}
    options = {"initial_beta_deg": 10.0} if how == "option" else None
    env = WedgeTurnVectorEnv(num_envs=n, **kwargs)
    obs, info = env.reset(seed=seed, options=options)
    assert obs.shape == (n, 16) and info["beta"] == pytest.approx(np.radians(10.0))
    actions = np.random.default_rng(0).uniform(-1, 1, (20, n, 5)).astype(np.float32)
    rows = [obs]
    for a in actions:
        rows.append(env.step(a)[0])
    for i in range(n):
        scalar = _scalar_rollout(seed + i, actions[:, i], options=options, **kwargs)
        np.testing.assert_array_equal(np.array([r[i] for r in rows]), np.array(scalar))
    env.reset(seed=seed)  # and a later reset still works


@pytest.mark.parametrize("value", [b"9", np.True_, np.bool_(False)])
def test_bytes_and_numpy_bools_are_not_numbers(value: object) -> None:
    with pytest.raises(ValueError, match="slope_deg must be a number"):
        make_task_params(slope_deg=value)
    with pytest.raises(ValueError, match="must be a number"):
        make_task_params(reward_weights={"speed": value})


def test_a_masked_action_is_refused_and_an_unmasked_one_is_its_data() -> None:
    env = gym.make("WedgeTurn-v1")
    env.reset(seed=0)
    masked = np.ma.masked_array(np.zeros(5), mask=[True, False, False, False, False])
    with pytest.raises(ValueError, match="action must be a real numeric array"):
        env.step(masked)
    plain = gym.make("WedgeTurn-v1")
    plain.reset(seed=0)
    a = np.full(5, 0.3)
    (obs, reward, *_), (obs_plain, reward_plain, *_) = (
        env.step(np.ma.masked_array(a)),
        plain.step(a),
    )
    np.testing.assert_array_equal(obs, obs_plain)
    assert reward == reward_plain
    vec = WedgeTurnVectorEnv(num_envs=2)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="actions must be a real numeric array"):
        vec.step(np.ma.masked_array(np.zeros((2, 5)), mask=np.eye(2, 5, dtype=bool)))


def test_bad_reset_options_are_refused_at_construction() -> None:
    with pytest.raises(ValueError, match="reset option 'slope_deg'"):
        WedgeTurnVectorEnv(reset_options={"slope_deg": 90})
    with pytest.raises(ValueError, match="unknown reset option"):
        WedgeTurnVectorEnv(reset_options={"slope": 5})
    WedgeTurnVectorEnv(num_envs=3, reset_options={"slope_deg": [5.0, 6.0, 7.0]})


def test_numpy_integers_give_the_number_of_envs() -> None:
    env = WedgeTurnVectorEnv(num_envs=np.int64(2), render_envs=np.int32(1))
    assert env.num_envs == 2 and type(env.num_envs) is int and env.render_envs == 1
    assert env.reset(seed=0)[0].shape == (2, 16)
