"""The WedgeTurn task: parameters, state, one task step, reward, termination, observation.

Pure functions of (previous state, action, new state, params), shared by the scalar env
(:mod:`wedge_env.env`) and the batched env (:mod:`wedge_env.vector`).  A
:class:`TaskState` holds Python floats for one skier, or NumPy arrays of shape ``(N,)`` for
N skiers (component-first); each formula is spelled once for both, through the namespace
:func:`wedge_env.physics.xp` picks.  The physics comes from :mod:`wedge_env.physics` only.

Two task versions share this code: ``"v1"`` (WedgeTurn-v1, the default) and ``"v0"``
(WedgeTurn-v0, kept so that v0 results re-run bit for bit).  :data:`V0_SETTINGS` lists the
settings that make v1's machinery behave as v0; :func:`reward_v0`, the |F| balance limit
and the 9-entry observation are the only v0-specific code.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np

from wedge_env.params import DEG, GRAVITY, TURN_END_FRACTION, balanced_load, check_range
from wedge_env.physics import (
    V_FLOOR,
    F,
    FloatMath,
    Scalar,
    SkiControls,
    SkiTerms,
    force_coefficients,
    rk4,
    ski_terms,
    slope_trig,
    xp,
)

TASK_VERSIONS = ("v0", "v1")
ACTION_MODES = ("physical", "paper")

#: Termination reasons, by code (0 = not terminated).  Checked in this order.
TERMINATION_REASONS = ("", "stopped", "turned_uphill", "left_corridor", "too_fast")
STOPPED, TURNED_UPHILL, LEFT_CORRIDOR, TOO_FAST = 1, 2, 3, 4

#: The v0 observation; v1 appends :data:`OBS_NAMES_V1_EXTRA`.
OBS_NAMES_V0 = (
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
OBS_NAMES_V1_EXTRA = (
    "target_turn_length",
    "turn_advance",
    "load_left",
    "attack_left",
    "attack_right",
    "edge_left",
    "edge_right",
)
#: The v1 observation (the default task).
OBS_NAMES = OBS_NAMES_V0 + OBS_NAMES_V1_EXTRA

REWARD_COMPONENTS = {
    "v0": ("speed", "progress", "amplitude", "symmetry", "smoothness", "termination"),
    "v1": ("speed", "progress", "turn", "symmetry", "smoothness", "validity", "termination"),
}

#: A turn that reverses before |β| reaches this fraction of the target amplitude does not
#: count as a turn: small wiggles near the fall line must not collect turn rewards.
MIN_TURN_FRACTION = 0.5

#: Largest turn advance the observation reports [m] (longer straight runs are clipped).
MAX_TURN_ADVANCE_OBS = 100.0


# -- parameters ---------------------------------------------------------------------------------
def param(
    default: Any,
    kwarg: str | None = None,
    *,
    lo: float | str | None = None,
    hi: float | str | None = None,
    lo_open: bool = True,
    hi_open: bool = False,
    unit: str = "",
    deg: bool = False,
    scale: float = 1.0,
    episode: bool = False,
    allow_inf: bool = False,
    optional: bool = False,
    integer: bool = False,
    choices: tuple[str, ...] | None = None,
    doc: str = "",
) -> Any:
    """A :class:`TaskParams` field with the metadata that drives everything about it.

    ``kwarg`` is the env's keyword argument (``deg``: given in degrees, stored in radians);
    ``lo``/``hi`` its range in the kwarg's unit (a string names another field);
    ``scale`` converts the kwarg's unit to SI (``deg`` is scale = 1°);
    ``episode`` makes it a reset option that can also be randomised at make time.  The
    default is written in the kwarg's unit.
    """
    meta = {
        "kwarg": kwarg,
        "default": default,
        "lo": lo,
        "hi": hi,
        "lo_open": lo_open,
        "hi_open": hi_open,
        "unit": "°" if deg else unit,
        "scale": DEG if deg else scale,
        "episode": episode,
        "allow_inf": allow_inf,
        "optional": optional,
        "integer": integer,
        "choices": choices,
        "doc": doc,
    }
    factor = DEG if deg else scale
    stored = default * factor if isinstance(default, float) else default
    return field(default=stored, metadata=meta)


@dataclass(frozen=True)
class RewardWeights:
    """Weights and kernel widths of the named reward components (formulas: env docstring)."""

    speed: float = 1.0
    progress: float = 1.0
    #: v1: the completed-turn term; v0: its "amplitude" term.
    turn: float = 2.0
    symmetry: float = 2.0
    smoothness: float = 0.1
    #: v1: cost per second outside the model's validity (see :func:`validity`).
    validity: float = 2.0
    termination: float = 10.0
    #: Width σ_v [m/s] of the speed-tracking kernel exp(−((V − V*)/σ_v)²).
    speed_sigma: float = 0.75
    #: Width σ_β [rad] of the amplitude and symmetry kernels.
    amplitude_sigma: float = 5.0 * DEG
    #: v1: width of the turn-size kernel, as a fraction of the target turn length L*.
    size_sigma: float = 0.25

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("sigma"):
                check_range(f"reward_weights['{f.name}']", value, 1e-3 * DEG, 1e3)
            else:
                check_range(f"reward_weights['{f.name}']", value, 0.0, 1e6, lo_open=False)


@dataclass(frozen=True)
class TaskParams:
    """Configuration of the task (SI units, radians inside), validated on construction.

    Each field's metadata (see :func:`param`) holds its keyword argument, unit, range and
    meaning; the env's kwargs, reset options, validation messages and the docstring's
    argument table (checked by a test) all come from it.  Fields marked ``episode`` are the
    per-episode defaults; :attr:`randomize` holds make-time ranges for them.
    """

    version: str = param("v1", "task_version", choices=TASK_VERSIONS, doc="task version")
    slope: float = param(
        7.0,
        "slope_deg",
        lo=0.0,
        hi=45.0,
        deg=True,
        episode=True,
        doc="slope inclination α (paper: 7°)",
    )
    target_speed: float = param(
        3.0,
        "target_speed",
        lo=0.0,
        hi="max_speed",
        hi_open=True,
        unit=" m/s",
        episode=True,
        doc="V* (paper: ≈ 3 m/s)",
    )
    initial_speed: float = param(
        3.0, "initial_speed", lo="stop_speed", hi="max_speed", unit=" m/s", episode=True, doc="V0"
    )
    target_amplitude: float = param(
        40.0,
        "target_amplitude_deg",
        lo=1.0,
        lo_open=False,
        hi=85.0,
        deg=True,
        episode=True,
        doc="β* (the paper's β_m = 40°)",
    )
    target_turn_length: float = param(
        4.5,
        "target_turn_length",
        lo=1.0,
        hi=30.0,
        unit=" m",
        episode=True,
        doc="L*, x-advance per turn (paper: ≈ 4.5 m)",
    )
    initial_beta: float | None = param(
        None,
        "initial_beta_deg",
        lo=-90.0,
        hi=90.0,
        hi_open=True,
        deg=True,
        episode=True,
        optional=True,
        doc="β0; None: uniform in ±0.9999 β*",
    )
    dt: float = param(0.02, "dt", lo=1e-3, hi=0.1, lo_open=False, unit=" s", doc="control interval")
    n_substeps: int = param(
        1,
        "n_substeps",
        lo=1,
        hi=100,
        lo_open=False,
        integer=True,
        doc="RK4 sub-steps per control interval",
    )
    corridor_half_width: float = param(
        6.0,
        "corridor_half_width",
        lo=0.0,
        hi=1000.0,
        unit=" m",
        doc="w, |y| beyond it ends the episode",
    )
    stop_speed: float = param(
        0.3, "stop_speed", lo=V_FLOOR, hi=10.0, unit=" m/s", doc="V below it ends the episode"
    )
    max_speed: float = param(
        15.0, "max_speed", lo="stop_speed", hi=100.0, unit=" m/s", doc="V above it ends the episode"
    )
    max_lean: float = param(
        33.4,
        "max_lean_deg",
        lo=1.0,
        hi=80.0,
        deg=True,
        doc="v1 balance: largest tilt atan|T| of the snow reaction",
    )
    max_lateral_acceleration: float = param(
        0.6,
        "max_lateral_accel_g",
        lo=0.0,
        hi=100.0,
        unit=" g",
        scale=GRAVITY,
        doc="v0 balance: limit on g|F| (Eq. 20)",
    )
    max_load_rate: float = param(
        2.0, "max_load_rate", lo=0.0, hi=1e6, unit=" /s", allow_inf=True, doc="largest |dA_N/dt|"
    )
    max_attack_rate: float = param(
        75.0,
        "max_attack_rate_deg",
        lo=0.0,
        hi=1e6,
        deg=True,
        allow_inf=True,
        doc="largest |dγ/dt| per ski [°/s]",
    )
    max_edge_rate: float = param(
        120.0,
        "max_edge_rate_deg",
        lo=0.0,
        hi=1e6,
        deg=True,
        allow_inf=True,
        doc="largest |dΨ/dt| per ski [°/s]",
    )
    min_attack: float = param(
        3.0,
        "min_attack_deg",
        lo=0.0,
        hi=10.0,
        lo_open=False,
        deg=True,
        doc="smallest |γ| of each ski (side-slip)",
    )
    ski_length: float = param(
        1.6, "ski_length", lo=0.5, hi=2.5, unit=" m", doc="L_s, for the validity measure"
    )
    max_reversed_slip: float = param(
        0.2,
        "max_reversed_slip",
        lo=0.0,
        hi=0.5,
        lo_open=False,
        doc="validity: largest reversed-slip share",
    )
    action_mode: str = param(
        "physical", "action_mode", choices=ACTION_MODES, doc='"physical" (5 actions) or "paper" (3)'
    )
    max_attack: float = param(
        30.0, "max_attack_deg", lo=0.0, hi=90.0, hi_open=True, deg=True, doc="γ_max, physical mode"
    )
    max_edge: float = param(
        45.0, "max_edge_deg", lo=0.0, hi=80.0, deg=True, doc="Ψ_max, physical mode"
    )
    wedge: float = param(
        20.0, "wedge_deg", lo=0.0, hi=90.0, hi_open=True, deg=True, doc="γ_w, paper mode (Eq. 22)"
    )
    leg_angle: float = param(
        33.4, "leg_angle_deg", lo=0.0, hi=80.0, deg=True, doc="Ψ_m, paper mode (Eq. 29)"
    )
    reward: RewardWeights = field(default_factory=RewardWeights)
    #: Make-time domain randomisation: field name -> (low, high) in SI units, drawn at
    #: every reset (and autoreset) for which no reset option is given.
    randomize: tuple[tuple[str, float, float], ...] = ()

    def __post_init__(self) -> None:
        for f in _VALIDATION_ORDER:
            meta = f.metadata
            value = getattr(self, f.name)
            name = meta["kwarg"]
            if meta["choices"] is not None:
                if value not in meta["choices"]:
                    raise ValueError(f"{name} must be one of {meta['choices']}, got {value!r}")
                continue
            if meta["optional"] and value is None:
                continue
            if meta["integer"]:
                if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                    raise ValueError(f"{name} must be an integer, got {value!r}")
                object.__setattr__(self, f.name, int(value))  # np.int64(2) -> 2
                value = int(value)
            check_range(name, value, *self._bounds(f.name), **self._range_style(f.name))
        if not isinstance(self.reward, RewardWeights):
            raise ValueError(f"reward must be RewardWeights, got {type(self.reward).__name__}")
        ceiling, ceiling_name = (
            (self.max_attack, "max_attack_deg")
            if self.action_mode == "physical"
            else (self.wedge, "wedge_deg")
        )
        if self.min_attack > ceiling:
            raise ValueError(
                f"min_attack_deg = {math.degrees(self.min_attack):g}° exceeds {ceiling_name} = "
                f"{math.degrees(ceiling):g}°: lower min_attack_deg or raise {ceiling_name}"
            )
        for name, lo, hi in self.randomize:
            meta = self.field_meta(name)
            if not meta["episode"]:
                raise ValueError(f"{meta['kwarg']} cannot be randomised")
            if not lo <= hi:
                raise ValueError(f"{meta['kwarg']} range must have low <= high, got {(lo, hi)}")
            for v in (lo, hi):
                check_range(meta["kwarg"], v, *self._bounds(name), **self._range_style(name))

    # -- metadata helpers --------------------------------------------------------------------
    @staticmethod
    def field_meta(name: str) -> dict[str, Any]:
        return dict(_FIELDS[name].metadata)

    def _bounds(self, name: str) -> tuple[float | None, float | None]:
        meta = _FIELDS[name].metadata
        out = []
        for b in (meta["lo"], meta["hi"]):
            if isinstance(b, str):
                out.append(getattr(self, b))
            else:
                out.append(None if b is None else b * meta["scale"])
        return out[0], out[1]

    @staticmethod
    def _range_style(name: str) -> dict[str, Any]:
        meta = _FIELDS[name].metadata
        return {
            "lo_open": meta["lo_open"],
            "hi_open": meta["hi_open"],
            "unit": meta["unit"],
            "scale": meta["scale"],
            "allow_inf": meta["allow_inf"],
        }

    # -- derived quantities ----------------------------------------------------------------
    @property
    def action_dim(self) -> int:
        return 5 if self.action_mode == "physical" else 3

    @property
    def obs_names(self) -> tuple[str, ...]:
        return OBS_NAMES_V0 if self.version == "v0" else OBS_NAMES

    @property
    def max_turn_coefficient(self) -> float:
        """Upper bound of |T| of Eq. 12 (and of μ_eff) over the action space."""
        tan_max = math.tan(self.max_edge if self.action_mode == "physical" else self.leg_angle)
        if self.version == "v1":
            return min(tan_max, math.tan(self.max_lean))
        return tan_max

    @property
    def max_beta_rate(self) -> float:
        """Bound of |dβ/dt| = g|F|/V (Eq. 12) while the episode runs (V ≥ stop_speed).

        |F| ≤ sin α + T_max cos α (Eq. 20); v1 takes its maximum over slopes α ∈ (0°, 45°]
        (at tan α = 1/T_max, or at 45°), v0 the looser 1 + T_max.
        """
        t = self.max_turn_coefficient
        if self.version == "v0":
            return GRAVITY * (1.0 + t) / self.stop_speed
        alpha = min(math.atan2(1.0, t), 0.25 * math.pi)
        return GRAVITY * (math.sin(alpha) + t * math.cos(alpha)) / self.stop_speed

    @property
    def control_limits(self) -> SkiControls:
        """Largest |value| of each control the action space can express."""
        if self.action_mode == "physical":
            return SkiControls(1.0, self.max_attack, self.max_attack, self.max_edge, self.max_edge)
        return SkiControls(1.0, self.wedge, self.wedge, self.leg_angle, self.leg_angle)


_FIELDS = {f.name: f for f in fields(TaskParams)}


def _validation_order() -> list[Any]:
    """Fields with metadata, each after the fields its range refers to."""
    todo = [f for f in fields(TaskParams) if f.metadata]
    done: list[Any] = []
    while todo:
        names = {f.name for f in done}
        ready = [
            f
            for f in todo
            if all(
                not isinstance(b, str) or b in names for b in (f.metadata["lo"], f.metadata["hi"])
            )
        ]
        done += ready
        todo = [f for f in todo if f not in ready]
    return done


_VALIDATION_ORDER = _validation_order()
#: Keyword argument -> TaskParams field, for every field with metadata.
KWARGS = {f.metadata["kwarg"]: f.name for f in fields(TaskParams) if f.metadata}
#: The reset options (and make-time randomisable kwargs).
RESET_OPTIONS = tuple(k for k, name in KWARGS.items() if _FIELDS[name].metadata["episode"])

#: The settings that make the v1 machinery behave as WedgeTurn-v0 (defaults of v0).
V0_SETTINGS = {
    "task_version": "v0",
    "max_load_rate": math.inf,
    "max_attack_rate_deg": math.inf,
    "max_edge_rate_deg": math.inf,
    "min_attack_deg": 0.0,
    "dt": 0.02,
}


def kwarg_defaults() -> dict[str, Any]:
    """Each keyword argument's default, in the kwarg's unit."""
    return {k: _FIELDS[name].metadata["default"] for k, name in KWARGS.items()}


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool | str | complex) or value is None:
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    return out


def _scaled(kwarg: str, value: Any, meta: Any) -> float:
    """A kwarg's value in SI units; a finite value that overflows is out of its range."""
    raw = _number(kwarg, value)
    out = raw * meta["scale"]
    if math.isfinite(raw) and not math.isfinite(out):
        lo, hi = meta["lo"], meta["hi"]
        raise ValueError(
            f"{kwarg} must be in ({lo}, {hi}]{meta['unit']}, got {raw:g}{meta['unit']}"
        )
    return out


