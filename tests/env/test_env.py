"""WedgeTurn-v1: registration, API conventions, checkers, bad input, reset options, rendering."""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from _policies import speed_holding_turner
from gymnasium.error import DependencyNotInstalled, ResetNeeded
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import wedge_env
from wedge_env.env import ACTION_NAMES, WedgeTurnEnv
from wedge_env.task import OBS_NAMES, action_to_controls

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

FREE_GLIDE = np.array([0.0, -1.0, -1.0, -1.0, -1.0], dtype=np.float32)  # γ = Ψ = 0
FULL_BRAKE = np.array([0.0, 1.0, 1.0, 1.0, 1.0], dtype=np.float32)  # symmetric, max edges


def test_registration_in_fresh_process():
    code = (
        "import gymnasium as gym\n"
        "env = gym.make('wedge_env:WedgeTurn-v1')\n"
        "obs, info = env.reset(seed=0)\n"
        "print(env.spec.max_episode_steps, obs.dtype, env.action_space.shape)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.split() == [str(wedge_env.MAX_EPISODE_STEPS), "float32", "(5,)"]


def test_make_after_import():
    env = gym.make("WedgeTurn-v1")
    assert isinstance(env.unwrapped, WedgeTurnEnv)
    assert env.spec.max_episode_steps == wedge_env.MAX_EPISODE_STEPS


@pytest.mark.parametrize("action_mode", ["physical", "paper"])
@pytest.mark.parametrize("render_mode", [None, "rgb_array", "human"])
@pytest.mark.parametrize("env_id", [wedge_env.ENV_ID, "WedgeTurn-v1"])
def test_checkers_pass_without_warnings(action_mode, render_mode, env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(env_id, action_mode=action_mode, render_mode=render_mode)
        gym_check_env(env.unwrapped, skip_render_check=render_mode is None)
        sb3_check_env(gym.make(env_id, action_mode=action_mode, render_mode=render_mode).unwrapped)
        env.close()
    # Gymnasium's make warns that an older version is out of date: nothing of the env's own.
    messages = [str(w.message) for w in caught]
    assert [m for m in messages if "is out of date" not in m] == []
    assert env_id != wedge_env.ENV_ID or messages == []


def test_spaces():
    env = WedgeTurnEnv()
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (5,), np.float32)
    assert env.observation_space.dtype == np.float32
    assert env.observation_space.shape == (len(OBS_NAMES),)
    assert np.all(np.isfinite(env.observation_space.low))
    assert np.all(np.isfinite(env.observation_space.high))
    assert WedgeTurnEnv(action_mode="paper").action_space.shape == (3,)
    assert env.metadata["render_fps"] == round(1 / env.dt)


def test_info_contents():
    env = WedgeTurnEnv(initial_beta_deg=-39.99)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(env.action_space.sample())
    for key in ("t", "x", "y", "speed", "beta", "mu_eff", "load_left", "gamma_left", "psi_right"):
        assert key in info
    parts = sum(v for k, v in info.items() if k.startswith("reward_"))
    assert math.isclose(parts, reward, rel_tol=1e-12, abs_tol=1e-12)


NO_RATE_LIMITS = {"max_load_rate": math.inf, "max_attack_rate_deg": math.inf,
                  "max_edge_rate_deg": math.inf}  # fmt: skip


def test_physical_action_mapping():
    env = WedgeTurnEnv(max_lean_deg=80.0, **NO_RATE_LIMITS)  # no edge release
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1.0, 1.0, 1.0, 1.0, 1.0], dtype=np.float32))
    p = env.params
    assert info["load_left"] == 1.0 and info["load_right"] == 0.0
    assert math.isclose(info["gamma_left"], -p.max_attack)
    assert math.isclose(info["gamma_right"], p.max_attack)
    assert math.isclose(info["psi_left"], p.max_edge)


def test_paper_action_mapping():
    env = WedgeTurnEnv(action_mode="paper", wedge_deg=20.0, leg_angle_deg=34.0, **NO_RATE_LIMITS)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 0.0, 1.0], dtype=np.float32))
    assert math.isclose(info["gamma_right"] - info["gamma_left"], math.radians(20.0))
    assert math.isclose(info["psi_left"] + info["psi_right"], math.radians(34.0))
    assert math.isclose(info["psi_left"], math.radians(34.0))


# -- termination ------------------------------------------------------------------------------
def _run(env, action, max_steps=5000):
    for _ in range(max_steps):
        obs, reward, terminated, truncated, info = env.step(action)
        assert env.observation_space.contains(obs)
        assert np.isfinite(reward)
        if terminated or truncated:
            return terminated, truncated, info
    raise AssertionError("episode did not end")


