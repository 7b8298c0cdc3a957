"""Every setting of the task: its keyword argument, unit, range and reset option.

:class:`TaskParams` holds what an episode uses (SI units, radians inside), built and
validated from the env's keyword arguments by :func:`make_task_params`; each field's
metadata (:func:`param`) drives the kwargs, the constructor's signature, the validation
messages, the docstring's argument table and the reset options (:func:`parse_reset_options`,
:func:`draw_reset_values`).  :data:`VERSIONS` names what a task version changes.
"""

from __future__ import annotations

import inspect
import math
import numbers
from dataclasses import dataclass, field, fields, replace
from typing import Any, ClassVar, NamedTuple

import numpy as np

from wedge_env.params import DEG, GRAVITY, PAPER, TURN_END_FRACTION, check_range, interval_text
from wedge_env.physics import V_FLOOR, FloatMath, SkiControls, array_namespace
from wedge_env.region import (
    CANDIDATES,
    central_task,
    first_feasible,
    region_mismatch,
    shipped_region,
)

#: Episode length at registration: 30 s of skiing at the default dt = 0.02 s.
MAX_EPISODE_STEPS = 1500

TASK_VERSIONS = ("v0", "v1", "v2")
ACTION_MODES = ("physical", "paper")
ACTION_NAMES = {
    "physical": ("load_left", "attack_left", "attack_right", "edge_left", "edge_right"),
    "paper": ("load_left", "attack_share_left", "edge_share_left"),
}


class VersionRules(NamedTuple):
    """What a task version changes in the shared machinery: the one place that names the
    versions' differences (v0 and v1 kept so that their results re-run bit for bit).  The
    fields after ``settings`` are v2's additions (False: v0/v1 behaviour)."""

    #: Number of observation entries (v0: the first 9 of
    #: :data:`~wedge_env.task.observe.OBSERVATION`).
    obs_size: int
    #: Balance by a lean limit on the snow reaction (v1), or by |F| ≤ max_lateral_accel_g
    #: (v0, Eq. 20); the lean and the balance scale are reported with the lean limit.
    lean_limit: bool
    #: The model-validity measure is computed, reported and costed.
    validity: bool
    #: The reward is v1's (per-turn progress potential Φ, turn quality Q), else v0's.
    turn_potential: bool
    #: The first ``prev_action`` is the action that holds the initial stance (v0: zeros).
    stance_action: bool
    #: v0's observation bounds: |dβ/dt| ≤ g (1 + T_max)/stop_speed, β* ≤ 90°.
    legacy_bounds: bool
    #: The settings the version starts from (kwargs given win).
    settings: dict[str, Any]
    #: v2: the held controls keep to the paper's leg geometry, Ψ^(l) + Ψ^(r) ≥ γ^(r) − γ^(l)
    #: (Section 3, Fig. 4, Eq. 29 with κ ≥ 1): where a command breaks it, the ski tips
    #: touch and the wedge is narrowed (or the edges raised) onto it
    #: (:func:`~wedge_env.task.dynamics.leg_geometry`).
    leg_geometry: bool = False
    #: v2: the reversed side-slip of each ski uses its own yaw rate ω_i = dβ/dt + dγ_i/dt,
    #: and a step with μ_eff < ``min_cutting_mu`` (the near-carving regime the paper
    #: excludes) is invalid; v1 uses ω = dβ/dt for both skis and no cutting floor.
    ski_yaw_validity: bool = False
    #: v2: the lean limit acts on the tilt of the full snow reaction, atan hypot(T, μ_eff)
    #: (across and fore-aft); v1 on its across part atan|T| only.
    full_tilt: bool = False
    #: v2: the reset stance raises its edges where the transition load would clip, so that
    #: F = 0 (Eq. 20) at the first step on every slope it can balance.
    balanced_reset: bool = False
    #: v2: the observation is divided by each entry's documented power-of-two scale
    #: (:data:`~wedge_env.task.observe.OBSERVATION`), so that no running normalisation is
    #: needed; dividing by 2^k is exact, so :func:`~wedge_env.task.observe.physical_obs`
    #: gives back the physical float32 values bit for bit.
    scaled_obs: bool = False


