"""The WedgeTurn task: action mapping, one task step, reward, termination and observation.

Pure functions of (state, action, params), shared by the scalar env (:mod:`wedge_env.env`)
and the batched env (:mod:`wedge_env.vector`).  A :class:`TaskState` holds Python floats
for one skier, or NumPy arrays of shape ``(N,)`` for N skiers (component-first); the same
code runs on both.  The physics comes from :mod:`wedge_env.physics` only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np

from wedge_env.params import GRAVITY, TURN_END_FRACTION, _check_range
from wedge_env.physics import (
    V_FLOOR,
    F,
    Scalar,
    SkiControls,
    State,
    force_coefficients,
    rk4,
    slope_trig,
)

_DEG = math.pi / 180.0

ACTION_MODES = ("physical", "paper")

#: Termination reasons, by code (0 = not terminated).  Checked in this order.
TERMINATION_REASONS = ("", "stopped", "turned_uphill", "left_corridor", "too_fast")
STOPPED, TURNED_UPHILL, LEFT_CORRIDOR, TOO_FAST = 1, 2, 3, 4

OBS_NAMES = (
    "speed",
    "speed_error",
    "sin_beta",
    "cos_beta",
    "beta_dot",
    "lateral_position",
    "turn_direction",
    "target_amplitude",
    "slope",
)

REWARD_COMPONENTS = ("speed", "progress", "amplitude", "symmetry", "smoothness", "termination")

#: A turn that reverses before |β| reaches this fraction of the target amplitude does not
#: count as a turn: small wiggles near the fall line must not collect turn rewards.
MIN_TURN_FRACTION = 0.5


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward components (see the env docstring for the formula)."""

    speed: float = 1.0
    progress: float = 1.0
    amplitude: float = 2.0
    symmetry: float = 2.0
    smoothness: float = 0.1
    termination: float = 10.0
    #: Width σ_v [m/s] of the speed-tracking kernel exp(−((V − V*)/σ_v)²).
    speed_sigma: float = 0.75
    #: Width σ_β [rad] of the amplitude and symmetry kernels.
    amplitude_sigma: float = 5.0 * _DEG

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("sigma"):
                _check_range(f"reward_weights['{f.name}']", value, 0.0, None)
            else:
                _check_range(f"reward_weights['{f.name}']", value, 0.0, None, lo_open=False)


