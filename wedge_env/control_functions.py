"""The paper's hand-designed control functions, Eqs. 22–34, as pure functions of β.

``direction`` is +1 for a *left* turn (β increases from −β_m to +β_m) and −1 for a *right*
turn (β decreases).  All functions accept floats or NumPy arrays (``direction`` may be an
array of ±1 too).

Outside [−β_m, β_m] the square root of Eqs. 24–25 is clamped at zero, so the functions stay
defined (and continuous) when a time-stepped run overshoots the transition.
"""

from __future__ import annotations

import math

import numpy as np

from wedge_env.params import ControlParams, a_m
from wedge_env.physics import Scalar, SkiControls


def _root_zeta(beta: Scalar, beta_m: float) -> Scalar:
    """(1 − (β/β_m)²)^{1/2}, clamped at 0 outside |β| ≤ β_m (Eqs. 24, 25)."""
    b = beta / beta_m
    if isinstance(b, np.ndarray):
        return np.sqrt(np.maximum(1.0 - b * b, 0.0))
    zeta = 1.0 - b * b
    return math.sqrt(zeta) if zeta > 0.0 else 0.0


def attack_share_left(beta: Scalar, direction: Scalar, beta_m: float) -> Scalar:
    """A_γ^(l)(β): share of the wedge angle carried by the left ski.

    Left turns (direction +1): 1/2 − 1/2 (1 − (β/β_m)²)^{1/2}   (Eq. 24)
    Right turns (direction −1): 1/2 + 1/2 (1 − (β/β_m)²)^{1/2}  (Eq. 25)
    A_γ^(r) = 1 − A_γ^(l) (Eq. 23), and the edge shares equal them (Eqs. 27, 28).
    """
    return 0.5 - 0.5 * direction * _root_zeta(beta, beta_m)


def load_left(beta: Scalar, direction: Scalar, beta_m: float, a0: float, am: float) -> Scalar:
    """A_N^(l)(β), the load share of the left ski.

    Left turns:  (A0 − 1/2) b² + (A_m − 1/2) b + 1 − A0   (Eq. 33)
    Right turns: −(A0 − 1/2) b² + (A_m − 1/2) b + A0      (Eq. 34)
    with b = β/β_m; both are written as one polynomial in ``direction``.
    """
    b = beta / beta_m
    q = direction * (a0 - 0.5)
    return q * b * b + (am - 0.5) * b + 0.5 - q


def control_functions(
    beta: Scalar,
    direction: Scalar,
    control: ControlParams,
    alpha: float,
) -> SkiControls:
    """All five controls of the paper at traverse angle β (Eqs. 22–34).

    γ^(l) = −A_γ^(l) γ_w, γ^(r) = A_γ^(r) γ_w                    (Eq. 22)
    Ψ^(l) = A_Ψ^(l) Ψ_m,  Ψ^(r) = A_Ψ^(r) Ψ_m, A_Ψ = A_γ          (Eqs. 26, 28)
    Ψ_m = κ γ_w                                                (Eq. 29)
    A_N^(l) from Eqs. 33/34 with A_m of Eq. 31.
    """
    share_l = attack_share_left(beta, direction, control.beta_m)
    share_r = 1.0 - share_l  # Eq. (23)
    psi_m = control.psi_m
    return SkiControls(
        load_left=load_left(beta, direction, control.beta_m, control.a0, a_m(alpha, control)),
        gamma_left=-share_l * control.gamma_w,
        gamma_right=share_r * control.gamma_w,
        psi_left=share_l * psi_m,
        psi_right=share_r * psi_m,
    )


def critical_wedge_angle(alpha: Scalar, kappa: float = 1.0) -> Scalar:
    """Wedge angle γ_w at which a symmetric wedge glides down the fall line at constant speed.

    Solves tan α = sin(γ_w/2) tan(Ψ_m/2) (Eq. 41) with Ψ_m = κ γ_w (Fig. 7 uses κ = 1) by
    bisection on γ_w ∈ (0, π/κ); the right side increases monotonically there.
    """
    scalar = not isinstance(alpha, np.ndarray)
    target = np.tan(np.asarray(alpha, dtype=float))
    lo = np.zeros_like(target)
    hi = np.full_like(target, min(math.pi, math.pi / kappa) * (1 - 1e-12))
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        f = np.sin(mid / 2.0) * np.tan(kappa * mid / 2.0) - target
        lo = np.where(f < 0.0, mid, lo)
        hi = np.where(f < 0.0, hi, mid)
    out = 0.5 * (lo + hi)
    return float(out) if scalar else out
