"""The gymnax-API JAX env (wedge_env.jax_env): jit + vmap, same-step autoreset, the NumPy
env's first steps, and a short rejax PPO run."""

from __future__ import annotations

import numpy as np
import pytest

jax = pytest.importorskip("jax", reason="JAX is optional: pip install 'wedge-env[jax]'")
pytest.importorskip("gymnax", reason="the JAX env needs gymnax: pip install 'wedge-env[jax]'")
jnp = jax.numpy

from gymnasium.vector import AutoresetMode  # noqa: E402

from wedge_env.jax_env import EnvState, WedgeTurnJax  # noqa: E402
from wedge_env.task import REWARD_COMPONENTS, tree_map  # noqa: E402
from wedge_env.vector import WedgeTurnVectorEnv  # noqa: E402

RANGES = {"slope_deg": (8.0, 20.0), "target_speed": (2.0, 5.0), "target_turn_length": (3.0, 8.0)}


@pytest.fixture(scope="module")
def env() -> WedgeTurnJax:
    return WedgeTurnJax(**RANGES)


@pytest.fixture(scope="module")
def vstep(env: WedgeTurnJax):
    return jax.jit(jax.vmap(env.step, in_axes=(0, 0, 0, None)))


def test_spaces_and_params(env: WedgeTurnJax) -> None:
    vec = WedgeTurnVectorEnv(num_envs=1, **RANGES)
    params = env.default_params
    assert params.slope == pytest.approx((np.radians(8.0), np.radians(20.0)))
    assert (
        params.target_amplitude[0] == params.target_amplitude[1] == env.task_params.target_amplitude
    )
    assert params.initial_beta is None and params.max_steps_in_episode == 1500
    obs_space, act_space = env.observation_space(params), env.action_space(params)
    np.testing.assert_array_equal(obs_space.low, vec.single_observation_space.low)
    np.testing.assert_array_equal(obs_space.high, vec.single_observation_space.high)
    assert act_space.shape == (5,) and act_space.dtype == jnp.float32
    assert float(act_space.low) == -1.0 and float(act_space.high) == 1.0


def test_reset_draws_within_the_ranges(env: WedgeTurnJax) -> None:
    params = env.default_params
    keys = jax.random.split(jax.random.PRNGKey(0), 512)
    obs, state = jax.jit(jax.vmap(env.reset, in_axes=(0, None)))(keys, params)
    assert obs.shape == (512, 16) and obs.dtype == jnp.float32
    ep = state.task.episode
    for name in ("slope", "target_speed", "target_turn_length"):
        lo, hi = getattr(params, name)
        values = np.asarray(getattr(ep, name))
        assert values.min() >= np.float32(lo) and values.max() <= np.float32(hi)
        assert values.std() > 0.1 * (hi - lo)  # drawn per env, not one value for all
    beta, amp = np.asarray(state.task.phys.beta), np.asarray(ep.target_amplitude)
    assert np.all(np.abs(beta) <= amp) and (beta > 0).any() and (beta < 0).any()
    assert np.all(np.asarray(state.time) == 0)
    assert obs_ok(env, obs)


def obs_ok(env: WedgeTurnJax, obs) -> bool:
    space = env.observation_space(env.default_params)
    return bool(jnp.all(jax.vmap(space.contains)(obs)))


def test_jit_vmap_steps_and_same_step_autoreset(env: WedgeTurnJax, vstep) -> None:
    """Random actions under jit + vmap: terminations and the time limit end episodes, and
    gymnax's step puts the new episode's first state in their place."""
    params = env.default_params.replace(max_steps_in_episode=150)
    n = 64
    key = jax.random.PRNGKey(1)
    obs, state = jax.vmap(env.reset, in_axes=(0, None))(jax.random.split(key, n), params)
    terminated = truncated = 0
    expected = np.zeros(n, dtype=np.int64)
    for _ in range(400):
        expected_before = expected
        key, k_act, k_step = jax.random.split(key, 3)
        action = jax.random.uniform(k_act, (n, 5), minval=-1.5, maxval=1.5)  # clipped
        obs, state, reward, done, info = vstep(jax.random.split(k_step, n), state, action, params)
        assert reward.shape == (n,) and reward.dtype == jnp.float32 and done.dtype == jnp.bool_
        done, term = np.asarray(done), np.asarray(info["terminated"])
        expected = np.where(done, 0, expected + 1)  # reset within the step
        np.testing.assert_array_equal(np.asarray(state.time), expected)
        np.testing.assert_array_equal(np.asarray(done), term | (expected_before + 1 >= 150))
        np.testing.assert_array_equal(np.asarray(state.task.phys.t)[done], 0.0)
        np.testing.assert_array_equal(np.asarray(info["discount"])[term], 0.0)
        assert np.all(np.asarray(info["reason"])[term] > 0)
        total = sum(np.asarray(info[f"reward_{k}"]) for k in REWARD_COMPONENTS["v1"])
        np.testing.assert_allclose(total, np.asarray(reward), rtol=1e-5, atol=1e-5)
        terminated += int(term.sum())
        truncated += int((np.asarray(info["truncated"]) & ~term).sum())
        assert obs_ok(env, obs)
    assert terminated > 0 and truncated > 0


