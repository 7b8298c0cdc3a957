"""The paper's hand-designed control functions (Eqs. 22–34) as an observation-only policy.

:class:`TextbookPolicy` reads nothing but the observation (β from sin β / cos β, the speed,
the turn direction, the slope α and, optionally, the target amplitude) plus its own
parameters and the env's public :class:`~wedge_env.task.TaskParams` captured at
construction.  A_m of Eq. 31 is recomputed from the observed slope on every call, so it
adapts per episode under domain randomisation.  The formulas come from
:mod:`wedge_env.control_functions` and :mod:`wedge_env.physics`; none is re-typed here.

## The turn transition under a zero-order hold

The reference solution (:func:`wedge_env.reference.solve_reference`) switches from one
turn's control functions to the next at exactly β = ±0.9999 β_m.  A time-stepped policy
holds each action for ``dt``.  Evaluating the controls at the current β ("naive") lags by
dt/2 everywhere and, worse, the switch waits for the first step that ends past
0.9999 β_m, so every transition stalls for up to a control interval and the phase error
accumulates from turn to turn.

This policy works in the turn *phase* p instead of β.  With b = β/β_m and d the turn
direction, b = −d cos p and the signed root of Eqs. 24–25 is σ = d sin p, p ∈ (0, π) within
a turn; the paper's controls are smooth functions of p and p advances monotonically.  The
reference's switch at ±0.9999 β_m is a jump of p from π − p₀ to p₀ (p₀ = arccos 0.9999)
with d → −d.  Each step the policy

1. recovers p from the observed β and d (clamped to [p₀, π − p₀]);
2. predicts p at the midpoint of the coming control interval with a midpoint (RK2)
   step of the phase rate ṗ = g F / (V β_m σ) (Eqs. 12, 20), where F is evaluated with
   :func:`wedge_env.physics.F` on the textbook controls at p — an analytic rate that is
   finite at the transition, unlike ḃ/σ from the observed dβ/dt (0/0 there);
3. applies the reference's jump when the prediction passes π − p₀ (switching the turn
   functions inside the predicted interval, not at the next step boundary);
4. holds the control functions evaluated at that predicted midpoint.

At the env's default dt = 0.02 s this follows the reference closely over several turns
(results/fidelity.md, ``python -m wedge_env.training.fidelity``, gives the errors).
``transition="naive"`` gives the naive time-stepped policy for comparison (β clamped to
±0.9999 β_m so that an overshoot does not stall it for good).

## Paper action mode

In ``action_mode="paper"`` the env fixes the wedge angle and the leg angle.  The policy
then refuses (ValueError) a ``wedge_deg`` or ``kappa·wedge_deg`` that differs from the
env's ``wedge_deg`` / ``leg_angle_deg``, because its actions would silently mean other
controls.  In physical mode it refuses a wedge or leg angle beyond the env's
``max_attack_deg`` / ``max_edge_deg``, which the action space cannot express.  A load
share outside [0, 1] (A_m of Eq. 31 outside [0, 1] on a steep slope) is clipped.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from wedge_env.control_functions import control_functions
from wedge_env.params import GRAVITY, PAPER, TURN_END_FRACTION, ControlParams
from wedge_env.physics import F, G, SkiControls, force_coefficients
from wedge_env.task import TaskParams, controls_to_action, obs_entry, obs_names, physical_obs

#: p₀: the phase at which a turn starts, b = ∓0.9999 (the reference's start, Section 3).
PHASE_START = math.acos(TURN_END_FRACTION)
TRANSITIONS = ("lookahead", "naive")


def env_task_params(env: Any) -> TaskParams:
    """The public :class:`TaskParams` of an env: its ``params`` attribute, the unwrapped
    env's (gym.make wrappers), or an SB3 VecEnv's ``get_attr("params")``; TaskParams
    themselves pass through, so every policy takes an env or its parameters."""
    if isinstance(env, TaskParams):
        return env
    params = getattr(env, "params", None)
    if params is None and hasattr(env, "unwrapped"):
        params = getattr(env.unwrapped, "params", None)
    if params is None and hasattr(env, "get_attr"):
        params = env.get_attr("params")[0]
    if not isinstance(params, TaskParams):
        raise TypeError(
            f"cannot find the WedgeTurn task parameters of {env!r}: expected a WedgeTurn env "
            "(or a wrapper / vector env of one) with a `params` attribute"
        )
    return params


def as_batch(obs: Any, n_features: int) -> tuple[np.ndarray, bool]:
    """(obs as a float64 (N, n_features) array, whether the input was a single row)."""
    arr = np.asarray(obs, dtype=np.float64)
    single = arr.ndim == 1
    arr2 = arr[None, :] if single else arr
    if arr2.ndim != 2 or arr2.shape[1] != n_features:
        raise ValueError(
            f"observation must have shape ({n_features},) or (N, {n_features}), got {arr.shape}"
        )
    return arr2, single


class ObservationPolicy:
    """Base of the observation-only policies: SB3's ``predict`` over single or batched
    observations.  Subclasses set ``params`` and implement ``_actions(obs (N, n)) -> (N, k)``,
    n the width of the env's observation (:func:`~wedge_env.task.obs_names`), and read its
    entries by name with :func:`~wedge_env.task.obs_entry`.
    """

    params: TaskParams

    @classmethod
    def from_env(cls, env: Any, *args: Any, **kwargs: Any) -> Any:
        """``cls(env, *args, **kwargs)``: every policy takes an env (or a wrapper or vector
        env of one) or its :class:`TaskParams` first, read with :func:`env_task_params`."""
        return cls(env, *args, **kwargs)

    @property
    def obs_names(self) -> tuple[str, ...]:
        """The names of the observation entries of the env this policy was built for."""
        return obs_names(self.params)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Actions for one observation (n,) -> (k,) or a batch (N, n) -> (N, k), float32,
        inside [−1, 1].  Stateless: ``state`` is returned unchanged."""
        obs, single = as_batch(observation, len(self.obs_names))
        obs = physical_obs(obs, self.params)  # v2 observes scaled entries
        action = np.clip(self._actions(obs), -1.0, 1.0).astype(np.float32)
        return (action[0] if single else action), state

    def __call__(self, observation: Any) -> np.ndarray:
        return self.predict(observation)[0]

    def _actions(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class TextbookPolicy(ObservationPolicy):
    """The paper's control functions as an SB3-style policy (see the module docstring).

    Args:
        params: the env's public task configuration (action mode, limits, ``dt``).
        beta_m_deg: turn amplitude β_m [°]; None follows the observed target amplitude.
        wedge_deg: wedge angle γ_w [°] (Eq. 22).
        a0: outside-ski load at the fall line A_0 (Eq. 32).
        kappa: edging factor κ, Ψ_m = κ γ_w (Eq. 29).
        transition: ``"lookahead"`` (phase look-ahead, default) or ``"naive"``.
    """

    def __init__(
        self,
        params: TaskParams | Any,
        beta_m_deg: float | None = PAPER.beta_m_deg,
        wedge_deg: float = PAPER.gamma_w_deg,
        a0: float = PAPER.a0,
        kappa: float = PAPER.kappa,
        transition: str = "lookahead",
    ) -> None:
        if transition not in TRANSITIONS:
            raise ValueError(f"transition must be one of {TRANSITIONS}, got {transition!r}")
        self.params = env_task_params(params)
        self.track_amplitude = beta_m_deg is None
        self.control = ControlParams.from_deg(
            PAPER.beta_m_deg if beta_m_deg is None else beta_m_deg, wedge_deg, kappa, a0
        )
        self.transition = transition
        self.dt = self.params.dt
        self._check_expressible()

    def _check_expressible(self) -> None:
        p, c = self.params, self.control
        if p.action_mode == "paper":
            if not math.isclose(c.gamma_w, p.wedge, rel_tol=1e-6):
                raise ValueError(
                    f"wedge_deg = {c.gamma_w_deg:g}° differs from the env's wedge_deg = "
                    f"{math.degrees(p.wedge):g}°; in action_mode='paper' the env fixes the "
                    "wedge angle: pass the env's value or make the env with this one"
                )
            if not math.isclose(c.psi_m, p.leg_angle, rel_tol=1e-6):
                raise ValueError(
                    f"kappa*wedge_deg = {c.psi_m_deg:g}° differs from the env's leg_angle_deg"
                    f" = {math.degrees(p.leg_angle):g}°; in action_mode='paper' the env fixes "
                    "the leg angle Ψ_m (Eq. 29): choose kappa = leg_angle_deg / wedge_deg"
                )
        else:
            if c.gamma_w > p.max_attack * (1 + 1e-9):
                raise ValueError(
                    f"wedge_deg = {c.gamma_w_deg:g}° exceeds the env's max_attack_deg = "
                    f"{math.degrees(p.max_attack):g}°: the action space cannot express it"
                )
            if c.psi_m > p.max_edge * (1 + 1e-9):
                raise ValueError(
                    f"kappa*wedge_deg = {c.psi_m_deg:g}° exceeds the env's max_edge_deg = "
                    f"{math.degrees(p.max_edge):g}°: the action space cannot express it"
                )

    def _actions(self, obs: np.ndarray) -> np.ndarray:
        out = np.empty((obs.shape[0], self.params.action_dim), dtype=np.float64)
        # control_functions takes one slope (A_m of Eq. 31 is scalar): one call per group.
        keys = self._group_keys(obs)
        if np.all(keys == keys[0]):
            groups, inverse = keys[:1], np.zeros(len(keys), dtype=np.intp)
        else:
            groups, inverse = np.unique(keys, axis=0, return_inverse=True)
        for g, key in enumerate(groups):
            rows = np.flatnonzero(inverse.ravel() == g)
            controls = self._controls(obs[rows], float(key[0]), self._group_control(key))
            out[rows] = controls_to_action(controls, self.params).T
        return out

    # -- hooks for subclasses ----------------------------------------------------------
    def _group_keys(self, obs: np.ndarray) -> np.ndarray:
        """(N, k) keys of the observation rows: rows with equal keys share one
        :class:`ControlParams` (from :meth:`_group_control`).  Column 0 must be the slope α,
        column 1 is the target amplitude (0 when it is not tracked); subclasses may append
        columns."""
        alpha = obs_entry(obs, "slope")
        amp = obs_entry(obs, "target_amplitude") if self.track_amplitude else np.zeros(len(obs))
        return np.stack([alpha, amp], axis=1)

    def _group_control(self, key: np.ndarray) -> ControlParams:
        """The control parameters of one group of rows (one row of :meth:`_group_keys`)."""
        return self.control if not self.track_amplitude else self._with_amplitude(key[1])

    # -- internals ---------------------------------------------------------------------
    def _with_amplitude(self, amplitude: float) -> ControlParams:
        # The observed target amplitude is float32; keep β_m inside ControlParams' range.
        return replace(self.control, beta_m=min(max(amplitude, 1e-6), 0.5 * math.pi - 1e-6))

    def _controls(self, obs: np.ndarray, alpha: float, control: ControlParams) -> SkiControls:
        beta = np.arctan2(obs_entry(obs, "sin_beta"), obs_entry(obs, "cos_beta"))
        d = np.where(obs_entry(obs, "turn_direction") >= 0.0, 1.0, -1.0)
        b_m = control.beta_m
        if self.transition == "naive":
            lim = TURN_END_FRACTION * b_m
            return control_functions(np.clip(beta, -lim, lim), d, control, alpha)
        v = np.maximum(obs_entry(obs, "speed"), self.params.stop_speed)
        b = np.clip(beta / b_m, -1.0, 1.0)
        p = np.clip(np.arctan2(np.sqrt(1.0 - b * b), -d * b), PHASE_START, math.pi - PHASE_START)
        h = 0.5 * self.dt  # the midpoint of the coming control interval
        rate, v_dot = self._phase_rate(p, d, v, alpha, control)
        p_q, d_q = _advance(p, d, 0.5 * h * rate)
        rate_q, _ = self._phase_rate(p_q, d_q, v + 0.5 * h * v_dot, alpha, control)
        p_mid, d_mid = _advance(p, d, h * rate_q)  # midpoint (RK2) step of the phase
        return _controls_at(p_mid, d_mid, alpha, control)

    @staticmethod
    def _phase_rate(
        p: np.ndarray, d: np.ndarray, v: np.ndarray, alpha: float, control: ControlParams
    ) -> tuple[np.ndarray, np.ndarray]:
        """(dp/dt, dV/dt) along the textbook controls at phase p.

        ḃ = g F / (V β_m) (Eqs. 12, 20) and ḃ = σ ṗ with σ = d sin p ≠ 0 for
        p ∈ [p₀, π − p₀]; dV/dt = g G (Eqs. 10, 19).
        """
        beta = -d * np.cos(p) * control.beta_m
        mu_eff, turn_coef = force_coefficients(control_functions(beta, d, control, alpha))
        sigma = d * np.sin(p)
        rate = GRAVITY * F(alpha, beta, turn_coef) / (v * control.beta_m * sigma)
        return rate, GRAVITY * G(alpha, beta, mu_eff)


def _advance(p: np.ndarray, d: np.ndarray, dp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Phase p + dp, with the reference's switch: past π − p₀ the next turn starts at p₀."""
    q = p + dp
    over = q > math.pi - PHASE_START
    q = np.where(over, q - (math.pi - 2.0 * PHASE_START), q)
    return np.clip(q, PHASE_START, math.pi - PHASE_START), np.where(over, -d, d)


def _controls_at(p: np.ndarray, d: np.ndarray, alpha: float, control: ControlParams):
    """The paper's controls (Eqs. 22–34) at phase p of a turn of direction d."""
    return control_functions(-d * np.cos(p) * control.beta_m, d, control, alpha)


__all__ = [
    "PHASE_START",
    "TRANSITIONS",
    "ObservationPolicy",
    "TextbookPolicy",
    "as_batch",
    "env_task_params",
]
