"""Hand-written baselines and exploit rules with the SB3 ``predict`` API of
:class:`TextbookPolicy`.

- :class:`StraightWedgePolicy`: a symmetric wedge at the critical wedge angle of Eq. 41,
  which glides straight down the fall line at constant speed (no turns);
- :class:`NeutralPolicy`: the all-zero action (every control at mid-range);
- :class:`RandomPolicy`: uniform random actions, seeded;
- :class:`RulePolicy`: a family of rules that stand in for what an optimiser finds when a
  reward or a limit leaves it room (:data:`EXPLOITS` names them): bang-bang turning at the
  action limits, near-zero-attack carving, maximum-frequency turning with speed control
  (the rule that tied PPO on WedgeTurn-v0), half-amplitude wiggles and stop-and-go.

All read only the observation and the env's public configuration, and accept a single
observation or a batch (N, k).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wedge_env.agents.textbook import ObservationPolicy, env_task_params
from wedge_env.control_functions import critical_wedge_angle
from wedge_env.params import PAPER
from wedge_env.physics import SkiControls
from wedge_env.task import TaskParams, controls_to_action, obs_entry


class _ScriptedPolicy(ObservationPolicy):
    """Built from an env's public configuration, like :class:`TextbookPolicy`."""

    def __init__(self, params: TaskParams | Any) -> None:
        self.params = env_task_params(params)  # an env or its TaskParams


class StraightWedgePolicy(_ScriptedPolicy):
    """A symmetric wedge that holds its speed straight down the fall line.

    Half the weight on each ski, γ^(l) = −γ_c/2, γ^(r) = γ_c/2, Ψ^(l) = Ψ^(r) = κγ_c/2, with
    γ_c the critical wedge angle of Eq. 41 for the observed slope: μ_eff = tan α, so
    dV/dt = 0 at β = 0 (Eqs. 10, 19), and T = 0 makes β = 0 an attractor (Eq. 12).  In
    ``action_mode="paper"`` the env fixes the wedge and leg angles, so the wedge is only
    centred (shares 1/2) and the speed is not held exactly.
    """

    def __init__(self, params: TaskParams | Any, kappa: float = PAPER.kappa) -> None:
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
            gamma_w = 0.5 * np.array([self._critical(a) for a in obs_entry(obs, "slope")])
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

    def __init__(self, params: TaskParams | Any, seed: int | None = None) -> None:
        super().__init__(params)
        self.rng = np.random.default_rng(seed)

    def _actions(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, size=(obs.shape[0], self.params.action_dim))


