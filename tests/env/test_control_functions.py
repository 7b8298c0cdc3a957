"""The paper's control functions (Eqs. 22-34): boundary values, F(±β_m) = 0, mirror symmetry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wedge_env.control_functions import (
    attack_share_left,
    control_functions,
    critical_wedge_angle,
    load_left,
)
from wedge_env.params import PAPER, ControlParams, PaperSetup
from wedge_env.physics import F, SkiControls, force_coefficients

#: (slope°, β_m°, γ_w°, κ, A0): the paper's set-up, its two degenerate pairs and a spread.
PARAMETER_SETS = [
    (PAPER.slope_deg, PAPER.beta_m_deg, PAPER.gamma_w_deg, PAPER.kappa, PAPER.a0),
    (7.0, 40.0, 20.0, 1.78, 0.7),
    (7.0, 40.0, 20.0, 1.57, 0.9),
    (3.0, 60.0, 10.0, 1.2, 0.6),
    (15.0, 30.0, 35.0, 1.9, 0.95),
    (25.0, 20.0, 45.0, 1.5, 1.0),
]
LEFT, RIGHT = 1, -1


def _setup(slope: float, beta_m: float, gamma_w: float, kappa: float, a0: float) -> PaperSetup:
    return PaperSetup.paper(slope, beta_m, gamma_w, kappa, a0)


@pytest.mark.parametrize("params", PARAMETER_SETS)
@pytest.mark.parametrize("direction", [LEFT, RIGHT])
@pytest.mark.parametrize("end", [-1.0, 1.0])
def test_f_vanishes_at_the_transitions(
    params: tuple[float, ...], direction: int, end: float
) -> None:
    """F(±β_m) = 0 (Eq. 21) with A_m of Eq. 31, for both turn directions."""
    setup = _setup(*params)
    alpha, control = setup.slope.alpha, setup.control
    beta = end * control.beta_m
    _, turn = force_coefficients(control_functions(beta, direction, control, alpha))
    assert abs(F(alpha, beta, turn)) < 1e-15
    # ... and F does not vanish just inside, so the transition is no stationary point.
    inside = end * 0.99 * control.beta_m
    _, turn_inside = force_coefficients(control_functions(inside, direction, control, alpha))
    assert direction * F(alpha, inside, turn_inside) > 1e-4


@pytest.mark.parametrize("params", PARAMETER_SETS)
def test_boundary_values(params: tuple[float, ...]) -> None:
    setup = _setup(*params)
    c, am = setup.control, setup.a_m
    for direction in (LEFT, RIGHT):
        # Eq. 30: A_N^(l) = A_m at +β_m and 1 − A_m at −β_m, whatever the turn direction.
        assert load_left(c.beta_m, direction, c.beta_m, c.a0, am) == pytest.approx(am, abs=1e-15)
        assert load_left(-c.beta_m, direction, c.beta_m, c.a0, am) == pytest.approx(1 - am)
        # Eqs. 24, 25: a symmetric wedge at the transitions.
        assert attack_share_left(c.beta_m, direction, c.beta_m) == 0.5
        assert attack_share_left(-c.beta_m, direction, c.beta_m) == 0.5
    # Eq. 32: the outside ski carries A0 at the fall line (right ski in a left turn).
    assert load_left(0.0, LEFT, c.beta_m, c.a0, am) == pytest.approx(1 - c.a0, abs=1e-15)
    assert load_left(0.0, RIGHT, c.beta_m, c.a0, am) == pytest.approx(c.a0, abs=1e-15)
    # In the middle of a left turn the inside (left) ski runs flat: γ = Ψ = 0 (Section 2.2.2).
    mid = control_functions(0.0, LEFT, c, setup.slope.alpha)
    assert (mid.gamma_left, mid.psi_left) == (0.0, 0.0)
    assert mid.gamma_right == pytest.approx(c.gamma_w)
    assert mid.psi_right == pytest.approx(c.psi_m)


def test_wedge_and_edge_sums_are_constant() -> None:
    """γ^(r) − γ^(l) = γ_w (Eqs. 22, 23) and Ψ^(l) + Ψ^(r) = Ψ_m (Eqs. 26, 27) at every β."""
    setup = PaperSetup.paper()
    c = setup.control
    beta = np.linspace(-c.beta_m, c.beta_m, 41)
    for direction in (LEFT, RIGHT):
        ctrl = control_functions(beta, direction, c, setup.slope.alpha)
        np.testing.assert_allclose(ctrl.gamma_right - ctrl.gamma_left, c.gamma_w, rtol=1e-14)
        np.testing.assert_allclose(ctrl.psi_left + ctrl.psi_right, c.psi_m, rtol=1e-14)
        np.testing.assert_allclose(ctrl.psi_left / c.psi_m, -ctrl.gamma_left / c.gamma_w)
        assert np.all((ctrl.load_left >= 0.0) & (ctrl.load_left <= 1.0))


@pytest.mark.parametrize("params", PARAMETER_SETS)
def test_left_turn_mirrors_right_turn(params: tuple[float, ...]) -> None:
    """Left-turn controls at β are the right-turn controls at −β with the skis swapped."""
    setup = _setup(*params)
    c, alpha = setup.control, setup.slope.alpha
    beta = np.linspace(-c.beta_m, c.beta_m, 33)
    left = control_functions(beta, LEFT, c, alpha)
    right = control_functions(-beta, RIGHT, c, alpha)
    np.testing.assert_allclose(right.load_left, 1.0 - left.load_left, rtol=0, atol=1e-15)
    np.testing.assert_allclose(right.gamma_left, -left.gamma_right, rtol=0, atol=1e-15)
    np.testing.assert_allclose(right.gamma_right, -left.gamma_left, rtol=0, atol=1e-15)
    np.testing.assert_allclose(right.psi_left, left.psi_right, rtol=0, atol=1e-15)
    np.testing.assert_allclose(right.psi_right, left.psi_left, rtol=0, atol=1e-15)
    mu_l, turn_l = force_coefficients(left)
    mu_r, turn_r = force_coefficients(right)
    np.testing.assert_allclose(mu_r, mu_l, rtol=1e-14)
    np.testing.assert_allclose(F(alpha, -beta, turn_r), -F(alpha, beta, turn_l), atol=1e-15)


def test_scalar_and_array_paths_agree() -> None:
    setup = PaperSetup.paper()
    c, alpha = setup.control, setup.slope.alpha
    beta = np.linspace(-c.beta_m, c.beta_m, 9)
    for direction in (LEFT, RIGHT):
        batch = control_functions(beta, np.full_like(beta, direction), c, alpha)
        for i, b in enumerate(beta):
            single = control_functions(float(b), direction, c, alpha)
            assert isinstance(single.load_left, float)
            np.testing.assert_allclose([f[i] for f in batch], single, rtol=1e-15, atol=1e-17)


def test_controls_are_clamped_beyond_the_transition() -> None:
    """Past ±β_m (a time step's overshoot) the square root of Eqs. 24-25 is clamped at 0."""
    c = ControlParams.from_deg()
    assert attack_share_left(1.01 * c.beta_m, LEFT, c.beta_m) == 0.5
    over = np.array([1.01, -1.2]) * c.beta_m
    np.testing.assert_array_equal(attack_share_left(over, RIGHT, c.beta_m), [0.5, 0.5])


def test_critical_wedge_angle_solves_eq_41() -> None:
    alpha = math.radians(5.0)
    gamma_w = critical_wedge_angle(alpha)
    # Eq. 41 with Ψ_m = γ_w: tan α = sin(γ_w/2) tan(γ_w/2); the paper reads 33° at α = 5°.
    assert math.sin(gamma_w / 2) * math.tan(gamma_w / 2) == pytest.approx(math.tan(alpha))
    assert math.degrees(gamma_w) == pytest.approx(33.0, abs=1.0)
    # κ = 2 (Ψ_m = 2 γ_w) needs a smaller wedge for the same slope.
    assert critical_wedge_angle(alpha, 2.0) < gamma_w


def test_control_functions_return_ski_controls() -> None:
    setup = PaperSetup.paper()
    out = control_functions(0.1, LEFT, setup.control, setup.slope.alpha)
    assert isinstance(out, SkiControls)