def make_task_params(**kwargs: Any) -> TaskParams:
    """Validated :class:`TaskParams` from the env's keyword arguments (degrees for ``*_deg``).

    An episode quantity given as a ``(low, high)`` pair is drawn uniformly at every reset
    (make-time domain randomisation).  ``task_version="v0"`` starts from
    :data:`V0_SETTINGS`.  Unknown names raise ValueError listing the valid ones.
    """
    weights = kwargs.pop("reward_weights", None)
    unknown = sorted(set(kwargs) - set(KWARGS))
    if unknown:
        raise ValueError(
            f"unknown keyword argument(s) {unknown}; valid: {sorted([*KWARGS, 'reward_weights'])}"
        )
    if kwargs.get("task_version", "v1") == "v0":
        kwargs = {**V0_SETTINGS, **kwargs}
    values: dict[str, Any] = {}
    randomize = []
    for kwarg, value in kwargs.items():
        name = KWARGS[kwarg]
        meta = _FIELDS[name].metadata
        if meta["choices"] is not None or meta["integer"] or (meta["optional"] and value is None):
            values[name] = value
            continue
        if meta["episode"] and isinstance(value, tuple | list) and len(value) == 2:
            lo, hi = (_scaled(kwarg, v, meta) for v in value)
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise ValueError(f"{kwarg} range must be finite, got {value!r}")
            randomize.append((name, lo, hi))
            values[name] = lo
            continue
        values[name] = _scaled(kwarg, value, meta)
    return TaskParams(**values, reward=reward_weights(weights), randomize=tuple(randomize))


