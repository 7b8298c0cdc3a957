"""Snow-machining mechanics of wedge turns: Eqs. 3–14, 19–20, 37, 39 of Komissarov (2022).

These functions are the only copy of the equations in the project.  The scalar env, the
batched env, the β-reference solver and the textbook policy all call them.

Every function works on Python floats *and* on NumPy arrays (batch axis last, state
component-first with shape ``(4, N)``).  The scalar path uses :mod:`math`, because NumPy on
0-d values costs about a microsecond per operation.

Conventions (Eq. 5, Fig. 2): x runs down the fall line, y across it; β is the traverse angle
from the fall line and γ the angle of attack from the direction of motion, both
counter-clockwise seen from above.  sgn γ^(l) = −1 and sgn γ^(r) = +1 in a wedge.  β
increases in a *left* turn.
"""

from __future__ import annotations

import math
from typing import NamedTuple, TypeVar

import numpy as np

from wedge_env.params import GRAVITY

Scalar = TypeVar("Scalar", float, np.ndarray)

#: 1/V in Eq. 12 is evaluated with V floored at this value [m/s].  It only matters below
#: the env's stop threshold, where the episode ends anyway; it keeps every stage finite.
V_FLOOR = 1e-3


def _is_array(value: object) -> bool:
    return isinstance(value, np.ndarray)


class SkiControls(NamedTuple):
    """The skier's controls: load share, angle of attack and edge angle of each ski.

    ``load_left`` is A_N^(l) ∈ [0, 1]; the right ski carries A_N^(r) = 1 − A_N^(l) (Eq. 8).
    Angles in radians.  Fields may be floats or equally shaped arrays.
    """

    load_left: Scalar
    gamma_left: Scalar
    gamma_right: Scalar
    psi_left: Scalar
    psi_right: Scalar

    @property
    def load_right(self) -> Scalar:
        return 1.0 - self.load_left  # Eq. (8)


class State(NamedTuple):
    """Dynamic state (V [m/s], β [rad], x [m], y [m]); floats or arrays of one shape."""

    v: Scalar
    beta: Scalar
    x: Scalar
    y: Scalar


def ski_coefficients(load: Scalar, gamma: Scalar, psi: Scalar) -> tuple[Scalar, Scalar]:
    """(braking, turning) coefficients of one ski:

    braking = A_N |sin γ| tan Ψ       (the summand of Eqs. 10 and 37)
    turning = A_N sgn γ cos γ tan Ψ   (the summand of Eq. 12)

    sgn γ comes from the edge normal n̂_s of Eq. 5; a ski with γ = 0 does not side-slip
    and so neither cuts snow nor turns (sgn 0 = 0).
    """
    if type(gamma) is float and type(psi) is float:
        load_tan = load * math.tan(psi)
        return (
            load_tan * abs(math.sin(gamma)),
            load_tan * ((gamma > 0.0) - (gamma < 0.0)) * math.cos(gamma),
        )
    load_tan = load * np.tan(psi)
    return load_tan * np.abs(np.sin(gamma)), load_tan * np.sign(gamma) * np.cos(gamma)


def force_coefficients(controls: SkiControls) -> tuple[Scalar, Scalar]:
    """(μ_eff, T) for one set of controls.

    μ_eff = Σ A_N^(i) |sin γ^(i)| tan Ψ^(i)            (Eq. 37, the braking sum of Eq. 10)
    T     = Σ A_N^(i) sgn γ^(i) cos γ^(i) tan Ψ^(i)    (the turning sum of Eq. 12)

    The controls are held over an env step, so this is computed once per step, not per
    RK4 stage.
    """
    load_l = controls.load_left
    brake_l, turn_l = ski_coefficients(load_l, controls.gamma_left, controls.psi_left)
    brake_r, turn_r = ski_coefficients(
        1.0 - load_l,
        controls.gamma_right,
        controls.psi_right,  # Eq. (8)
    )
    return brake_l + brake_r, turn_l + turn_r


def _G(sin_a: float, cos_a: float, cos_b: Scalar, mu_eff: Scalar) -> Scalar:
    return sin_a * cos_b - cos_a * mu_eff  # Eq. (19)


def _F(sin_a: float, cos_a: float, sin_b: Scalar, turn: Scalar) -> Scalar:
    return cos_a * turn - sin_a * sin_b  # Eq. (20)


def G(alpha: float, beta: Scalar, mu_eff: Scalar) -> Scalar:
    """G = sin α cos β − μ_eff cos α (Eq. 19), so that dV/dt = g G (Eqs. 10, 38)."""
    if _is_array(beta) or _is_array(alpha):
        return _G(np.sin(alpha), np.cos(alpha), np.cos(beta), mu_eff)
    return _G(math.sin(alpha), math.cos(alpha), math.cos(beta), mu_eff)


def slope_trig(alpha: Scalar) -> tuple[Scalar, Scalar]:
    """(sin α, cos α), for callers that reuse them across :func:`F` and :func:`rk4`."""
    if _is_array(alpha):
        return np.sin(alpha), np.cos(alpha)
    return math.sin(alpha), math.cos(alpha)


