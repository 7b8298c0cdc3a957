"""WedgeTurn-v2's physics (issue 19, items 1-5): the leg geometry, validity from each
ski's own yaw and the cutting floor, the balance on the full snow reaction, the balanced
reset, and the scaled observation."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import wedge_env
from tests import _policies
from wedge_env.agents import FittedTextbookPolicy, StraightWedgePolicy, TextbookPolicy
from wedge_env.agents.scripted import EXPLOITS, NeutralPolicy, RandomPolicy, exploit
from wedge_env.physics import FloatMath, SkiControls, force_coefficients, ski_terms
from wedge_env.task import (
    RANGE_OBS,
    Physical,
    balance,
    breaks_leg_geometry,
    geometry_violation_share,
    hold_controls,
    leg_geometry,
    make_task_params,
    obs_entry,
    observation_bounds,
    observe,
    physical_obs,
    reset_state,
    ski_yaw_validity,
    task_step,
)

DEG = math.pi / 180.0

POLICIES = {
    "textbook": TextbookPolicy,
    "fitted": FittedTextbookPolicy,
    "straight_wedge": StraightWedgePolicy,
    "neutral": NeutralPolicy,
    "random": lambda p: RandomPolicy(p, seed=0),
    **{f"exploit_{n}": (lambda p, n=n: exploit(n, p)) for n in EXPLOITS},
    **{
        f"tests_{n}": (lambda p, n=n: getattr(_policies, n)(p))
        for n in ("straight_wedge", "speed_holding_turner", "half_turn_wiggler", "drifting_turner")
    },
}


def _act(policy, obs: np.ndarray) -> np.ndarray:
    if hasattr(policy, "predict"):
        return policy.predict(obs)[0]
    return np.stack([policy(o) for o in obs])


def _rollout(env_id: str, name: str, steps: int = 400, n: int = 3, tol: float = 1e-12):
    """(held controls broken by more than ``tol`` [rad, rounding] per step, observations,
    infos) of policy ``name``."""
    env = gym.make_vec(env_id, num_envs=n)
    policy = POLICIES[name](env.params)
    obs, _ = env.reset(seed=0)
    broken, rows, infos = [], [], []
    for _ in range(steps):
        obs, _, _, _, info = env.step(_act(policy, obs))
        broken.append(breaks_leg_geometry(env.state.controls, tol=tol))
        rows.append(obs)
        infos.append(info)
    return np.array(broken), np.array(rows), infos


@pytest.mark.parametrize("name", list(POLICIES))
def test_no_v2_rollout_breaks_the_leg_geometry(name):
    broken, obs, infos = _rollout(wedge_env.ENV_ID, name)
    assert not broken.any()
    assert geometry_violation_share(obs, make_task_params(task_version="v2")) == 0.0
    projected = np.concatenate([i["geometry_projected"] for i in infos])
    assert projected.dtype == bool


def test_v1_lets_policies_cross_the_tips():
    """What v2 projects: on v1 random actions, max-frequency turning and stop-and-go cross
    the tips."""
    p1 = make_task_params(task_version="v1")
    for name, share in (("random", 0.005), ("exploit_max_frequency", 0.02)):
        broken, obs, _ = _rollout("WedgeTurn-v1", name, steps=200, tol=0.0)
        assert broken.mean() > share, name
        assert geometry_violation_share(obs, p1) == pytest.approx(broken.mean(), abs=0.01)
    _, _, infos = _rollout(wedge_env.ENV_ID, "random", steps=200)
    assert np.mean([i["geometry_projected"].mean() for i in infos]) > 0.005


def test_the_projection_narrows_the_wedge_then_raises_the_edges():
    p = make_task_params(
        task_version="v2", max_attack_rate_deg=math.inf, max_edge_rate_deg=math.inf
    )
    held = SkiControls(0.5, -10 * DEG, 10 * DEG, 20 * DEG, 20 * DEG)
    # 30° + 10° of wedge on 5° + 15° of edge: both attacks shrink by 20/40
    cmd = SkiControls(0.5, -30 * DEG, 10 * DEG, 5 * DEG, 15 * DEG)
    out, broken = leg_geometry(hold_controls(cmd, held, p, FloatMath), p, FloatMath)
    assert broken
    assert out.gamma_left == pytest.approx(-15 * DEG) and out.gamma_right == pytest.approx(5 * DEG)
    assert (out.psi_left, out.psi_right) == (5 * DEG, 15 * DEG)
    # flat skis: the attacks stop at the 3° floor, and both edges rise to 3°
    cmd = SkiControls(0.5, -20 * DEG, 20 * DEG, 0.0, 0.0)
    out, broken = leg_geometry(hold_controls(cmd, held, p, FloatMath), p, FloatMath)
    assert broken and out.gamma_right == out.psi_left == out.psi_right == pytest.approx(3 * DEG)
    assert not breaks_leg_geometry(out, tol=1e-12)
    ok = SkiControls(0.5, -10 * DEG, 10 * DEG, 10 * DEG, 10 * DEG)
    assert leg_geometry(ok, p, FloatMath) == (ok, False)


def _phys(v: float, beta_dot: float) -> Physical:
    return Physical(0.0, v, 0.0, 0.0, 0.0, beta_dot)


def test_validity_counts_each_skis_own_yaw_and_the_cutting_floor():
    p = make_task_params(task_version="v2")
    c = SkiControls(0.5, -10 * DEG, 10 * DEG, 20 * DEG, 20 * DEG)
    terms = ski_terms(c)
    mu = force_coefficients(terms)[0]
    v = 3.0
    # no path rotation, the right ski swings at 3 rad/s: its tail slips the other way
    out = ski_yaw_validity(_phys(v, 0.0), terms, mu, 0.0, 3.0, p, FloatMath)
    a = 3.0 * 0.5 * p.ski_length
    share = 0.5 * (1.0 - v * math.sin(10 * DEG) / a)
    assert out.reversed_slip == pytest.approx(0.5 * share)  # half the cutting force
    assert out.reversed_slip_path == 0.0 and out.valid_radius and out.valid_cutting
    assert out.valid_slip == (out.reversed_slip <= p.max_reversed_slip)
    assert out.valid == (out.valid_radius and out.valid_slip and out.valid_cutting)
    # a skier turning at ω with skis whose attack turns back at −ω: the skis do not yaw
    out = ski_yaw_validity(_phys(v, 1.0), terms, mu, -1.0, -1.0, p, FloatMath)
    assert out.reversed_slip == 0.0 < out.reversed_slip_path
    # the same step on the path measure alone is v1's
    p1 = make_task_params(task_version="v1")
    from wedge_env.task import validity

    assert out.reversed_slip_path == validity(_phys(v, 1.0), terms, p1, FloatMath).reversed_slip
    # below the cutting floor: invalid, whatever the slip
    out = ski_yaw_validity(_phys(v, 0.0), terms, 0.9 * p.min_cutting_mu, 0.0, 0.0, p, FloatMath)
    assert not out.valid_cutting and not out.valid and out.valid_slip and out.valid_radius
    out = ski_yaw_validity(_phys(v, 0.0), terms, mu, 0.0, 0.0, p, FloatMath)
    assert out.valid


@pytest.mark.parametrize("half_wedge_deg", [5.0, 10.0, 25.0])
def test_balance_tilt_of_a_symmetric_braking_wedge_is_atan_mu(half_wedge_deg):
    g = half_wedge_deg * DEG
    c = SkiControls(0.5, -g, g, 40 * DEG, 40 * DEG)
    mu = math.sin(g) * math.tan(40 * DEG)  # Eq. (37) with A_N = 1/2 on both skis
    trig = (math.sin(0.1), math.cos(0.1))
    for max_lean_deg, expect_scale in ((80.0, 1.0), (10.0, math.tan(10 * DEG) / mu)):
        p = make_task_params(task_version="v2", max_lean_deg=max_lean_deg)
        _, mu_eff, turn, scale, _ = balance(c, 0.0, 0.1, trig, p, FloatMath)
        assert turn == pytest.approx(0.0, abs=1e-15)
        assert scale == pytest.approx(min(1.0, expect_scale))
        assert math.atan(mu_eff) == pytest.approx(min(math.atan(mu), max_lean_deg * DEG))
    # v1 reads 0° of lean for the same wedge: it never releases it
    p1 = make_task_params(task_version="v1", max_lean_deg=10.0)
    assert balance(c, 0.0, 0.1, trig, p1, FloatMath)[3] == 1.0


def test_lean_reports_the_full_tilt_and_its_fore_aft_part():
    env = gym.make(wedge_env.ENV_ID)
    env.reset(seed=0)
    info = env.step(env.action_space.sample())[4]
    t = math.tan(info["lean"])
    assert info["lean_fore_aft"] == pytest.approx(math.atan(info["mu_eff"]))
    assert t >= math.tan(info["lean_fore_aft"]) - 1e-12
    assert info["lean"] <= env.unwrapped.params.max_lean + 1e-12


@pytest.mark.parametrize("beta_sign", [-1.0, 1.0])
def test_the_v2_reset_stance_is_balanced_on_every_slope(beta_sign):
    slopes = np.linspace(0.5, 45.0, 46)
    p = make_task_params(task_version="v2")
    beta0 = beta_sign * 0.9999 * p.target_amplitude
    for version, expect in (("v2", True), ("v1", False)):
        params = make_task_params(task_version=version)
        state = reset_state(
            params,
            {"slope_deg": slopes, "initial_beta_deg": np.degrees(beta0) + 0 * slopes},
            np.random.default_rng(0),
            n=len(slopes),
        )
        out = task_step(state, state.prev_action, params)
        balanced = np.abs(out.state.phys.beta_dot) < 1e-9
        assert balanced.all() == expect, (version, slopes[~balanced])
        assert not breaks_leg_geometry(state.controls).any()


def test_the_v2_observation_is_scaled_exactly():
    p2 = make_task_params(task_version="v2", slope_deg=(4.0, 12.0))
    p1 = make_task_params(task_version="v1", slope_deg=(4.0, 12.0))
    state = reset_state(p2, None, np.random.default_rng(3), n=64)
    policy = TextbookPolicy(p2)
    for _ in range(50):
        state = task_step(
            state, policy.predict(observe(state, *observation_bounds(p2), "v2"))[0].T, p2
        ).state
    scaled = observe(state, *observation_bounds(p2), "v2")
    physical = observe(state, *observation_bounds(p1), "v1")
    np.testing.assert_array_equal(physical_obs(scaled, p2), physical)
    # every entry of real skiing of order one, the task entries spread
    assert np.abs(scaled).max() < 2.5 and np.abs(physical).max() > 4.0
    low, high = observation_bounds(p2)
    assert (scaled >= low).all() and (scaled <= high).all()
    env = gym.make(wedge_env.ENV_ID)
    assert env.observation_space.low.tolist() == low.tolist()
    assert (
        TextbookPolicy(p2).predict(scaled)[0].tolist()
        == TextbookPolicy(p1).predict(physical)[0].tolist()
    )


def test_range_obs_maps_the_distributions_ranges_onto_minus_one_to_one():
    """range_obs: the task entries at the ends and the centre of the distribution's ranges
    (wedge_env.grid.RANGES) are observed as −1, 1 and 0; β* (held at β_m) as 0."""
    env = gym.make(wedge_env.DISTRIBUTION_ID, range_obs=True)
    index = {name: i for i, name in enumerate(RANGE_OBS)}
    for slope, speed, length, expect in [(6.0, 2.5, 4.0, -1.0), (10.0, 3.5, 5.0, 1.0),
                                          (8.0, 3.0, 4.5, 0.0)]:  # fmt: skip
        options = {"slope_deg": slope, "target_speed": speed, "target_turn_length": length,
                   "initial_speed": speed}  # fmt: skip
        obs, _ = env.reset(seed=0, options=options)
        for name in ("slope", "target_turn_length", "speed"):
            assert obs[index[name]] == pytest.approx(expect, abs=1e-6), name
        assert obs[index["target_amplitude"]] == pytest.approx(0.0, abs=1e-6)
        assert obs[index["speed_error"]] == pytest.approx(0.0, abs=1e-6)
        assert env.observation_space.contains(obs)
    with pytest.raises(ValueError, match="range_obs=True needs a version with a scaled"):
        gym.make("WedgeTurn-v1", range_obs=True)


def test_range_obs_is_v2_seen_through_another_map():
    """The same actions give the same rewards, ends and infos with and without range_obs;
    the observations agree in physical units to float32 rounding, their bounds are the
    mapped physical bounds, and the textbooks (reading physical values) act alike."""
    plain = gym.make_vec(wedge_env.DISTRIBUTION_ID, num_envs=8)
    ranged = gym.make_vec(wedge_env.DISTRIBUTION_ID, num_envs=8, range_obs=True)
    p1, p2 = plain.params, ranged.params
    spread = np.array([v[1] for v in RANGE_OBS.values()])
    centre = np.array([v[0] for v in RANGE_OBS.values()])
    low, high = observation_bounds(p1)
    phys_low, phys_high = physical_obs(low, p1), physical_obs(high, p1)
    np.testing.assert_allclose(ranged.single_observation_space.low, (phys_low - centre) / spread,
                               rtol=1e-6)  # fmt: skip
    np.testing.assert_allclose(ranged.single_observation_space.high,
                               (phys_high - centre) / spread, rtol=1e-6)  # fmt: skip
    o1, _ = plain.reset(seed=4)
    o2, _ = ranged.reset(seed=4)
    policy = FittedTextbookPolicy(p1)
    rng = np.random.default_rng(0)
    for t in range(400):
        a1 = policy.predict(o1)[0]
        np.testing.assert_allclose(FittedTextbookPolicy(p2).predict(o2)[0], a1, atol=1e-4)
        action = a1 if t % 2 else rng.uniform(-1, 1, a1.shape).astype(np.float32)
        o1, r1, te1, tr1, i1 = plain.step(action)
        o2, r2, te2, tr2, i2 = ranged.step(action)
        assert r1.tolist() == r2.tolist() and te1.tolist() == te2.tolist()
        assert tr1.tolist() == tr2.tolist() and i1["valid"].tolist() == i2["valid"].tolist()
        np.testing.assert_allclose(physical_obs(o2, p2), physical_obs(o1, p1), rtol=1e-6,
                                   atol=1e-6 * spread.max())  # fmt: skip
        assert np.allclose(obs_entry(o2, "slope", p2), obs_entry(o1, "slope", p1), atol=1e-7)
    # the task entries spread over [-1, 1], every entry of real skiing of order one
    assert np.abs(o2[:, [8, 9]]).max() <= 1.0 + 1e-6


def test_paper_mode_keeps_to_the_geometry_by_construction():
    """Ψ_m = κγ_w with κ = 1.67 ≥ (γ_w + γ_min)/γ_w: random shares never cross the tips."""
    env = gym.make_vec(wedge_env.ENV_ID, num_envs=8, action_mode="paper")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        info = env.step(rng.uniform(-1, 1, (8, 3)).astype(np.float32))[4]
        assert not info["geometry_projected"].any()
    p = env.params
    assert p.leg_angle >= p.wedge + p.min_attack
