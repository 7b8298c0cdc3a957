"""WedgeTurn-v0 stays reproducible: its trajectories equal, bit for bit, those recorded with
the v0 release code (commit 80b8c36, before v1), in tests/data/v0_golden.json."""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wedge_env  # noqa: F401

GOLDEN = json.loads((Path(__file__).parent.parent / "data" / "v0_golden.json").read_text())


V0_INFO = ("speed", "beta", "x", "y", "mu_eff", "turns_completed")


def trajectory(
    kwargs: dict,
    seed: int,
    steps: int = 400,
    env_id: str = "WedgeTurn-v0",
    info_keys: tuple[str, ...] = V0_INFO,
) -> dict:
    """Seeded Gaussian actions through ``env_id``, with resets; what the golden files hash."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # "v0 is out of date"
        env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    rows, rewards, infos = [obs.astype(float)], [], []
    for _ in range(steps):
        a = np.clip(rng.normal(0.0, 0.5, env.action_space.shape), -1, 1).astype(np.float32)
        obs, r, te, tr, info = env.step(a)
        rows.append(obs.astype(float))
        rewards.append(r)
        infos.append([float(info[k]) for k in info_keys])
        if te or tr:
            obs, _ = env.reset()
            rows.append(obs.astype(float))
    return {
        "obs": np.array(rows),
        "rewards": np.array(rewards, dtype=float),
        "info": np.array(infos, dtype=float),
    }


@pytest.fixture
def libm_float_math(monkeypatch):
    """The scalar env's tan, arctan and exp as the golden files were recorded: libm's
    (wedge_env.physics.LIBM).  Since 0.7.0 FloatMath calls NumPy's ufuncs, which on an
    AVX-512 NumPy differ from libm by an ulp on a few inputs (so that the scalar env agrees
    with the vector env there); the recorded trajectories pin the task code, not the
    machine's transcendental functions."""
    from wedge_env.physics import LIBM, FloatMath

    for name, fn in LIBM.items():
        monkeypatch.setattr(FloatMath, name, staticmethod(fn))


def digest(traj: dict) -> str:
    h = hashlib.sha256()
    for key in ("obs", "rewards", "info"):
        h.update(np.ascontiguousarray(traj[key], dtype=np.float64).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("case", GOLDEN, ids=lambda c: json.dumps(c["kwargs"]))
def test_v0_trajectories_are_bit_identical(case, libm_float_math):
    traj = trajectory(case["kwargs"], case["seed"])
    assert traj["rewards"].sum() == case["reward_sum"]
    np.testing.assert_array_equal(traj["obs"][-1], case["last_obs"])
    assert digest(traj) == case["sha256"]


def test_v0_keeps_its_spaces_and_reward_names():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        env = gym.make("WedgeTurn-v0")
    assert env.observation_space.shape == (9,)
    env.reset(seed=0)
    info = env.step(np.zeros(5, np.float32))[4]
    assert "reward_amplitude" in info and "reward_turn" not in info and "valid" not in info
