"""Closed forms and invariants of the time equations (Eqs. 10-14, 37-41) and of the RK4 step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wedge_env.control_functions import critical_wedge_angle
from wedge_env.params import GRAVITY
from wedge_env.physics import (
    F,
    G,
    SkiControls,
    State,
    curvature_radius,
    force_coefficients,
    rhs,
    rk4,
)

DEG = math.pi / 180.0
SQRT3 = math.sqrt(3.0)


def test_force_coefficients_by_hand() -> None:
    # A_N^(l) = 1/4, γ^(l) = −30°, Ψ^(l) = 45°; A_N^(r) = 3/4, γ^(r) = 60°, Ψ^(r) = 45°.
    controls = SkiControls(0.25, -30 * DEG, 60 * DEG, 45 * DEG, 45 * DEG)
    mu_eff, turn = force_coefficients(controls)
    # Eq. 37: 1/4 · 1/2 · 1 + 3/4 · √3/2 · 1
    assert mu_eff == pytest.approx(0.125 + 0.375 * SQRT3, rel=1e-14)
    # Eq. 12 sum: 1/4 · (−1) · √3/2 · 1 + 3/4 · (+1) · 1/2 · 1
    assert turn == pytest.approx(-0.125 * SQRT3 + 0.375, rel=1e-14)


def test_ski_with_zero_attack_angle_neither_brakes_nor_turns() -> None:
    mu_eff, turn = force_coefficients(SkiControls(1.0, 0.0, 0.3, 0.5, 0.5))
    assert (mu_eff, turn) == (0.0, 0.0)


def test_g_and_f_by_hand() -> None:
    alpha, beta = 30 * DEG, 60 * DEG
    assert G(alpha, beta, 0.2) == pytest.approx(0.5 * 0.5 - 0.2 * SQRT3 / 2, rel=1e-14)  # Eq. 19
    assert F(alpha, beta, 0.2) == pytest.approx(-0.5 * SQRT3 / 2 + 0.2 * SQRT3 / 2, rel=1e-14)


def test_curvature_radius_by_hand() -> None:
    assert curvature_radius(3.0, -0.5) == 6.0  # Eq. 39: R = V/|dβ/dt|
    assert curvature_radius(2.0, 4.0) == 0.5
    assert curvature_radius(3.0, 0.0) == math.inf
    radii = curvature_radius(np.array([3.0, 2.0, 3.0]), np.array([-0.5, 4.0, 0.0]))
    np.testing.assert_array_equal(radii, [6.0, 0.5, np.inf])


def test_rhs_by_hand() -> None:
    # Fall line, μ_eff = 0.1, T = 0.05, α = 30°, V = 2: Eqs. 10, 12, 13, 14.
    d = rhs(State(2.0, 0.0, 0.0, 0.0), 30 * DEG, 0.1, 0.05)
    assert d.v == pytest.approx(GRAVITY * (0.5 - 0.1 * SQRT3 / 2), rel=1e-14)
    assert d.beta == pytest.approx(GRAVITY * 0.05 * SQRT3 / 2 / 2.0, rel=1e-14)
    assert (d.x, d.y) == (2.0, 0.0)


def _symmetric_wedge(gamma_w: float, kappa: float) -> SkiControls:
    """Eq. 40's straight run: β = 0, A_N = 1/2, γ = ∓γ_w/2, Ψ = Ψ_m/2 on each ski."""
    psi_m = kappa * gamma_w
    return SkiControls(0.5, -gamma_w / 2, gamma_w / 2, psi_m / 2, psi_m / 2)


@pytest.mark.parametrize("alpha_deg", [1.0, 5.0, 7.0, 15.0, 25.0])
@pytest.mark.parametrize("kappa", [1.0, 1.67])
def test_critical_wedge_angle_gives_constant_speed(alpha_deg: float, kappa: float) -> None:
    alpha = alpha_deg * DEG
    gamma_c = critical_wedge_angle(alpha, kappa)
    state = State(3.0, 0.0, 0.0, 0.0)

    def dv_dt(gamma_w: float) -> tuple[float, float]:
        d = rhs(state, alpha, *force_coefficients(_symmetric_wedge(gamma_w, kappa)))
        return d.v, d.beta

    dv, dbeta = dv_dt(gamma_c)
    assert abs(dv) < 1e-12  # Eq. 41
    assert dbeta == 0.0  # the symmetric wedge goes straight
    assert dv_dt(0.95 * gamma_c)[0] > 0.0  # a narrower wedge accelerates
    assert dv_dt(1.05 * gamma_c)[0] < 0.0  # a wider one brakes


def test_critical_wedge_angle_on_arrays_matches_scalars() -> None:
    alphas = np.radians([1.0, 5.0, 25.0])
    np.testing.assert_allclose(
        critical_wedge_angle(alphas), [critical_wedge_angle(float(a)) for a in alphas], rtol=1e-14
    )


