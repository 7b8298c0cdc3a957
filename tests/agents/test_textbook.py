"""TextbookPolicy: the predict API, observation-only behaviour, and the return ranking
against the scripted baselines (its fidelity to the reference: tests/training/test_fidelity.py)."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

from wedge_env.agents import NeutralPolicy, RandomPolicy, StraightWedgePolicy, TextbookPolicy

MODES = ("physical", "paper")


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(
    "make", [TextbookPolicy.from_env, StraightWedgePolicy.from_env, NeutralPolicy.from_env]
)
def test_predict_shapes_dtypes_in_space(mode, make):
    env = gym.make("WedgeTurn-v0", action_mode=mode)
    policy = make(env)
    k = env.action_space.shape[0]
    obs_rows = []
    obs, _ = env.reset(seed=3, options={"slope_deg": (3.0, 12.0)})
    for _ in range(200):
        obs_rows.append(obs)
        action, state = policy.predict(obs)
        assert action.shape == (k,) and action.dtype == np.float32
        assert env.action_space.contains(action)
        assert state is None
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    batch = np.array(obs_rows)
    actions, _ = policy.predict(batch, state=None, episode_start=np.ones(len(batch), bool))
    assert actions.shape == (len(batch), k) and actions.dtype == np.float32
    assert np.all(actions >= -1.0) and np.all(actions <= 1.0)
    singles = np.array([policy.predict(o)[0] for o in batch])
    np.testing.assert_allclose(actions, singles, rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="shape"):
        policy.predict(np.zeros(4))


def test_random_policy_in_space_and_seeded():
    env = gym.make("WedgeTurn-v0")
    obs = np.zeros((7, 9), dtype=np.float32)
    a1, _ = RandomPolicy.from_env(env, seed=1).predict(obs)
    a2, _ = RandomPolicy.from_env(env, seed=1).predict(obs)
    assert a1.shape == (7, 5) and a1.dtype == np.float32
    np.testing.assert_array_equal(a1, a2)
    assert all(env.action_space.contains(a) for a in a1)


def test_reads_only_the_observation():
    env_a = gym.make("WedgeTurn-v0")
    env_b = gym.make("WedgeTurn-v0", corridor_half_width=9.0)
    policy = TextbookPolicy.from_env(env_a)
    obs_a, _ = env_a.reset(seed=5)
    obs_b, _ = env_b.reset(seed=5)
    np.testing.assert_array_equal(obs_a, obs_b)
    for _ in range(120):
        act_a, _ = policy.predict(obs_a)
        np.testing.assert_array_equal(act_a, policy.predict(obs_b)[0])
        np.testing.assert_array_equal(act_a, TextbookPolicy.from_env(env_b).predict(obs_b)[0])
        obs_a, *_ = env_a.step(act_a)
        obs_b, *_ = env_b.step(act_a)
    clone = copy.deepcopy(policy)
    revived = pickle.loads(pickle.dumps(policy))
    np.testing.assert_array_equal(clone.predict(obs_a)[0], policy.predict(obs_a)[0])
    np.testing.assert_array_equal(revived.predict(obs_a)[0], policy.predict(obs_a)[0])


def test_slope_from_observation_changes_load():
    policy = TextbookPolicy.from_env(gym.make("WedgeTurn-v0"))
    obs = np.zeros((2, 9), dtype=np.float32)
    obs[:, 0] = 3.0
    obs[:, 2], obs[:, 3] = np.sin(0.5), np.cos(0.5)
    obs[:, 6], obs[:, 7] = 1.0, np.radians(40.0)
    obs[:, 8] = np.radians([5.0, 10.0])
    load = policy.predict(obs)[0][:, 0]
    # A_m (Eq. 31) falls with the slope, and so does the left load at β > 0 in a left turn.
    assert load[1] < load[0] - 1e-3


def test_paper_mode_mismatch_is_refused():
    env = gym.make("WedgeTurn-v0", action_mode="paper")
    with pytest.raises(ValueError, match="wedge_deg"):
        TextbookPolicy.from_env(env, wedge_deg=25.0)
    with pytest.raises(ValueError, match="leg_angle_deg"):
        TextbookPolicy.from_env(env, kappa=1.2)
    with pytest.raises(ValueError, match="max_attack_deg"):
        TextbookPolicy.from_env(gym.make("WedgeTurn-v0", max_attack_deg=15.0))
    with pytest.raises(ValueError, match="transition"):
        TextbookPolicy.from_env(env, transition="magic")


def _returns(env, policy, seeds):
    out = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            action, _ = policy.predict(obs)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        out.append(total)
    return np.array(out)


def test_textbook_return_far_above_scripted():
    env = gym.make("WedgeTurn-v0")
    seeds = (0, 1, 2)
    textbook = _returns(env, TextbookPolicy.from_env(env), seeds)
    straight = _returns(env, StraightWedgePolicy.from_env(env), seeds)
    random = _returns(env, RandomPolicy.from_env(env, seed=0), seeds)
    assert textbook.min() > 2.0 * straight.max(), (textbook, straight)
    assert straight.min() > random.max() + 20.0, (straight, random)


def test_every_policy_takes_an_env_or_its_parameters():
    from wedge_env.agents import FittedTextbookPolicy

    env = gym.make("WedgeTurn-v1")
    obs, _ = env.reset(seed=0)
    for cls in (TextbookPolicy, FittedTextbookPolicy, StraightWedgePolicy, NeutralPolicy):
        np.testing.assert_array_equal(
            cls(env).predict(obs)[0], cls(env.unwrapped.params).predict(obs)[0]
        )


def test_the_v1_limits_leave_the_paper_textbook_unchanged():
    # The docstring's claim: from the paper's start the rate limits never bind, the balance
    # limit never releases the edges, and every step is valid.
    from wedge_env.task import action_to_controls

    env = gym.make("WedgeTurn-v1", initial_beta_deg=-0.9999 * 40.0)
    params = env.unwrapped.params
    policy = TextbookPolicy(env)
    obs, _ = env.reset(seed=0)
    for _ in range(1500):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        cmd = action_to_controls(np.clip(action.astype(np.float64), -1, 1), params)
        cmd = cmd._replace(
            gamma_left=min(cmd.gamma_left, -params.min_attack),
            gamma_right=max(cmd.gamma_right, params.min_attack),
        )
        held = env.unwrapped.state.controls
        assert max(abs(c - h) for c, h in zip(cmd, held, strict=True)) < 1e-9
        assert info["balance_scale"] == 1.0 and info["valid"]
        assert not terminated
        if truncated:
            break