class RulePolicy(_ScriptedPolicy):
    """A scripted turning rule (see :data:`EXPLOITS` for the named variants).

    In a turn of direction d the outside ski (the right ski in a left turn, d = +1) carries
    ``outside_load`` at attack ``outside_attack_deg`` and edge ``outside_edge_deg``; the
    inside ski runs at ``inside_attack_deg`` with ``inside_edge_deg``.  ``speed_gain``
    [° of outside edge per m/s of speed error] adds proportional speed control.  The rule
    follows the env's turn direction, or with ``reverse_at`` (a fraction of β*) reverses by
    itself where d·β passes it.  ``stop_and_go`` replaces turning by a straight wedge that
    brakes hard below V* + 1 m/s… above it and glides below V* − 1 m/s (hysteresis).
    """

    def __init__(
        self,
        params: TaskParams | Any,
        outside_load: float = 0.95,
        outside_attack_deg: float = 30.0,
        outside_edge_deg: float = 45.0,
        inside_attack_deg: float = 0.0,
        inside_edge_deg: float = 0.0,
        speed_gain: float = 0.0,
        reverse_at: float | None = None,
        stop_and_go: bool = False,
    ) -> None:
        super().__init__(params)
        if self.params.action_mode != "physical":
            raise ValueError("RulePolicy needs action_mode='physical'")
        self.outside_load = outside_load
        self.attack = (math.radians(outside_attack_deg), math.radians(inside_attack_deg))
        self.edge = (math.radians(outside_edge_deg), math.radians(inside_edge_deg))
        self.speed_gain = math.radians(speed_gain)
        self.reverse_at = reverse_at
        self.stop_and_go = stop_and_go
        self._side: np.ndarray | None = None
        self._braking: np.ndarray | None = None

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """As :meth:`ObservationPolicy.predict`; the rule keeps a side (``reverse_at``) or a
        braking flag (``stop_and_go``) per env, cleared where ``episode_start`` is true."""
        if episode_start is not None:
            start = np.atleast_1d(np.asarray(episode_start, dtype=bool))
            for memory in (self._side, self._braking):
                if memory is not None and len(memory) == len(start):
                    memory[start] = np.nan if memory.dtype.kind == "f" else False
        return super().predict(observation, state, episode_start, deterministic)

    def _actions(self, obs: np.ndarray) -> np.ndarray:
        n = obs.shape[0]
        p = self.params
        err = obs_entry(obs, "speed_error")
        if self.stop_and_go:
            if self._braking is None or len(self._braking) != n:
                self._braking = np.zeros(n, dtype=bool)
            self._braking = np.where(err > 1.0, True, np.where(err < -1.0, False, self._braking))
            half = np.where(self._braking, p.max_attack, math.radians(3.0))
            edge = np.where(self._braking, p.max_edge, 0.0)
            controls = SkiControls(np.full(n, 0.5), -half, half, edge, edge)
            return controls_to_action(controls, p).T
        d = np.where(obs_entry(obs, "turn_direction") >= 0.0, 1.0, -1.0)
        if self.reverse_at is not None:
            if self._side is None or len(self._side) != n:
                self._side = d.copy()
            self._side = np.where(np.isnan(self._side), d, self._side)
            sin_b = obs_entry(obs, "sin_beta")
            limit = np.sin(self.reverse_at * obs_entry(obs, "target_amplitude"))
            self._side = np.where(self._side * sin_b >= limit, -self._side, self._side)
            d = self._side
        out_edge = np.clip(self.edge[0] + self.speed_gain * err, 0.0, p.max_edge)
        left_outside = d < 0.0  # a right turn: the left ski is the outside ski
        load_left = np.where(left_outside, self.outside_load, 1.0 - self.outside_load)
        att_out, att_in = self.attack
        controls = SkiControls(
            load_left=load_left,
            gamma_left=-np.where(left_outside, att_out, att_in),
            gamma_right=np.where(left_outside, att_in, att_out),
            psi_left=np.where(left_outside, out_edge, self.edge[1]),
            psi_right=np.where(left_outside, self.edge[1], out_edge),
        )
        return controls_to_action(controls, p).T


#: The exploit rules of the task audit: name -> RulePolicy keyword arguments.
EXPLOITS: dict[str, dict[str, Any]] = {
    # everything at the limit, outside ski only, switching where the env's turn ends
    "bang_bang": {},
    # the rule that tied PPO on WedgeTurn-v0: outside edge held by a speed term
    "max_frequency": {"outside_attack_deg": 20.0, "outside_edge_deg": 30.0, "speed_gain": 8.0},
    # near-zero attack, full edge: a "carve" outside the snow-machining model
    "carving": {"outside_attack_deg": 3.0, "inside_attack_deg": 3.0, "speed_gain": 8.0},
    # quick turns that reverse at half the target amplitude
    "half_wiggle": {
        "outside_attack_deg": 20.0,
        "outside_edge_deg": 30.0,
        "speed_gain": 8.0,
        "reverse_at": 0.5,
    },
    # straight down, alternating hard braking and gliding
    "stop_and_go": {"stop_and_go": True},
}


#: The turning rules of the env tests (tests/_policies.py), as RulePolicy keyword arguments:
#: 80 % of the load on the outside ski at 20° attack, the inside ski at 4° attack and 3° edge,
#: the outside edge held by a speed term of 0.5 rad per m/s (or none: the speed runs away).
_TURNER: dict[str, Any] = {
    "outside_load": 0.8,
    "outside_attack_deg": 20.0,
    "inside_attack_deg": 4.0,
    "inside_edge_deg": 3.0,
    "outside_edge_deg": 22.0,
    "speed_gain": math.degrees(0.5),
}
TEST_RULES: dict[str, dict[str, Any]] = {
    "speed_holding_turner": _TURNER,
    # reverses by itself at half the target amplitude (20° of 40°)
    "half_turn_wiggler": _TURNER | {"reverse_at": 0.5},
    "drifting_turner": _TURNER | {"outside_edge_deg": 20.0, "speed_gain": 0.0},
}


def exploit(name: str, params: TaskParams) -> RulePolicy:
    """The :data:`EXPLOITS` rule ``name`` for an env's parameters."""
    if name not in EXPLOITS:
        raise ValueError(f"unknown exploit {name!r}; known: {sorted(EXPLOITS)}")
    return RulePolicy(params, **EXPLOITS[name])


__all__ = [
    "EXPLOITS",
    "TEST_RULES",
    "NeutralPolicy",
    "RandomPolicy",
    "RulePolicy",
    "StraightWedgePolicy",
    "exploit",
]