def test_free_glide_conserves_energy() -> None:
    """All edge angles 0: no snow is cut, and V² − V0² = 2 g sin α x (RK4 to 1e-8)."""
    alpha = 12 * DEG
    controls = SkiControls(0.3, -0.2, 0.25, 0.0, 0.0)
    mu_eff, turn = force_coefficients(controls)
    assert (mu_eff, turn) == (0.0, 0.0)
    state = State(2.0, 1.2, 0.0, 0.0)  # start across the slope, so β swings to the fall line
    worst = 0.0
    for _ in range(200):
        state = rk4(state, alpha, mu_eff, turn, dt=0.02, n_sub=2).state
        residual = state.v**2 - 2.0**2 - 2 * GRAVITY * math.sin(alpha) * state.x
        worst = max(worst, abs(residual))
    assert state.x > 10.0 and abs(state.beta) < 0.5  # it really glided down
    assert worst < 1e-8  # measured 4.5e-10


def test_rk4_is_fourth_order() -> None:
    """Held controls, smooth solution: halving dt divides the error by ≈ 16."""
    alpha = 7 * DEG
    mu_eff, turn = force_coefficients(SkiControls(0.3, -0.05, 0.3, 0.05, 0.5))
    start = State(3.0, -0.5, 0.0, 0.0)
    t_end = 2.0

    def solve(n: int) -> np.ndarray:
        return np.array(rk4(start, alpha, mu_eff, turn, dt=t_end, n_sub=n).state)

    exact = solve(4096)
    errors = [np.max(np.abs(solve(n) - exact)) for n in (10, 20, 40, 80)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 15.0) & (ratios < 17.5)), ratios  # measured 16.3, 16.1, 16.1
    assert errors[-1] < 1e-8


def test_rk4_tracks_stage_minimum_and_maximum() -> None:
    alpha = 7 * DEG
    mu_eff, turn = force_coefficients(_symmetric_wedge(60 * DEG, 1.0))  # strong braking
    result = rk4(State(1.0, 0.0, 0.0, 0.0), alpha, mu_eff, turn, dt=0.1, n_sub=1)
    assert result.v_min == result.state.v < 1.0
    assert result.abs_beta_max == 0.0


def _mirror_controls(c: SkiControls) -> SkiControls:
    """Swap the skis: A_N^(l) ↔ 1 − A_N^(l), γ^(l) ↔ −γ^(r), Ψ^(l) ↔ Ψ^(r)."""
    return SkiControls(1.0 - c.load_left, -c.gamma_right, -c.gamma_left, c.psi_right, c.psi_left)


@pytest.mark.parametrize(
    "controls",
    [
        SkiControls(0.3, -0.05, 0.3, 0.05, 0.5),
        SkiControls(0.8, -0.3, 0.02, 0.6, 0.1),
        SkiControls(0.5, -0.17, 0.17, 0.29, 0.29),
    ],
)
def test_mirror_symmetry_of_the_rk4_path(controls: SkiControls) -> None:
    alpha = 7 * DEG
    coeffs = force_coefficients(controls)
    mirrored_coeffs = force_coefficients(_mirror_controls(controls))
    assert mirrored_coeffs[0] == pytest.approx(coeffs[0], rel=1e-15)
    assert mirrored_coeffs[1] == pytest.approx(-coeffs[1], rel=1e-15)
    state = State(3.0, -0.4, 1.0, 0.5)
    mirrored = State(3.0, 0.4, 1.0, -0.5)
    for _ in range(50):
        state = rk4(state, alpha, *coeffs, dt=0.05, n_sub=2).state
        mirrored = rk4(mirrored, alpha, *mirrored_coeffs, dt=0.05, n_sub=2).state
    np.testing.assert_allclose(
        mirrored, [state.v, -state.beta, state.x, -state.y], rtol=1e-13, atol=1e-13
    )


def test_array_path_matches_scalar_path() -> None:
    alpha = 7 * DEG
    controls = [SkiControls(0.3, -0.05, 0.3, 0.05, 0.5), SkiControls(0.8, -0.3, 0.02, 0.6, 0.1)]
    starts = [State(3.0, -0.4, 0.0, 0.0), State(2.0, 0.6, 1.0, -1.0)]
    batch_controls = SkiControls(*(np.array(c) for c in zip(*controls, strict=True)))
    batch_start = State(*(np.array(s) for s in zip(*starts, strict=True)))
    batch = rk4(batch_start, alpha, *force_coefficients(batch_controls), dt=0.1, n_sub=3)
    for i, (c, s) in enumerate(zip(controls, starts, strict=True)):
        single = rk4(s, alpha, *force_coefficients(c), dt=0.1, n_sub=3)
        np.testing.assert_allclose(np.array(batch.state)[:, i], single.state, rtol=1e-14)
        assert batch.v_min[i] == pytest.approx(single.v_min, rel=1e-14)
        assert batch.abs_beta_max[i] == pytest.approx(single.abs_beta_max, rel=1e-14)
