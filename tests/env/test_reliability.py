"""The env refuses what it cannot compute and survives what it accepts (issue 12's env
findings): bounded rewards and physical infos on terminating steps, strict types, a reset
that refuses options before it touches np_random, pickling after render, and a 10^6-step
fuzz of the native vector env over random configurations."""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest

import wedge_env  # noqa: F401
from wedge_env.env import WedgeTurnEnv
from wedge_env.vector import WedgeTurnVectorEnv

FULL_BRAKE = np.ones(5, dtype=np.float32)


def step_bound(params) -> float:
    w = params.reward
    return (
        (w.speed + w.validity) * params.dt
        + w.progress
        + w.turn
        + w.symmetry
        + 4 * w.smoothness
        + w.termination
    )


@pytest.mark.parametrize("version", ["v1", "v0"])
@pytest.mark.parametrize("start", [(0.35, 30.0), (1.0, 0.0)])
def test_stop_inside_a_long_step_pays_a_bounded_reward_and_physical_info(version, start):
    # v0 with dt = 1 and V* = 0.5 paid 758 on one step, with speed -3.4 m/s and beta 4e5 rad
    # (at dt = 0.1: -134 with beta -141 rad).
    env = WedgeTurnEnv(task_version=version, dt=0.1, target_speed=0.5, initial_speed=start[0],
                       initial_beta_deg=start[1], max_load_rate=math.inf,
                       max_attack_rate_deg=math.inf, max_edge_rate_deg=math.inf)  # fmt: skip
    for seed in range(5):
        env.reset(seed=seed)
        terminated = False
        while not terminated:
            obs, reward, terminated, _, info = env.step(FULL_BRAKE)
            assert abs(reward) <= step_bound(env.params) + (version == "v0")
        assert info["termination_reason"] in ("stopped", "turned_uphill")
        assert info["speed"] >= 0.0 and abs(info["beta"]) <= math.pi / 2
        assert env.observation_space.contains(obs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"target_amplitude_deg": 1e-310}, "target_amplitude_deg"),
        ({"reward_weights": {"speed_sigma": 1e-160}}, "speed_sigma"),
        ({"reward_weights": {"speed": 10**400}}, "reward_weights"),
        ({"n_substeps": True}, "n_substeps must be an integer"),
        ({"dt": 5e-324}, "dt must be in"),
        ({"max_lateral_accel_g": 1e308}, "max_lateral_accel_g must be in"),
    ],
)
def test_values_that_cannot_be_computed_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        WedgeTurnEnv(**kwargs)


def test_numpy_integers_are_integers():
    assert WedgeTurnEnv(n_substeps=np.int64(2)).params.n_substeps == 2


@pytest.mark.parametrize("bad", ["0.5", b"1", True, 1 + 2j, [True, False]])
def test_strings_bools_and_complex_are_not_actions_or_options(bad):
    env = WedgeTurnEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(np.array([bad] * 5) if not isinstance(bad, list) else np.array(bad * 3)[:5])
    with pytest.raises(ValueError):
        env.reset(options={"slope_deg": bad})


def test_a_refused_reset_does_not_reseed():
    env = WedgeTurnEnv()
    env.reset(seed=1)
    before = env.np_random.bit_generator.state
    with pytest.raises(ValueError):
        env.reset(seed=99, options={"slope_deg": 90.0})
    assert env.np_random.bit_generator.state == before


@pytest.mark.parametrize("vector", [False, True])
def test_pickle_and_deepcopy_after_render(vector):
    pytest.importorskip("pygame")
    env = (WedgeTurnVectorEnv(num_envs=2, render_mode="rgb_array") if vector
           else WedgeTurnEnv(render_mode="rgb_array"))  # fmt: skip
    env.reset(seed=0)
    env.render()
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        a = np.zeros(env.action_space.shape, np.float32)
        np.testing.assert_array_equal(clone.step(a)[0], copy.deepcopy(env).step(a)[0])
        clone.render()  # a fresh renderer
    env.close()


def test_sb3_adapter_answers_get_wrapper_attr():
    pytest.importorskip("stable_baselines3")
    from wedge_env.agents.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("WedgeTurn-v1", 2, 0, monitor=False)
    assert venv.env_method("get_wrapper_attr", "dt") == [0.02, 0.02]


def test_a_million_fuzzed_vector_steps_stay_finite_bounded_and_in_space():
    rng = np.random.default_rng(12)
    steps = 0
    while steps < 1_000_000:
        kw = {"dt": float(rng.choice([0.001, 0.02, 0.1])), "n_substeps": int(rng.integers(1, 3)),
              "max_lean_deg": float(rng.uniform(2, 80)),
              "min_attack_deg": float(rng.uniform(0, 10)),
              "max_load_rate": float(rng.choice([0.1, 2.0, math.inf])),
              "target_turn_length": float(rng.uniform(1.01, 30)), "slope_deg": (0.5, 45.0),
              "target_speed": (0.5, 10.0), "target_amplitude_deg": (1.0, 85.0),
              "action_mode": str(rng.choice(["physical", "paper"]))}  # fmt: skip
        env = WedgeTurnVectorEnv(num_envs=2048, max_episode_steps=int(rng.integers(20, 400)), **kw)
        bound = step_bound(env.params)
        env.reset(seed=int(rng.integers(2**31)))
        for _ in range(100):
            scale = rng.choice([1.0, 3.0])
            obs, reward, _, _, info = env.step(rng.uniform(-scale, scale, env.action_space.shape))
            assert env.observation_space.contains(obs)
            assert np.all(np.isfinite(reward)) and np.all(np.abs(reward) <= bound + 1e-9)
            assert np.all(info["speed"] >= 0.0) and np.all(np.abs(info["beta"]) <= math.pi / 2)
            assert np.all(np.isfinite(info["mu_eff"])) and np.all(np.isfinite(info["lean"]))
        steps += 100 * env.num_envs
    assert steps >= 1_000_000
