"""The task code traced by JAX (xp = jax.numpy) against the NumPy task code, step by step.

Both run the same functions (:func:`task_step`, :func:`observe`); only the namespace that
:func:`~wedge_env.physics.array_namespace` picks differs.  NumPy drives the episodes: its
actions (random, or the textbook policy on the NumPy observation), its resets (termination,
or a time limit) and its fresh reset states are fed to JAX as well, so that the two runs see
the same inputs and any difference is the arithmetic's.

Errors are relative to max(|NumPy value|, 1): the state is in SI units (m, m/s, rad, s)
of order 1, and a pure relative error is undefined where a value crosses 0.
"""

from __future__ import annotations

import numpy as np
import pytest

jax = pytest.importorskip("jax", reason="JAX is optional: pip install 'wedge-env[jax]'")
jnp = jax.numpy

from wedge_env.agents import TextbookPolicy  # noqa: E402
from wedge_env.task import (  # noqa: E402
    make_task_params,
    obs_mode,
    observation_bounds,
    observe,
    reset_state,
    task_step,
    tree_map,
)

#: Task ranges drawn per episode, so that slopes, speeds and turn sizes vary across resets.
RANGES = {
    "slope_deg": (8.0, 20.0),
    "target_speed": (2.0, 5.0),
    "target_amplitude_deg": (25.0, 55.0),
    "target_turn_length": (3.0, 8.0),
}
#: The tolerance of the float64 parity (the issue's figure).
F64_TOL = 1e-12
#: The tolerance of one float32 step from the same (rounded) state, relative as above:
#: float32 carries 6e-8 relative; one step (RK4, dβ/dt = gF/V, the reward) loses up to ~60
#: ulps (measured: 8e-7 in state and reward, 3e-6 in the observation's dβ/dt).
F32_TOL = 1e-5


def _errors(jax_tree, np_tree) -> float:
    """max |JAX − NumPy| / max(|NumPy|, 1) over every leaf of two trees."""
    worst = 0.0
    for a, b in zip(jax.tree.leaves(jax_tree), jax.tree.leaves(np_tree), strict=True):
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        worst = max(worst, float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0))))
    return worst


def _jax_functions(params, low, high):
    def step(state, action):
        out = task_step(state, action, params)
        obs = observe(out.state, low, high, obs_mode(params))
        return out.state, out.reward, out.reason, out.turn_done, obs

    def merge(fresh, state, reset):
        return tree_map(lambda f, s: jnp.where(reset, f, s), fresh, state)

    return jax.jit(step), jax.jit(merge)


def _drive(version: str, n: int, steps: int, time_limit: int, dtype, resync: bool, **extra):
    """Run NumPy and JAX side by side; returns (worst state/reward error, worst obs error,
    counts).  Envs [0, n/2) act at random, [n/2, n) with the textbook policy.
    ``resync`` restarts JAX from the NumPy state (cast to ``dtype``) at every step."""
    params = make_task_params(task_version=version, **RANGES, **extra)
    low, high = observation_bounds(params)
    mode = obs_mode(params)
    step, merge = _jax_functions(params, low, high)
    rng, act_rng = np.random.default_rng(5), np.random.default_rng(6)
    policy = TextbookPolicy(params, beta_m_deg=None)
    cast = lambda s: tree_map(lambda x: jnp.asarray(x, dtype), s)  # noqa: E731
    state = reset_state(params, None, rng, n)
    jstate = cast(state)
    obs = observe(state, low, high, mode)
    age = np.zeros(n, dtype=np.int64)
    worst, worst_obs = 0.0, 0.0
    counts = {"turns": 0, "terminations": 0, "truncations": 0, "mismatched": 0}
    half = n // 2
    for _ in range(steps):
        action = np.empty((params.action_dim, n))
        action[:, :half] = act_rng.uniform(-1.0, 1.0, (params.action_dim, half))
        action[:, half:] = policy.predict(obs[half:])[0].T.astype(np.float64)
        with np.errstate(all="ignore"):
            out = task_step(state, action, params)
        if resync:
            jstate = cast(state)
        jnew, jreward, jreason, jdone, jobs = step(jstate, jnp.asarray(action, dtype))
        same = (np.asarray(jreason) == out.reason) & (np.asarray(jdone) == out.turn_done)
        counts["mismatched"] += int(np.sum(~same))
        if same.all():
            worst = max(worst, _errors((jnew, jreward), (out.state, out.reward)))
            obs_now = observe(out.state, low, high, mode)
            worst_obs = max(worst_obs, _errors(jobs, obs_now))
        counts["turns"] += int(np.sum(out.turn_done))
        age += 1
        terminated, truncated = out.reason > 0, age >= time_limit
        counts["terminations"] += int(np.sum(terminated))
        counts["truncations"] += int(np.sum(truncated & ~terminated))
        reset = terminated | truncated
        state, jstate = out.state, jnew
        if reset.any():  # same-step autoreset of the finished envs, with NumPy's draws
            fresh = reset_state(params, None, rng, n)
            state = tree_map(lambda f, s, r=reset: np.where(r, f, s), fresh, state)
            jstate = merge(cast(fresh), jstate, jnp.asarray(reset))
            age[reset] = 0
        obs = observe(state, low, high, mode)
    return worst, worst_obs, counts


