"""Tests of the native batched env (wedge_env.vector) and its SB3 adapter.

The oracle is the scalar env: N scalar envs (Gymnasium's SyncVectorEnv, SB3's
DummyVecEnv) given the same seeds and actions must produce the same observations,
rewards, terminations, truncations and infos as the native vector env, across autoresets.
"""

from __future__ import annotations

from collections import Counter

import gymnasium as gym
import numpy as np
import pytest
from _oracles import ATOL, StressPolicy, assert_infos_equal
from gymnasium.vector import AutoresetMode

import wedge_env
from wedge_env.vector import WedgeTurnVectorEnv


def run_pair(ref, nat, policy, steps, reset_kwargs) -> Counter:
    obs_r, info_r = ref.reset(**reset_kwargs)
    obs_n, info_n = nat.reset(**reset_kwargs)
    np.testing.assert_array_equal(obs_n, obs_r)
    assert_infos_equal(info_r, info_n)
    seen: Counter = Counter()
    for _ in range(steps):
        a = policy(obs_r)
        o_r, r_r, te_r, tr_r, i_r = ref.step(a)
        o_n, r_n, te_n, tr_n, i_n = nat.step(a)
        assert o_n.dtype == np.float32 and o_n.shape == o_r.shape
        np.testing.assert_allclose(o_n, o_r, rtol=0, atol=ATOL)
        assert r_n.dtype == r_r.dtype
        np.testing.assert_allclose(r_n, r_r, rtol=0, atol=ATOL)
        np.testing.assert_array_equal(te_n, te_r)
        np.testing.assert_array_equal(tr_n, tr_r)
        assert_infos_equal(i_r, i_n)
        obs_r = o_r
        seen["terminated"] += int(te_r.sum())
        seen["truncated"] += int(tr_r.sum())
        if "_turn_duration" in i_r:
            seen["turns"] += int(i_r["_turn_duration"].sum())
        if "final_info" in i_r and "_turn_duration" in i_r["final_info"]:
            seen["turns"] += int(i_r["final_info"]["_turn_duration"].sum())
    return seen


def test_make_vec_returns_native_env():
    env = gym.make_vec("WedgeTurn-v1", num_envs=3)
    assert isinstance(env, WedgeTurnVectorEnv)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.max_episode_steps == wedge_env.MAX_EPISODE_STEPS
    assert WedgeTurnVectorEnv(num_envs=1).max_episode_steps == wedge_env.MAX_EPISODE_STEPS
    assert env.observation_space.shape == (3, 16) and env.action_space.shape == (3, 5)
    env2 = gym.make_vec("WedgeTurn-v1", num_envs=2, max_episode_steps=7, action_mode="paper")
    assert env2.max_episode_steps == 7 and env2.single_action_space.shape == (3,)
    same = gym.make_vec("WedgeTurn-v1", num_envs=2, autoreset_mode="same_step")
    assert same.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("action_mode", ["physical", "paper"])
@pytest.mark.parametrize("env_id", ["WedgeTurn-v1", "WedgeTurn-v2"])
@pytest.mark.parametrize("n", [8, 3])  # 3: the small-batch path (LEAN_MAX_ENVS)
def test_equivalence_with_sync_vector_env(mode, action_mode, env_id, n):
    steps, limit = 600, 150
    kw = {"max_episode_steps": limit, "action_mode": action_mode}
    ref = gym.make_vec(
        env_id,
        num_envs=n,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        **kw,
    )
    nat = gym.make_vec(env_id, num_envs=n, autoreset_mode=mode, **kw)
    policy = StressPolicy(nat.params, n, seed=1)
    reset = {"seed": 11, "options": {"slope_deg": (5.0, 12.0), "target_speed": (2.0, 4.0)}}
    seen = run_pair(ref, nat, policy, steps, reset)
    # The run must exercise what it claims to test.
    assert seen["terminated"] > 0 and seen["truncated"] > 0 and seen["turns"] > 0, seen


def test_per_env_option_arrays_match_scalar_envs():
    n = 5
    speeds = np.linspace(2.0, 5.0, n)
    amps = np.array([20.0, 30.0, 40.0, 50.0, 60.0])
    nat = WedgeTurnVectorEnv(num_envs=n)
    opts = {"initial_speed": speeds, "target_amplitude_deg": amps, "slope_deg": (4.0, 12.0)}
    obs, info = nat.reset(seed=100, options=opts)
    rng = np.random.default_rng(5)
    actions = rng.uniform(-0.1, 0.1, (20, n, 5))  # gentle: no episode ends
    scalar_obs = []
    for i in range(n):
        env = gym.make("WedgeTurn-v1")
        o, inf = env.reset(
            seed=100 + i,
            options={
                "initial_speed": speeds[i],
                "target_amplitude_deg": amps[i],
                "slope_deg": (4.0, 12.0),
            },
        )
        np.testing.assert_array_equal(obs[i], o)
        assert info["slope"][i] == inf["slope"] and info["beta"][i] == inf["beta"]
        scalar_obs.append([env.step(a[i])[0] for a in actions])
    got = np.stack([nat.step(a)[0] for a in actions], axis=1)
    np.testing.assert_allclose(got, np.array(scalar_obs), rtol=0, atol=ATOL)
    assert len(set(info["slope"].tolist())) == n  # drawn per env