def reward_weights(weights: dict[str, float] | RewardWeights | None) -> RewardWeights:
    if isinstance(weights, RewardWeights):
        return weights
    if weights is not None and not isinstance(weights, dict):
        raise ValueError(f"reward_weights must be a dict, got {type(weights).__name__}")
    weights_kw = dict(weights or {})
    known = {f.name for f in fields(RewardWeights)}
    unknown = set(weights_kw) - known
    if unknown:
        raise ValueError(
            f"reward_weights has unknown keys {sorted(unknown)}; known: {sorted(known)}"
        )
    return RewardWeights(**{k: _number(f"reward_weights['{k}']", v) for k, v in weights_kw.items()})


# -- state ------------------------------------------------------------------------------------
class Physical(NamedTuple):
    """The skier: time, Eqs. 10–14's state, and dβ/dt (Eq. 12) under the last controls."""

    t: Scalar
    v: Scalar
    beta: Scalar
    x: Scalar
    y: Scalar
    beta_dot: Scalar


class Episode(NamedTuple):
    """The episode's task, drawn at reset."""

    slope: Scalar
    target_speed: Scalar
    target_amplitude: Scalar
    target_turn_length: Scalar


class TurnTracker(NamedTuple):
    """The current turn and the previous completed one."""

    #: +1 while turning left (β increasing), −1 while turning right.
    direction: Scalar
    t0: Scalar
    x0: Scalar
    y_min: Scalar
    y_max: Scalar
    distance: Scalar  # ∫V dt over the turn, for its mean speed
    extreme: Scalar  # max of direction·β over the turn
    full: Scalar  # 1.0 if the turn started from an extreme, else 0.0
    credit: Scalar  # v1 progress potential Φ reached so far
    invalid_time: Scalar  # v1: seconds outside validity in this turn
    prev_amplitude: Scalar  # < 0: no previous full turn yet
    prev_duration: Scalar
    prev_span: Scalar
    prev_dx: Scalar  # x-advance of the previous completed turn (0: none yet)
    count: Scalar


