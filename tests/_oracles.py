"""Shared test oracles: batched infos compared like Gymnasium's SyncVectorEnv builds them,
and a stress policy that exercises every episode end."""

from __future__ import annotations

from typing import Any

import numpy as np

#: The native vector env and N scalar envs agree bit for bit.
ATOL = 0.0


def assert_infos_equal(expected: dict[str, Any], actual: dict[str, Any], path: str = "") -> None:
    """Batched infos agree: same keys and masks, same dtypes, values to ATOL."""
    assert set(expected) == set(actual), (path, sorted(set(expected) ^ set(actual)))
    for key, want in expected.items():
        got = actual[key]
        if isinstance(want, dict):
            assert_infos_equal(want, got, f"{path}{key}.")
            continue
        assert got.dtype == want.dtype, (path + key, want.dtype, got.dtype)
        assert got.shape == want.shape, (path + key, want.shape, got.shape)
        if want.dtype == object:
            for w, g in zip(want, got, strict=True):
                if isinstance(w, np.ndarray):
                    np.testing.assert_array_equal(g, w, err_msg=path + key)
                else:
                    assert g == w, (path + key, w, g)
        elif want.dtype.kind in "biu":
            np.testing.assert_array_equal(got, want, err_msg=path + key)
        else:
            np.testing.assert_allclose(got, want, rtol=0, atol=ATOL, err_msg=path + key)


class StressPolicy:
    """Actions that exercise every episode end: a third of the envs follow the paper's
    textbook controls (with a little noise) and complete turns, a third hold sticky extreme
    actions (|u| = 3, clipped to ±1) that stop skiers, turn them uphill or out of the
    corridor (some at the balance limit), and a third act at random, out of range too."""

    def __init__(self, params, n: int, seed: int):
        from wedge_env.agents.textbook import TextbookPolicy

        self.textbook = TextbookPolicy(params, beta_m_deg=None)
        self.rng = np.random.default_rng(seed)
        self.k = params.action_dim
        self.sticky = self.rng.choice([-3.0, 3.0], (n, self.k))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        n = len(obs)
        a = self.rng.uniform(-1.3, 1.3, (n, self.k))
        a[0::3] = self.textbook.predict(obs[0::3])[0] + self.rng.normal(
            0.0, 0.05, (len(a[0::3]), self.k)
        )
        flip = self.rng.random(n) < 0.02
        self.sticky[flip] = self.rng.choice([-3.0, 3.0], (int(flip.sum()), self.k))
        a[1::3] = self.sticky[1::3]
        return a.astype(np.float32)