def test_terminates_stopped():
    env = WedgeTurnEnv(initial_beta_deg=0.0)
    env.reset(seed=0)
    terminated, _, info = _run(env, FULL_BRAKE)
    assert terminated and info["termination_reason"] == "stopped"
    assert info["reward_termination"] == -env.params.reward.termination


def test_terminates_turned_uphill():
    # All weight on a fully attacked, edged left ski turns hard right until β < −90°.
    env = WedgeTurnEnv(
        initial_beta_deg=0.0, initial_speed=6.0, corridor_half_width=50.0, max_lateral_accel_g=5.0
    )
    env.reset(seed=0)
    action = np.array([1.0, 1.0, -1.0, 1.0, -1.0], dtype=np.float32)
    terminated, _, info = _run(env, action)
    assert terminated and info["termination_reason"] == "turned_uphill"


def test_terminates_left_corridor():
    env = WedgeTurnEnv(initial_beta_deg=80.0, corridor_half_width=1.0)
    env.reset(seed=0)
    terminated, _, info = _run(env, FREE_GLIDE)
    assert terminated and info["termination_reason"] == "left_corridor"


def test_terminates_too_fast():
    env = WedgeTurnEnv(initial_beta_deg=0.0, max_speed=4.0)
    env.reset(seed=0)
    terminated, _, info = _run(env, FREE_GLIDE)
    assert terminated and info["termination_reason"] == "too_fast"


def test_balance_limit_releases_the_edges():
    # Nearly flat attack with the outside ski fully edged would "carve" at > 0.8 g (Eq. 12);
    # the edges are released until the lateral acceleration g|F| is at the 0.6 g limit.
    limited = WedgeTurnEnv(task_version="v0", initial_beta_deg=0.0)
    free = WedgeTurnEnv(task_version="v0", initial_beta_deg=0.0, max_lateral_accel_g=5.0)
    limited.reset(seed=0)
    free.reset(seed=0)
    action = np.array([-0.6, -1.0, -0.45, -1.0, 1.0], dtype=np.float32)
    *_, info_free = free.step(action)
    assert info_free["speed"] * abs(info_free["beta_dot"]) > 0.75 * 9.81
    for _ in range(40):
        *_, terminated, _, info = limited.step(action)
        assert not terminated
        # Limited at each step start; within a step β moves on a little.
        assert info["speed"] * abs(info["beta_dot"]) < 0.62 * 9.81
    assert info["psi_right"] < limited.params.max_edge
    assert info["psi_left"] == 0.0


def test_balance_limit_leaves_feasible_controls_alone():
    env = WedgeTurnEnv(task_version="v0", initial_beta_deg=-39.99)
    obs, _ = env.reset(seed=0)
    policy = speed_holding_turner(env.params)
    for _ in range(200):
        action = policy(obs)
        obs, _, _, _, info = env.step(action)
        controls = action_to_controls(np.clip(action.astype(np.float64), -1, 1), env.params)
        assert info["psi_left"] == controls.psi_left and info["psi_right"] == controls.psi_right


def test_stop_detected_inside_step():
    # One long control interval of full braking from a low speed: V crosses stop_speed
    # inside the step; it is caught at the RK4 stages and nothing goes non-finite.
    env = WedgeTurnEnv(initial_beta_deg=0.0, initial_speed=0.32, dt=0.1, **NO_RATE_LIMITS)
    env.reset(seed=0)
    obs, reward, terminated, _, info = env.step(FULL_BRAKE)
    assert terminated and info["termination_reason"] == "stopped"
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


def test_truncation_at_time_limit():
    env = gym.make("WedgeTurn-v1", initial_beta_deg=0.0)
    env.reset(seed=0)
    # A symmetric wedge at the critical angle of Eq. 41 holds its speed straight down.
    from wedge_env.physics import SkiControls
    from wedge_env.task import controls_to_action

    g = math.radians(10.0)
    psi = math.atan(math.tan(math.radians(7.0)) / math.sin(g))
    action = controls_to_action(SkiControls(0.5, -g, g, psi, psi), env.unwrapped.params)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(action.astype(np.float32))
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == wedge_env.MAX_EPISODE_STEPS
    assert "termination_reason" not in info


def test_step_after_termination_needs_reset():
    env = WedgeTurnEnv(initial_beta_deg=0.0)
    env.reset(seed=0)
    _run(env, FULL_BRAKE)
    with pytest.raises(ResetNeeded, match="terminated"):
        env.step(FULL_BRAKE)


# -- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("index", [0, 2, 4])
def test_non_finite_action_raises_and_keeps_state(bad, index):
    env = WedgeTurnEnv()
    env.reset(seed=3)
    env.step(np.full(5, 0.1, dtype=np.float32))
    before = env.state
    action = np.zeros(5, dtype=np.float32)
    action[index] = bad
    with pytest.raises(
        ValueError, match=rf"action\[{index}\] \({ACTION_NAMES['physical'][index]}\)"
    ):
        env.step(action)
    assert env.state is before
    obs, reward, *_ = env.step(np.zeros(5, dtype=np.float32))  # the episode goes on
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


