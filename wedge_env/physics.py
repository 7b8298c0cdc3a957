"""Snow-machining mechanics of wedge turns: Eqs. 3–14, 19–20, 37, 39 of Komissarov (2022).

These functions are the only copy of the equations in the project.  The scalar env, the
batched env, the β-reference solver and the textbook policy all call them.

Every function works on Python floats, on NumPy arrays (batch axis last, state
component-first with shape ``(4, N)``) *and* on JAX arrays under ``jax.jit``/``jax.vmap``, with
each formula spelled once: :func:`array_namespace` picks :mod:`numpy`, ``jax.numpy`` or
:class:`FloatMath` (the same names over :mod:`math`, because NumPy on 0-d values costs about a
microsecond per operation) once per call; functions take that namespace as ``xp``.  No
value-dependent Python branch is taken on arrays: a shortcut that only pays for floats or
NumPy checks the namespace, never the values.

Conventions (Eq. 5, Fig. 2): x runs down the fall line, y across it; β is the traverse angle
from the fall line and γ the angle of attack from the direction of motion, both
counter-clockwise seen from above.  sgn γ^(l) = −1 and sgn γ^(r) = +1 in a wedge.  β
increases in a *left* turn.
"""

from __future__ import annotations

import functools
import math
import sys
from typing import Any, NamedTuple, TypeVar

import numpy as np

from wedge_env.params import GRAVITY

Scalar = TypeVar("Scalar", float, np.ndarray)

#: 1/V in Eq. 12 is evaluated with V floored at this value [m/s].  It only matters below
#: the env's stop threshold, where the episode ends anyway; it keeps every stage finite.
V_FLOOR = 1e-3


class FloatMath:
    """The NumPy names this project uses, for Python floats (via :mod:`math`).

    :func:`array_namespace` picks this namespace or :mod:`numpy` once per call, so that each formula
    is spelled once for floats and arrays (NumPy on 0-d values costs ~1 µs per operation).
    """

    # sin, cos and sqrt of libm agree with NumPy's to the bit.  tan, arctan and exp need not:
    # where NumPy runs its own SIMD loops (AVX-512 builds, e.g. an AMD EPYC here) they differ
    # from libm by an ulp on 0.1-4 % of inputs.  So these three call NumPy's ufunc on the
    # scalar, and the scalar and vector envs agree bit for bit on every machine
    # (tests/env/test_vector.py).  :data:`LIBM` names the libm functions that the v0/v1
    # golden trajectories were recorded with (tests/env/test_v1_golden.py runs with them).
    sin, cos, sqrt = math.sin, math.cos, math.sqrt

    @staticmethod
    def tan(a: float) -> float:
        return float(np.tan(a))

    @staticmethod
    def arctan(a: float) -> float:
        return float(np.arctan(a))

    @staticmethod
    def exp(a: float) -> float:
        return float(np.exp(a))

    abs, maximum, minimum = staticmethod(abs), staticmethod(max), staticmethod(min)

    @staticmethod
    def where(cond: bool, a: float, b: float) -> float:
        return a if cond else b

    @staticmethod
    def clip(a: float, lo: float, hi: float) -> float:
        return lo if a < lo else hi if a > hi else a

    @staticmethod
    def sign(a: float) -> float:
        return 1.0 if a > 0.0 else -1.0 if a < 0.0 else 0.0

    @staticmethod
    def copysign(a: float, b: float) -> float:
        return math.copysign(a, b)


#: The libm spelling of FloatMath's tan, arctan and exp (before 0.7.0): machine-independent
#: under glibc, the golden trajectories' reference.
LIBM = {"tan": math.tan, "arctan": math.atan, "exp": math.exp}


def _fold(ufunc: Any) -> Any:
    """The n-ary form of a binary ufunc (builtin min/max take n values for floats)."""
    return lambda *values: functools.reduce(ufunc, values)


np_min_of, np_max_of = _fold(np.minimum), _fold(np.maximum)


def min_max_of(xp: Any) -> tuple[Any, Any]:
    """The n-ary (min, max) of a namespace: builtin min/max for floats, folded ufuncs else."""
    if xp is FloatMath:
        return min, max
    if xp is np:
        return np_min_of, np_max_of
    return _fold(xp.minimum), _fold(xp.maximum)


def array_namespace(*values: object) -> object:
    """:mod:`numpy` if any value is a NumPy array, else ``jax.numpy`` if any is a JAX array
    (a tracer under ``jax.jit``/``jax.vmap`` included), else :class:`FloatMath`.

    JAX is looked up in ``sys.modules`` only: wedge_env never imports it, and a JAX value
    cannot exist before JAX is imported.
    """
    for v in values:
        if type(v) is np.ndarray or isinstance(v, np.ndarray):
            return np
    jax = sys.modules.get("jax")
    if jax is not None:
        for v in values:
            if type(v) is not float and isinstance(v, jax.Array):  # floats: no ABC check
                return jax.numpy
    return FloatMath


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