@dataclass(frozen=True)
class TaskParams:
    """Fixed configuration of the task (SI units, radians).  Validated on construction.

    Per-episode quantities (slope, target speed, target amplitude, initial state) live in
    :class:`TaskState`, so that reset options can randomise them per env; the values here
    are their defaults.
    """

    slope: float = 7.0 * _DEG
    target_speed: float = 3.0
    initial_speed: float = 3.0
    target_amplitude: float = 40.0 * _DEG
    #: None: β0 drawn uniformly in ±0.9999·target amplitude at reset.
    initial_beta: float | None = None
    dt: float = 0.02
    n_substeps: int = 1
    corridor_half_width: float = 6.0
    stop_speed: float = 0.3
    max_speed: float = 15.0
    #: Largest lateral acceleration V·|dβ/dt| = g|F| (Eqs. 12, 20) the skier can balance
    #: [m/s²]; see :func:`balance_limit`.  0.6 g needs a lean of atan(0.6) = 31° into the
    #: turn, about the paper's leg angle Ψ_m ≈ 34°; the textbook turns reach 0.46 g.  It
    #: also keeps the model in the skidding regime: near-zero attack with large edge angles
    #: would "carve" at > 0.8 g, where the snow-machining model does not apply (Section 4).
    max_lateral_acceleration: float = 0.6 * GRAVITY
    action_mode: str = "physical"
    max_attack: float = 30.0 * _DEG
    max_edge: float = 45.0 * _DEG
    wedge: float = 20.0 * _DEG
    leg_angle: float = 1.67 * 20.0 * _DEG
    reward: RewardWeights = field(default_factory=RewardWeights)

    def __post_init__(self) -> None:
        deg = {"unit": "°", "scale": _DEG}
        _check_range("stop_speed", self.stop_speed, V_FLOOR, None)
        _check_range("max_speed", self.max_speed, self.stop_speed, 100.0)
        _check_range("slope_deg", self.slope, 0.0, 45 * _DEG, **deg)
        _check_range("target_speed", self.target_speed, 0.0, self.max_speed, hi_open=True)
        _check_range("initial_speed", self.initial_speed, self.stop_speed, self.max_speed)
        _check_range("target_amplitude_deg", self.target_amplitude, 0.0, 85 * _DEG, **deg)
        if self.initial_beta is not None:
            _check_range(
                "initial_beta_deg", self.initial_beta, -90 * _DEG, 90 * _DEG, hi_open=True, **deg
            )
        _check_range("dt", self.dt, 0.0, 1.0)
        if not isinstance(self.n_substeps, int) or self.n_substeps < 1:
            raise ValueError(f"n_substeps must be an integer >= 1, got {self.n_substeps!r}")
        _check_range("corridor_half_width", self.corridor_half_width, 0.0, 1000.0)
        _check_range(
            "max_lateral_accel_g",
            self.max_lateral_acceleration,
            0.0,
            None,
            unit=" g",
            scale=GRAVITY,
        )
        if self.action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {self.action_mode!r}")
        _check_range("max_attack_deg", self.max_attack, 0.0, 90 * _DEG, hi_open=True, **deg)
        _check_range("max_edge_deg", self.max_edge, 0.0, 80 * _DEG, **deg)
        _check_range("wedge_deg", self.wedge, 0.0, 90 * _DEG, hi_open=True, **deg)
        # One ski can carry the whole leg angle in paper mode: keep tan Ψ finite.
        _check_range("leg_angle_deg", self.leg_angle, 0.0, 80 * _DEG, **deg)
        if not isinstance(self.reward, RewardWeights):
            raise ValueError(f"reward must be RewardWeights, got {type(self.reward).__name__}")

    @property
    def action_dim(self) -> int:
        return 5 if self.action_mode == "physical" else 3

    @property
    def max_turn_coefficient(self) -> float:
        """Upper bound of |T| of Eq. 12 (and of μ_eff) over the action space."""
        if self.action_mode == "physical":
            return math.tan(self.max_edge)
        return math.tan(self.leg_angle)

    @property
    def max_beta_rate(self) -> float:
        """Bound of |dβ/dt| = g|F|/V (Eq. 12) while the episode runs (V ≥ stop_speed)."""
        return GRAVITY * (1.0 + self.max_turn_coefficient) / self.stop_speed


class TaskState(NamedTuple):
    """Everything the task evolves; floats (one skier) or ``(N,)`` arrays (N skiers)."""

    t: Scalar
    v: Scalar
    beta: Scalar
    x: Scalar
    y: Scalar
    beta_dot: Scalar
    #: +1 while turning left (β increasing), −1 while turning right.
    direction: Scalar
    # per-episode task
    slope: Scalar
    target_speed: Scalar
    target_amplitude: Scalar
    # the current turn
    turn_t0: Scalar
    turn_x0: Scalar
    turn_y_min: Scalar
    turn_y_max: Scalar
    turn_distance: Scalar  # ∫V dt over the turn, for its mean speed
    turn_extreme: Scalar  # max of direction·β over the turn
    turn_full: Scalar  # 1.0 if the turn started from an extreme, else 0.0
    # the previous completed turn (amplitude < 0: none yet)
    prev_amplitude: Scalar
    prev_duration: Scalar
    prev_span: Scalar
    turns: Scalar
    #: The previous (clipped) action: a k-tuple of floats, or a (k, N) array.
    prev_action: Any


class StepOutput(NamedTuple):
    """Result of :func:`task_step`.  ``turn_done`` marks a completed turn, whose metrics are
    in the ``turn_*`` fields (meaningless where ``turn_done`` is false)."""

    state: TaskState
    reward: Scalar
    components: dict[str, Scalar]
    reason: Scalar  # int code into TERMINATION_REASONS
    controls: SkiControls
    mu_eff: Scalar
    turn_done: Scalar
    turn_direction: Scalar
    turn_amplitude: Scalar
    turn_duration: Scalar
    turn_dx: Scalar
    turn_span: Scalar
    turn_mean_speed: Scalar