def _from_numpy(task_state) -> EnvState:
    """A vmappable EnvState of a NumPy batch: (N,) leaves, prev_action (k, N) -> (N, k)."""
    task = tree_map(lambda x: jnp.asarray(x.T if np.ndim(x) == 2 else x, jnp.float32), task_state)
    return EnvState(task=task, time=jnp.zeros(len(task_state.phys.v), jnp.int32))


def test_first_steps_equal_the_numpy_env(env: WedgeTurnJax, vstep) -> None:
    """From the NumPy vector env's reset state, the JAX env's observations and rewards follow
    the NumPy env's to float32 round-off over its first 25 steps."""
    n = 32
    vec = WedgeTurnVectorEnv(num_envs=n, autoreset_mode=AutoresetMode.SAME_STEP, **RANGES)
    np_obs, _ = vec.reset(seed=3)
    state = _from_numpy(vec.state)
    params = env.default_params
    rng = np.random.default_rng(4)
    running = np.ones(n, dtype=bool)
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    np.testing.assert_allclose(np.asarray(env.get_obs(state)), np_obs, rtol=1e-6, atol=1e-6)
    compared = 0
    for _ in range(25):
        action = rng.uniform(-0.3, 0.3, (n, 5)).astype(np.float32)
        np_obs, np_reward, term, _, _ = vec.step(action)
        obs, state, reward, done, _ = vstep(keys, state, jnp.asarray(action), params)
        np.testing.assert_array_equal(np.asarray(done)[running], term[running])
        running &= ~term
        tol = {"rtol": 1e-4, "atol": 1e-4}
        np.testing.assert_allclose(np.asarray(obs)[running], np_obs[running], **tol)
        np.testing.assert_allclose(np.asarray(reward)[running], np_reward[running], **tol)
        compared += int(running.sum())
    assert compared > 20 * n


def test_rejax_ppo_trains(env: WedgeTurnJax) -> None:
    """rejax's PPO runs the env unmodified: a 4,096-step run compiles, trains and moves the
    actor's weights (all finite)."""
    rejax = pytest.importorskip("rejax", reason="rejax is optional: pip install 'wedge-env[jax]'")
    params = env.default_params.replace(max_steps_in_episode=200)
    algo = rejax.PPO.create(
        env=env,
        env_params=params,
        total_timesteps=4096,
        eval_freq=4096,
        skip_initial_evaluation=True,
        num_envs=16,
        num_steps=64,
        num_minibatches=4,
        num_epochs=2,
        normalize_observations=True,
    )
    key = jax.random.PRNGKey(0)
    before = algo.init_state(key)
    trained, _ = jax.jit(algo.train)(key)
    leaves = jax.tree.leaves(trained.actor_ts.params)
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in leaves)
    moved = [
        float(jnp.max(jnp.abs(a - b)))
        for a, b in zip(leaves, jax.tree.leaves(before.actor_ts.params), strict=True)
    ]
    assert max(moved) > 0.0
    action = algo.make_act(trained)(env.reset(key, params)[0], key)
    assert action.shape == (5,) and bool(jnp.all(jnp.isfinite(action)))


def test_a_fixed_initial_beta_is_kept_without_an_env_param() -> None:
    env = WedgeTurnJax(initial_beta_deg=10.0)
    beta = np.radians(10.0)
    assert env.default_params.initial_beta == pytest.approx((beta, beta))
    for params in (env.default_params, env.default_params.replace(initial_beta=None)):
        _, state = jax.jit(env.reset)(jax.random.PRNGKey(0), params)
        assert float(state.task.phys.beta) == pytest.approx(beta, rel=1e-6)