class SkiTerms(NamedTuple):
    """Per-ski terms of Eqs. 3, 10 and 12: cut = A_N tan Ψ (the cutting force per unit
    weight, N tanΨ / (Mg cos α)), brake = cut |sin γ| (the summand of Eqs. 10, 37) and
    turn = cut sgn γ cos γ (the summand of Eq. 12)."""

    cut_left: Scalar
    brake_left: Scalar
    turn_left: Scalar
    cut_right: Scalar
    brake_right: Scalar
    turn_right: Scalar


def ski_coefficients(
    load: Scalar, gamma: Scalar, psi: Scalar, xp: object = None
) -> tuple[Scalar, Scalar, Scalar]:
    """(cut, braking, turning) coefficients of one ski:

    cut     = A_N tan Ψ               (the snow reaction N tanΨ n̂_s of Eq. 3, per Mg cos α)
    braking = A_N |sin γ| tan Ψ       (the summand of Eqs. 10 and 37)
    turning = A_N sgn γ cos γ tan Ψ   (the summand of Eq. 12)

    sgn γ comes from the edge normal n̂_s of Eq. 5; a ski with γ = 0 does not side-slip
    and so neither cuts snow nor turns (sgn 0 = 0).
    """
    xp = xp or array_namespace(load, gamma, psi)
    cut = load * xp.tan(psi)
    return cut, cut * xp.abs(xp.sin(gamma)), cut * xp.sign(gamma) * xp.cos(gamma)


def ski_terms(controls: SkiControls, xp: object = None) -> SkiTerms:
    """:class:`SkiTerms` of both skis; A_N^(r) = 1 − A_N^(l) (Eq. 8)."""
    load_l, gamma_l, gamma_r, psi_l, psi_r = controls
    xp = xp or array_namespace(load_l, gamma_l, gamma_r, psi_l, psi_r)
    return SkiTerms(
        *ski_coefficients(load_l, gamma_l, psi_l, xp),
        *ski_coefficients(1.0 - load_l, gamma_r, psi_r, xp),
    )


def force_coefficients(controls: SkiControls | SkiTerms) -> tuple[Scalar, Scalar]:
    """(μ_eff, T) for one set of controls (or their :class:`SkiTerms`).

    μ_eff = Σ A_N^(i) |sin γ^(i)| tan Ψ^(i)            (Eq. 37, the braking sum of Eq. 10)
    T     = Σ A_N^(i) sgn γ^(i) cos γ^(i) tan Ψ^(i)    (the turning sum of Eq. 12)

    The controls are held over an env step, so this is computed once per step, not per
    RK4 stage.
    """
    t = controls if isinstance(controls, SkiTerms) else ski_terms(controls)
    return t.brake_left + t.brake_right, t.turn_left + t.turn_right


def _G(sin_a: float, cos_a: float, cos_b: Scalar, mu_eff: Scalar) -> Scalar:
    return sin_a * cos_b - cos_a * mu_eff  # Eq. (19)


def _F(sin_a: float, cos_a: float, sin_b: Scalar, turn_coef: Scalar) -> Scalar:
    return cos_a * turn_coef - sin_a * sin_b  # Eq. (20)


def slope_trig(alpha: Scalar, xp: object = None) -> tuple[Scalar, Scalar]:
    """(sin α, cos α), for callers that reuse them across :func:`F` and :func:`rk4`."""
    xp = xp or array_namespace(alpha)
    return xp.sin(alpha), xp.cos(alpha)


def G(alpha: Scalar, beta: Scalar, mu_eff: Scalar) -> Scalar:
    """G = sin α cos β − μ_eff cos α (Eq. 19), so that dV/dt = g G (Eqs. 10, 38)."""
    sin_a, cos_a = slope_trig(alpha)
    return _G(sin_a, cos_a, array_namespace(beta).cos(beta), mu_eff)


def F(
    alpha: Scalar,
    beta: Scalar,
    turn_coef: Scalar,
    alpha_trig: tuple[Scalar, Scalar] | None = None,
    xp: object = None,
    sin_beta: Scalar | None = None,
) -> Scalar:
    """F = −sin α sin β + T cos α (Eq. 20), so that dβ/dt = g F / V (Eq. 12).

    ``alpha_trig`` optionally passes (sin α, cos α) from :func:`slope_trig`, ``sin_beta``
    sin β; ``xp`` the namespace of :func:`array_namespace`.
    """
    sin_a, cos_a = slope_trig(alpha) if alpha_trig is None else alpha_trig
    if sin_beta is None:
        sin_beta = (xp or array_namespace(beta)).sin(beta)
    return _F(sin_a, cos_a, sin_beta, turn_coef)


