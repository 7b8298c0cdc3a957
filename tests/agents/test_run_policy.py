"""DecisionInterval: a policy trained with a longer control interval acting on the default
task (every k-th step, its last action held in between, per row)."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import wedge_env  # noqa: F401
from wedge_env.agents.run import DecisionInterval, interval_of


class Counter:
    """Returns the number of calls so far as every action component."""

    def __init__(self) -> None:
        self.calls = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        shape = (5,) if np.ndim(obs) == 1 else (len(obs), 5)
        return np.full(shape, float(self.calls), dtype=np.float32), None


def test_acts_every_k_steps_and_restarts_a_row_on_episode_start():
    policy = DecisionInterval(Counter(), 3)
    obs = np.zeros((2, 16), dtype=np.float32)
    seen = []
    for step in range(7):
        start = np.array([step == 0, step == 4])
        seen.append(policy.predict(obs, episode_start=start)[0][:, 0].tolist())
    # row 0 decides at steps 0, 3, 6; row 1 at 0, 3 and (restarted at 4) 4
    assert seen == [[1, 1], [1, 1], [1, 1], [2, 2], [2, 3], [2, 3], [4, 3]]


def test_a_single_observation_gets_a_single_action():
    policy = DecisionInterval(Counter(), 2)
    actions = [policy.predict(np.zeros(16, dtype=np.float32))[0] for _ in range(3)]
    assert [a.shape for a in actions] == [(5,)] * 3 and [a[0] for a in actions] == [1, 1, 2]


def test_for_default_task_drops_the_interval_arguments():
    run = SimpleNamespace(env_id="WedgeTurn-v1",
                          env_kwargs={"dt": 0.08, "n_substeps": 4, "max_episode_steps": 375,
                                      "slope_deg": 8.0})  # fmt: skip
    policy, kwargs = DecisionInterval.for_default_task(run)
    assert policy.k == 4 and policy.policy is run and kwargs == {"slope_deg": 8.0}
    env = gym.make("WedgeTurn-v1", **kwargs)
    assert env.unwrapped.params.dt == 0.02 and env.spec.max_episode_steps == 1500
    same, kwargs = DecisionInterval.for_default_task(SimpleNamespace(env_id="WedgeTurn-v1",
                                                                     env_kwargs={}))  # fmt: skip
    assert kwargs == {} and not isinstance(same, DecisionInterval)
    for bad in ({"dt": 0.05, "n_substeps": 2}, {"dt": 0.08, "n_substeps": 2}):
        with pytest.raises(ValueError, match="whole multiple"):
            DecisionInterval.for_default_task(SimpleNamespace(env_id="WedgeTurn-v1",
                                                              env_kwargs=bad))  # fmt: skip


def test_interval_of_reads_the_default_dt_without_building_an_env(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("interval_of built an env")

    monkeypatch.setattr(gym, "make", refuse)
    assert interval_of("WedgeTurn-v1", {"dt": 0.06, "n_substeps": 3}) == (3, {})
    assert interval_of("WedgeTurn-v0", {"slope_deg": 8.0}) == (1, {"slope_deg": 8.0})


def test_the_default_task_scores_the_registered_reward():
    """A run trained on shaped reward weights is scored on the registered reward: the
    periodic evaluations and ``evaluate --default-task`` drop ``reward_weights``, at every
    interval; other task arguments stay."""
    shaped = {"reward_weights": {"validity": 10.0}, "slope_deg": 8.0}
    assert interval_of("WedgeTurn-v2", shaped) == (1, {"slope_deg": 8.0})
    coarse = {**shaped, "dt": 0.08, "n_substeps": 4, "max_episode_steps": 375}
    run = SimpleNamespace(env_id="WedgeTurnRandomized-v2", env_kwargs=coarse)
    policy, kwargs = DecisionInterval.for_default_task(run)
    assert policy.k == 4 and kwargs == {"slope_deg": 8.0}
    env = gym.make("WedgeTurnRandomized-v2", **kwargs)
    assert env.unwrapped.params.reward.validity == 2.0
    env.close()


def test_interval_of_counts_the_run_ids_own_default_dt(monkeypatch):
    """A run made on an id whose default dt is 0.04 s, without a dt of its own, decides every
    2 steps of another id's 0.02 s: the run's defaults come from its own id, not the eval id."""
    spec = gym.spec("WedgeTurn-v2")
    coarse = dataclasses.replace(spec, id="WedgeTurnCoarse-v2",
                                 kwargs={**spec.kwargs, "dt": 0.04, "n_substeps": 2})  # fmt: skip
    monkeypatch.setitem(gym.registry, "WedgeTurnCoarse-v2", coarse)
    assert interval_of("WedgeTurn-v2", {}, "WedgeTurnCoarse-v2") == (2, {})
    assert interval_of("WedgeTurnCoarse-v2", {}) == (1, {})
    run = SimpleNamespace(env_id="WedgeTurnCoarse-v2", env_kwargs={"slope_deg": 8.0})
    policy, kwargs = DecisionInterval.for_default_task(run, "WedgeTurn-v2")
    assert policy.k == 2 and kwargs == {"slope_deg": 8.0}
    # An id not registered here: its dt and n_substeps given, or a ValueError naming it.
    assert interval_of("WedgeTurn-v2", {"dt": 0.04, "n_substeps": 2}, "Elsewhere-v0") == (2, {})
    with pytest.raises(ValueError, match="Elsewhere-v0"):
        interval_of("WedgeTurn-v2", {}, "Elsewhere-v0")


def test_decision_interval_on_the_native_env_matches_the_scalar_env_acting_every_k_steps():
    """k side-by-side rows of the native env, the policy deciding every k-th step, give each
    row the return of a scalar env stepped with the same held actions."""
    k, n = 4, 3
    policy = DecisionInterval(Counter(), k)
    venv = gym.make_vec("WedgeTurn-v1", num_envs=n, vectorization_mode="vector_entry_point",
                        max_episode_steps=10)  # fmt: skip
    obs, _ = venv.reset(seed=7)
    start, actions, returns = np.ones(n, dtype=bool), [], np.zeros(n)
    for _ in range(10):
        action = policy.predict(obs, episode_start=start)[0] / 10
        start[:] = False
        actions.append(action.copy())
        obs, reward, *_ = venv.step(action)
        returns += reward
    assert [a[0, 0] * 10 for a in actions] == [1, 1, 1, 1, 2, 2, 2, 2, 3, 3]
    for i in range(n):
        env = gym.make("WedgeTurn-v1", max_episode_steps=10)
        env.reset(seed=7 + i)
        scalar = sum(env.step(a[i])[1] for a in actions)
        assert returns[i] == pytest.approx(scalar, abs=1e-9)