class TaskState(NamedTuple):
    """Everything the task evolves, split by meaning.  ``controls`` are the controls the
    skier holds (after the attack floor and the rate limits); ``prev_action`` the last
    clipped action (a k-tuple, or a (k, N) array)."""

    phys: Physical
    episode: Episode
    turn: TurnTracker
    controls: SkiControls
    prev_action: Any


def tree_map(fn: Callable[..., Any], *trees: Any) -> Any:
    """Apply ``fn`` leaf by leaf over equally shaped :class:`TaskState` trees (NamedTuples
    nest; ``prev_action`` is one leaf)."""
    first = trees[0]
    if isinstance(first, tuple) and hasattr(first, "_fields"):
        return type(first)(*(tree_map(fn, *parts) for parts in zip(*trees, strict=True)))
    return fn(*trees)


class Validity(NamedTuple):
    """The model-validity measure of a step (see :func:`validity`)."""

    radius: Scalar
    reversed_slip: Scalar
    valid: Scalar


class CompletedTurn(NamedTuple):
    """Metrics of a completed turn (meaningless where the turn is not done)."""

    direction: Scalar
    amplitude: Scalar  # extreme |β| reached
    duration: Scalar
    dx: Scalar
    span: Scalar
    mean_speed: Scalar
    valid_fraction: Scalar
    full: Scalar  # the turn started from an extreme
    prev_amplitude: Scalar  # of the previous full turn (< 0: none)
    prev_duration: Scalar
    prev_span: Scalar


class StepOutput(NamedTuple):
    """Result of :func:`task_step`; ``completed`` holds where ``turn_done``."""

    state: TaskState
    reward: Scalar
    components: dict[str, Scalar]
    reason: Scalar  # int code into TERMINATION_REASONS
    controls: SkiControls  # applied over the step (after the balance release)
    mu_eff: Scalar
    lean: Scalar
    balance_scale: Scalar
    validity: Validity
    turn_done: Scalar
    completed: CompletedTurn | None  # None: a single skier completed no turn