def action_to_controls(action: Any, params: TaskParams) -> SkiControls:
    """Map a clipped action in [−1, 1]^k to the physical controls (see the env docstring).

    ``action`` is a length-k sequence of floats or a ``(k, N)`` array.
    """
    if params.action_mode == "physical":
        a0, a1, a2, a3, a4 = action[0], action[1], action[2], action[3], action[4]
        return SkiControls(
            load_left=0.5 * (a0 + 1.0),
            gamma_left=-0.5 * (a1 + 1.0) * params.max_attack,
            gamma_right=0.5 * (a2 + 1.0) * params.max_attack,
            psi_left=0.5 * (a3 + 1.0) * params.max_edge,
            psi_right=0.5 * (a4 + 1.0) * params.max_edge,
        )
    a0, a1, a2 = action[0], action[1], action[2]
    share_gamma = 0.5 * (a1 + 1.0)  # A_γ^(l) of Eq. 22
    share_psi = 0.5 * (a2 + 1.0)  # A_Ψ^(l) of Eq. 26
    return SkiControls(
        load_left=0.5 * (a0 + 1.0),
        gamma_left=-share_gamma * params.wedge,  # Eq. (22)
        gamma_right=(1.0 - share_gamma) * params.wedge,  # Eqs. (22, 23)
        psi_left=share_psi * params.leg_angle,  # Eq. (26)
        psi_right=(1.0 - share_psi) * params.leg_angle,  # Eqs. (26, 27)
    )


def controls_to_action(controls: SkiControls, params: TaskParams) -> np.ndarray:
    """Inverse of :func:`action_to_controls` (unclipped), shape (k,) or (k, N).

    In ``"paper"`` mode only the left ski's shares are used; the right ski is implied.
    """
    if params.action_mode == "physical":
        parts = [
            2.0 * controls.load_left - 1.0,
            -2.0 * controls.gamma_left / params.max_attack - 1.0,
            2.0 * controls.gamma_right / params.max_attack - 1.0,
            2.0 * controls.psi_left / params.max_edge - 1.0,
            2.0 * controls.psi_right / params.max_edge - 1.0,
        ]
    else:
        parts = [
            2.0 * controls.load_left - 1.0,
            -2.0 * controls.gamma_left / params.wedge - 1.0,
            2.0 * controls.psi_left / params.leg_angle - 1.0,
        ]
    return np.array(parts, dtype=np.float64)


def initial_state(
    params: TaskParams,
    slope: Scalar,
    target_speed: Scalar,
    target_amplitude: Scalar,
    initial_speed: Scalar,
    initial_beta: Scalar,
    n: int | None = None,
) -> TaskState:
    """The state at reset.  The first turn goes away from the side β0 lies on."""
    zero = 0.0 if n is None else np.zeros(n)
    where = np.where if n is not None else _select_scalar
    direction = where(initial_beta > 0.0, -1.0, 1.0)
    full = where(-direction * initial_beta >= MIN_TURN_FRACTION * target_amplitude, 1.0, 0.0)
    prev_action = (0.0,) * params.action_dim if n is None else np.zeros((params.action_dim, n))
    return TaskState(
        t=zero,
        v=initial_speed + zero,
        beta=initial_beta + zero,
        x=zero,
        y=zero,
        beta_dot=zero,
        direction=direction + zero,
        slope=slope + zero,
        target_speed=target_speed + zero,
        target_amplitude=target_amplitude + zero,
        turn_t0=zero,
        turn_x0=zero,
        turn_y_min=zero,
        turn_y_max=zero,
        turn_distance=zero,
        turn_extreme=direction * initial_beta + zero,
        turn_full=full + zero,
        prev_amplitude=zero - 1.0,
        prev_duration=zero,
        prev_span=zero,
        turns=zero,
        prev_action=prev_action,
    )