def _rhs(
    v: Scalar,
    cos_b: Scalar,
    sin_b: Scalar,
    sin_a: float,
    cos_a: float,
    mu_eff: Scalar,
    turn_coef: Scalar,
    g: float,
    maximum: Any,
) -> tuple[Scalar, Scalar, Scalar, Scalar]:
    """(dV/dt, dβ/dt, dx/dt, dy/dt) of Eqs. 10, 12–14 at (V, β), given cos β and sin β: the
    RK4 stage of :func:`rk4`.

    Flat positional arguments on purpose: four calls per RK4 step on the hot path, with
    (sin α, cos α) and the namespace's functions looked up once per step by the caller.
    """
    return (
        g * _G(sin_a, cos_a, cos_b, mu_eff),  # Eq. (10)
        g * _F(sin_a, cos_a, sin_b, turn_coef) / maximum(v, V_FLOOR),  # Eq. (12)
        v * cos_b,  # Eq. (13)
        v * sin_b,  # Eq. (14)
    )


def rhs(
    state: State, alpha: Scalar, mu_eff: Scalar, turn_coef: Scalar, g: float = GRAVITY
) -> State:
    """Time derivatives (dV/dt, dβ/dt, dx/dt, dy/dt) of Eqs. 10, 12, 13, 14."""
    sin_a, cos_a = slope_trig(alpha)
    xp = array_namespace(*state[:2])
    v, beta = state[0], state[1]
    return State(
        *_rhs(v, xp.cos(beta), xp.sin(beta), sin_a, cos_a, mu_eff, turn_coef, g, xp.maximum)
    )


def curvature_radius(v: Scalar, beta_dot: Scalar) -> Scalar:
    """R = V / |dβ/dt| (Eq. 39) [m]; inf on a straight line."""
    xp = array_namespace(v, beta_dot)
    rate = xp.abs(beta_dot)
    with np.errstate(divide="ignore"):
        return xp.where(rate > 0.0, v / xp.maximum(rate, 1e-300), math.inf)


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
    turn_coef: Scalar,
    dt: float,
    n_sub: int = 1,
    g: float = GRAVITY,
    alpha_trig: tuple[Scalar, Scalar] | None = None,
    xp: object = None,
    beta_trig: tuple[Scalar, Scalar] | None = None,
) -> StepResult:
    """Advance Eqs. 10–14 by ``dt`` with ``n_sub`` classical RK4 sub-steps.

    The controls, and with them μ_eff and T, are held constant over the interval
    (a zero-order hold), which is how an env step applies an action.  ``alpha_trig``
    optionally passes (sin α, cos α) from :func:`slope_trig`, ``beta_trig`` (sin β, cos β)
    of the initial β, ``xp`` the namespace of :func:`array_namespace`.
    """
    sin_a, cos_a = slope_trig(alpha) if alpha_trig is None else alpha_trig
    v, b, x, y = state
    xp = xp or array_namespace(v, b)
    cos, sin, maximum, absolute = xp.cos, xp.sin, xp.maximum, xp.abs
    min_of, max_of = min_max_of(xp)
    v_min, b_max = v, absolute(b)
    h = dt / n_sub
    h2 = 0.5 * h
    h6 = h / 6.0
    sin_b, cos_b = (sin(b), cos(b)) if beta_trig is None else beta_trig
    for i in range(n_sub):
        if i:
            sin_b, cos_b = sin(b), cos(b)
        k1v, k1b, k1x, k1y = _rhs(v, cos_b, sin_b, sin_a, cos_a, mu_eff, turn_coef, g, maximum)
        v2, b2 = v + h2 * k1v, b + h2 * k1b
        k2v, k2b, k2x, k2y = _rhs(v2, cos(b2), sin(b2), sin_a, cos_a, mu_eff, turn_coef, g, maximum)
        v3, b3 = v + h2 * k2v, b + h2 * k2b
        k3v, k3b, k3x, k3y = _rhs(v3, cos(b3), sin(b3), sin_a, cos_a, mu_eff, turn_coef, g, maximum)
        v4, b4 = v + h * k3v, b + h * k3b
        k4v, k4b, k4x, k4y = _rhs(v4, cos(b4), sin(b4), sin_a, cos_a, mu_eff, turn_coef, g, maximum)
        v = v + h6 * (k1v + 2.0 * (k2v + k3v) + k4v)
        b = b + h6 * (k1b + 2.0 * (k2b + k3b) + k4b)
        x = x + h6 * (k1x + 2.0 * (k2x + k3x) + k4x)
        y = y + h6 * (k1y + 2.0 * (k2y + k3y) + k4y)
        v_min = min_of(v_min, v2, v3, v4, v)
        b_max = max_of(b_max, absolute(b2), absolute(b3), absolute(b4), absolute(b))
    return StepResult(State(v, b, x, y), v_min, b_max)