# -- actions ---------------------------------------------------------------------------------
def action_to_controls(action: Any, params: TaskParams) -> SkiControls:
    """Map a clipped action in [−1, 1]^k to the commanded controls (env docstring).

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


def initial_controls(params: TaskParams, slope: Scalar, beta0: Scalar) -> SkiControls:
    """The stance at reset: a balanced traverse in the paper's transition wedge.

    The wedge is symmetric (Eqs. 22–28 with A_γ = A_Ψ = 1/2): in physical mode γ_w =
    min(20°, γ_max) and Ψ_m = min(κγ_w, Ψ_max) of the paper's set-up (κ = 1.67), in paper
    mode the env's own.  The load puts F = 0 (Eq. 20) at β0, so the skier starts in a
    steady traverse: T = (1 − 2A_N^(l)) cos(γ_w/2) tan(Ψ_m/2) = tan α sin β0, which at
    β0 = ±β_m is the transition load A_m of Eqs. 30–31 (clipped to [0, 1]).  The paper's
    textbook starts from exactly this stance, so the rate limits do not delay its start.
    """
    if params.action_mode == "paper":
        gamma_w, psi_m = params.wedge, params.leg_angle
    else:
        gamma_w = min(20.0 * DEG, params.max_attack)
        psi_m = min(1.67 * gamma_w, params.max_edge)
    m = xp(slope, beta0)
    load = m.clip(balanced_load(m.tan(slope), m.sin(beta0), gamma_w, psi_m), 0.0, 1.0)
    half = max(0.5 * gamma_w, params.min_attack)
    return SkiControls(load, -half, half, 0.5 * psi_m, 0.5 * psi_m)


def hold_controls(
    commanded: SkiControls, held: SkiControls, params: TaskParams, m: Any
) -> SkiControls:
    """The controls the skier can reach from ``held`` within one step.

    Each ski keeps at least ``min_attack`` of side-slip (γ^(l) ≤ −γ_min ≤ γ_min ≤ γ^(r),
    the wedge of Eq. 5), and each control moves towards its command by at most its rate
    limit times dt.  With v0's settings (no floor, infinite rates) it returns the command.
    """
    gl, gr = commanded.gamma_left, commanded.gamma_right
    if params.min_attack > 0.0:
        gl, gr = m.minimum(gl, -params.min_attack), m.maximum(gr, params.min_attack)
    load, pl, pr = commanded.load_left, commanded.psi_left, commanded.psi_right
    if params.max_load_rate != math.inf:
        step = params.max_load_rate * params.dt
        load = held.load_left + m.clip(load - held.load_left, -step, step)
    if params.max_attack_rate != math.inf:
        step = params.max_attack_rate * params.dt
        gl = held.gamma_left + m.clip(gl - held.gamma_left, -step, step)
        gr = held.gamma_right + m.clip(gr - held.gamma_right, -step, step)
    if params.max_edge_rate != math.inf:
        step = params.max_edge_rate * params.dt
        pl = held.psi_left + m.clip(pl - held.psi_left, -step, step)
        pr = held.psi_right + m.clip(pr - held.psi_right, -step, step)
    return SkiControls(load, gl, gr, pl, pr)


# -- balance ------------------------------------------------------------------------------------
def balance(
    controls: SkiControls,
    beta: Scalar,
    slope: Scalar,
    alpha_trig: tuple[Scalar, Scalar],
    params: TaskParams,
    m: Any,
) -> tuple[SkiControls, Scalar, Scalar, Scalar, SkiTerms]:
    """(applied controls, μ_eff, T, s, ski terms of the held controls): the controls the
    skier can balance.

    Where the held controls ask for more than the balance limit, both skis are released
    off their edges, tan Ψ^(i) → s·tan Ψ^(i); μ_eff (Eq. 37) and T (Eq. 12) are linear in
    tan Ψ, so they scale by s too.

    - v1, a lean limit: the snow reaction per unit weight is cos α (k̂ + Σ A_N tanΨ n̂_s)
      (Eqs. 3, 7), so its tilt from the slope normal across the direction of motion is
      atan|T|.  s puts |T| ≤ tan(max_lean).
    - v0, the lateral-acceleration limit: s puts |F| (Eq. 20) ≤ max_lateral_accel_g.
    """
    terms = ski_terms(controls, m)
    mu_eff, turn = force_coefficients(terms)  # Eqs. (37), (12): held over the step
    if params.version == "v1":
        t_max = math.tan(params.max_lean)
        scale = m.minimum(1.0, t_max / m.maximum(m.abs(turn), 1e-300))
    else:
        sin_a, cos_a = alpha_trig
        f_max = params.max_lateral_acceleration / GRAVITY
        f = F(slope, beta, turn, alpha_trig)
        gravity = sin_a * m.sin(beta)
        # With T = 0 only gravity turns the skier: releasing cannot change F.
        edged = turn != 0.0
        want = (gravity + m.copysign(f_max, f)) / m.where(edged, cos_a * turn, 1.0)
        scale = m.where((m.abs(f) > f_max) & edged, m.clip(want, 0.0, 1.0), 1.0)
    if (scale == 1.0) if m is not np else not (scale < 1.0).any():  # most steps
        return controls, mu_eff, turn, scale, terms
    released = controls._replace(
        psi_left=m.where(
            scale < 1.0, m.arctan(scale * m.tan(controls.psi_left)), controls.psi_left
        ),
        psi_right=m.where(
            scale < 1.0, m.arctan(scale * m.tan(controls.psi_right)), controls.psi_right
        ),
    )
    return released, scale * mu_eff, scale * turn, scale, terms


# -- validity -----------------------------------------------------------------------------------
def validity(phys: Physical, terms: SkiTerms, params: TaskParams, m: Any) -> Validity:
    """Whether the snow-machining model holds for this step.

    The paper assumes that both skis move with the skier's velocity (Section 2.1).  A ski
    of length L_s yawing at ω = dβ/dt has a local side-slip V sin γ + ω s along it,
    s ∈ [−L_s/2, L_s/2]; where a = |ω| L_s/2 > V|sin γ| part of the ski slips the other
    way and cuts snow in the opposite direction.  That part is (1 − V|sin γ|/a)/2 of the
    ski; ``reversed_slip`` is its share weighted by each ski's cutting force A_N tan Ψ
    (``terms.cut_*``; the balance release scales both alike, so the share is the same
    for the held and the applied controls).  The step is valid where ``reversed_slip ≤
    max_reversed_slip`` and the turn radius R = V/|ω| (Eq. 39) is at least one ski length.
    """
    rate = m.abs(phys.beta_dot)
    a = rate * (0.5 * params.ski_length)
    v = m.maximum(phys.v, 0.0)
    # cut·max(a − V|sin γ|, 0) = max(a·cut − V·brake, 0), brake = cut |sin γ| (Eq. 37)
    rev = m.maximum(a * terms.cut_left - v * terms.brake_left, 0.0) + m.maximum(
        a * terms.cut_right - v * terms.brake_right, 0.0
    )
    reversed_slip = rev / m.maximum(2.0 * a * (terms.cut_left + terms.cut_right), 1e-300)
    radius = v / m.maximum(rate, 1e-300)
    valid = (radius >= params.ski_length) & (reversed_slip <= params.max_reversed_slip)
    return Validity(radius, reversed_slip, valid)


_ALWAYS_VALID = Validity(math.inf, 0.0, True)


# -- reward -------------------------------------------------------------------------------------
def _kernel(m: Any, err: Scalar) -> Scalar:
    return m.exp(-(err * err))


def reward(
    prev: TaskState,
    new: TaskState,
    completed: CompletedTurn,
    done: Scalar,
    action: Any,
    reason: Scalar,
    valid: Scalar,
    params: TaskParams,
) -> dict[str, Scalar]:
    """The v1 reward components of one step (formulas in the env docstring).

    Callable with hand-made states and turns.  ``done`` marks a completed turn; the
    progress potential Φ of the new state is ``new.turn.credit`` (reset to 0 on a
    completed turn, when the Φ reached by the old turn is in ``completed``-step terms).
    """
    m = xp(new.phys.v)
    w, ep = params.reward, prev.episode
    dt = params.dt
    speed_match = _kernel(m, (new.phys.v - ep.target_speed) / w.speed_sigma)
    # Progress: the potential Φ of the turn so far, telescoping within a turn; on a
    # completed turn the old turn's final Φ is paid and the new turn starts at Φ = 0.
    credit = _credit(prev, new.phys, m) if m is np or done else new.turn.credit
    r_progress = w.progress * (credit - prev.turn.credit)
    r_turn, r_symmetry = on_completed(_turn_terms, completed, ep, done, params, m, 2)
    return {
        "speed": w.speed * dt * speed_match,
        "progress": r_progress,
        "turn": r_turn,
        "symmetry": r_symmetry,
        "smoothness": _smoothness(action, prev.prev_action, w.smoothness, m),
        "validity": -w.validity * dt * (1.0 - valid),
        "termination": (reason > 0) * -w.termination,
    }


def on_completed(
    terms: Callable[..., tuple[Scalar, ...]],
    completed: CompletedTurn | None,
    episode: Episode,
    done: Scalar,
    params: TaskParams,
    m: Any,
    count: int,
) -> tuple[Scalar, ...]:
    """``terms(completed, episode, params)`` where a turn is done, 0 elsewhere.

    Few skiers complete a turn on a given step, so the batched path evaluates the terms
    on those skiers only, and a single skier only on its completing steps.
    """
    if m is not np:
        return terms(completed, episode, params) if done else (0.0,) * count
    out = tuple(np.zeros(done.shape) for _ in range(count))
    idx = np.flatnonzero(done)
    if idx.size:
        pick = lambda f: f[idx] if np.ndim(f) else f  # noqa: E731
        values = terms(tree_map(pick, completed), tree_map(pick, episode), params)
        for o, v in zip(out, values, strict=True):
            o[idx] = v
    return out


def _turn_terms(turn: CompletedTurn, episode: Episode, params: TaskParams) -> tuple[Scalar, ...]:
    """(turn, symmetry) reward of a completed v1 turn: w_turn Q and w_symmetry Q e^(−S)."""
    w = params.reward
    quality = turn_quality(turn, episode, params)
    has_prev = (turn.prev_amplitude >= 0.0) & (turn.full > 0.5)
    sym = symmetry_error(turn, w.amplitude_sigma)
    return w.turn * quality, has_prev * (w.symmetry * quality * xp(sym).exp(-sym))


def turn_quality(turn: CompletedTurn, episode: Episode, params: TaskParams) -> Scalar:
    """Q ∈ [0, 1] of a completed v1 turn: size, amplitude, speed and validity matched.

    Q = min(1, Δx/L*) · k_L(Δx) · k_β(β_ext) · k_v(V̄) · valid share, with the kernels
    k_L = exp(−((Δx − L*)/(σ_L L*))²), k_β = exp(−((β_ext − β*)/σ_β)²) and k_v of the speed
    term.  The factor min(1, Δx/L*) bounds the turn terms per metre of descent: they can
    pay at most (w_turn + w_symmetry)/L* per metre, whatever the turn frequency.
    """
    m = xp(turn.dx)
    w = params.reward
    length = episode.target_turn_length
    k_size = _kernel(m, (turn.dx - length) / (w.size_sigma * length))
    k_amp = _kernel(m, (turn.amplitude - episode.target_amplitude) / w.amplitude_sigma)
    k_speed = _kernel(m, (turn.mean_speed - episode.target_speed) / w.speed_sigma)
    share = m.clip(turn.dx / length, 0.0, 1.0)
    return share * k_size * k_amp * k_speed * turn.valid_fraction


def symmetry_error(turn: CompletedTurn, sigma: float) -> Scalar:
    """S: squared, scaled differences of this turn and the previous one (amplitude with
    σ_β, duration and lateral span relative to their means)."""
    mean_dur = 0.5 * (turn.duration + turn.prev_duration)
    mean_span = 0.5 * (turn.span + turn.prev_span)
    return (
        ((turn.amplitude - turn.prev_amplitude) / sigma) ** 2
        + ((turn.duration - turn.prev_duration) / (0.15 * mean_dur + 1e-9)) ** 2
        + ((turn.span - turn.prev_span) / (0.15 * mean_span + 0.05)) ** 2
    )


def _smoothness(action: Any, prev_action: Any, weight: float, m: Any) -> Scalar:
    if m is np:  # np.sum over axis 0 adds the rows in order, as the loop below does
        diff = action - prev_action
        return -weight * np.sum(diff * diff, axis=0) / len(action)
    total = 0.0
    for a, p in zip(action, prev_action, strict=True):
        total += (a - p) * (a - p)
    return -weight * total / len(action)


def _credit(state: TaskState, phys: Physical, m: Any) -> Scalar:
    """Φ = clip(min(φ_β, φ_x), 0, 1) of the current turn at ``phys``: φ_β = (dβ + β*)/(2β*)
    is how far β has swung, φ_x = (x − x0)/L* how far the turn has advanced."""
    ep, tr = state.episode, state.turn
    phase_beta = (tr.direction * phys.beta + ep.target_amplitude) / (2.0 * ep.target_amplitude)
    phase_x = (phys.x - tr.x0) / ep.target_turn_length
    return m.clip(m.minimum(phase_beta, phase_x), 0.0, 1.0)


def _turn_terms_v0(turn: CompletedTurn, episode: Episode, params: TaskParams) -> tuple[Scalar, ...]:
    """(progress payback, amplitude, symmetry) of a completed v0 turn."""
    m = xp(turn.amplitude)
    w = params.reward
    amp_t = episode.target_amplitude
    turn_speed = _kernel(m, (turn.mean_speed - episode.target_speed) / w.speed_sigma)
    amp_match = _kernel(m, (turn.amplitude - amp_t) / w.amplitude_sigma)
    has_prev = (turn.prev_amplitude >= 0.0) & (turn.full > 0.5)
    shortfall = m.maximum(amp_t - turn.amplitude, 0.0)
    sym = m.exp(-symmetry_error(turn, w.amplitude_sigma))
    return (
        turn_speed * shortfall / amp_t,
        w.turn * turn_speed * amp_match,
        has_prev * (w.symmetry * turn_speed * amp_match * sym),
    )


def reward_v0(
    prev: TaskState,
    new: TaskState,
    completed: CompletedTurn,
    done: Scalar,
    action: Any,
    reason: Scalar,
    params: TaskParams,
) -> dict[str, Scalar]:
    """WedgeTurn-v0's reward components (kept for reproducibility; see its docstring)."""
    m = xp(new.phys.v)
    w, ep = params.reward, prev.episode
    amp_t = ep.target_amplitude
    speed_match = _kernel(m, (new.phys.v - ep.target_speed) / w.speed_sigma)
    progress = speed_match * (prev.turn.direction * (new.phys.beta - prev.phys.beta)) / amp_t
    short, r_amp, r_sym = on_completed(_turn_terms_v0, completed, ep, done, params, m, 3)
    progress = progress - short
    return {
        "speed": w.speed * params.dt * speed_match,
        # capped at one full swing: a step that ends past a stop spins β (1/V in Eq. 12)
        "progress": w.progress * m.clip(progress, -2.0, 2.0),
        "amplitude": r_amp,
        "symmetry": r_sym,
        "smoothness": _smoothness(action, prev.prev_action, w.smoothness, m),
        "termination": (reason > 0) * -w.termination,
    }