def F(
    alpha: float,
    beta: Scalar,
    turn: Scalar,
    alpha_trig: tuple[Scalar, Scalar] | None = None,
) -> Scalar:
    """F = −sin α sin β + T cos α (Eq. 20), so that dβ/dt = g F / V (Eq. 12).

    ``alpha_trig`` optionally passes (sin α, cos α) from :func:`slope_trig`.
    """
    sin_a, cos_a = slope_trig(alpha) if alpha_trig is None else alpha_trig
    sin_b = np.sin(beta) if _is_array(beta) else math.sin(beta)
    return _F(sin_a, cos_a, sin_b, turn)


def _rhs(
    v: Scalar,
    beta: Scalar,
    sin_a: float,
    cos_a: float,
    mu_eff: Scalar,
    turn: Scalar,
    g: float,
    array: bool,
) -> tuple[Scalar, Scalar, Scalar, Scalar]:
    if array:
        cos_b, sin_b = np.cos(beta), np.sin(beta)
        v_safe = np.maximum(v, V_FLOOR)
    else:
        cos_b, sin_b = math.cos(beta), math.sin(beta)
        v_safe = v if v > V_FLOOR else V_FLOOR
    return (
        g * _G(sin_a, cos_a, cos_b, mu_eff),  # Eq. (10)
        g * _F(sin_a, cos_a, sin_b, turn) / v_safe,  # Eq. (12)
        v * cos_b,  # Eq. (13)
        v * sin_b,  # Eq. (14)
    )


def rhs(state: State, alpha: float, mu_eff: Scalar, turn: Scalar, g: float = GRAVITY) -> State:
    """Time derivatives (dV/dt, dβ/dt, dx/dt, dy/dt) of Eqs. 10, 12, 13, 14."""
    if _is_array(alpha):
        sin_a, cos_a = np.sin(alpha), np.cos(alpha)
    else:
        sin_a, cos_a = math.sin(alpha), math.cos(alpha)
    array = _is_array(state[0]) or _is_array(state[1])
    return State(*_rhs(state[0], state[1], sin_a, cos_a, mu_eff, turn, g, array))


def curvature_radius(v: Scalar, beta_dot: Scalar) -> Scalar:
    """R = V / |dβ/dt| (Eq. 39) [m]; inf on a straight line."""
    if _is_array(beta_dot) or _is_array(v):
        with np.errstate(divide="ignore"):
            return np.where(beta_dot == 0.0, np.inf, v / np.abs(beta_dot))
    return math.inf if beta_dot == 0.0 else v / abs(beta_dot)


class StepResult(NamedTuple):
    """Result of :func:`rk4`: the new state and the smallest speed and largest |β| met at
    any RK4 stage inside the interval, so that a stop or an uphill turn is detected even
    when it happens within the step."""

    state: State
    v_min: Scalar
    abs_beta_max: Scalar


def rk4(
    state: State,
    alpha: float,
    mu_eff: Scalar,
    turn: Scalar,
    dt: float,
    n_sub: int = 1,
    g: float = GRAVITY,
    alpha_trig: tuple[Scalar, Scalar] | None = None,
) -> StepResult:
    """Advance Eqs. 10–14 by ``dt`` with ``n_sub`` classical RK4 sub-steps.

    The controls, and with them μ_eff and T, are held constant over the interval
    (a zero-order hold), which is how an env step applies an action.  ``alpha_trig``
    optionally passes (sin α, cos α) from :func:`slope_trig`.
    """
    sin_a, cos_a = slope_trig(alpha) if alpha_trig is None else alpha_trig
    array = _is_array(state[0]) or _is_array(state[1])
    v, b, x, y = state
    v_min = v
    b_max = np.abs(b) if array else abs(b)
    h = dt / n_sub
    h2 = 0.5 * h
    h6 = h / 6.0
    for _ in range(n_sub):
        k1v, k1b, k1x, k1y = _rhs(v, b, sin_a, cos_a, mu_eff, turn, g, array)
        v2, b2 = v + h2 * k1v, b + h2 * k1b
        k2v, k2b, k2x, k2y = _rhs(v2, b2, sin_a, cos_a, mu_eff, turn, g, array)
        v3, b3 = v + h2 * k2v, b + h2 * k2b
        k3v, k3b, k3x, k3y = _rhs(v3, b3, sin_a, cos_a, mu_eff, turn, g, array)
        v4, b4 = v + h * k3v, b + h * k3b
        k4v, k4b, k4x, k4y = _rhs(v4, b4, sin_a, cos_a, mu_eff, turn, g, array)
        v = v + h6 * (k1v + 2.0 * (k2v + k3v) + k4v)
        b = b + h6 * (k1b + 2.0 * (k2b + k3b) + k4b)
        x = x + h6 * (k1x + 2.0 * (k2x + k3x) + k4x)
        y = y + h6 * (k1y + 2.0 * (k2y + k3y) + k4y)
        if array:
            v_min = np.minimum(np.minimum(np.minimum(v_min, v2), np.minimum(v3, v4)), v)
            b_max = np.maximum(
                np.maximum(np.maximum(b_max, np.abs(b2)), np.maximum(np.abs(b3), np.abs(b4))),
                np.abs(b),
            )
        else:
            v_min = min(v_min, v2, v3, v4, v)
            b_max = max(b_max, abs(b2), abs(b3), abs(b4), abs(b))
    return StepResult(State(v, b, x, y), v_min, b_max)