@pytest.mark.parametrize(
    ("version", "n", "steps", "time_limit"),
    [("v2", 64, 1600, 500), ("v1", 64, 1600, 500), ("v0", 32, 600, 200)],
)
def test_float64_matches_numpy(version: str, n: int, steps: int, time_limit: int) -> None:
    """≥ 10⁵ v1 steps (64 envs × 1,600) with turns, terminations and autoresets: the JAX
    float64 trajectory (never re-synced) stays within 1e-12 of NumPy's."""
    with jax.enable_x64(True):
        worst, worst_obs, counts = _drive(version, n, steps, time_limit, jnp.float64, False)
    print(version, f"state/reward {worst:.2e}, obs {worst_obs:.2e}", counts)
    assert counts["mismatched"] == 0
    assert counts["turns"] > n and counts["terminations"] > 10
    assert counts["truncations"] > 0
    assert worst <= F64_TOL
    # float32 observations of float64 values that agree to 1e-12: at most one rounding apart
    assert worst_obs <= 1.2e-7


def test_float64_matches_numpy_with_range_obs() -> None:
    """The range_obs map (an affine one, with centres) traced by JAX: within one float32
    rounding of NumPy's observation (in the mapped unit, where a value is of order one)."""
    with jax.enable_x64(True):
        worst, worst_obs, counts = _drive("v2", 16, 400, 200, jnp.float64, False, range_obs=True)
    assert counts["mismatched"] == 0 and counts["turns"] > 16
    assert worst <= F64_TOL
    assert worst_obs <= 1.2e-7


@pytest.mark.parametrize("version", ["v2", "v1"])
def test_float32_step_tolerance(version: str) -> None:
    """One float32 JAX step from the NumPy state (rounded to float32) is within F32_TOL of
    the float64 NumPy step; steps where a threshold decision (termination, turn end) differs
    by the rounding are rare and excluded from the error."""
    worst, worst_obs, counts = _drive(version, 64, 400, 300, jnp.float32, resync=True)
    print(f"float32 state/reward {worst:.2e}, obs {worst_obs:.2e}", counts)
    assert counts["turns"] > 0 and counts["terminations"] > 0
    assert counts["mismatched"] <= 1e-3 * 64 * 400
    assert worst <= F32_TOL
    assert worst_obs <= F32_TOL


def test_importing_wedge_env_does_not_import_jax() -> None:
    """JAX stays optional: wedge_env (and its task and physics) never import it."""
    import subprocess
    import sys

    code = "import sys, wedge_env, wedge_env.task, wedge_env.vector; print('jax' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.stdout.strip() == "False", result.stderr