def balance_limit(
    controls: SkiControls,
    slope: Scalar,
    beta: Scalar,
    alpha_trig: tuple[Scalar, Scalar],
    params: TaskParams,
) -> tuple[SkiControls, Scalar, Scalar]:
    """The controls the skier can balance, with their (μ_eff, T) of Eqs. 37 and 12.

    The lateral acceleration is V·|dβ/dt| = g|F| (Eq. 12).  A skier cannot lean into more
    than ``max_lateral_acceleration``: where the commanded controls would exceed it at the
    start of the step, both skis are released off their edges, tan Ψ^(i) → s·tan Ψ^(i)
    with the s ∈ [0, 1] that puts |F| (Eq. 20) at the limit.  μ_eff and T are both
    proportional to tan Ψ, so they scale by s too; the returned controls carry the
    released edge angles.
    """
    mu_eff, turn = force_coefficients(controls)  # Eqs. (37), (12): held over the step
    sin_a, cos_a = alpha_trig
    f_max = params.max_lateral_acceleration / GRAVITY
    f = F(slope, beta, turn, alpha_trig)
    if isinstance(f, np.ndarray):
        over = np.abs(f) > f_max
        if not over.any():
            return controls, mu_eff, turn
        gravity = sin_a * np.sin(beta)
        # With T = 0 only gravity turns the skier (a slope over 37°): releasing the edges
        # cannot change F, so the controls stay.
        edged = turn != 0.0
        scale = np.where(
            edged, (gravity + np.sign(f) * f_max) / np.where(edged, cos_a * turn, 1.0), 1.0
        )
        scale = np.where(over, np.clip(scale, 0.0, 1.0), 1.0)
        atan, tan = np.arctan, np.tan
    else:
        if abs(f) <= f_max:
            return controls, mu_eff, turn
        gravity = sin_a * math.sin(beta)
        # With T = 0 only gravity turns the skier (a slope over 37°): releasing the edges
        # cannot change F, so the controls stay.
        if not turn:
            return controls, mu_eff, turn
        scale = (gravity + math.copysign(f_max, f)) / (cos_a * turn)
        scale = min(max(scale, 0.0), 1.0)
        atan, tan = math.atan, math.tan
    released = controls._replace(
        psi_left=atan(scale * tan(controls.psi_left)),
        psi_right=atan(scale * tan(controls.psi_right)),
    )
    return released, scale * mu_eff, scale * turn


def _select_scalar(cond: bool, a: float, b: float) -> float:
    return a if cond else b


