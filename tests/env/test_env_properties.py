"""Property test: random and extreme actions under random v1 kwargs (limits, rates,
validity, turn size, dt) and random reset options never produce an observation outside
the space, a non-finite or out-of-bound reward, or a non-finite info (>= 10^5 steps)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wedge_env.env import WedgeTurnEnv

STEPS_PER_EXAMPLE = 2000
EXAMPLES = 50  # 50 x 2000 = 10^5 steps

kwargs = st.fixed_dictionaries(
    {},
    optional={
        "max_lean_deg": st.floats(1.5, 80.0),
        "max_load_rate": st.one_of(st.floats(0.01, 1e3), st.just(float("inf"))),
        "max_attack_rate_deg": st.one_of(st.floats(0.1, 1e4), st.just(float("inf"))),
        "max_edge_rate_deg": st.one_of(st.floats(0.1, 1e4), st.just(float("inf"))),
        "min_attack_deg": st.floats(0.0, 10.0),
        "ski_length": st.floats(0.51, 2.5),
        "max_reversed_slip": st.floats(0.0, 0.5),
        "dt": st.floats(0.001, 0.1),
        "n_substeps": st.integers(1, 4),
        "target_turn_length": st.floats(1.01, 30.0),
        "stop_speed": st.floats(0.01, 1.0),
    },
)

options = st.fixed_dictionaries(
    {},
    optional={
        "slope_deg": st.floats(0.5, 45.0),
        "target_speed": st.floats(0.5, 10.0),
        "initial_speed": st.floats(0.31, 15.0),
        "initial_beta_deg": st.floats(-89.9, 89.9),
        "target_amplitude_deg": st.floats(1.0, 85.0),
        "target_turn_length": st.floats(1.01, 30.0),
    },
)


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    mode=st.sampled_from(["physical", "paper"]),
    seed=st.integers(0, 2**31 - 1),
    kw=kwargs,
    opts=options,
    style=st.sampled_from(["uniform", "corners", "wild", "sticky"]),
)
def test_random_and_extreme_actions_stay_finite_and_in_space(mode, seed, kw, opts, style):
    env = WedgeTurnEnv(action_mode=mode, **kw)
    if opts.get("initial_speed", 3.0) <= env.params.stop_speed:  # the range is open there
        opts = {**opts, "initial_speed": 1.01 * env.params.stop_speed}
    w = env.params.reward
    # One step pays at most: speed w·dt, progress w (Φ ∈ [0, 1]), the turn terms, and costs
    # at most smoothness 4w, validity w·dt and termination.
    bound = (w.speed + w.validity) * env.params.dt + w.progress + w.turn + w.symmetry
    bound += 4 * w.smoothness + w.termination
    rng = np.random.default_rng(seed)
    k = env.action_space.shape[0]
    obs, _ = env.reset(seed=seed, options=opts)
    assert env.observation_space.contains(obs)
    steps = 0
    action = np.zeros(k, dtype=np.float32)
    while steps < STEPS_PER_EXAMPLE:
        if style == "uniform":
            action = rng.uniform(-1, 1, k)
        elif style == "corners":
            action = rng.choice([-1.0, 1.0], k)
        elif style == "wild":
            action = rng.uniform(-1e6, 1e6, k) * (rng.random(k) < 0.5)
        elif rng.random() < 0.05:  # sticky: hold an extreme action for a while
            action = rng.choice([-1.0, 0.0, 1.0], k)
        obs, reward, terminated, truncated, info = env.step(np.asarray(action, np.float32))
        steps += 1
        assert env.observation_space.contains(obs), (obs, info)
        assert np.isfinite(reward) and abs(reward) <= bound + 1e-9, (reward, info)
        finite = [k for k, v in info.items() if isinstance(v, float) and k != "turn_radius"]
        assert all(np.isfinite(info[k]) for k in finite), info
        assert isinstance(info["valid"], bool) and 0.0 <= info["reversed_slip"] <= 0.5 + 1e-12
        if terminated or truncated:
            obs, _ = env.reset(options=opts)
            assert env.observation_space.contains(obs)
