"""The fitted textbook as a policy (agents/fitted.py): the fitted turn in WedgeTurn-v0, the
target turn length read from the observation, and the speed trim (the fit itself:
tests/env/test_fit.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import wedge_env  # noqa: F401  (registers the envs)
from wedge_env.agents import FittedTextbookPolicy
from wedge_env.fit import ENV_LIMITS, FitTarget, fit_textbook
from wedge_env.fit_table import fitted
from wedge_env.params import PAPER, TURN_END_FRACTION
from wedge_env.task import OBS_NAMES, obs_names

# WedgeTurn-v0 is the legacy task; gymnasium warns when it is made.
pytestmark = pytest.mark.filterwarnings("ignore:.*out of date:DeprecationWarning")

#: The paper's start (Section 3): V0 = V* on its slope, at the turn boundary of β_m.
PAPER_START = {
    "slope_deg": PAPER.slope_deg,
    "initial_speed": PAPER.v0,
    "initial_beta_deg": -TURN_END_FRACTION * PAPER.beta_m_deg,
    "target_speed": PAPER.v0,
}


def _turn_ends(env, policy, options, n_steps=1500):
    """(x, V) at each turn-direction flip of one episode (the reset state first)."""
    d_col = OBS_NAMES.index("turn_direction")
    obs, info = env.reset(seed=0, options=options)
    d, ends = obs[d_col], [(0.0, info["speed"])]
    rows = []
    for _ in range(n_steps):
        rows.append(obs)
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        if obs[d_col] != d:
            ends.append((info["x"], info["speed"]))
            d = obs[d_col]
        if terminated or truncated:
            break
    return np.array(ends), np.array(rows)


def test_policy_in_v0_reproduces_the_fitted_turn():
    env = gym.make("WedgeTurn-v0")
    policy = FittedTextbookPolicy.from_env(env, turn_length=4.5)
    ends, rows = _turn_ends(env, policy, PAPER_START)
    assert len(ends) >= 8
    dx = np.diff(ends[:7, 0])
    np.testing.assert_allclose(dx, 4.5, rtol=0.01)
    np.testing.assert_allclose(ends[:7, 1], 3.0, rtol=0.005)
    assert len(policy._fitted) == 1  # float32 noise in V* did not trigger refits
    actions, _ = policy.predict(rows)
    singles = np.array([policy.predict(r)[0] for r in rows[:50]])
    np.testing.assert_allclose(actions[:50], singles, atol=1e-6)
    assert actions.dtype == np.float32 and np.all(np.abs(actions) <= 1.0)
    with pytest.raises(ValueError, match="target_turn_length"):
        FittedTextbookPolicy.from_env(env)
    with pytest.raises(ValueError, match="physical"):
        FittedTextbookPolicy.from_env(
            gym.make("WedgeTurn-v0", action_mode="paper"), turn_length=4.5
        )


def test_policy_reads_the_target_turn_length():
    if "target_turn_length" not in OBS_NAMES:
        pytest.skip("the observation has no target_turn_length yet")
    env = gym.make("WedgeTurn-v1")
    policy = FittedTextbookPolicy.from_env(env)
    obs, _ = env.reset(seed=1, options={**PAPER_START, "target_turn_length": 4.5})
    action, state = policy.predict(obs)
    assert env.action_space.contains(action) and state is None
    key = next(iter(policy._fitted))
    control = policy._fitted[key]
    fit = fit_textbook(FitTarget(7.0, 3.0, 4.5))
    assert math.degrees(control.gamma_w) == pytest.approx(fit.gamma_w_deg)
    # From the shipped table (wedge_env/fit_table.py): the solve's κ to its tolerance.
    assert control.kappa == pytest.approx(fit.kappa, rel=1e-6)
    shorter = obs.copy()
    shorter[OBS_NAMES.index("target_turn_length")] = 4.0
    policy.predict(np.stack([obs, shorter]))
    gammas = sorted(math.degrees(c.gamma_w) for c in policy._fitted.values())
    assert len(gammas) == 2
    assert gammas[0] == pytest.approx(fit_textbook(FitTarget(7.0, 3.0, 4.0)).gamma_w_deg)


# -- the speed trim ---------------------------------------------------------------------------
def _v1_rows(policy, seed: int, n_steps: int):
    """(observations, turn ends) of one WedgeTurn-v1 episode: the speed and Δx at each step
    that reports a completed turn, and whether every step was valid."""
    env = gym.make("WedgeTurn-v1")
    obs, _ = env.reset(seed=seed)
    rows, speeds, dxs, valid = [], [], [], True
    for _ in range(n_steps):
        rows.append(obs)
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        valid &= bool(info["valid"])
        if "turn_dx" in info:
            speeds.append(info["speed"])
            dxs.append(info["turn_dx"])
        if terminated or truncated:
            break
    return np.array(rows), np.array(speeds), np.array(dxs), valid


@pytest.fixture(scope="module")
def v1_policies():
    env = gym.make("WedgeTurn-v1")
    return (
        env.unwrapped.params,
        FittedTextbookPolicy.from_env(env),
        FittedTextbookPolicy.from_env(env, speed_gain=0.0),
    )


def test_speed_gain_zero_reproduces_the_untrimmed_actions(v1_policies):
    from wedge_env.agents import TextbookPolicy

    params, trimmed, untrimmed = v1_policies
    rows, *_ = _v1_rows(trimmed, seed=3, n_steps=300)
    fit = fitted(FitTarget(7.0, 3.0, 4.5), ENV_LIMITS)  # the policy's: the table
    # The untrimmed fitted textbook: TextbookPolicy with the fitted (γ_w, κ).
    plain = TextbookPolicy(params, None, fit.gamma_w_deg, fit.a0, fit.kappa)
    np.testing.assert_array_equal(untrimmed.predict(rows)[0], plain.predict(rows)[0])
    # Off the speed profile (the run from seed 3 starts ≈ 5 % slow) the trim acts...
    assert np.max(np.abs(trimmed.predict(rows)[0] - plain.predict(rows)[0])) > 0.01
    # ... and on it (V = V* u(dβ/β*)) the trimmed controls are the fitted ones.
    names = obs_names(params)
    col = {n: names.index(n) for n in ("speed", "speed_error", "sin_beta", "cos_beta")}
    v_star = rows[:, col["speed"]] - rows[:, col["speed_error"]]
    d = np.where(rows[:, names.index("turn_direction")] >= 0.0, 1.0, -1.0)
    beta = np.arctan2(rows[:, col["sin_beta"]], rows[:, col["cos_beta"]])
    s, u = fit.speed_profile()
    on = rows.astype(np.float64)
    on[:, col["speed"]] = v_star * np.interp(d * beta / math.radians(40.0), s, u)
    on[:, col["speed_error"]] = on[:, col["speed"]] - v_star
    np.testing.assert_allclose(trimmed.trimmed_kappa(on), fit.kappa, rtol=1e-5)
    np.testing.assert_allclose(trimmed.predict(on)[0], plain.predict(on)[0], atol=1e-4)
    # A batch gives the single-row actions.
    singles = np.array([trimmed.predict(r)[0] for r in rows[:20]])
    np.testing.assert_allclose(trimmed.predict(rows[:20])[0], singles, atol=1e-6)
    with pytest.raises(ValueError, match="speed_gain"):
        FittedTextbookPolicy(params, speed_gain=-1.0)


def test_trim_brakes_when_fast_and_stays_inside_the_limits(v1_policies):
    from wedge_env.params import a_m

    params, _, _ = v1_policies
    policy = FittedTextbookPolicy(params, speed_gain=100.0)  # to reach both clips
    fit = fitted(FitTarget(7.0, 3.0, 4.5), ENV_LIMITS)  # the policy's: the table
    env = gym.make("WedgeTurn-v1")
    obs, _ = env.reset(seed=0)
    names = obs_names(params)
    i_v, i_e = names.index("speed"), names.index("speed_error")
    rows = np.repeat(obs[None, :].astype(np.float64), 5, axis=0)
    v_star = obs[i_v] - obs[i_e]
    s, u = fit.speed_profile()
    d = 1.0 if obs[names.index("turn_direction")] >= 0.0 else -1.0
    beta = math.atan2(obs[names.index("sin_beta")], obs[names.index("cos_beta")])
    v_profile = v_star * np.interp(d * beta / params.target_amplitude, s, u)
    rows[:, i_v] = v_profile * np.array([0.5, 0.999, 1.0, 1.001, 1.5])
    rows[:, i_e] = rows[:, i_v] - v_star
    kappa = policy.trimmed_kappa(rows)
    # Faster than the profile: more edge, by gain·e where no clip binds.
    assert kappa[2] == pytest.approx(fit.kappa, rel=1e-5)
    e = (rows[[1, 3], i_v] - v_profile) / v_star
    np.testing.assert_allclose(kappa[[1, 3]], fit.kappa * (1.0 + 100.0 * e), rtol=1e-4)
    assert np.all(np.diff(kappa) > 0.0)
    control = next(iter(policy._fitted.values()))
    max_edge = math.degrees(params.max_edge)
    assert kappa[-1] * fit.gamma_w_deg == pytest.approx(max_edge)  # Ψ_m = max_edge binds
    assert kappa[0] < fit.kappa and a_m(params.slope, replace(control, kappa=kappa[0])) >= 0.0
    raw = policy._actions(rows)  # before predict's clip to [−1, 1]
    assert np.all(np.abs(raw) <= 1.0 + 1e-9)
    # Edge actions (Ψ^(l), Ψ^(r)) grow with the speed.
    assert np.all(raw[-1, 3:] >= raw[2, 3:] - 1e-12) and np.any(raw[-1, 3:] > raw[2, 3:])


def test_trim_holds_the_turn_length_and_the_speed_from_a_random_start(v1_policies):
    params, trimmed, untrimmed = v1_policies
    target, length = params.target_speed, params.target_turn_length
    _, speeds, dxs, valid = _v1_rows(trimmed, seed=3, n_steps=1500)
    assert valid and len(dxs) >= 15
    dx = float(np.median(dxs[2:]))
    assert dx == pytest.approx(length, rel=0.015)
    drift = (speeds[-1] / speeds[2]) ** (1.0 / (len(speeds) - 3)) - 1.0
    assert abs(drift) <= 1e-3
    assert speeds[-1] == pytest.approx(target, rel=0.005)
    # The untrimmed fit keeps the ≈ 5 % lost in the first turn: shorter turns.
    _, slow, slow_dxs, _ = _v1_rows(untrimmed, seed=3, n_steps=1500)
    assert abs(np.median(slow_dxs[2:]) - length) > 2.0 * abs(dx - length)
    assert slow[-1] < speeds[-1]
