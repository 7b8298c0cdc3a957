"""WedgeTurn-v1 stays reproducible: its trajectories equal, bit for bit, those recorded with
the v1 code before WedgeTurn-v2 (commit b503a72), in tests/data/v1_golden.json.

Regenerate (only on purpose, from the code the file must pin)::

    .venv/bin/python tests/env/test_v1_golden.py
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wedge_env  # noqa: F401

PATH = Path(__file__).parent.parent / "data" / "v1_golden.json"
INFO_KEYS = (
    "speed", "beta", "x", "y", "mu_eff", "turns_completed", "lean", "balance_scale",
    "turn_radius", "reversed_slip", "valid", "psi_left", "psi_right", "gamma_left",
)  # fmt: skip
CASES = [
    ({}, 0),
    ({"action_mode": "paper"}, 1),
    ({"slope_deg": 20.0, "n_substeps": 2}, 2),
    ({"slope_deg": 30.0, "initial_beta_deg": -35.0}, 3),
    ({"slope_deg": (5.0, 12.0), "target_speed": (2.5, 3.5), "max_lean_deg": 20.0}, 4),
]


def trajectory(kwargs: dict, seed: int, steps: int = 400) -> dict:
    """Seeded Gaussian actions through WedgeTurn-v1, with resets; what the golden file hashes."""
    env = gym.make("WedgeTurn-v1", **kwargs)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    rows, rewards, infos = [obs.astype(float)], [], []
    for _ in range(steps):
        a = np.clip(rng.normal(0.0, 0.5, env.action_space.shape), -1, 1).astype(np.float32)
        obs, r, te, tr, info = env.step(a)
        rows.append(obs.astype(float))
        rewards.append(r)
        infos.append([float(info[k]) for k in INFO_KEYS])
        if te or tr:
            obs, _ = env.reset()
            rows.append(obs.astype(float))
    return {
        "obs": np.array(rows),
        "rewards": np.array(rewards, dtype=float),
        "info": np.array(infos, dtype=float),
    }


def digest(traj: dict) -> str:
    h = hashlib.sha256()
    for key in ("obs", "rewards", "info"):
        h.update(np.ascontiguousarray(traj[key], dtype=np.float64).tobytes())
    return h.hexdigest()


def _record() -> list[dict]:
    out = []
    for kwargs, seed in CASES:
        traj = trajectory(kwargs, seed)
        out.append(
            {
                "kwargs": kwargs,
                "seed": seed,
                "reward_sum": float(traj["rewards"].sum()),
                "last_obs": traj["obs"][-1].tolist(),
                "sha256": digest(traj),
            }
        )
    return out


GOLDEN = json.loads(PATH.read_text()) if PATH.exists() else []


def _kwargs(case: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in case["kwargs"].items()}


@pytest.mark.parametrize("case", GOLDEN, ids=lambda c: json.dumps(c["kwargs"]))
def test_v1_trajectories_are_bit_identical(case):
    traj = trajectory(_kwargs(case), case["seed"])
    assert traj["rewards"].sum() == case["reward_sum"]
    np.testing.assert_array_equal(traj["obs"][-1], case["last_obs"])
    assert digest(traj) == case["sha256"]


def test_the_golden_file_covers_every_case():
    assert len(GOLDEN) == len(CASES)


if __name__ == "__main__":
    PATH.write_text(json.dumps(_record(), indent=1) + "\n")