_V1 = VersionRules(
    obs_size=16,
    lean_limit=True,
    validity=True,
    turn_potential=True,
    stance_action=True,
    legacy_bounds=False,
    settings={},
)
#: Task version -> what it changes.  v2 is v1 with issue 19's physics and the scaled
#: observation; v0 starts with the rate limits off and no side-slip floor (which may still
#: be set) at dt = 0.02 s.
VERSIONS = {
    "v2": _V1._replace(
        leg_geometry=True,
        ski_yaw_validity=True,
        full_tilt=True,
        balanced_reset=True,
        scaled_obs=True,
    ),
    "v1": _V1,
    "v0": VersionRules(
        obs_size=9,
        lean_limit=False,
        validity=False,
        turn_potential=False,
        stance_action=False,
        legacy_bounds=True,
        settings={
            "task_version": "v0",
            "max_load_rate": math.inf,
            "max_attack_rate_deg": math.inf,
            "max_edge_rate_deg": math.inf,
            "min_attack_deg": 0.0,
            "dt": 0.02,
        },
    ),
}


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
    ``scale`` converts the kwarg's unit to SI (``deg`` is scale = 1°, its unit "°" unless
    ``unit`` says otherwise);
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
        "unit": (unit or "°") if deg else unit,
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

    # fmt: off
    version: str = param("v1", "task_version", choices=TASK_VERSIONS, doc="task version")
    slope: float = param(PAPER.slope_deg, "slope_deg", lo=0.0, hi=45.0, deg=True, episode=True,
                         doc="slope inclination α (paper: 7°)")
    target_speed: float = param(PAPER.v0, "target_speed", lo=0.0, hi="max_speed", hi_open=True,
                                unit=" m/s", episode=True, doc="V* (paper: ≈ 3 m/s)")
    initial_speed: float = param(PAPER.v0, "initial_speed", lo="stop_speed", hi="max_speed",
                                 unit=" m/s", episode=True, doc="V0")
    target_amplitude: float = param(PAPER.beta_m_deg, "target_amplitude_deg", lo=1.0, lo_open=False,
                                    hi=85.0, deg=True, episode=True,
                                    doc="β* (the paper's β_m = 40°)")
    target_turn_length: float = param(4.5, "target_turn_length", lo=1.0, hi=30.0, unit=" m",
                                      episode=True, doc="L*, x-advance per turn (paper: ≈ 4.5 m)")
    initial_beta: float | None = param(None, "initial_beta_deg", lo=-90.0, hi=90.0, hi_open=True,
                                       deg=True, episode=True, optional=True,
                                       doc="β0; None: uniform in ±0.9999 β*")
    feasible_tasks: bool = param(False, "feasible_tasks", choices=(False, True),
                                 doc="only feasible tasks (α, V*, L*; wedge_env.region)")
    range_obs: bool = param(False, "range_obs", choices=(False, True),
                            doc="v2: observe (value − centre)/spread by known ranges")
    dt: float = param(0.02, "dt", lo=1e-3, hi=0.1, lo_open=False, unit=" s", doc="control interval")
    n_substeps: int = param(1, "n_substeps", lo=1, hi=100, lo_open=False, integer=True,
                            doc="RK4 sub-steps per control interval")
    corridor_half_width: float = param(6.0, "corridor_half_width", lo=0.0, hi=1000.0, unit=" m",
                                       doc="w, |y| beyond it ends the episode")
    stop_speed: float = param(0.3, "stop_speed", lo=V_FLOOR, hi=10.0, unit=" m/s",
                              doc="V below it ends the episode")
    max_speed: float = param(15.0, "max_speed", lo="stop_speed", hi=100.0, unit=" m/s",
                             doc="V above it ends the episode")
    max_lean: float = param(PAPER.kappa * PAPER.gamma_w_deg, "max_lean_deg", lo=1.0, hi=80.0,
                            deg=True,
                            doc="balance: largest tilt of the reaction (assumed)")
    max_lateral_acceleration: float = param(0.6, "max_lateral_accel_g", lo=0.0, hi=100.0, unit=" g",
                                            scale=GRAVITY, doc="v0 balance: limit on g|F| (Eq. 20)")
    max_load_rate: float = param(2.0, "max_load_rate", lo=0.0, hi=1e6, unit=" /s", allow_inf=True,
                                 doc="largest |dA_N/dt|")
    max_attack_rate: float = param(75.0, "max_attack_rate_deg", lo=0.0, hi=1e6, deg=True,
                                   unit="°/s", allow_inf=True, doc="largest |dγ/dt| per ski")
    max_edge_rate: float = param(120.0, "max_edge_rate_deg", lo=0.0, hi=1e6, deg=True,
                                 unit="°/s", allow_inf=True, doc="largest |dΨ/dt| per ski")
    min_attack: float = param(3.0, "min_attack_deg", lo=0.0, hi=10.0, lo_open=False, deg=True,
                              doc="smallest |γ| of each ski (side-slip)")
    ski_length: float = param(1.6, "ski_length", lo=0.5, hi=2.5, unit=" m",
                              doc="L_s, for the validity measure")
    max_reversed_slip: float = param(0.2, "max_reversed_slip", lo=0.0, hi=0.5, lo_open=False,
                                     doc="validity: largest reversed-slip share")
    min_cutting_mu: float = param(0.04, "min_cutting_mu", lo=0.0, hi=1.0, lo_open=False,
                                  doc="v2 validity: smallest μ_eff (Eq. 37), ~ ski–snow friction")
    action_mode: str = param("physical", "action_mode", choices=ACTION_MODES,
                             doc='"physical" (5 actions) or "paper" (3)')
    max_attack: float = param(30.0, "max_attack_deg", lo=0.0, hi=90.0, hi_open=True, deg=True,
                              doc="γ_max, physical mode")
    max_edge: float = param(45.0, "max_edge_deg", lo=0.0, hi=80.0, deg=True,
                            doc="Ψ_max, physical mode")
    wedge: float = param(PAPER.gamma_w_deg, "wedge_deg", lo=0.0, hi=90.0, hi_open=True, deg=True,
                         doc="γ_w, paper mode (Eq. 22)")
    leg_angle: float = param(PAPER.kappa * PAPER.gamma_w_deg, "leg_angle_deg", lo=0.0, hi=80.0,
                             deg=True, doc="Ψ_m, paper mode (Eq. 29)")
    # fmt: on
    reward: RewardWeights = field(default_factory=RewardWeights)
    #: Make-time domain randomisation: field name -> (low, high) in SI units, drawn at
    #: every reset (and autoreset) for which no reset option is given; such a field holds
    #: None (:meth:`setting` gives the value or the range).
    randomize: tuple[tuple[str, float, float], ...] = ()

    #: What this task version changes (:data:`VERSIONS`), set on construction.  Not a
    #: field, and not cached through ``__dict__``: attribute reads stay on the hot path's
    #: fast path.
    rules: ClassVar[VersionRules]

    def __post_init__(self) -> None:
        drawn = {name for name, _, _ in self.randomize}
        for f in _VALIDATION_ORDER:
            meta = f.metadata
            value = getattr(self, f.name)
            name = meta["kwarg"]
            if meta["choices"] is not None:
                if isinstance(value, np.bool_):
                    value = bool(value)
                    object.__setattr__(self, f.name, value)
                flag = isinstance(meta["choices"][0], bool)
                if value not in meta["choices"] or isinstance(value, bool) != flag:
                    raise ValueError(f"{name} must be one of {meta['choices']}, got {value!r}")
                continue
            if value is None and (meta["optional"] or f.name in drawn):
                continue
            if meta["integer"]:
                if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                    raise ValueError(f"{name} must be an integer, got {value!r}")
                object.__setattr__(self, f.name, int(value))  # np.int64(2) -> 2
                value = int(value)
            check_range(name, value, *self.bounds(f.name), **self._range_style(f.name))
        object.__setattr__(self, "rules", VERSIONS[self.version])
        if self.range_obs and not self.rules.scaled_obs:
            raise ValueError(
                f"range_obs=True needs a version with a scaled observation (v2), got "
                f"task_version={self.version!r}"
            )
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
                shown = ", ".join(f"{v / meta['scale']:g}{meta['unit']}" for v in (lo, hi))
                raise ValueError(f"{meta['kwarg']} range must have low <= high, got ({shown})")
            for v in (lo, hi):
                check_range(meta["kwarg"], v, *self.bounds(name), **self._range_style(name))
        if self.feasible_tasks:
            self._check_region()

    def _check_region(self) -> None:
        """``feasible_tasks`` needs the settings its band was computed for, and a box of
        (α, V*, L*) settings that holds a feasible task (the draw's fallback)."""
        wrong = region_mismatch(self)
        if wrong:
            raise ValueError(
                "feasible_tasks=True needs the settings its feasible band "
                f"(wedge_env/feasible_region.json) was computed for: {'; '.join(wrong)}"
            )
        shortest = shipped_region().limits.get("valid_from_length", 0.0)
        if self.region_box()[2][0] < shortest:
            raise ValueError(
                f"feasible_tasks=True needs target_turn_length >= {shortest:g} m: the feasible "
                f"band's fitted textbook is checked valid from there (shorter turns at the same "
                f"L*/V*² are sharper against the fixed ski length), got "
                f"{self.region_box()[2][0]:g} m"
            )
        if central_task(self.region_box()) is None:
            shown = []
            for name, (lo, hi) in zip(REGION_FIELDS, self.region_box(), strict=True):
                meta = _FIELDS[name].metadata
                span = interval_text(lo, hi, lo_open=False, unit=meta["unit"], scale=meta["scale"])
                shown.append(f"{meta['kwarg']} in {span}")
            raise ValueError(
                f"feasible_tasks=True: no task with {', '.join(shown)} lies in the fitted "
                "textbook's feasible band (results/feasibility): move or widen the ranges"
            )

    def region_box(self) -> tuple[tuple[float, float], ...]:
        """(low, high) of α, V*, L* (SI; low == high where fixed): the box of the draws."""
        out = []
        for name in REGION_FIELDS:
            value = self.setting(name)
            out.append(tuple(value) if isinstance(value, tuple) else (value, value))
        return tuple(out)

    # -- metadata helpers --------------------------------------------------------------------
    @staticmethod
    def field_meta(name: str) -> dict[str, Any]:
        return dict(_FIELDS[name].metadata)

    def bounds(self, name: str) -> tuple[float | None, float | None]:
        """(low, high) of field ``name`` in SI units (None: unbounded)."""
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

    def setting(self, name: str) -> Any:
        """Field ``name`` as configured: its value, or the ``(low, high)`` range that each
        episode draws it from."""
        for n, lo, hi in self.randomize:
            if n == name:
                return (lo, hi)
        return getattr(self, name)

    # -- derived quantities ----------------------------------------------------------------
    @property
    def action_dim(self) -> int:
        return 5 if self.action_mode == "physical" else 3

    @property
    def max_turn_coefficient(self) -> float:
        """Upper bound of |T| of Eq. 12 (and of μ_eff) over the action space."""
        tan_max = math.tan(self.max_edge if self.action_mode == "physical" else self.leg_angle)
        if self.rules.lean_limit:
            return min(tan_max, math.tan(self.max_lean))
        return tan_max

    @property
    def max_beta_rate(self) -> float:
        """Bound of |dβ/dt| = g|F|/V (Eq. 12) while the episode runs (V ≥ stop_speed).

        |F| ≤ sin α + T_max cos α (Eq. 20); v1 takes its maximum over slopes α ∈ (0°, 45°]
        (at tan α = 1/T_max, or at 45°), v0 the looser 1 + T_max.
        """
        t = self.max_turn_coefficient
        if self.rules.legacy_bounds:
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


