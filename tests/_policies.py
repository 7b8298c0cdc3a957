"""Simple hand-written policies for env tests (the textbook policy lives in agents/)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from wedge_env.physics import SkiControls
from wedge_env.task import TaskParams, controls_to_action, physical_obs

Policy = Callable[[np.ndarray], np.ndarray]


def _clipped(controls: SkiControls, params: TaskParams) -> np.ndarray:
    return np.clip(controls_to_action(controls, params), -1.0, 1.0).astype(np.float32)


def straight_wedge(params: TaskParams, half_wedge_deg: float = 10.0) -> Policy:
    """Symmetric wedge straight down the fall line at the critical edge angle of Eq. 41."""
    g = math.radians(half_wedge_deg)
    psi = math.atan(math.tan(params.slope) / math.sin(g))  # Ψ_m/2 from Eq. (41)
    action = _clipped(SkiControls(0.5, -g, g, psi, psi), params)
    return lambda obs: action


def turner(
    params: TaskParams, edge_deg: float, speed_gain: float, amplitude_deg: float | None = None
) -> Policy:
    """Bang-bang turner: 80 % of the load on the outside ski at 20° attack; its edge angle
    is ``edge_deg`` plus ``speed_gain`` [rad per m/s] times the speed error.  It follows the
    env's turn direction, or with ``amplitude_deg`` reverses by itself at that |β|."""
    side = [1.0]

    def policy(obs: np.ndarray) -> np.ndarray:
        obs = physical_obs(obs, params)  # v2 observes scaled entries
        edge = math.radians(edge_deg) + speed_gain * float(obs[1])
        edge = min(max(edge, 0.0), params.max_edge)
        g_out, g_in, flat = math.radians(20.0), math.radians(4.0), math.radians(3.0)
        direction = obs[6]
        if amplitude_deg is not None:
            if side[0] * float(obs[2]) >= math.sin(math.radians(amplitude_deg)):
                side[0] = -side[0]
            direction = side[0]
        if direction > 0:  # left turn: the right ski is the outside ski
            controls = SkiControls(0.2, -g_in, g_out, flat, edge)
        else:
            controls = SkiControls(0.8, -g_out, g_in, edge, flat)
        return _clipped(controls, params)

    return policy


def speed_holding_turner(params: TaskParams) -> Policy:
    return turner(params, edge_deg=22.0, speed_gain=0.5)


def half_turn_wiggler(params: TaskParams) -> Policy:
    """Holds the speed like the turner but reverses at half the target amplitude (20°)."""
    return turner(params, edge_deg=22.0, speed_gain=0.5, amplitude_deg=20.0)


def drifting_turner(params: TaskParams) -> Policy:
    """Turns as well, but its fixed, smaller edge angle lets the speed run away."""
    return turner(params, edge_deg=20.0, speed_gain=0.0)