def task_step(state: TaskState, action: Any, params: TaskParams) -> StepOutput:
    """Advance the task by one control interval with ``action`` (already clipped to [−1, 1]).

    ``action`` is a length-k float sequence (scalar state) or a ``(k, N)`` array.
    """
    array = isinstance(state.v, np.ndarray)
    where = np.where if array else _select_scalar
    exp = np.exp if array else math.exp
    w = params.reward
    dt = params.dt
    alpha_trig = slope_trig(state.slope)
    controls, mu_eff, turn_coef = balance_limit(
        action_to_controls(action, params), state.slope, state.beta, alpha_trig, params
    )
    res = rk4(
        State(state.v, state.beta, state.x, state.y),
        state.slope,
        mu_eff,
        turn_coef,
        dt,
        params.n_substeps,
        alpha_trig=alpha_trig,
    )
    v, beta, x, y = res.state
    t = state.t + dt
    # dβ/dt = g F / V (Eq. 12) at the new state under the controls just applied: what the
    # skier feels.  V is floored as in the RK4 stages; below stop_speed the episode ends.
    v_safe = np.maximum(v, V_FLOOR) if array else (v if v > V_FLOOR else V_FLOOR)
    f_end = F(state.slope, beta, turn_coef, alpha_trig)
    beta_dot = GRAVITY * f_end / v_safe

    # Termination, detected at every RK4 stage inside the step (first match wins).
    reason = where(
        res.v_min < params.stop_speed,
        STOPPED,
        where(
            res.abs_beta_max >= 0.5 * math.pi,
            TURNED_UPHILL,
            where(
                abs(y) > params.corridor_half_width,
                LEFT_CORRIDOR,
                where(v > params.max_speed, TOO_FAST, 0),
            ),
        ),
    )
    running = reason == 0

    # Turn bookkeeping.  A turn ends when β reaches ±0.9999 of the target amplitude, or
    # when β reverses after passing MIN_TURN_FRACTION of it.
    d = state.direction
    amp_t = state.target_amplitude
    d_beta = d * beta
    extreme = where(d_beta > state.turn_extreme, d_beta, state.turn_extreme)
    y_min = where(y < state.turn_y_min, y, state.turn_y_min)
    y_max = where(y > state.turn_y_max, y, state.turn_y_max)
    distance = state.turn_distance + 0.5 * (state.v + v) * dt
    progress = d * (beta - state.beta)
    reached = d_beta >= TURN_END_FRACTION * amp_t
    reversed_ = (progress < 0.0) & (extreme >= MIN_TURN_FRACTION * amp_t)
    done = (reached | reversed_) & running
    duration = t - state.turn_t0
    span = y_max - y_min

    # Reward components (formulas in the env docstring).  Boolean masks multiply, so the
    # same expressions serve floats and arrays.
    speed_match = exp(-(((v - state.target_speed) / w.speed_sigma) ** 2))
    r_speed = w.speed * dt * speed_match
    mean_speed = distance / duration
    # Terms of a completed turn.  A single skier skips them on the other steps (most of
    # them); where done is false they are exactly 0 and the old trackers, as computed below.
    if array or done:
        turn_speed_match = exp(-(((mean_speed - state.target_speed) / w.speed_sigma) ** 2))
        amp_err = (extreme - amp_t) / w.amplitude_sigma
        r_amplitude = done * (w.amplitude * turn_speed_match * exp(-(amp_err * amp_err)))
        has_prev = (state.prev_amplitude >= 0.0) & (state.turn_full > 0.5)
        mean_dur = 0.5 * (duration + state.prev_duration)
        mean_span = 0.5 * (span + state.prev_span)
        sym = (
            ((extreme - state.prev_amplitude) / w.amplitude_sigma) ** 2
            + ((duration - state.prev_duration) / (0.15 * mean_dur + 1e-9)) ** 2
            + ((span - state.prev_span) / (0.15 * mean_span + 0.05)) ** 2
        )
        # Symmetric turns only count at the target amplitude.
        amp_match = exp(-(amp_err * amp_err))
        r_shortfall_scale = done * turn_speed_match
        r_symmetry = (done & has_prev) * (w.symmetry * turn_speed_match * amp_match * exp(-sym))
        # On a completed turn the direction flips and the turn trackers restart.
        new_d = where(done, -d, d)
        trackers = (
            where(done, t, state.turn_t0),
            where(done, x, state.turn_x0),
            where(done, y, y_min),
            where(done, y, y_max),
            where(done, 0.0, distance),
            where(done, new_d * beta, extreme),
            where(done, 1.0, state.turn_full),
            where(done, where(state.turn_full > 0.5, extreme, -1.0), state.prev_amplitude),
            where(done, duration, state.prev_duration),
            where(done, span, state.prev_span),
        )
    else:
        r_amplitude = r_symmetry = r_shortfall_scale = 0.0
        new_d = d
        trackers = (
            state.turn_t0,
            state.turn_x0,
            y_min,
            y_max,
            distance,
            extreme,
            state.turn_full,
            state.prev_amplitude,
            state.prev_duration,
            state.prev_span,
        )
    if array:
        r_smooth = -w.smoothness * np.mean((action - state.prev_action) ** 2, axis=0)
    else:
        r_smooth = (
            -w.smoothness
            * sum((a - p) * (a - p) for a, p in zip(action, state.prev_action, strict=True))
            / len(action)
        )
    r_term = (~running if array else not running) * -w.termination
    # Turning towards the current turn's target, paid only at the target speed.  A turn
    # that ends short of β* pays back (β* − β_ext)/β*, so a symmetric turn of amplitude A
    # nets (3A − β*)/β*: 0.5 for a half-amplitude wiggle, 2 for a full turn.  (Without it,
    # and with symmetry not tied to the amplitude, PPO farmed 78 wiggles of 20.7° for 251;
    # paying back twice as much made the first small turns a loss, and PPO never turned.)
    shortfall = np.maximum(amp_t - extreme, 0.0) if array else max(amp_t - extreme, 0.0)
    r_progress = w.progress * (
        speed_match * progress / amp_t - r_shortfall_scale * shortfall / amp_t
    )
    reward = r_speed + r_progress + r_amplitude + r_symmetry + r_smooth + r_term
    components = {
        "speed": r_speed,
        "progress": r_progress,
        "amplitude": r_amplitude,
        "symmetry": r_symmetry,
        "smoothness": r_smooth,
        "termination": r_term,
    }

    new_state = TaskState(
        t,
        v,
        beta,
        x,
        y,
        beta_dot,
        new_d,
        state.slope,
        state.target_speed,
        amp_t,
        *trackers,
        turns=state.turns + done,
        prev_action=action.copy() if array else tuple(action),
    )
    return StepOutput(
        state=new_state,
        reward=reward,
        components=components,
        reason=reason,
        controls=controls,
        mu_eff=mu_eff,
        turn_done=done,
        turn_direction=d,
        turn_amplitude=extreme,
        turn_duration=duration,
        turn_dx=x - state.turn_x0,
        turn_span=span,
        turn_mean_speed=mean_speed,
    )


