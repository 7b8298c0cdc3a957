"""The feasible band (wedge_env/region.py, wedge_env/feasible_region.json) and the draw of
``feasible_tasks``: the band regenerates from the fit table, lies inside the feasible set,
every draw lies in it, the scalar and native envs draw the same tasks across autoresets, the
JAX env draws inside it, and bad settings are refused with a clear message."""

from __future__ import annotations

import json
from importlib.resources import files

import gymnasium as gym
import numpy as np
import pytest

import wedge_env
from wedge_env import grid
from wedge_env.fit_table import BAND_KWARGS, feasibility, shipped_table, slope_band
from wedge_env.params import DEG
from wedge_env.region import (
    CANDIDATES,
    REGION_FILE,
    central_task,
    first_feasible,
    inside,
    shipped_region,
)
from wedge_env.task import make_task_params

BOX = tuple((lo * (DEG if k == "slope_deg" else 1.0), hi * (DEG if k == "slope_deg" else 1.0))
            for k, (lo, hi) in grid.RANGES.items())  # fmt: skip


def test_the_shipped_band_regenerates_from_the_fit_table():
    """A few nodes again from the shipped fit table (fit_map --region writes them all)."""
    r, params = shipped_region(), make_task_params(**BAND_KWARGS)
    table = shipped_table()
    fit_lows = json.loads(files("wedge_env").joinpath(REGION_FILE).read_text())["u_min_fit"]
    for i in (0, 2, len(r.slopes_deg) // 2, len(r.slopes_deg) - 1):
        band = slope_band(table, params, float(r.slopes_deg[i]))
        assert band == pytest.approx((fit_lows[i], r.u_max[i]), abs=1e-9)
    assert (r.u_min >= np.asarray(fit_lows)).all()  # raised where the fitted is not valid
    below = float(r.slopes_deg[0] - (r.slopes_deg[1] - r.slopes_deg[0]))
    assert slope_band(table, params, below) is None  # the cutting floor: no band below 5.5°


def test_the_interpolated_band_lies_inside_the_feasible_set():
    """On a lattice 5× finer than the nodes in α and of 0.002 in u, every point the band
    holds is feasible: the fit exists within the limits, keeps the leg geometry, and its
    smallest μ_eff is at least the cutting floor."""
    r, params, table = shipped_region(), make_task_params(**BAND_KWARGS), shipped_table()
    slopes = np.arange(r.slopes_deg[0], r.slopes_deg[-1] + 1e-9, 0.05)
    units = np.arange(0.3, 0.8, 0.002)
    s, u = (a.ravel() for a in np.meshgrid(slopes, units))
    held = inside(s * DEG, np.ones_like(s), u, np)
    assert held.sum() > 1000
    bad = [(a, b) for a, b in zip(s[held], u[held], strict=True)
           if feasibility(table.interpolate(float(a), float(b)), params) != "ok"]  # fmt: skip
    assert bad == []


def test_the_cutting_floor_is_a_feasibility_limit_on_v2_only():
    table = shipped_table()
    at = table.interpolate(5.0, 0.5)  # μ_eff min 0.037 < 0.04, every other limit met
    assert feasibility(at, make_task_params(task_version="v2")) == "cutting floor"
    assert feasibility(at, make_task_params(task_version="v2", min_cutting_mu=0.03)) == "ok"
    assert feasibility(at, make_task_params(task_version="v1")) == "ok"


def test_every_draw_of_the_distribution_lies_in_the_band_and_spans_it():
    venv = gym.make_vec(wedge_env.DISTRIBUTION_ID, num_envs=500,
                        vectorization_mode="vector_entry_point")  # fmt: skip
    _, info = venv.reset(seed=0)
    s, v, L = info["slope"], info["target_speed"], info["target_turn_length"]
    assert inside(s, v, L, np).all()
    for x, (lo, hi) in zip((s, v, L), BOX, strict=True):
        assert lo <= x.min() and x.max() <= hi
        assert x.min() < lo + 0.1 * (hi - lo) and x.max() > hi - 0.1 * (hi - lo)


def test_a_reset_option_fixing_the_task_bypasses_the_band():
    env = gym.make(wedge_env.DISTRIBUTION_ID)
    task = {"slope_deg": 5.0, "target_speed": 3.5, "target_turn_length": 4.0}  # infeasible
    _, info = env.reset(seed=0, options=task)
    assert info["slope"] == pytest.approx(5.0 * DEG) and info["target_speed"] == 3.5
    assert not inside(info["slope"], info["target_speed"], info["target_turn_length"], np)


@pytest.mark.parametrize("options", [None, {"target_speed": (2.5, 3.0)}])
def test_scalar_and_native_envs_draw_the_same_tasks_across_autoresets(options):
    """Short episodes (every 7 steps an autoreset) of the distribution id: the sync vector
    env of scalar envs and the native vector env agree bit for bit, tasks included."""
    n, kwargs = 4, {"max_episode_steps": 7}
    envs = [gym.make_vec(wedge_env.DISTRIBUTION_ID, num_envs=n, vectorization_mode=mode, **kwargs)
            for mode in ("sync", "vector_entry_point")]  # fmt: skip
    first = [e.reset(seed=3, options=options) for e in envs]
    np.testing.assert_array_equal(first[0][0], first[1][0])
    rng, slopes = np.random.default_rng(0), []
    for _ in range(30):
        action = rng.uniform(-1, 1, (n, 5)).astype(np.float32)
        out = [e.step(action) for e in envs]
        for a, b in zip(out[0][:4], out[1][:4], strict=True):
            np.testing.assert_array_equal(a, b)
        slopes.append(out[1][0][:, 0])
    assert len({float(x) for x in np.ravel(slopes)}) > n  # the autoresets drew new tasks


def test_the_fallback_is_the_boxs_most_central_feasible_task():
    centre = central_task(BOX)
    assert centre is not None and inside(*centre, np)
    outside = [(np.full(2, 5.0 * DEG), np.full(2, 3.5), np.full(2, 4.0))] * CANDIDATES
    inside_one = (np.array([5.0 * DEG, 7.0 * DEG]), np.array([3.5, 3.0]), np.array([4.0, 4.5]))
    candidates = [*outside[:5], inside_one, *outside[6:]]
    stacked = [np.stack([c[i] for c in candidates]) for i in range(3)]
    picked = first_feasible(*stacked, centre, np)
    np.testing.assert_array_equal(picked[0], [centre[0], 7.0 * DEG])
    np.testing.assert_array_equal(picked[1], [centre[1], 3.0])
    assert central_task(((3.0 * DEG, 4.0 * DEG), (2.5, 3.5), (4.0, 5.0))) is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"feasible_tasks": "yes"}, "feasible_tasks must be one of (False, True)"),
        ({"feasible_tasks": 1}, "feasible_tasks must be one of (False, True)"),
        ({"max_lean_deg": 30.0}, "max_lean_deg = 30.0 (the band's: 33.4)"),
        ({"task_version": "v1"}, "task_version = 'v1'"),
        ({"target_amplitude_deg": [30, 50]}, "target_amplitude_deg = [30.0, 50.0]"),
        ({"slope_deg": [3.0, 4.0]}, "slope_deg in [3°, 4°]"),
    ],
)
def test_bad_settings_of_feasible_tasks_are_refused_clearly(kwargs, message):
    with pytest.raises(ValueError) as err:
        gym.make(wedge_env.DISTRIBUTION_ID, **kwargs)
    assert message in str(err.value)


