"""The observation, as one table of (name, value, low, high).

:data:`OBSERVATION` is the only place the observation's layout is written: the env's
observation space (:func:`observation_bounds`), the observation itself (:func:`observe`),
the env docstring's observation table (checked against :func:`observation_table` by a
test) and every policy's reading of it (:func:`obs_entry`, by name) come from it.
WedgeTurn-v0 observes the first :attr:`~wedge_env.task.config.VersionRules.obs_size`
entries, so an entry's index is the same in every version.

WedgeTurn-v2 (:attr:`~wedge_env.task.config.VersionRules.scaled_obs`) observes each entry
divided by its ``scale``: a power of two of the entry's unit, chosen so that the values of
real turns are of order 0.1–1 and the task entries (slope, β*, L*, V* through the speed
error) spread over their ranges, with no running normalisation (VecNormalize) needed.  A
division by 2^k is exact in floating point, so :func:`physical_obs` (and
:func:`obs_entry` given the task) recover the physical float32 values bit for bit: a
policy that reads them behaves on v2 exactly as on a physical observation.

``range_obs=True`` (v2 only) observes instead each entry as (value − centre) / spread, the
centres and spreads of :data:`RANGE_OBS`, fixed numbers (a model sees the same numbers for
the same state whatever the env's other arguments).  They come from known ranges, not from
running statistics: the task entries' from the task distribution's ranges
(:data:`wedge_env.grid.RANGES`, mapped onto [−1, 1]), β's from the paper's β_m, and the held
controls' from their action ranges at the default limits.  Power-of-two scales leave a task
entry a narrow spread over the distribution (slope 6–10° observed as 0.42–0.70), which a
network trained without VecNormalize learns slowly from (results/generalist/tuning.md).
The map is affine, so :func:`physical_obs` gives back the physical values to about one
float32 rounding of the value (measured: up to 1 ulp), not bit for bit; a policy that reads
them acts almost, not exactly, as on v2 (the fitted textbook's grid returns differ by up to
0.1).  The score's references therefore ski without it (``training.evaluate``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from wedge_env.grid import RANGES
from wedge_env.params import DEG, PAPER
from wedge_env.physics import FloatMath, Scalar, array_namespace
from wedge_env.task.config import VERSIONS, TaskParams
from wedge_env.task.state import TaskState

#: Largest turn advance the observation reports [m] (longer straight runs are clipped).
MAX_TURN_ADVANCE_OBS = 100.0


class ObsEntry(NamedTuple):
    """One observation entry: its name, its value in a state, its bounds for a task, and its
    row of the env docstring's table.

    ``value`` is an expression in ``ph`` (:class:`~wedge_env.task.state.Physical`), ``ep``
    (:class:`~wedge_env.task.state.Episode`), ``tr`` (the
    :class:`~wedge_env.task.state.TurnTracker`), ``c`` (the held
    :class:`~wedge_env.physics.SkiControls`) and ``xp`` (the array namespace).
    """

    name: str
    value: str
    low: Callable[[TaskParams], float]
    high: Callable[[TaskParams], float]
    label: str
    low_doc: str
    high_doc: str
    unit: str
    #: v2: the observation holds value / scale (a power of two, in ``unit``).
    scale: float = 1.0


def _amplitude_high(p: TaskParams) -> float:
    """The largest target amplitude the kwarg allows (v0's bound: 90°)."""
    return 0.5 * math.pi if p.rules.legacy_bounds else p.bounds("target_amplitude")[1]


def _limits(name: str) -> tuple[Callable[[TaskParams], float], Callable[[TaskParams], float]]:
    """(low, high) read from the parameter ``name``'s own range."""
    return (lambda p: p.bounds(name)[0]), (lambda p: p.bounds(name)[1])


def _zero(p: TaskParams) -> float:
    return 0.0


def _one(p: TaskParams) -> float:
    return 1.0


def _minus_one(p: TaskParams) -> float:
    return -1.0


# fmt: off
#: The observation of WedgeTurn-v1, in order (v0: the first 9 entries).
OBSERVATION = (
    ObsEntry("speed", "ph.v",
             _zero, lambda p: p.max_speed, "speed V", "0", "max_speed", "m/s", 8.0),
    ObsEntry("speed_error", "ph.v - ep.target_speed",
             lambda p: -p.max_speed, lambda p: p.max_speed,
             "speed error V − V*", "−max_speed", "max_speed", "m/s", 4.0),
    ObsEntry("sin_beta", "xp.sin(ph.beta)",
             _minus_one, _one, "sin β", "−1", "1", "–"),
    ObsEntry("cos_beta", "xp.cos(ph.beta)",
             _minus_one, _one, "cos β", "−1", "1", "–"),
    ObsEntry("beta_dot", "ph.beta_dot",
             lambda p: -p.max_beta_rate, lambda p: p.max_beta_rate,
             "dβ/dt (Eq. 12, at the new state under the last controls)", "−ω_max", "ω_max",
             "rad/s", 2.0),
    ObsEntry("lateral_position", "ph.y",
             lambda p: -p.corridor_half_width, lambda p: p.corridor_half_width,
             "lateral position y", "−w", "w", "m", 8.0),
    ObsEntry("turn_direction", "tr.direction",
             _minus_one, _one, "turn direction (+1 left, −1 right)", "−1", "1", "–"),
    ObsEntry("target_amplitude", "ep.target_amplitude",
             _zero, _amplitude_high, "target amplitude β*", "0", "85°", "rad"),
    ObsEntry("slope", "ep.slope",
             _zero, _limits("slope")[1], "slope angle α", "0", "π/4", "rad", 0.25),
    ObsEntry("target_turn_length", "ep.target_turn_length",
             *_limits("target_turn_length"), "target turn length L*", "1", "30", "m", 8.0),
    ObsEntry("turn_advance", "ph.x - tr.x0",
             _zero, lambda p: MAX_TURN_ADVANCE_OBS,
             "turn advance x − x_turn start", "0", "100", "m", 8.0),
    ObsEntry("load_left", "c.load_left",
             _zero, _one, "held load A_N^(l)", "0", "1", "–"),
    ObsEntry("attack_left", "c.gamma_left",
             lambda p: -p.control_limits.gamma_left, _zero, "held γ^(l)", "−γ_max", "0", "rad",
             0.5),
    ObsEntry("attack_right", "c.gamma_right",
             _zero, lambda p: p.control_limits.gamma_right, "held γ^(r)", "0", "γ_max", "rad",
             0.5),
    ObsEntry("edge_left", "c.psi_left",
             _zero, lambda p: p.control_limits.psi_left, "held Ψ^(l)", "0", "Ψ_max", "rad", 0.5),
    ObsEntry("edge_right", "c.psi_right",
             _zero, lambda p: p.control_limits.psi_right, "held Ψ^(r)", "0", "Ψ_max", "rad", 0.5),
)
# fmt: on

#: The names of the v1 observation entries, in order.
OBS_NAMES = tuple(e.name for e in OBSERVATION)
#: The names of the v0 observation entries (the first ones of :data:`OBS_NAMES`).
OBS_NAMES_V0 = OBS_NAMES[: VERSIONS["v0"].obs_size]
#: Observation entry name -> its index (the same in v0 and v1).
OBS_INDEX = {name: i for i, name in enumerate(OBS_NAMES)}


#: Entry scales (the v2 observation holds value / scale; a power of two each).
OBS_SCALE = np.array([e.scale for e in OBSERVATION])
assert all(math.frexp(s)[0] == 0.5 for s in OBS_SCALE), "scales must be powers of two"


def _mid_half(low: float, high: float) -> tuple[float, float]:
    return 0.5 * (low + high), 0.5 * (high - low)


_BETA_M = PAPER.beta_m_deg * DEG
_SPEED = _mid_half(*RANGES["target_speed"])
_SLOPE = tuple(x * DEG for x in _mid_half(*RANGES["slope_deg"]))
_LENGTH = _mid_half(*RANGES["target_turn_length"])
_ATTACK = TaskParams().max_attack  # the default limits (a fixed map, whatever the env's)
_EDGE = TaskParams().max_edge
# fmt: off
#: ``range_obs=True``: entry name -> (centre, spread, where they come from), in the entry's
#: physical unit; the observation holds (value − centre) / spread.
RANGE_OBS: dict[str, tuple[float, float, str]] = {
    "speed": (_SPEED[0], _SPEED[1], "V* range of the distribution"),
    "speed_error": (0.0, _SPEED[1], "half the V* range"),
    "sin_beta": (0.0, math.sin(_BETA_M), "±sin β_m (paper: β_m = 40°)"),
    "cos_beta": (0.5 * (1.0 + math.cos(_BETA_M)), 0.5 * (1.0 - math.cos(_BETA_M)),
                 "[cos β_m, 1]"),
    "beta_dot": (0.0, 2.0 * _BETA_M * _SPEED[0] / _LENGTH[0],
                 "2β_m V*/L* at the centres: a turn's mean rate"),
    "lateral_position": (0.0, _LENGTH[0] * math.tan(_BETA_M) / math.pi,
                         "L* tan β_m / π: a sine path's amplitude"),
    "turn_direction": (0.0, 1.0, "±1"),
    "target_amplitude": (_BETA_M, 10.0 * DEG, "β_m ± 10° (the distribution holds β_m)"),
    "slope": (_SLOPE[0], _SLOPE[1], "slope range of the distribution"),
    "target_turn_length": (_LENGTH[0], _LENGTH[1], "L* range of the distribution"),
    "turn_advance": (0.5 * _LENGTH[0], 0.5 * _LENGTH[0], "[0, L*] at the centre"),
    "load_left": (0.5, 0.5, "[0, 1]"),
    "attack_left": (-0.5 * _ATTACK, 0.5 * _ATTACK, "[−γ_max, 0] at the default γ_max"),
    "attack_right": (0.5 * _ATTACK, 0.5 * _ATTACK, "[0, γ_max] at the default γ_max"),
    "edge_left": (0.5 * _EDGE, 0.5 * _EDGE, "[0, Ψ_max] at the default Ψ_max"),
    "edge_right": (0.5 * _EDGE, 0.5 * _EDGE, "[0, Ψ_max] at the default Ψ_max"),
}
# fmt: on
assert tuple(RANGE_OBS) == OBS_NAMES
_RANGE_CENTRE = np.array([RANGE_OBS[n][0] for n in OBS_NAMES])
_RANGE_SPREAD = np.array([RANGE_OBS[n][1] for n in OBS_NAMES])


def obs_mode(params: TaskParams) -> str:
    """The key of a task's observation map: its version, or ``"v2-range"`` (``range_obs``)."""
    return f"{params.version}-range" if params.range_obs else params.version


def _affine(mode: str, size: int) -> tuple[np.ndarray, np.ndarray] | None:
    """(centre, 1/scale) of the map value -> (value − centre) / scale (None: identity)."""
    if mode.endswith("-range"):
        return _RANGE_CENTRE[:size], 1.0 / _RANGE_SPREAD[:size]
    if VERSIONS[mode].scaled_obs:
        return np.zeros(size), 1.0 / OBS_SCALE[:size]
    return None


#: Observation map (:func:`obs_mode`) -> its task version: each version's own, and
#: ``range_obs``'s for the versions with a scaled observation.
_MODES = {v: v for v in VERSIONS} | {f"{v}-range": v for v, r in VERSIONS.items() if r.scaled_obs}


def obs_entry(obs: Any, name: str, params: TaskParams | None = None) -> Any:
    """The entry ``name`` of an observation: a float of one ``(n,)`` observation, or the
    ``(N,)`` column of a batch ``(N, n)``, in its physical unit where ``params`` (the
    task the observation is of) is given (v2 observes it scaled, see :func:`physical_obs`).
    Policies read the observation through this."""
    i = OBS_INDEX[name]
    if params is None:
        return obs[..., i]
    return physical_obs(np.asarray(obs)[..., i : i + 1], params, first=i)[..., 0]


def physical_obs(obs: Any, params: TaskParams, first: int = 0) -> Any:
    """An observation (or a batch) of the task ``params`` in physical units: v2's entries
    times their :attr:`ObsEntry.scale` (exact: powers of two), ``range_obs``'s times their
    spread plus their centre (to float32 rounding), v0/v1's unchanged.  ``first``: the
    index of the observation's first entry (for a slice of the entries)."""
    affine = _AFFINE[obs_mode(params)]
    if affine is None:
        return obs
    obs = np.asarray(obs)
    centre, inv = (a[first : first + obs.shape[-1]] for a in affine)
    if params.range_obs:  # affine: in float64, then one rounding to the observation's dtype
        return (obs / inv + centre).astype(obs.dtype)
    return obs * (1.0 / inv).astype(obs.dtype)  # powers of two: exact in its own dtype


def obs_names(params: TaskParams) -> tuple[str, ...]:
    """The observation entries of a task."""
    return OBS_NAMES[: params.rules.obs_size]


def observation_table(version: str = "v1") -> list[tuple[str, ...]]:
    """The rows (index, label, min, max, unit) of the env docstring's observation table;
    v2's have a sixth column, the scale the entry is divided by."""
    rules = VERSIONS[version]
    return [
        (str(i), e.label, e.low_doc, e.high_doc, e.unit)
        + ((f"{e.scale:g}",) if rules.scaled_obs else ())
        for i, e in enumerate(OBSERVATION[: rules.obs_size])
    ]


def range_obs_table() -> list[tuple[str, ...]]:
    """The rows (index, centre, spread, unit, source) of the env docstring's ``range_obs``
    table (:data:`RANGE_OBS`, 4 significant digits)."""
    return [
        (str(i), f"{c:.4g}", f"{s:.4g}", e.unit, source)
        for i, (e, (c, s, source)) in enumerate(zip(OBSERVATION, RANGE_OBS.values(), strict=True))
    ]


def observation_bounds(params: TaskParams) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the observation, in the order of :func:`obs_names`."""
    entries = OBSERVATION[: params.rules.obs_size]
    low = np.array([e.low(params) for e in entries], dtype=np.float32)
    high = np.array([e.high(params) for e in entries], dtype=np.float32)
    affine = _AFFINE[obs_mode(params)]
    if affine is None:
        return low, high
    centre, inv = affine
    # The observation's own formula in float64, then the cast (the same rounding as observe).
    return (
        ((low.astype(np.float64) - centre) * inv).astype(np.float32),
        ((high.astype(np.float64) - centre) * inv).astype(np.float32),
    )


def _values_function(
    size: int, affine: tuple[np.ndarray, np.ndarray] | None
) -> Callable[..., list[Scalar]]:
    """``f(ph, ep, tr, c, xp)``: the first ``size`` entries' values, each mapped to (value −
    centre) × 1/scale (``affine``; v2's powers of two have no centre, so their values stay
    exact), the table's expressions compiled into one function (one call per entry would
    cost as much as the rest of :func:`observe`).  The expressions are this module's own
    constants."""
    terms = [e.value for e in OBSERVATION[:size]]
    if affine is not None:
        terms = [
            f"({term}) * {inv!r}" if centre == 0.0 else f"(({term}) - {centre!r}) * {inv!r}"
            for term, centre, inv in zip(terms, *(a.tolist() for a in affine), strict=True)
        ]
    return eval(f"lambda ph, ep, tr, c, xp: [{', '.join(terms)}]", {"__builtins__": {}})


#: Observation map -> its (centre, 1/scale), None: observed unscaled.
_AFFINE = {mode: _affine(mode, VERSIONS[v].obs_size) for mode, v in _MODES.items()}
#: Observation map -> the function of its observation's (mapped) values.
_VALUES = {
    mode: _values_function(VERSIONS[v].obs_size, _AFFINE[mode]) for mode, v in _MODES.items()
}


def _values(state: TaskState, xp: Any, mode: str) -> list[Scalar]:
    """The observation entries of ``state`` in table order (floats or (N,) arrays), mapped
    as the observation map ``mode`` (:func:`obs_mode`) says."""
    return _VALUES[mode](state.phys, state.episode, state.tracker, state.controls, xp)


class _KnownTrig:
    """NumPy for the table's expressions, with sin β and cos β of the state already known."""

    def __init__(self, beta: np.ndarray, sin_beta: np.ndarray, cos_beta: np.ndarray):
        self.beta, self.sin_beta, self.cos_beta = beta, sin_beta, cos_beta

    def sin(self, x: Any) -> Any:
        return self.sin_beta if x is self.beta else np.sin(x)

    def cos(self, x: Any) -> Any:
        return self.cos_beta if x is self.beta else np.cos(x)

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)