def _as_int(value: Scalar) -> Any:
    return value.astype(np.int64) if isinstance(value, np.ndarray) else int(value)


def reset_info(state: TaskState) -> dict[str, Any]:
    """The ``info`` of a reset (floats, or arrays for the batched env)."""
    s = state
    return {
        "t": s.t,
        "x": s.x,
        "y": s.y,
        "speed": s.v,
        "beta": s.beta,
        "turn_direction": s.direction,
        "slope": s.slope,
        "target_speed": s.target_speed,
        "target_amplitude": s.target_amplitude,
        "turns_completed": _as_int(s.turns),
    }


def step_info(out: StepOutput) -> dict[str, Any]:
    """The ``info`` entries present on every step: state, controls, μ_eff, reward parts."""
    s, c = out.state, out.controls
    info: dict[str, Any] = {
        "t": s.t,
        "x": s.x,
        "y": s.y,
        "speed": s.v,
        "beta": s.beta,
        "beta_dot": s.beta_dot,
        "turn_direction": s.direction,
        "load_left": c.load_left,
        "load_right": 1.0 - c.load_left,  # Eq. (8)
        "gamma_left": c.gamma_left,
        "gamma_right": c.gamma_right,
        "psi_left": c.psi_left,
        "psi_right": c.psi_right,
        "mu_eff": out.mu_eff,
        "turns_completed": _as_int(s.turns),
    }
    for name in REWARD_COMPONENTS:
        info["reward_" + name] = out.components[name]
    return info


def turn_info(out: StepOutput) -> dict[str, Any]:
    """The ``info`` entries of a step that completes a turn (where ``out.turn_done``)."""
    return {
        "turn_direction_done": out.turn_direction,
        "turn_beta_extreme": out.turn_direction * out.turn_amplitude,
        "turn_duration": out.turn_duration,
        "turn_dx": out.turn_dx,
        "turn_lateral_span": out.turn_span,
        "turn_mean_speed": out.turn_mean_speed,
    }


def observation_bounds(params: TaskParams) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the observation, in the order of :data:`OBS_NAMES`."""
    vmax = params.max_speed
    w = params.corridor_half_width
    rate = params.max_beta_rate
    low = np.array([0.0, -vmax, -1.0, -1.0, -rate, -w, -1.0, 0.0, 0.0], dtype=np.float32)
    high = np.array(
        [vmax, vmax, 1.0, 1.0, rate, w, 1.0, 0.5 * math.pi, 0.25 * math.pi], dtype=np.float32
    )
    return low, high


def _obs_components(state: TaskState, sin_b: Scalar, cos_b: Scalar) -> list[Scalar]:
    """The observation entries in the order of :data:`OBS_NAMES` (one definition for both
    paths)."""
    return [
        state.v,
        state.v - state.target_speed,
        sin_b,
        cos_b,
        state.beta_dot,
        state.y,
        state.direction,
        state.target_amplitude,
        state.slope,
    ]


def observe(state: TaskState, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Observation (float32, clipped to [low, high]); shape (9,) or (N, 9)."""
    b = state.beta
    if isinstance(b, np.ndarray):
        # Component-first (9, N) with in-place bounds is ~1.6x faster than np.clip of an
        # (N, 9) stack; clipping in float64 then casting equals casting then clipping.
        obs = np.stack(_obs_components(state, np.sin(b), np.cos(b)))
        np.maximum(obs, low[:, None], out=obs)
        np.minimum(obs, high[:, None], out=obs)
        return obs.T.astype(np.float32, order="C")
    obs = np.array(_obs_components(state, math.sin(b), math.cos(b)), dtype=np.float32)
    return np.minimum(np.maximum(obs, low), high)
