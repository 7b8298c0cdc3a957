"""WedgeTurn-v1 stays reproducible: its trajectories equal, bit for bit, those recorded with
the v1 code before WedgeTurn-v2 (commit b503a72), in tests/data/v1_golden.json.

Regenerate (only on purpose, from the code the file must pin)::

    .venv/bin/python tests/env/test_v1_golden.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.env.test_v0_legacy import digest, libm_float_math  # noqa: F401 (a fixture)
from tests.env.test_v0_legacy import trajectory as v0_trajectory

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


def trajectory(kwargs: dict, seed: int) -> dict:
    return v0_trajectory(kwargs, seed, env_id="WedgeTurn-v1", info_keys=INFO_KEYS)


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


@pytest.mark.usefixtures("libm_float_math")
@pytest.mark.parametrize("case", GOLDEN, ids=lambda c: json.dumps(c["kwargs"]))
def test_v1_trajectories_are_bit_identical(case):
    traj = trajectory(_kwargs(case), case["seed"])
    assert traj["rewards"].sum() == case["reward_sum"]
    np.testing.assert_array_equal(traj["obs"][-1], case["last_obs"])
    assert digest(traj) == case["sha256"]


def test_the_golden_file_covers_every_case():
    assert len(GOLDEN) == len(CASES)


if __name__ == "__main__":
    from wedge_env.physics import LIBM, FloatMath

    for _name, _fn in LIBM.items():  # as libm_float_math: what the file records
        setattr(FloatMath, _name, staticmethod(_fn))
    PATH.write_text(json.dumps(_record(), indent=1) + "\n")
