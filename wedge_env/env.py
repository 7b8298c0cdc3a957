"""WedgeTurn-v0: a Gymnasium env of alpine-skiing wedge (snow-plough) turns."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from wedge_env.params import GRAVITY, TURN_END_FRACTION
from wedge_env.task import (
    OBS_NAMES,
    TERMINATION_REASONS,
    RewardWeights,
    StepOutput,
    TaskParams,
    TaskState,
    initial_state,
    observation_bounds,
    observe,
    reset_info,
    step_info,
    task_step,
    turn_info,
)

_DEG = math.pi / 180.0

ACTION_NAMES = {
    "physical": ("load_left", "attack_left", "attack_right", "edge_left", "edge_right"),
    "paper": ("load_left", "attack_share_left", "edge_share_left"),
}

#: Reset options: name -> (TaskParams field, degrees?).
RESET_OPTIONS = {
    "slope_deg": ("slope", True),
    "target_speed": ("target_speed", False),
    "initial_speed": ("initial_speed", False),
    "initial_beta_deg": ("initial_beta", True),
    "target_amplitude_deg": ("target_amplitude", True),
}


def _number(name: str, value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None


def make_task_params(
    *,
    slope_deg: float = 7.0,
    target_speed: float = 3.0,
    initial_speed: float = 3.0,
    target_amplitude_deg: float = 40.0,
    initial_beta_deg: float | None = None,
    dt: float = 0.02,
    n_substeps: int = 1,
    corridor_half_width: float = 6.0,
    stop_speed: float = 0.3,
    max_speed: float = 15.0,
    max_lateral_accel_g: float = 0.6,
    action_mode: str = "physical",
    max_attack_deg: float = 30.0,
    max_edge_deg: float = 45.0,
    wedge_deg: float = 20.0,
    leg_angle_deg: float = 33.4,
    reward_weights: dict[str, float] | RewardWeights | None = None,
) -> TaskParams:
    """Build validated :class:`TaskParams` from the env's keyword arguments (degrees)."""
    if isinstance(reward_weights, RewardWeights):
        weights = reward_weights
    else:
        weights_kw = dict(reward_weights or {})
        known = set(RewardWeights.__dataclass_fields__)
        unknown = set(weights_kw) - known
        if unknown:
            raise ValueError(
                f"reward_weights has unknown keys {sorted(unknown)}; known: {sorted(known)}"
            )
        weights = RewardWeights(**weights_kw)

    def rad(name: str, value: Any) -> float:
        return _number(name, value) * _DEG

    return TaskParams(
        slope=rad("slope_deg", slope_deg),
        target_speed=target_speed,
        initial_speed=initial_speed,
        target_amplitude=rad("target_amplitude_deg", target_amplitude_deg),
        initial_beta=None
        if initial_beta_deg is None
        else rad("initial_beta_deg", initial_beta_deg),
        dt=dt,
        n_substeps=n_substeps,
        corridor_half_width=corridor_half_width,
        stop_speed=stop_speed,
        max_speed=max_speed,
        max_lateral_acceleration=_number("max_lateral_accel_g", max_lateral_accel_g) * GRAVITY,
        action_mode=action_mode,
        max_attack=rad("max_attack_deg", max_attack_deg),
        max_edge=rad("max_edge_deg", max_edge_deg),
        wedge=rad("wedge_deg", wedge_deg),
        leg_angle=rad("leg_angle_deg", leg_angle_deg),
        reward=weights,
    )


