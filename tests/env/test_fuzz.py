"""Issue 21's fuzz, small: the scalar env (SyncVectorEnv of gym.make) and the native vector
env over random configurations from the parameter table, bit-identical, finite and inside
the observation space, refusing bad configurations with the same ValueError.  The full run
(10^6 steps of each) is the command ``python -m wedge_env.training.fuzz``."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from wedge_env.training import fuzz
from wedge_env.vector import WedgeTurnVectorEnv


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # WedgeTurn-v0 is out of date
        yield


def test_fuzzed_scalar_and_vector_steps_are_bit_identical():
    figures = fuzz.run(fuzz.Args(steps=16_000, envs=16, rollout=100, seed=3))
    assert figures["failures"] == 0, figures["first_failures"]
    assert figures["scalar_steps"] >= 16_000 and figures["vector_steps"] >= 16_000
    assert figures["configs_with_fixed_initial_beta"] > 0 and figures["configs_refused"] > 0
    assert figures["terminations"] > 0 and figures["truncations"] > 0


def test_every_kwarg_is_drawn_and_a_fixed_initial_beta_among_them():
    rng = np.random.default_rng(0)
    drawn, env_ids = set(), set()
    for _ in range(300):
        env_id, kwargs, options = fuzz.draw_config(rng)
        drawn |= set(kwargs) | set(options)
        env_ids.add(env_id)
    assert set(fuzz.KWARGS) - set(fuzz.NOT_DRAWN) <= drawn
    # a boolean kwarg is drawn as a bool, both ways (its string would always be refused)
    assert {fuzz.draw_value(rng, "range_obs", {}) for _ in range(20)} == {False, True}
    assert env_ids == set(fuzz.env_ids()) and {"WedgeTurn-v0", "WedgeTurn-v1"} <= env_ids


def test_a_one_ulp_difference_is_a_failure(monkeypatch):
    step = WedgeTurnVectorEnv.step

    def off_by_one_ulp(self, actions):
        obs, reward, *rest = step(self, actions)
        return (obs, np.nextafter(reward, np.inf), *rest)

    monkeypatch.setattr(WedgeTurnVectorEnv, "step", off_by_one_ulp)
    figures = fuzz.run(fuzz.Args(steps=500, envs=2, rollout=5, seed=1))
    assert figures["failures"] > 0 and "differ" in figures["first_failures"][0]