def test_a_reset_option_outside_the_bands_settings_is_refused_and_changes_nothing():
    env = gym.make(wedge_env.DISTRIBUTION_ID)
    env.reset(seed=0)
    state = env.unwrapped.np_random.bit_generator.state
    with pytest.raises(ValueError, match="reset option 'target_amplitude_deg'"):
        env.reset(options={"target_amplitude_deg": 30.0})
    assert env.unwrapped.np_random.bit_generator.state == state
    for seed in range(20):  # a range as the option: still a draw inside the band
        _, info = env.reset(seed=seed, options={"slope_deg": (6.0, 7.0)})
        assert 6.0 * DEG <= info["slope"] <= 7.0 * DEG
        assert inside(info["slope"], info["target_speed"], info["target_turn_length"], np)


def test_the_jax_env_draws_only_feasible_tasks():
    jax = pytest.importorskip("jax")
    from wedge_env.jax_env import WedgeTurnJax

    env = WedgeTurnJax(**grid.distribution_kwargs())
    params = env.default_params
    keys = jax.random.split(jax.random.PRNGKey(0), 2000)
    _, state = jax.jit(jax.vmap(lambda k: env.reset_env(k, params)))(keys)
    e = state.task.episode
    s, v, L = (np.asarray(x, dtype=np.float64) for x in (e.slope, e.target_speed,
                                                          e.target_turn_length))  # fmt: skip
    assert inside(s, v, L, np).all()
    for x, (lo, hi) in zip((s, v, L), BOX, strict=True):
        assert lo - 1e-6 <= x.min() < lo + 0.1 * (hi - lo) and hi - 0.1 * (hi - lo) < x.max()
        assert x.max() <= hi + 1e-6


def test_the_fitted_textbook_is_valid_at_the_bands_lower_end():
    """Where the band is tightest, at its lower end with the shortest turn (4 m: sharpest
    against the fixed ski length), the fitted textbook is valid on at least the band's
    goal share of a full episode's steps (v2's measure)."""
    from wedge_env.agents import builtin_policy

    r = shipped_region()
    slopes = np.array([6.0, 8.0, 10.0])
    u = np.interp(slopes, r.slopes_deg, r.u_min) + 1e-6
    length = r.limits["valid_from_length"]
    venv = gym.make_vec("WedgeTurn-v2", num_envs=3, vectorization_mode="vector_entry_point")
    policy = builtin_policy("fitted", venv.unwrapped.params)
    options = {"slope_deg": slopes, "target_speed": np.sqrt(length / u),
               "target_turn_length": np.full(3, length)}  # fmt: skip
    obs, _ = venv.reset(seed=1000, options=options)
    valid = np.zeros(3)
    for _ in range(1500):
        obs, _, terminated, _, info = venv.step(policy.predict(obs)[0])
        valid += info["valid"]
        assert not terminated.any()
    assert (valid / 1500 >= r.limits["valid_goal"]).all(), valid / 1500