@pytest.mark.parametrize("shape", [(4,), (6,), (1, 5), ()])
def test_wrong_shape_raises(shape):
    env = WedgeTurnEnv()
    env.reset(seed=0)
    before = env.state
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(shape, dtype=np.float32))
    assert env.state is before


def test_non_numeric_action_raises():
    env = WedgeTurnEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(["a", "b", "c", "d", "e"])


def test_out_of_range_action_is_clipped():
    a, b = WedgeTurnEnv(initial_beta_deg=-10.0), WedgeTurnEnv(initial_beta_deg=-10.0)
    a.reset(seed=0)
    b.reset(seed=0)
    wild = np.array([5.0, -3.0, 2.0, 1.5, -7.0], dtype=np.float32)
    oa, ra, *_, ia = a.step(wild)
    ob, rb, *_, ib = b.step(np.clip(wild, -1, 1))
    np.testing.assert_array_equal(oa, ob)
    assert ra == rb and ia["reward_smoothness"] == ib["reward_smoothness"]


def test_step_before_reset_raises():
    with pytest.raises(ResetNeeded, match="reset"):
        WedgeTurnEnv().step(np.zeros(5, dtype=np.float32))
    with pytest.raises(ResetNeeded):
        gym.make("WedgeTurn-v1").step(np.zeros(5, dtype=np.float32))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"slope_deg": 0.0}, "slope_deg"),
        ({"slope_deg": 50.0}, "slope_deg"),
        ({"slope_deg": "steep"}, "slope_deg"),
        ({"target_speed": -1.0}, "target_speed"),
        ({"initial_speed": 0.0}, "initial_speed"),
        ({"initial_speed": math.nan}, "initial_speed"),
        ({"target_amplitude_deg": 0.0}, "target_amplitude_deg"),
        ({"initial_beta_deg": 95.0}, "initial_beta_deg"),
        ({"dt": 0.0}, "dt"),
        ({"dt": 2.0}, "dt"),
        ({"n_substeps": 0}, "n_substeps"),
        ({"n_substeps": 1.5}, "n_substeps"),
        ({"corridor_half_width": -1.0}, "corridor_half_width"),
        ({"stop_speed": 0.0}, "stop_speed"),
        ({"max_speed": 0.1}, "max_speed"),
        ({"max_lateral_accel_g": 0.0}, "max_lateral_accel_g"),
        ({"max_lateral_accel_g": "high"}, "max_lateral_accel_g"),
        ({"action_mode": "torque"}, "action_mode"),
        ({"max_attack_deg": 95.0}, "max_attack_deg"),
        ({"max_edge_deg": -5.0}, "max_edge_deg"),
        ({"wedge_deg": 0.0}, "wedge_deg"),
        ({"leg_angle_deg": 200.0}, "leg_angle_deg"),
        ({"action_mode": "paper", "leg_angle_deg": 120.0}, "leg_angle_deg"),
        ({"reward_weights": {"speed": -1.0}}, "speed"),
        ({"reward_weights": {"style": 1.0}}, "style"),
    ],
)
def test_invalid_constructor_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        WedgeTurnEnv(**kwargs)


def test_invalid_render_mode():
    with pytest.raises(ValueError, match="render_mode"):
        WedgeTurnEnv(render_mode="ascii")


# -- reset ------------------------------------------------------------------------------------
def test_reset_options_set_the_task():
    env = WedgeTurnEnv()
    obs, info = env.reset(
        seed=0,
        options={
            "slope_deg": 10.0,
            "target_speed": 4.0,
            "initial_speed": 2.5,
            "initial_beta_deg": 20.0,
            "target_amplitude_deg": 30.0,
        },
    )
    s, ep = env.state.phys, env.state.episode
    assert math.isclose(ep.slope, math.radians(10.0))
    assert ep.target_speed == 4.0 and s.v == 2.5
    assert math.isclose(s.beta, math.radians(20.0))
    assert math.isclose(ep.target_amplitude, math.radians(30.0))
    assert (
        env.state.tracker.direction == -1.0
    )  # starting on the left side, the first turn is a right turn
    assert math.isclose(obs[0], 2.5) and math.isclose(obs[1], -1.5)
    assert math.isclose(obs[8], math.radians(10.0), rel_tol=1e-6)
    assert info["turn_direction"] == -1.0
    # Options apply to one episode only.
    env.reset()
    assert math.isclose(env.state.episode.slope, math.radians(7.0))