def test_per_env_arrays_survive_a_two_env_reset_mask():
    nat = WedgeTurnVectorEnv(num_envs=4)
    nat.reset(seed=0)
    mask = np.array([True, False, True, False])
    speeds = np.array([2.0, 3.0, 4.0, 5.0])
    nat.reset(options={"initial_speed": speeds, "reset_mask": mask})
    np.testing.assert_array_equal(nat.state.phys.v, [2.0, 3.0, 4.0, 3.0])


def test_reset_mask_resets_only_selected_envs():
    nat = WedgeTurnVectorEnv(num_envs=3)
    nat.reset(seed=0)
    for _ in range(5):
        nat.step(np.zeros((3, 5)))
    before = nat.state.phys.t.copy()
    obs, info = nat.reset(seed=50, options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(nat.state.phys.t, [before[0], 0.0, before[2]])
    np.testing.assert_array_equal(info["_t"], [False, True, False])
    ref = gym.make("WedgeTurn-v1")
    o, _ = ref.reset(seed=51)
    np.testing.assert_array_equal(obs[1], o)
    with pytest.raises(ValueError, match="reset_mask"):
        nat.reset(options={"reset_mask": np.zeros(3, dtype=bool)})


def test_seeding_is_reproducible_and_per_env():
    a, b = WedgeTurnVectorEnv(num_envs=4), WedgeTurnVectorEnv(num_envs=4)
    np.testing.assert_array_equal(a.reset(seed=9)[0], b.reset(seed=9)[0])
    assert len(set(a.state.phys.beta.tolist())) == 4
    c = WedgeTurnVectorEnv(num_envs=4)
    c.reset(seed=[9, 10, 11, 12])
    np.testing.assert_array_equal(c.state.phys.beta, a.state.phys.beta)
    assert not np.array_equal(a.reset(seed=10)[0], b.reset(seed=9)[0])
    with pytest.raises(ValueError, match="length must match"):
        a.reset(seed=[1, 2])


def test_invalid_actions_raise_and_leave_state_unchanged():
    nat = WedgeTurnVectorEnv(num_envs=4)
    nat.reset(seed=0)
    nat.step(np.zeros((4, 5)))
    before = [np.copy(f) for f in nat.state]
    bad = np.zeros((4, 5))
    bad[2, 3] = np.nan
    with pytest.raises(ValueError, match=r"actions\[2, 3\] \(env 2, edge_left\) is nan"):
        nat.step(bad)
    bad[2, 3] = np.inf
    with pytest.raises(ValueError, match="env 2, edge_left"):
        nat.step(bad)
    with pytest.raises(ValueError, match=r"shape \(4, 5\)"):
        nat.step(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="numeric"):
        nat.step([["a"] * 5] * 4)
    for f, g in zip(before, nat.state, strict=True):
        np.testing.assert_array_equal(f, g)
    with pytest.raises(gym.error.ResetNeeded):
        WedgeTurnVectorEnv(num_envs=2).step(np.zeros((2, 5)))


def test_next_step_ignores_the_action_of_an_autoresetting_env():
    nat = WedgeTurnVectorEnv(num_envs=2, max_episode_steps=3)
    nat.reset(seed=0)
    for _ in range(3):
        _, _, _, trunc, _ = nat.step(np.zeros((2, 5)))
    assert trunc.all()
    bad = np.full((2, 5), np.nan)
    _, rew, term, trunc, info = nat.step(bad)  # both envs reset: actions unused
    np.testing.assert_array_equal(rew, 0.0)
    assert not term.any() and not trunc.any() and info["_slope"].all()


def test_time_limit_none_and_constructor_errors():
    nat = WedgeTurnVectorEnv(num_envs=2, max_episode_steps=None)
    nat.reset(seed=0)
    assert not nat.step(np.zeros((2, 5)))[3].any()
    for kwargs, match in [
        ({"num_envs": 0}, "num_envs"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"render_mode": "human"}, "render_mode"),
        ({"autoreset_mode": "bogus"}, "autoreset_mode"),
        ({"slope_deg": 60.0}, "slope_deg"),
        ({"num_envs": 2, "render_envs": 3}, "render_envs"),
    ]:
        with pytest.raises(ValueError, match=match):
            WedgeTurnVectorEnv(**kwargs)
    with pytest.raises(ValueError, match="unknown reset option"):
        nat.reset(options={"bogus": 1.0})


def test_render_gives_the_per_env_frames_of_sync_mode():
    pytest.importorskip("pygame")
    from wedge_env.rendering import tile

    nat = WedgeTurnVectorEnv(num_envs=3, render_mode="rgb_array")
    sync = gym.make_vec(
        "WedgeTurn-v1", num_envs=3, vectorization_mode="sync", render_mode="rgb_array"
    )
    nat.reset(seed=4)
    sync.reset(seed=4)
    for a in np.random.default_rng(0).uniform(-1, 1, (10, 3, 5)):
        nat.step(a)
        sync.step(a)
    frames, want = nat.render(), sync.render()
    assert len(frames) == len(want) == 3
    for got, ref in zip(frames, want, strict=True):
        np.testing.assert_array_equal(got, ref)
    assert not np.array_equal(frames[0], frames[1])
    grid = tile(frames)
    assert grid.shape == (2 * frames[0].shape[0], 2 * frames[0].shape[1], 3)
    assert not grid[frames[0].shape[0] :, frames[0].shape[1] :].any()  # blank tile
    two = WedgeTurnVectorEnv(num_envs=4, render_mode="rgb_array", render_envs=2)
    two.reset(seed=0)
    assert len(two.render()) == 2
    for env in (nat, sync, two):
        env.close()
