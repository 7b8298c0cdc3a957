"""Simple hand-written baselines with the SB3 ``predict`` API of :class:`TextbookPolicy`.

- :class:`StraightWedgePolicy`: a symmetric wedge at the critical wedge angle of Eq. 41,
  which glides straight down the fall line at constant speed (no turns);
- :class:`NeutralPolicy`: the all-zero action (every control at mid-range);
- :class:`RandomPolicy`: uniform random actions, seeded.

All read only the observation and the env's public configuration, and accept a single
observation (9,) or a batch (N, 9).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.textbook import ObservationPolicy, env_task_params
from wedge_env.control_functions import critical_wedge_angle
from wedge_env.physics import SkiControls
from wedge_env.task import OBS_NAMES, TaskParams, controls_to_action

_SLOPE = OBS_NAMES.index("slope")


class _ScriptedPolicy(ObservationPolicy):
    """Built from an env's public configuration, like :class:`TextbookPolicy`."""

    def __init__(self, params: TaskParams) -> None:
        self.params = params

    @classmethod
    def from_env(cls, env: Any, **kwargs: Any):
        return cls(env_task_params(env), **kwargs)


class StraightWedgePolicy(_ScriptedPolicy):
    """A symmetric wedge that holds its speed straight down the fall line.

    Half the weight on each ski, γ^(l) = −γ_c/2, γ^(r) = γ_c/2, Ψ^(l) = Ψ^(r) = κγ_c/2, with
    γ_c the critical wedge angle of Eq. 41 for the observed slope: μ_eff = tan α, so
    dV/dt = 0 at β = 0 (Eqs. 10, 19), and T = 0 makes β = 0 an attractor (Eq. 12).  In
    ``action_mode="paper"`` the env fixes the wedge and leg angles, so the wedge is only
    centred (shares 1/2) and the speed is not held exactly.
    """

    def __init__(self, params: TaskParams, kappa: float = 1.67) -> None:
        super().__init__(params)
        if not kappa > 0.0:
            raise ValueError(f"kappa must be > 0, got {kappa!r}")
        self.kappa = kappa
        self._cache: dict[float, float] = {}

    def _critical(self, alpha: float) -> float:
        """γ_c of Eq. 41 for slope α, cached: the bisection costs ~1 ms."""
        key = float(alpha)
        if key not in self._cache:
            if len(self._cache) > 4096:
                self._cache.clear()
            self._cache[key] = critical_wedge_angle(key, self.kappa)
        return self._cache[key]

    def _actions(self, obs: np.ndarray) -> np.ndarray:
        n = obs.shape[0]
        if self.params.action_mode == "paper":
            half = np.full(n, 0.5)
            gamma_w, psi_m = self.params.wedge * half, self.params.leg_angle * half
        else:
            gamma_w = 0.5 * np.array([self._critical(a) for a in obs[:, _SLOPE]])
            psi_m = self.kappa * gamma_w
        controls = SkiControls(
            load_left=np.full(n, 0.5),
            gamma_left=-gamma_w,
            gamma_right=gamma_w,
            psi_left=psi_m,
            psi_right=psi_m,
        )
        return controls_to_action(controls, self.params).T


class NeutralPolicy(_ScriptedPolicy):
    """The all-zero action: every control at the middle of its range."""

    def _actions(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], self.params.action_dim))


class RandomPolicy(_ScriptedPolicy):
    """Uniform random actions in [−1, 1]^k from its own seeded generator."""

    def __init__(self, params: TaskParams, seed: int | None = None) -> None:
        super().__init__(params)
        self.rng = np.random.default_rng(seed)

    def _actions(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, size=(obs.shape[0], self.params.action_dim))


__all__ = ["NeutralPolicy", "RandomPolicy", "StraightWedgePolicy"]
