"""What the env reports besides the observation: the ``info`` of a reset and of a step."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wedge_env.physics import Scalar, array_namespace
from wedge_env.task.config import TaskParams
from wedge_env.task.dynamics import TERMINATION_REASONS
from wedge_env.task.reward import REWARD_COMPONENTS
from wedge_env.task.state import StepOutput, TaskState

_REASON_NAMES = np.asarray(TERMINATION_REASONS, dtype=object)
_REWARD_KEYS = {
    v: tuple(("reward_" + n, n) for n in names) for v, names in REWARD_COMPONENTS.items()
}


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
        "turn_direction": state.tracker.direction,
        "slope": ep.slope,
        "target_speed": ep.target_speed,
        "target_amplitude": ep.target_amplitude,
        "target_turn_length": ep.target_turn_length,
        "turns_completed": _as_int(state.tracker.count),
    }


def info(out: StepOutput, params: TaskParams) -> list[tuple[dict[str, Any], Any]]:
    """The ``info`` of a step as (entries, where) groups: ``where`` is None (every step) or
    the mask of the skiers that report the entries (a bool for one skier).  The scalar env
    merges the groups that apply; the vector env batches them with their masks.  A batch
    gets a masked group only where some skier reports it (most steps complete no turn and
    end no episode: those entries are not built)."""
    every = _every_step(out, params)
    t = out.completed
    if t is None:  # a single skier on a step that completes no turn
        return [(every, None)] + (
            []
            if not out.reason
            else [({"termination_reason": TERMINATION_REASONS[out.reason]}, True)]
        )
    groups: list[tuple[dict[str, Any], Any]] = [(every, None)]
    done, ended = out.turn_done, out.reason > 0
    if bool(done) if np.ndim(done) == 0 else done.any():
        turn_entries = {
            "turn_direction_done": t.direction,
            "turn_beta_extreme": t.direction * t.amplitude,
            "turn_duration": t.duration,
            "turn_dx": t.dx,
            "turn_lateral_span": t.span,
            "turn_mean_speed": t.mean_speed,
        }
        if params.rules.validity:
            turn_entries["turn_valid_fraction"] = t.valid_fraction
        groups.append((turn_entries, done))
    if bool(ended) if np.ndim(ended) == 0 else ended.any():
        groups.append(({"termination_reason": _REASON_NAMES[out.reason]}, ended))
    return groups


def _every_step(out: StepOutput, params: TaskParams) -> dict[str, Any]:
    """The entries of every step's ``info``."""
    s, c = out.state, out.controls
    p = s.phys
    # A terminating step may end past a stop or a turn uphill inside the RK4 step: the info
    # stays physical (no-ops while the episode runs: V ≥ stop_speed, |β| < 90°).
    xp = array_namespace(p.v)
    speed, beta = xp.maximum(p.v, 0.0), xp.clip(p.beta, -0.5 * math.pi, 0.5 * math.pi)
    every: dict[str, Any] = {
        "t": p.t,
        "x": p.x,
        "y": p.y,
        "speed": speed,
        "beta": beta,
        "beta_dot": p.beta_dot,
        "turn_direction": s.tracker.direction,
        "load_left": c.load_left,
        "load_right": 1.0 - c.load_left,  # Eq. (8)
        "gamma_left": c.gamma_left,
        "gamma_right": c.gamma_right,
        "psi_left": c.psi_left,
        "psi_right": c.psi_right,
        "mu_eff": out.mu_eff,
        "turns_completed": _as_int(s.tracker.count),
    }
    rules = params.rules
    if rules.lean_limit:
        every["lean"] = out.lean
        every["balance_scale"] = out.balance_scale
    if rules.full_tilt:
        every["lean_fore_aft"] = out.lean_fore_aft
    if rules.leg_geometry:
        every["geometry_projected"] = out.geometry_projected
    if rules.validity:
        v = out.validity
        every["turn_radius"] = v.radius
        every["reversed_slip"] = v.reversed_slip
        every["valid"] = v.valid
    if rules.ski_yaw_validity:
        v = out.validity
        every["reversed_slip_path"] = v.reversed_slip_path
        every["valid_radius"] = v.valid_radius
        every["valid_slip"] = v.valid_slip
        every["valid_cutting"] = v.valid_cutting
    components = out.components
    for key, name in _REWARD_KEYS[params.version]:
        every[key] = components[name]
    return every
