"""DecisionInterval: a policy trained with a longer control interval acting on the default
task (every k-th step, its last action held in between, per row)."""

from __future__ import annotations

from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import wedge_env  # noqa: F401
from wedge_env.agents.run import DecisionInterval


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


def test_action_repeat_sums_k_default_steps_and_stops_at_the_end():
    from wedge_env.agents.run import ActionRepeat

    plain, repeated = gym.make("WedgeTurn-v1"), ActionRepeat(gym.make("WedgeTurn-v1"), 4)
    action = np.array([0.2, 0.5, -0.5, 0.3, 0.3], dtype=np.float32)
    plain.reset(seed=5), repeated.reset(seed=5)
    steps = [plain.step(action) for _ in range(4)]
    obs, reward, *_ = repeated.step(action)
    assert reward == pytest.approx(sum(s[1] for s in steps))
    assert np.array_equal(obs, steps[-1][0])
    short = ActionRepeat(gym.make("WedgeTurn-v1", max_episode_steps=6), 4)
    short.reset(seed=0)
    assert not short.step(action)[3] and short.step(action)[3]  # truncated after 6, not 8