def kwarg_defaults() -> dict[str, Any]:
    """Each keyword argument's default, in the kwarg's unit."""
    return {k: _FIELDS[name].metadata["default"] for k, name in KWARGS.items()}


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool | np.bool_ | str | bytes | complex) or value is None:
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
        raise ValueError(f"{kwarg} must be in {range_text(kwarg)}, got {raw:g}{meta['unit']}")
    return out


def range_text(kwarg: str) -> str:
    """The range of keyword argument ``kwarg`` in its own unit, as its messages write it:
    ``(0°, 45°]``; a bound set by another setting by that setting's name."""
    meta = _FIELDS[KWARGS[kwarg]].metadata
    if meta["choices"] is not None:
        return " or ".join(f'"{c}"' if isinstance(c, str) else repr(c) for c in meta["choices"])
    bounds = [
        b if isinstance(b, str) or b is None else b * meta["scale"]
        for b in (meta["lo"], meta["hi"])
    ]
    text = interval_text(*bounds, lo_open=meta["lo_open"], hi_open=meta["hi_open"],
                         unit=meta["unit"], scale=meta["scale"])  # fmt: skip
    text += " or inf" if meta["allow_inf"] else ""
    text += ", an integer" if meta["integer"] else ""
    return text + ("; None: " + meta["doc"].split("None: ", 1)[1] if meta["optional"] else "")