def test_reset_option_ranges_are_drawn_with_np_random():
    env = WedgeTurnEnv()
    options = {"slope_deg": (4.0, 12.0), "initial_speed": (2.0, 4.0), "target_speed": [2.5, 3.5]}
    draws = []
    for seed in range(20):
        env.reset(seed=seed, options=options)
        s, ep = env.state.phys, env.state.episode
        assert math.radians(4.0) <= ep.slope <= math.radians(12.0)
        assert 2.0 <= s.v <= 4.0 and 2.5 <= ep.target_speed <= 3.5
        draws.append((ep.slope, s.v, ep.target_speed, s.beta))
    env.reset(seed=7, options=options)
    s, ep = env.state.phys, env.state.episode
    assert (ep.slope, s.v, ep.target_speed, s.beta) == draws[7]
    assert len(set(draws)) == 20


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"slope": 5.0}, "unknown reset option"),
        ({"slope_deg": 60.0}, "slope_deg"),
        ({"slope_deg": (5.0, 60.0)}, "slope_deg"),
        ({"initial_speed": -1.0}, "initial_speed"),
        ({"initial_beta_deg": 120.0}, "initial_beta_deg"),
        ({"target_speed": "fast"}, "target_speed"),
        ({"target_speed": (4.0, 2.0)}, "low <= high"),
        ({"target_amplitude_deg": (1.0, 2.0, 3.0)}, "target_amplitude_deg"),
        ({"initial_speed": math.nan}, "initial_speed"),
    ],
)
def test_bad_reset_options(options, match):
    env = WedgeTurnEnv()
    env.reset(seed=0)
    before = env.state
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)
    assert env.state is before


def test_bad_reset_option_leaves_the_generator_alone():
    a, b = WedgeTurnEnv(), WedgeTurnEnv()
    a.reset(seed=5)
    b.reset(seed=5)
    with pytest.raises(ValueError, match="initial_speed"):
        # the first option would be drawn before the bad second one is checked
        a.reset(options={"slope_deg": (5.0, 9.0), "initial_speed": -1.0})
    a.reset(options={"slope_deg": (5.0, 9.0)})
    b.reset(options={"slope_deg": (5.0, 9.0)})
    assert a.state == b.state


def test_determinism_bit_for_bit():
    def rollout():
        env = gym.make("WedgeTurn-v1")
        rng = np.random.default_rng(123)
        obs, _ = env.reset(seed=42, options={"slope_deg": (5.0, 9.0)})
        out = [obs]
        for _ in range(600):
            obs, reward, terminated, truncated, _ = env.step(
                rng.uniform(-1.2, 1.2, 5).astype(np.float32)
            )
            out.append(np.append(obs, reward))
            if terminated or truncated:
                obs, _ = env.reset()
                out.append(obs)
        return out

    a, b = rollout(), rollout()
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.tobytes() == y.tobytes()


def test_turn_metrics_reported():
    env = WedgeTurnEnv(initial_beta_deg=-39.99)
    obs, _ = env.reset(seed=0)
    policy = speed_holding_turner(env.params)
    turns = []
    for _ in range(600):
        obs, _, terminated, _, info = env.step(policy(obs))
        if "turn_duration" in info:
            turns.append(info)
        assert not terminated
    assert len(turns) >= 5
    for first, second in itertools.pairwise(turns):
        assert first["turn_direction_done"] == -second["turn_direction_done"]  # alternation
    for info in turns:
        assert abs(abs(info["turn_beta_extreme"]) - math.radians(40)) < math.radians(3)
        assert info["turn_duration"] > 0 and info["turn_dx"] > 0
        assert info["turn_lateral_span"] > 0 and 2.0 < info["turn_mean_speed"] < 4.0


# -- rendering --------------------------------------------------------------------------------
def test_rgb_array_rendering_reads_state_only():
    env = gym.make("WedgeTurn-v1", render_mode="rgb_array", initial_beta_deg=-39.99)
    obs, _ = env.reset(seed=0)
    policy = speed_holding_turner(env.unwrapped.params)
    for _ in range(30):
        obs, *_ = env.step(policy(obs))
    before = env.unwrapped.state
    frame = env.render()
    assert frame.shape == (600, 600, 3) and frame.dtype == np.uint8
    assert env.unwrapped.state is before
    assert frame.std() > 0  # something is drawn
    np.testing.assert_array_equal(frame, env.render())
    env.close()


def test_human_rendering_headless():
    env = WedgeTurnEnv(render_mode="human")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert env.render() is None
    env.close()


def test_render_without_mode_warns():
    env = WedgeTurnEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_missing_pygame_raises_dependency_not_installed(monkeypatch):
    monkeypatch.setitem(sys.modules, "pygame", None)
    env = WedgeTurnEnv(render_mode="rgb_array")
    env.reset(seed=0)
    with pytest.raises(DependencyNotInstalled, match="pip install"):
        env.render()
