"""Property test: random and extreme actions under random reset options never produce an
observation outside the space or a non-finite reward (>= 10^5 steps in all)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wedge_env.env import WedgeTurnEnv

STEPS_PER_EXAMPLE = 2000
EXAMPLES = 50  # 50 x 2000 = 10^5 steps

ENVS = {mode: WedgeTurnEnv(action_mode=mode) for mode in ("physical", "paper")}

options = st.fixed_dictionaries(
    {},
    optional={
        "slope_deg": st.floats(0.5, 45.0),
        "target_speed": st.floats(0.5, 10.0),
        "initial_speed": st.floats(0.31, 15.0),
        "initial_beta_deg": st.floats(-89.9, 89.9),
        "target_amplitude_deg": st.floats(1.0, 85.0),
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
    opts=options,
    style=st.sampled_from(["uniform", "corners", "wild", "sticky"]),
)
def test_random_and_extreme_actions_stay_finite_and_in_space(mode, seed, opts, style):
    env = ENVS[mode]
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
        assert np.isfinite(reward)
        assert all(np.isfinite(v) for v in info.values() if isinstance(v, float))
        if terminated or truncated:
            obs, _ = env.reset(options=opts)
            assert env.observation_space.contains(obs)