# -- termination --------------------------------------------------------------------------------
def terminate(
    v_min: Scalar, abs_beta_max: Scalar, phys: Physical, params: TaskParams, m: Any = None
) -> Scalar:
    """Termination code (0: running), detected at every RK4 stage (first match wins)."""
    m = m or xp(phys.v)
    return m.where(
        v_min < params.stop_speed,
        STOPPED,
        m.where(
            abs_beta_max >= 0.5 * math.pi,
            TURNED_UPHILL,
            m.where(
                m.abs(phys.y) > params.corridor_half_width,
                LEFT_CORRIDOR,
                m.where(phys.v > params.max_speed, TOO_FAST, 0),
            ),
        ),
    )


# -- reset and step -----------------------------------------------------------------------------
def initial_state(params: TaskParams, episode: Episode, v0: Scalar, beta0: Scalar) -> TaskState:
    """The state at reset.  The first turn goes away from the side β0 lies on."""
    m = xp(v0, beta0, *episode)
    n = next((np.shape(v) for v in (v0, beta0, *episode) if np.ndim(v)), None)
    zero = 0.0 if n is None else np.zeros(n)
    direction = m.where(beta0 > 0.0, -1.0, 1.0) + zero
    amp = episode.target_amplitude
    full = m.where(-direction * beta0 >= MIN_TURN_FRACTION * amp, 1.0, 0.0) + zero
    held = SkiControls(*(c + zero for c in initial_controls(params, episode.slope, beta0)))
    # v1: the action that holds the initial stance; v0: zeros.
    if params.version == "v1":
        prev = np.clip(controls_to_action(held, params), -1.0, 1.0)
    else:
        prev = np.zeros((params.action_dim, *(n or ())))
    return TaskState(
        phys=Physical(zero, v0 + zero, beta0 + zero, zero, zero, zero),
        episode=Episode(*(e + zero for e in episode)),
        turn=TurnTracker(
            direction=direction,
            t0=zero,
            x0=zero,
            y_min=zero,
            y_max=zero,
            distance=zero,
            extreme=direction * beta0 + zero,
            full=full,
            credit=zero,
            invalid_time=zero,
            prev_amplitude=zero - 1.0,
            prev_duration=zero,
            prev_span=zero,
            prev_dx=zero,
            count=zero,
        ),
        controls=held,
        prev_action=tuple(prev.tolist()) if n is None else prev + zero,
    )


