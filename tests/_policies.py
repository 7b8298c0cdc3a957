"""Simple hand-written policies for env tests (the textbook policy lives in agents/).

The turners are the :data:`~wedge_env.agents.scripted.TEST_RULES` of the scripted rules, so
the task audit (``python -m wedge_env.training.audit``) tabulates the same rules.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from wedge_env.agents.scripted import TEST_RULES, RulePolicy
from wedge_env.physics import SkiControls
from wedge_env.task import TaskParams, controls_to_action

Policy = Callable[[np.ndarray], np.ndarray]


def _clipped(controls: SkiControls, params: TaskParams) -> np.ndarray:
    return np.clip(controls_to_action(controls, params), -1.0, 1.0).astype(np.float32)


def straight_wedge(params: TaskParams, half_wedge_deg: float = 10.0) -> Policy:
    """Symmetric wedge straight down the fall line at the critical edge angle of Eq. 41."""
    g = math.radians(half_wedge_deg)
    psi = math.atan(math.tan(params.slope) / math.sin(g))  # Ψ_m/2 from Eq. (41)
    action = _clipped(SkiControls(0.5, -g, g, psi, psi), params)
    return lambda obs: action


def _rule(name: str, params: TaskParams) -> Policy:
    """The test rule ``name`` as ``obs -> action`` (one env; the rule keeps its own side)."""
    rule = RulePolicy(params, **TEST_RULES[name])
    return lambda obs: rule.predict(obs)[0]


def speed_holding_turner(params: TaskParams) -> Policy:
    """Bang-bang turner: 80 % of the load on the outside ski at 20° attack, its edge held
    by a speed term; it follows the env's turn direction."""
    return _rule("speed_holding_turner", params)


def half_turn_wiggler(params: TaskParams) -> Policy:
    """Holds the speed like the turner but reverses at half the target amplitude (20°)."""
    return _rule("half_turn_wiggler", params)


def drifting_turner(params: TaskParams) -> Policy:
    """Turns as well, but its fixed, smaller edge angle lets the speed run away."""
    return _rule("drifting_turner", params)
