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


@pytest.mark.parametrize("mode", ["SameStep", "NextStep", "Disabled"])
def test_step_info_ended_reports_only_the_envs_that_ended(mode: str) -> None:
    """``step_info="ended"`` leaves out the running envs' step info and nothing else: the
    ended envs' info (final_info in SAME_STEP), the reset info, the observations, rewards
    and flags are those of ``"all"``, bit for bit."""
    n, limit = 5, 40
    kw = {"max_episode_steps": limit, "corridor_half_width": 1.5, "autoreset_mode": mode}
    envs = [gym.make_vec("WedgeTurn-v2", n, vectorization_mode="vector_entry_point", **kw)
            for _ in range(2)]  # fmt: skip
    full, lean = (e.unwrapped for e in envs)
    lean.step_info = "ended"
    obs = [e.reset(seed=5)[0] for e in (full, lean)]
    np.testing.assert_array_equal(*obs)
    policy = StressPolicy(full.params, n, seed=5)
    ended_steps, pending = 0, np.zeros(n, dtype=bool)
    for _ in range(150):
        a = policy(obs[0])
        (o_f, r_f, te_f, tr_f, i_f), (o_l, r_l, te_l, tr_l, i_l) = (e.step(a) for e in (full, lean))
        for x, y in ((o_f, o_l), (r_f, r_l), (te_f, te_l), (tr_f, tr_l)):
            np.testing.assert_array_equal(x, y)
        ended = te_f | tr_f
        if mode == "SameStep":
            reported = {k for k in i_l if not k.startswith("_")}
            if ended.any():
                ended_steps += 1
                np.testing.assert_array_equal(i_l["_final_obs"], i_f["_final_obs"])
                for i in np.flatnonzero(ended):
                    np.testing.assert_array_equal(i_l["final_obs"][i], i_f["final_obs"][i])
                assert i_l["final_info"].keys() == i_f["final_info"].keys()
                for key, value in i_f["final_info"].items():
                    np.testing.assert_array_equal(i_l["final_info"][key], value)
                reset_keys = set(full._reset_keys)  # the reset info's keys
                assert reported - {"final_obs", "final_info"} == reset_keys and reset_keys
                for key in reset_keys:  # the reset info, as in "all"
                    np.testing.assert_array_equal(i_l["_" + key], ended)
                    np.testing.assert_array_equal(i_l[key][ended], i_f[key][ended])
            else:
                assert not reported
        else:  # the ended envs' step info and the resetting envs' reset info, as in "all"
            shown = ended | pending if mode == "NextStep" else ended
            ended_steps += bool(ended.any())
            for key in (k for k in i_f if not k.startswith("_")):
                mask = i_f["_" + key] & shown
                if not mask.any():
                    assert key not in i_l
                    continue
                np.testing.assert_array_equal(i_l["_" + key], mask)
                np.testing.assert_array_equal(i_l[key][mask], i_f[key][mask])
            assert set(i_l) <= set(i_f)
            pending = ended
        if mode == "Disabled" and ended.any():
            for e in (full, lean):
                e.reset(options={"reset_mask": ended})
        obs = [o_f, o_l]
    assert ended_steps > 0


def test_step_info_is_checked_and_excludes_full_info() -> None:
    venv = gym.make_vec("WedgeTurn-v2", 2, vectorization_mode="vector_entry_point").unwrapped
    with pytest.raises(ValueError, match="step_info must be one of all, ended, got 'none'"):
        venv.step_info = "none"
    assert venv.step_info == "all"
    with pytest.raises(ValueError, match=r"full_info=True .* needs step_info='all'"):
        make_sb3_vec_env("WedgeTurn-v2", 2, full_info=True, step_info="ended")
    lean = make_sb3_vec_env("WedgeTurn-v2", 2, seed=0, step_info="ended")
    assert lean.unwrapped.venv.step_info == "ended"
    from wedge_env.agents.sb3 import SB3VecEnvAdapter

    assert SB3VecEnvAdapter(lean.unwrapped.venv).venv.step_info == "ended"  # None: kept
    with pytest.raises(ValueError, match="needs step_info='all', got step_info='ended'"):
        SB3VecEnvAdapter(lean.unwrapped.venv, full_info=True)
    full = make_sb3_vec_env("WedgeTurn-v2", 2, full_info=True, monitor=False)
    with pytest.raises(ValueError, match="needs step_info='all', got step_info='ended'"):
        full.set_attr("step_info", "ended")
    assert full.venv.step_info == "all"