def task_step(state: TaskState, action: Any, params: TaskParams) -> StepOutput:
    """Advance the task by one control interval with ``action`` (already clipped to [−1, 1]).

    ``action`` is a length-k float sequence (scalar state) or a ``(k, N)`` array.
    """
    p, ep, _tr = state.phys, state.episode, state.turn
    m = xp(p.v)
    dt = params.dt
    alpha_trig = slope_trig(ep.slope, m)
    held = hold_controls(action_to_controls(action, params), state.controls, params, m)
    applied, mu_eff, turn_coef, scale, terms = balance(
        held, p.beta, ep.slope, alpha_trig, params, m
    )
    res = rk4(
        (p.v, p.beta, p.x, p.y),
        ep.slope,
        mu_eff,
        turn_coef,
        dt,
        params.n_substeps,
        alpha_trig=alpha_trig,
        m=m,
    )
    v, beta, x, y = res.state
    # dβ/dt = g F / V (Eq. 12) at the new state under the controls just applied: what the
    # skier feels.  V is floored as in the RK4 stages; below stop_speed the episode ends.
    beta_dot = GRAVITY * F(ep.slope, beta, turn_coef, alpha_trig, m) / m.maximum(v, V_FLOOR)
    phys = Physical(p.t + dt, v, beta, x, y, beta_dot)
    reason = terminate(res.v_min, res.abs_beta_max, phys, params, m)
    val = validity(phys, terms, params, m) if params.version == "v1" else _ALWAYS_VALID
    turn, completed, done = track_turn(state, phys, val.valid, reason, params, m)
    new = TaskState(phys, ep, turn, held, action.copy() if m is np else tuple(action))
    if params.version == "v1":
        components = reward(state, new, completed, done, action, reason, val.valid, params)
    else:
        components = reward_v0(state, new, completed, done, action, reason, params)
    total = sum(components.values())
    lean = m.arctan(m.abs(turn_coef))
    return StepOutput(
        new, total, components, reason, applied, mu_eff, lean, scale, val, done, completed
    )


def track_turn(
    state: TaskState,
    phys: Physical,
    valid: Scalar,
    reason: Scalar,
    params: TaskParams,
    m: Any = None,
) -> tuple[TurnTracker, CompletedTurn | None, Scalar]:
    """(new tracker, the turn just completed, whether one completed).  A single skier
    gets None for the turn on the steps that complete none.

    A turn ends when β reaches ±0.9999 of the target amplitude, or when β reverses after
    passing MIN_TURN_FRACTION of it; on completion the direction flips and the trackers
    restart.
    """
    tr, ep = state.turn, state.episode
    m = m or xp(phys.v)
    d = tr.direction
    amp_t = ep.target_amplitude
    d_beta = d * phys.beta
    extreme = m.maximum(d_beta, tr.extreme)
    y_min = m.minimum(phys.y, tr.y_min)
    y_max = m.maximum(phys.y, tr.y_max)
    distance = tr.distance + 0.5 * (state.phys.v + phys.v) * params.dt
    invalid_time = tr.invalid_time + params.dt * (1.0 - valid)
    reached = d_beta >= TURN_END_FRACTION * amp_t
    reversed_ = (d * (phys.beta - state.phys.beta) < 0.0) & (extreme >= MIN_TURN_FRACTION * amp_t)
    done = (reached | reversed_) & (reason == 0)
    credit = _credit(state, phys, m) if params.version == "v1" else tr.credit
    if m is not np and not done:  # most scalar steps: only the running trackers move
        tracker = TurnTracker(
            d,
            tr.t0,
            tr.x0,
            y_min,
            y_max,
            distance,
            extreme,
            tr.full,
            credit,
            invalid_time,
            tr.prev_amplitude,
            tr.prev_duration,
            tr.prev_span,
            tr.prev_dx,
            tr.count,
        )
        return tracker, None, done
    duration = phys.t - tr.t0
    span = y_max - y_min
    dx = phys.x - tr.x0
    completed = CompletedTurn(
        direction=d,
        amplitude=extreme,
        duration=duration,
        dx=dx,
        span=span,
        mean_speed=distance / duration,
        valid_fraction=m.clip(1.0 - invalid_time / duration, 0.0, 1.0),
        full=tr.full,
        prev_amplitude=tr.prev_amplitude,
        prev_duration=tr.prev_duration,
        prev_span=tr.prev_span,
    )
    new_d = m.where(done, -d, d)
    tracker = TurnTracker(
        direction=new_d,
        t0=m.where(done, phys.t, tr.t0),
        x0=m.where(done, phys.x, tr.x0),
        y_min=m.where(done, phys.y, y_min),
        y_max=m.where(done, phys.y, y_max),
        distance=m.where(done, 0.0, distance),
        extreme=m.where(done, new_d * phys.beta, extreme),
        full=m.where(done, 1.0, tr.full),
        credit=m.where(done, 0.0, credit),
        invalid_time=m.where(done, 0.0, invalid_time),
        prev_amplitude=m.where(done, m.where(tr.full > 0.5, extreme, -1.0), tr.prev_amplitude),
        prev_duration=m.where(done, duration, tr.prev_duration),
        prev_span=m.where(done, span, tr.prev_span),
        prev_dx=m.where(done, dx, tr.prev_dx),
        count=tr.count + done,
    )
    return tracker, completed, done


