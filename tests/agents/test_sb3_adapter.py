"""The SB3 VecEnv adapter of the native vector env (wedge_env.agents.sb3): it behaves like a
DummyVecEnv of scalar envs, and SB3 trains through it."""

from __future__ import annotations

from collections import Counter
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import wedge_env  # noqa: F401

pytest.importorskip("stable_baselines3")
from _oracles import ATOL, StressPolicy
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from wedge_env.agents.sb3 import make_sb3_vec_env


def _dummy(n: int, limit: int, **kwargs: Any) -> DummyVecEnv:
    return DummyVecEnv(
        [lambda: gym.make("WedgeTurn-v1", max_episode_steps=limit, **kwargs) for _ in range(n)]
    )


def test_sb3_adapter_matches_dummy_vec_env():
    n, limit, steps = 6, 80, 400
    # A narrow corridor, so that episodes also terminate within the short time limit.
    ref = _dummy(n, limit, corridor_half_width=1.5)
    nat = make_sb3_vec_env(
        "WedgeTurn-v1",
        n,
        env_kwargs={"max_episode_steps": limit, "corridor_half_width": 1.5},
        monitor=False,
        full_info=True,
    )
    ref.seed(21)
    nat.seed(21)
    ref.set_options({"slope_deg": (6.0, 15.0)})
    nat.set_options({"slope_deg": (6.0, 15.0)})
    o_r = ref.reset()
    np.testing.assert_array_equal(nat.reset(), o_r)
    for want, got in zip(ref.reset_infos, nat.reset_infos, strict=True):
        assert want == pytest.approx(got, abs=ATOL)
    ends = Counter()
    policy = StressPolicy(nat.venv.params, n, seed=2)
    for _ in range(steps):
        a = policy(o_r)
        o_r, r_r, d_r, i_r = ref.step(a)
        o_n, r_n, d_n, i_n = nat.step(a)
        np.testing.assert_allclose(o_n, o_r, rtol=0, atol=ATOL)
        assert r_n.dtype == r_r.dtype == np.float32
        np.testing.assert_array_equal(r_n, r_r)
        np.testing.assert_array_equal(d_n, d_r)
        for want, got in zip(i_r, i_n, strict=True):
            assert set(want) == set(got)
            for key, value in want.items():
                if key == "terminal_observation":
                    np.testing.assert_array_equal(got[key], value)
                elif isinstance(value, str | bool):
                    assert got[key] == value
                else:
                    assert got[key] == pytest.approx(value, abs=ATOL)
        for i in np.flatnonzero(d_r):
            assert nat.reset_infos[i] == pytest.approx(ref.reset_infos[i], abs=ATOL)
            ends["truncated" if i_r[i]["TimeLimit.truncated"] else "terminated"] += 1
    assert ends["truncated"] > 0 and ends["terminated"] > 0, ends


def test_sb3_adapter_light_infos_and_vec_monitor():
    n, limit = 4, 50
    ref = VecMonitor(_dummy(n, limit))
    nat = make_sb3_vec_env("WedgeTurn-v1", n, seed=3, env_kwargs={"max_episode_steps": limit})
    assert isinstance(nat, VecMonitor)
    ref.seed(3)
    o_r = ref.reset()
    np.testing.assert_array_equal(nat.reset(), o_r)
    episodes = 0
    policy = StressPolicy(nat.unwrapped.venv.params, n, seed=3)
    for _ in range(200):
        a = policy(o_r)
        o_r, _, d_r, i_r = ref.step(a)
        _, _, d_n, i_n = nat.step(a)
        np.testing.assert_array_equal(d_n, d_r)
        for i in range(n):
            if d_r[i]:
                episodes += 1
                assert i_n[i]["episode"]["l"] == i_r[i]["episode"]["l"]
                assert i_n[i]["episode"]["r"] == pytest.approx(i_r[i]["episode"]["r"], abs=1e-5)
                assert "terminal_observation" in i_n[i] and "speed" in i_n[i]
            else:
                assert i_n[i] == {"TimeLimit.truncated": False}  # light infos by default
    assert episodes >= n


def test_sb3_adapter_attributes_and_methods():
    nat = make_sb3_vec_env("WedgeTurn-v1", 3, seed=0, monitor=False)
    nat.reset()
    assert nat.get_attr("dt") == [0.02] * 3
    assert nat.get_attr("render_mode", indices=[1]) == [None]
    gens = nat.get_attr("np_random")
    assert len(gens) == 3 and len({id(g) for g in gens}) == 3
    states = nat.get_attr("state", indices=[2])
    assert states[0].phys.v == pytest.approx(3.0)
    nat.set_attr("reset_options", {"initial_speed": 4.0})
    assert nat.venv.reset_options == {"initial_speed": 4.0}
    with pytest.raises(ValueError, match="all envs"):
        nat.set_attr("reset_options", None, indices=[0])
    assert nat.env_is_wrapped(gym.Wrapper) == [False] * 3
    assert nat.env_method("env_state", 1, indices=[0, 1]) == [nat.venv.env_state(1)] * 2
    with pytest.raises(ValueError, match="no native"):
        make_sb3_vec_env("Pendulum-v1", 2)


def test_make_sb3_vec_env_is_called_like_sb3s_make_vec_env():
    """``(env_id, n_envs, seed)`` as SB3's ``make_vec_env``; the 0.4 order (n_envs first)
    is refused with the call to write."""
    venv = make_sb3_vec_env("WedgeTurn-v1", n_envs=2, seed=5)
    assert isinstance(venv, VecMonitor) and venv.num_envs == 2
    ref = VecMonitor(_dummy(2, 1500))
    ref.seed(5)
    np.testing.assert_array_equal(venv.reset(), ref.reset())
    with pytest.raises(TypeError, match=r"make_sb3_vec_env\('WedgeTurn-v1', n_envs\)"):
        make_sb3_vec_env(2, 0)


def test_sb3_adapter_per_env_options():
    n = 3
    ref, nat = _dummy(n, 100), make_sb3_vec_env("WedgeTurn-v1", n, monitor=False)
    opts = [{"initial_speed": 2.0}, {}, {"initial_speed": 5.0, "slope_deg": (5.0, 9.0)}]
    for venv in (ref, nat):
        venv.seed(7)
        venv.set_options(opts)
    np.testing.assert_array_equal(nat.reset(), ref.reset())


def test_ppo_trains_through_the_adapter():
    from stable_baselines3 import PPO

    venv = make_sb3_vec_env("WedgeTurn-v1", 8, seed=0, env_kwargs={"max_episode_steps": 100})
    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=256, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=3072)
    assert model.num_timesteps >= 3072
    assert len(model.ep_info_buffer) > 0  # VecMonitor reported finished episodes
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (8, 5)
    venv.close()