def arguments_table() -> str:
    """The rows of the env docstring's Arguments table for every :class:`TaskParams` keyword
    argument (default, meaning, range), generated from the fields' :func:`param` metadata;
    a test checks that :class:`~wedge_env.env.WedgeTurnEnv`'s docstring holds exactly these.
    Print them with ``python -c "import wedge_env.task.config as c; print(c.arguments_table())"``.
    """
    rows = []
    for kwarg, name in KWARGS.items():
        meta = _FIELDS[name].metadata
        default = meta["default"]
        shown = f'"{default}"' if isinstance(default, str) else repr(default)
        shown = repr(round(default, 4)) if isinstance(default, float) else shown
        doc = meta["doc"].split("; None: ")[0].replace("|", "\\|")
        named = meta["choices"] and all(f'"{c}"' in doc for c in meta["choices"])
        rows.append(f"| {kwarg} | {shown} | {doc if named else f'{doc}, {range_text(kwarg)}'} |")
    return "\n".join(rows)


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
    rules = VERSIONS.get(kwargs.get("task_version", "v1"))
    if rules is not None:
        kwargs = {**rules.settings, **kwargs}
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
            values[name] = None  # drawn per episode: the range is in ``randomize``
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


# -- reset options ------------------------------------------------------------------------------
def _option_array(name: str, raw: Any) -> np.ndarray:
    """A reset option as a float64 array; strings, bools and complex values are refused."""
    try:
        arr = np.asarray(raw)
        if arr.dtype.kind not in "iuf":
            raise TypeError
        out = arr.astype(np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(
            f"reset option {name!r} must be a number or a (low, high) pair, got {raw!r}"
        ) from None
    if not np.isfinite(out).all():
        raise ValueError(f"reset option {name!r} must be finite, got {raw!r}")
    return out


def parse_reset_options(
    params: TaskParams, options: dict[str, Any] | None, n: int | None
) -> dict[str, tuple[str, Any]]:
    """Validated reset ``options``: field -> ("value", v) or ("range", (low, high)), SI.

    Each option is a number, a ``(low, high)`` pair to draw uniformly from, or (for the
    vector env, n given) an array of n values, checked with the constructor's ranges; a
    bad one raises ValueError naming it.  Quantities without an option take the make-time
    range (``params.randomize``) if any.
    """
    options = dict(options or {})
    unknown = set(options) - set(RESET_OPTIONS)
    if unknown:
        raise ValueError(
            f"unknown reset option(s) {sorted(unknown)}; known options: {list(RESET_OPTIONS)}"
        )
    # field -> ("value", v) or ("range", (lo, hi)), SI units
    parsed: dict[str, tuple[str, Any]] = {
        n_: ("range", (lo, hi)) for n_, lo, hi in params.randomize
    }
    for kwarg in RESET_OPTIONS:
        name = KWARGS[kwarg]
        if options.get(kwarg) is None:
            continue
        scale = TaskParams.field_meta(name)["scale"]
        raw = options[kwarg]
        arr = _option_array(kwarg, raw) * scale
        if arr.ndim == 0:
            parsed[name] = ("value", float(arr))
        elif arr.shape == (2,):
            if not arr[0] <= arr[1]:
                unit = TaskParams.field_meta(name)["unit"]
                shown = ", ".join(f"{v / scale:g}{unit}" for v in arr)
                raise ValueError(
                    f"reset option {kwarg!r} range must have low <= high, got ({shown})"
                )
            parsed[name] = ("range", (float(arr[0]), float(arr[1])))
        elif n is not None and arr.shape == (n,):
            parsed[name] = ("value", arr)
        else:
            raise ValueError(
                f"reset option {kwarg!r} must be a number or a (low, high) pair"
                + (f" or an array of {n} values" if n is not None else "")
                + f", got shape {arr.shape}"
            )
        for c in np.atleast_1d(arr).tolist():
            try:
                replace(params, **{name: c})
            except ValueError as err:
                raise ValueError(f"reset option {kwarg!r}: {err}") from None
    return parsed


#: The episode quantities (TaskParams fields) that a ``feasible_tasks`` draw takes together.
REGION_FIELDS = ("slope", "target_speed", "target_turn_length")


def _feasible_task(
    params: TaskParams, parsed: dict[str, tuple[str, Any]], rng: Any, n: Any
) -> dict[str, Any]:
    """With ``feasible_tasks``: (α, V*, L*) drawn uniformly from their ranges restricted to
    the fitted textbook's feasible band (:mod:`wedge_env.region`), by rejection with a fixed
    number of candidates (:data:`~wedge_env.region.CANDIDATES` triples, so that every env of
    a batch makes the same draws): the first candidate inside the band, else the box's
    central feasible task (:func:`~wedge_env.region.central_task`; with the distribution's
    acceptance that happens with odds below 1e-14).  Empty (no rejection) without the flag,
    where a reset option fixes one of the three (the grid), or where none is drawn."""
    if not params.feasible_tasks:
        return {}
    kinds = [parsed.get(name, ("default", getattr(params, name))) for name in REGION_FIELDS]
    if any(kind == "value" for kind, _ in kinds) or all(kind != "range" for kind, _ in kinds):
        return {}
    fallback = central_task(params.region_box())
    if n is None:  # one call: its draws are the K × 3 scalar calls' (row-major), bit for bit
        lows = np.array([v[0] if k == "range" else v for k, v in kinds])
        highs = np.array([v[1] if k == "range" else v for k, v in kinds])
        drawn = [k == "range" for k, _ in kinds]
        grid = np.broadcast_to(lows, (CANDIDATES, 3)).copy()
        grid[:, drawn] = rng.uniform(lows[drawn], highs[drawn], size=(CANDIDATES, sum(drawn)))
        picked = tuple(float(v) for v in first_feasible(*grid.T, fallback, np))
        return dict(zip(REGION_FIELDS, picked, strict=True))
    columns: list[list[Any]] = [[], [], []]
    for _ in range(CANDIDATES):  # one draw per env and call (the vector env's generators)
        for column, (kind, value) in zip(columns, kinds, strict=True):
            ranged = kind == "range"
            column.append(rng.uniform(value[0], value[1], size=n) if ranged else np.full(n, value))
    xp = array_namespace(*(c[0] for c in columns))
    xp = np if xp is FloatMath else xp
    picked = first_feasible(*(xp.stack(c) for c in columns), fallback, xp)
    return dict(zip(REGION_FIELDS, picked, strict=True))


def draw_reset_values(
    params: TaskParams,
    options: dict[str, Any] | None,
    rng: Any,
    n: int | None,
    parsed: dict[str, tuple[str, Any]] | None = None,
) -> dict[str, Any]:
    """The episode's values (floats, or arrays of n) for ``options`` (or their ``parsed``
    form), drawn with ``rng``; every option is checked before anything is drawn, so a bad
    one leaves ``rng`` where it was.  With ``params.feasible_tasks`` the slope, V* and L*
    are drawn together inside the feasible band (:func:`_feasible_task`)."""
    if parsed is None:
        parsed = parse_reset_options(params, options, n)
    values: dict[str, Any] = _feasible_task(params, parsed, rng, n)
    for kwarg in RESET_OPTIONS:
        name = KWARGS[kwarg]
        if name in values:
            continue
        kind, value = parsed.get(name, ("default", getattr(params, name)))
        if kind == "range":
            draw = rng.uniform(value[0], value[1], size=n)
            value = float(draw) if n is None else draw
        values[name] = value
    if values["initial_beta"] is None:
        bound = TURN_END_FRACTION * values["target_amplitude"]
        draw = rng.uniform(-1.0, 1.0, size=n) * bound
        values["initial_beta"] = float(draw) if n is None else draw
    return values


def env_signature(*leading: inspect.Parameter) -> inspect.Signature:
    """An env constructor's signature from the parameter metadata, after ``leading``."""
    kw = inspect.Parameter.KEYWORD_ONLY
    params = [inspect.Parameter(k, kw, default=v) for k, v in kwarg_defaults().items()]
    params.append(inspect.Parameter("reward_weights", kw, default=None))
    return inspect.Signature([*leading, *params])