_REASON_NAMES = np.asarray(TERMINATION_REASONS, dtype=object)
_REWARD_KEYS = {
    v: tuple(("reward_" + n, n) for n in names) for v, names in REWARD_COMPONENTS.items()
}


# -- info and observation -----------------------------------------------------------------------
def _as_int(value: Scalar) -> Any:
    return value.astype(np.int64) if isinstance(value, np.ndarray) else int(value)


def reset_info(state: TaskState) -> dict[str, Any]:
    """The ``info`` of a reset (floats, or arrays for the batched env)."""
    p, ep = state.phys, state.episode
    return {
        "t": p.t,
        "x": p.x,
        "y": p.y,
        "speed": p.v,
        "beta": p.beta,
        "turn_direction": state.turn.direction,
        "slope": ep.slope,
        "target_speed": ep.target_speed,
        "target_amplitude": ep.target_amplitude,
        "target_turn_length": ep.target_turn_length,
        "turns_completed": _as_int(state.turn.count),
    }


def info(out: StepOutput, params: TaskParams) -> list[tuple[dict[str, Any], Any]]:
    """The ``info`` of a step as (entries, where) groups: ``where`` is None (every step) or
    the mask of the skiers that report the entries (a bool for one skier).  The scalar env
    merges the groups that apply; the vector env batches them with their masks."""
    s, c = out.state, out.controls
    p = s.phys
    # A terminating step may end past a stop or a turn uphill inside the RK4 step: the info
    # stays physical (no-ops while the episode runs: V ≥ stop_speed, |β| < 90°).
    m = xp(p.v)
    speed, beta = m.maximum(p.v, 0.0), m.clip(p.beta, -0.5 * math.pi, 0.5 * math.pi)
    every: dict[str, Any] = {
        "t": p.t,
        "x": p.x,
        "y": p.y,
        "speed": speed,
        "beta": beta,
        "beta_dot": p.beta_dot,
        "turn_direction": s.turn.direction,
        "load_left": c.load_left,
        "load_right": 1.0 - c.load_left,  # Eq. (8)
        "gamma_left": c.gamma_left,
        "gamma_right": c.gamma_right,
        "psi_left": c.psi_left,
        "psi_right": c.psi_right,
        "mu_eff": out.mu_eff,
        "turns_completed": _as_int(s.turn.count),
    }
    if params.version == "v1":
        v = out.validity
        every["lean"] = out.lean
        every["balance_scale"] = out.balance_scale
        every["turn_radius"] = v.radius
        every["reversed_slip"] = v.reversed_slip
        every["valid"] = v.valid
    components = out.components
    for key, name in _REWARD_KEYS[params.version]:
        every[key] = components[name]
    t = out.completed
    if t is None:  # a single skier on a step that completes no turn
        return [(every, None)] + (
            []
            if not out.reason
            else [({"termination_reason": TERMINATION_REASONS[out.reason]}, True)]
        )
    turn = {
        "turn_direction_done": t.direction,
        "turn_beta_extreme": t.direction * t.amplitude,
        "turn_duration": t.duration,
        "turn_dx": t.dx,
        "turn_lateral_span": t.span,
        "turn_mean_speed": t.mean_speed,
    }
    if params.version == "v1":
        turn["turn_valid_fraction"] = t.valid_fraction
    return [
        (every, None),
        (turn, out.turn_done),
        ({"termination_reason": _REASON_NAMES[out.reason]}, out.reason > 0),
    ]


def observation_bounds(params: TaskParams) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the observation, in the order of ``params.obs_names``."""
    vmax = params.max_speed
    w = params.corridor_half_width
    rate = params.max_beta_rate
    low = [0.0, -vmax, -1.0, -1.0, -rate, -w, -1.0, 0.0, 0.0]
    high = [vmax, vmax, 1.0, 1.0, rate, w, 1.0, 0.5 * math.pi, 0.25 * math.pi]
    if params.version == "v1":
        high[7] = 85.0 * DEG  # the largest target amplitude
        lim = params.control_limits
        low += [1.0, 0.0, 0.0, -lim.gamma_left, 0.0, 0.0, 0.0]
        high += [30.0, MAX_TURN_ADVANCE_OBS, 1.0, 0.0, lim.gamma_right, lim.psi_left, lim.psi_right]
    return np.array(low, dtype=np.float32), np.array(high, dtype=np.float32)


def _obs_components(state: TaskState, m: Any, version: str) -> list[Scalar]:
    """The observation entries in the order of ``obs_names`` (one definition for both)."""
    p, ep, tr = state.phys, state.episode, state.turn
    out = [
        p.v,
        p.v - ep.target_speed,
        m.sin(p.beta),
        m.cos(p.beta),
        p.beta_dot,
        p.y,
        tr.direction,
        ep.target_amplitude,
        ep.slope,
    ]
    if version == "v1":
        out += [ep.target_turn_length, p.x - tr.x0, *state.controls]
    return out


def observe(state: TaskState, low: np.ndarray, high: np.ndarray, version: str) -> np.ndarray:
    """Observation (float32, clipped to [low, high]); shape (k,) or (N, k)."""
    m = xp(state.phys.v)
    if m is np:
        # Component-first (k, N) with in-place bounds is ~1.6x faster than np.clip of an
        # (N, k) stack; clipping in float64 then casting equals casting then clipping.
        obs = np.stack(_obs_components(state, m, version))
        np.maximum(obs, low[:, None], out=obs)
        np.minimum(obs, high[:, None], out=obs)
        return obs.T.astype(np.float32, order="C")
    obs = np.array(_obs_components(state, m, version), dtype=np.float32)
    np.maximum(obs, low, out=obs)
    return np.minimum(obs, high, out=obs)


__all__ = [
    "OBS_NAMES",
    "OBS_NAMES_V0",
    "RESET_OPTIONS",
    "TERMINATION_REASONS",
    "CompletedTurn",
    "Episode",
    "FloatMath",
    "Physical",
    "RewardWeights",
    "TaskParams",
    "TaskState",
    "TurnTracker",
    "make_task_params",
    "reward",
    "task_step",
]