def draw_reset_values(
    params: TaskParams, options: dict[str, Any] | None, rng: np.random.Generator, n: int | None
) -> dict[str, Any]:
    """Validate reset ``options`` and draw the per-episode values (floats, or arrays of n).

    Each option is a number, a ``(low, high)`` pair to draw uniformly from, or (for the
    vector env, n given) an array of n values.  Values are checked with the same ranges as
    the constructor arguments, and a bad one raises ValueError naming the option.
    """
    options = dict(options or {})
    unknown = set(options) - set(RESET_OPTIONS)
    if unknown:
        raise ValueError(
            f"unknown reset option(s) {sorted(unknown)}; known options: {sorted(RESET_OPTIONS)}"
        )
    # Parse and validate every option before drawing anything, so that a bad option leaves
    # np_random where it was.
    parsed: dict[str, tuple[str, Any]] = {}  # field -> ("value" | "range", value or (lo, hi))
    for name, (field_name, is_deg) in RESET_OPTIONS.items():
        if name not in options or options[name] is None:
            continue
        scale = _DEG if is_deg else 1.0
        raw = options[name]
        try:
            arr = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"reset option {name!r} must be a number or a (low, high) pair, got {raw!r}"
            ) from None
        if arr.ndim == 0:
            parsed[field_name] = ("value", float(arr) * scale)
            checks = [float(arr) * scale]
        elif arr.shape == (2,):
            lo, hi = float(arr[0]), float(arr[1])
            if not lo <= hi:
                raise ValueError(f"reset option {name!r} range must have low <= high, got {raw!r}")
            parsed[field_name] = ("range", (lo, hi, scale))
            checks = [lo * scale, hi * scale]
        elif n is not None and arr.shape == (n,):
            parsed[field_name] = ("value", arr * scale)
            checks = list(arr * scale)
        else:
            raise ValueError(
                f"reset option {name!r} must be a number or a (low, high) pair"
                + (f" or an array of {n} values" if n is not None else "")
                + f", got shape {arr.shape}"
            )
        for c in checks:
            try:
                replace(params, **{field_name: c})
            except ValueError as err:
                raise ValueError(f"reset option {name!r}: {err}") from None
    values: dict[str, Any] = {}
    for field_name, _ in RESET_OPTIONS.values():
        kind, value = parsed.get(field_name, ("default", None))
        if kind == "default":
            values[field_name] = getattr(params, field_name)
        elif kind == "value":
            values[field_name] = value
        else:
            lo, hi, scale = value
            draw = rng.uniform(lo, hi, size=n)
            values[field_name] = (float(draw) if n is None else draw) * scale
    amp = values["target_amplitude"]
    if values["initial_beta"] is None:
        bound = TURN_END_FRACTION * amp
        values["initial_beta"] = rng.uniform(-1.0, 1.0, size=n) * bound
        if n is None:
            values["initial_beta"] = float(values["initial_beta"])
    return values


class WedgeTurnEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    A skier descends a plane slope in a wedge (snow plough) and must link symmetric turns
    at a target speed.  The physics is the snow-machining model of Komissarov, "Mechanics
    of wedge turns in alpine skiing" (Sports Engineering, 2022): each ski, set at an angle
    of attack γ and an edge angle Ψ and carrying a share A_N of the skier's weight, cuts
    snow and feels a reaction force N tanΨ n̂_s with a braking and a turning part.  The
    speed V, traverse angle β (from the fall line, counter-clockwise seen from above) and
    position (x down the fall line, y across it) follow Eqs. 10, 12, 13 and 14, integrated
    with classical RK4 (``n_substeps`` per step) while the controls are held over the
    control interval ``dt``.  There is no snow friction and no air drag (Section 2.1).

    β increases in a *left* turn and decreases in a *right* turn.  The turn direction is
    part of the state: it flips when β reaches ±0.9999 of the target amplitude, or when
    β reverses after passing half of it (a turn completes).

    ## Action Space

    ``Box(-1, 1, (5,), float32)`` with ``action_mode="physical"`` (default).  An action u
    maps linearly onto the physical controls:

    | Num | Action       | Control                     | u = −1 | u = +1      | Unit |
    |-----|--------------|-----------------------------|--------|-------------|------|
    | 0   | load_left    | A_N^(l), A_N^(r) = 1 − A_N^(l) (Eq. 8) | 0 | 1  | –    |
    | 1   | attack_left  | γ^(l) = −(u+1)/2 · γ_max    | 0      | −γ_max      | rad  |
    | 2   | attack_right | γ^(r) = (u+1)/2 · γ_max     | 0      | γ_max       | rad  |
    | 3   | edge_left    | Ψ^(l) = (u+1)/2 · Ψ_max     | 0      | Ψ_max       | rad  |
    | 4   | edge_right   | Ψ^(r) = (u+1)/2 · Ψ_max     | 0      | Ψ_max       | rad  |

    Both skis always form a wedge (tips together): γ^(l) ≤ 0 ≤ γ^(r) in Eq. 5's sign
    convention.  Defaults γ_max = 30° and Ψ_max = 45°: the paper's wedge γ_w = 20° puts up to
    20° on the outside ski and its leg angle Ψ_m = κγ_w ≈ 34° up to 34° of edge on it, so
    the limits leave room above the textbook technique while staying within what a
    snow-plough stance allows (a wider wedge crosses the tips; Fig. 4, and Ψ beyond ~45°
    is no longer a skidded wedge).

    With ``action_mode="paper"`` the action is ``Box(-1, 1, (3,), float32)``, the paper's
    constrained parameterisation with a fixed wedge angle γ_w (``wedge_deg``) and leg
    angle Ψ_m (``leg_angle_deg``) shared between the skis (Eqs. 22, 23, 26, 27):

    | Num | Action            | Control                                        | Range  |
    |-----|-------------------|------------------------------------------------|--------|
    | 0   | load_left         | A_N^(l) = (u+1)/2                              | 0..1 |
    | 1   | attack_share_left | A_γ^(l) = (u+1)/2: γ^(l) = −A_γ^(l)γ_w, γ^(r) = A_γ^(r)γ_w | 0..1 |
    | 2   | edge_share_left   | A_Ψ^(l) = (u+1)/2: Ψ^(l) = A_Ψ^(l)Ψ_m, Ψ^(r) = A_Ψ^(r)Ψ_m  | 0..1 |

    with A_γ^(r) = 1 − A_γ^(l) and A_Ψ^(r) = 1 − A_Ψ^(l).

    Finite out-of-range actions are clipped to [−1, 1] (as in Gymnasium's continuous
    control envs); NaN/inf or a wrong shape raise ``ValueError`` and leave the state as it
    was.

    ## Observation Space

    ``Box(low, high, (9,), float32)``, all quantities a skier can sense:

    | Num | Observation       | Min       | Max      | Unit  |
    |-----|-------------------|-----------|----------|-------|
    | 0   | speed V           | 0         | max_speed | m/s  |
    | 1   | speed error V − V*| −max_speed | max_speed | m/s |
    | 2   | sin β             | −1        | 1        | –     |
    | 3   | cos β             | −1        | 1        | –     |
    | 4   | dβ/dt (Eq. 12, at the new state under the last controls) | −ω_max | ω_max | rad/s |
    | 5   | lateral position y | −w       | w        | m     |
    | 6   | turn direction (+1 left, −1 right) | −1 | 1 | –     |
    | 7   | target amplitude β* | 0       | π/2      | rad   |
    | 8   | slope angle α     | 0         | π/4      | rad   |

    ω_max = g (1 + tan Ψ_max) / stop_speed (tan Ψ_m in paper mode) bounds |dβ/dt| while the
    episode runs, and w is
    ``corridor_half_width``.  The observation at termination is clipped to the bounds.

    ## Rewards

    Each step returns the sum of named components (weights in ``reward_weights``).  With
    k_v(V) = exp(−((V − V*)/σ_v)²) the speed match (σ_v = 0.75 m/s) and d the turn
    direction:

    | Component  | Per step                                                       |
    |------------|----------------------------------------------------------------|
    | speed      | w_speed · dt · k_v(V)                                          |
    | progress   | w_progress · [k_v(V) · d · Δβ − (on a completed turn) k_v(V̄) · short] / β* |
    | amplitude  | on a completed turn: w_amplitude · k_v(V̄) · A, A = exp(−((β_ext − β*)/σ_β)²) |
    | symmetry   | on a completed full turn after another: w_symmetry · k_v(V̄) · A · exp(−S) |
    | smoothness | −w_smoothness · mean((u_t − u_{t−1})²), on the clipped action  |
    | termination| −w_termination on termination                                 |

    V̄ is the turn's mean speed, β_ext its extreme |β|, short = max(β* − β_ext, 0),
    σ_β = 5°, and
    S = (Δβ_ext/σ_β)² + (ΔT/(0.15 T̄))² + (Δspan/(0.15 s̄ + 0.05 m))², the differences taken
    between this turn and the previous one (extreme |β|, duration T, lateral span) and T̄,
    s̄ their means.  Defaults: w_speed = w_progress = 1, w_amplitude = w_symmetry = 2,
    w_smoothness = 0.1, w_termination = 10.

    Holding the target speed earns 1 per second.  A full turn from −β* to +β* at the target
    speed earns 2 in progress, up to 2 for reaching the target amplitude and up to 2 more
    for matching the previous turn's amplitude, duration and lateral span.  A turn that
    reverses short of β* pays back (β* − β_ext)/β* of its progress, so a symmetric turn of
    amplitude A nets (3A − β*)/β*: 0.5 at half the amplitude against 2 for a full turn, and
    the amplitude and symmetry terms pay only full turns, so quick wiggles cannot farm the
    reward (turns reversing before β*/2 do not complete at all).
    Turning only pays at the target speed (k_v) and amplitude (A), so slow
    turns or turns that let the speed run away score little; going straight down earns
    only the speed term; stopping, turning uphill or leaving the corridor costs 10.

    Measured over a 1500-step episode (mean of seeds 0–3): the paper's textbook
    control (agents.textbook) ≈ 110, a straight symmetric wedge ≈ 30, neutral actions ≈ 5,
    random actions ≈ −77 (mostly the smoothness term, and they leave the corridor).

    ## Starting State

    V = ``initial_speed``, x = y = 0, β = ``initial_beta_deg`` or, if None, uniform in
    ±0.9999 β*.  The first turn heads away from the side β starts on.

    ## Episode End

    Termination (``info["termination_reason"]``):
    - ``"stopped"``: V falls below ``stop_speed`` at any RK4 stage of a step (before 1/V of
      Eq. 12 can blow up);
    - ``"turned_uphill"``: |β| ≥ 90° at any RK4 stage;
    - ``"left_corridor"``: |y| > ``corridor_half_width``;
    - ``"too_fast"``: V > ``max_speed``.

    Balance: the lateral acceleration V·|dβ/dt| = g|F| (Eq. 12) is limited to
    ``max_lateral_accel_g`` (0.6 g: a lean of 31° into the turn, about the paper's leg
    angle Ψ_m ≈ 34°; the textbook reaches 0.46 g).  Where an action would exceed it at the
    start of a step, the skier cannot hold the edges: both tan Ψ are scaled down until
    |F| is at the limit, and ``info`` reports the released edge angles.  This keeps the
    skier in the skidding regime of the snow-machining model (near-zero attack angles with
    large edge angles would otherwise "carve" at over 0.8 g, where the paper says the
    model does not apply).

    Truncation: ``max_episode_steps`` = 1500 at registration (30 s at dt = 0.02 s, about
    18 paper turns).

    ## Info

    Every step: ``t, x, y, speed, beta, beta_dot, turn_direction, load_left, load_right,
    gamma_left, gamma_right, psi_left, psi_right, mu_eff`` (SI units, radians),
    ``reward_<component>`` for each component, and ``turns_completed``.  On a step that
    completes a turn: ``turn_direction_done`` ("left"/"right" as ±1), ``turn_beta_extreme``
    [rad], ``turn_duration`` [s], ``turn_dx`` [m], ``turn_lateral_span`` [m],
    ``turn_mean_speed`` [m/s].  On termination: ``termination_reason``.

    ## Arguments

    | Argument | Default | Meaning |
    |----------|---------|---------|
    | render_mode | None | "human" (pygame window) or "rgb_array" |
    | slope_deg | 7.0 | slope inclination α, (0°, 45°] |
    | target_speed | 3.0 | V* [m/s], (0, max_speed) |
    | initial_speed | 3.0 | V0 [m/s], (stop_speed, max_speed] |
    | target_amplitude_deg | 40.0 | β* (the paper's β_m), (0°, 85°] |
    | initial_beta_deg | None | β0, None: random in ±0.9999 β* |
    | dt | 0.02 | control interval [s], (0, 1] |
    | n_substeps | 1 | RK4 sub-steps per control interval |
    | corridor_half_width | 6.0 | w [m] |
    | stop_speed | 0.3 | [m/s] |
    | max_speed | 15.0 | [m/s] |
    | max_lateral_accel_g | 0.6 | balance limit on V·|dβ/dt| [g]; edges release above it |
    | action_mode | "physical" | "physical" (5 actions) or "paper" (3 actions) |
    | max_attack_deg, max_edge_deg | 30, 45 | γ_max (< 90°), Ψ_max (≤ 80°), physical mode |
    | wedge_deg, leg_angle_deg | 20, 33.4 | γ_w (< 90°), Ψ_m (≤ 80°), paper mode |
    | reward_weights | None | dict overriding :class:`RewardWeights` fields |

    Reset ``options`` (each a number or a (low, high) pair drawn uniformly with
    ``self.np_random``): ``slope_deg, target_speed, initial_speed, initial_beta_deg,
    target_amplitude_deg``.  Unknown keys or out-of-range values raise ``ValueError``.

    ## Version History

    * v0: initial release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.params = make_task_params(**kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / self.params.dt)}
        self.dt = self.params.dt
        k = self.params.action_dim
        self.action_names = ACTION_NAMES[self.params.action_mode]
        self.action_space = spaces.Box(-1.0, 1.0, (k,), np.float32)
        low, high = observation_bounds(self.params)
        self._obs_low, self._obs_high = low, high
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._state: TaskState | None = None
        self._last: StepOutput | None = None
        self._trail: list[tuple[float, float]] = []
        self._renderer = None

    # -- Gymnasium API -------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        values = draw_reset_values(self.params, options, self.np_random, None)
        self._state = initial_state(
            self.params,
            slope=values["slope"],
            target_speed=values["target_speed"],
            target_amplitude=values["target_amplitude"],
            initial_speed=values["initial_speed"],
            initial_beta=values["initial_beta"],
        )
        self._last = None
        self._trail = [(0.0, 0.0)]
        if self.render_mode == "human":
            self.render()
        return observe(self._state, self._obs_low, self._obs_high), self._reset_info()

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._state is None:
            raise ResetNeeded("Cannot call WedgeTurnEnv.step() before reset(); call reset() first.")
        if self._last is not None and self._last.reason > 0:
            raise ResetNeeded(
                "The episode has terminated "
                f"({TERMINATION_REASONS[self._last.reason]}); call reset() before step()."
            )
        u = self._validated_action(action)
        out = task_step(self._state, u, self.params)
        self._state = out.state
        self._last = out
        if self.render_mode is not None:
            self._trail.append((out.state.x, out.state.y))
        obs = observe(out.state, self._obs_low, self._obs_high)
        terminated = out.reason > 0
        info = self._step_info(out)
        if self.render_mode == "human":
            self.render()
        return obs, float(out.reward), bool(terminated), False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode at initialization, e.g. gym.make("WedgeTurn-v0", '
                'render_mode="rgb_array")'
            )
            return None
        if self._renderer is None:
            from wedge_env.rendering import Renderer

            self._renderer = Renderer(self.params, self.render_mode, self.metadata["render_fps"])
        return self._renderer.render(self._state, self._last, self._trail)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- helpers ----------------------------------------------------------------------------
    @property
    def state(self) -> TaskState | None:
        """The current :class:`TaskState` (read-only view; None before reset)."""
        return self._state

    def _validated_action(self, action: Any) -> list[float]:
        k = self.params.action_dim
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"action must be a numeric array of shape ({k},), got {action!r}"
            ) from None
        if a.shape != (k,):
            raise ValueError(f"action must have shape ({k},), got shape {a.shape}")
        u = a.tolist()
        for i, value in enumerate(u):
            if not math.isfinite(value):
                raise ValueError(
                    f"action[{i}] ({self.action_names[i]}) is {value}; actions must be finite"
                )
            if value > 1.0:
                u[i] = 1.0
            elif value < -1.0:
                u[i] = -1.0
        return u

    def _reset_info(self) -> dict[str, Any]:
        assert self._state is not None
        return reset_info(self._state)

    def _step_info(self, out: StepOutput) -> dict[str, Any]:
        info = step_info(out)
        if out.turn_done:
            info.update(turn_info(out))
        if out.reason > 0:
            info["termination_reason"] = TERMINATION_REASONS[out.reason]
        return info


__all__ = ["OBS_NAMES", "WedgeTurnEnv", "make_task_params"]