def observe(
    state: TaskState,
    low: np.ndarray,
    high: np.ndarray,
    mode: str,
    beta_trig: tuple[Any, Any] | None = None,
) -> np.ndarray:
    """Observation (float32, clipped to [low, high]); shape (n,) or (N, n) (under JAX: the
    batch shape of the state, then n), mapped as ``mode`` (:func:`obs_mode`) says.
    ``beta_trig`` optionally passes (sin β, cos β) of the state's β (NumPy arrays)."""
    xp = array_namespace(state.phys.v)
    # The values come mapped (v2, range_obs) in float64, then cast to float32.
    if xp is not np and xp is not FloatMath:  # JAX: clip in the state's dtype, then cast
        obs = xp.stack(xp.broadcast_arrays(*_values(state, xp, mode)), axis=-1)
        return xp.minimum(xp.maximum(obs, low), high).astype(xp.float32)
    if xp is np:
        # Component-first (n, N) float32, each row cast from float64 as it is written (v2:
        # scaled in float64 first), with in-place bounds, is faster than clipping a float64
        # stack; clipping in float64 then casting equals casting then clipping (the bounds
        # are float32 values).
        known = xp if beta_trig is None else _KnownTrig(state.phys.beta, *beta_trig)
        values = _values(state, known, mode)
        obs = np.empty((len(values), np.shape(state.phys.v)[0]), dtype=np.float32)
        for i, value in enumerate(values):
            obs[i] = value
        np.maximum(obs, low[:, None], out=obs)
        np.minimum(obs, high[:, None], out=obs)
        return obs.T.copy()
    obs = np.array(_values(state, xp, mode), dtype=np.float32)
    np.maximum(obs, low, out=obs)
    return np.minimum(obs, high, out=obs)
