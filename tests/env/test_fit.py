"""The zero-drift fit (wedge_env/fit.py): the fit against independent reference solves and
independently measured zero-drift facts, the limits, the V² scaling, the inputs' checks."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

import wedge_env.fit
from wedge_env.fit import ENV_LIMITS, FitLimits, FitTarget, fit_textbook, zero_drift_kappa
from wedge_env.params import PAPER, PaperSetup
from wedge_env.reference import solve_reference
from wedge_env.task import TaskParams

#: Zero-drift κ and x per turn at V0 = 3 m/s, β_m = 40°, A0 = 0.8, measured by an
#: independent solver: (slope [°], γ_w [°], κ, Δx [m]).
FACTS = [
    (5.0, 16.0, 1.92, 4.63),
    (5.0, 20.0, 1.26, 5.95),
    (7.0, 20.0, 1.700, 4.23),
    (7.0, 25.0, 1.13, 5.51),
    (9.0, 20.0, 2.09, 3.27),
    (9.0, 25.0, 1.40, 4.27),
    (12.0, 25.0, 1.77, 3.19),
    (12.0, 30.0, 1.29, 4.04),
]


def _turns(fit, v0: float, n_turns: int = 2):
    setup = PaperSetup.paper(fit.slope_deg, fit.beta_m_deg, fit.gamma_w_deg, fit.kappa, fit.a0, v0)
    return solve_reference(setup, n_turns).turn_records()


def test_fit_at_7_deg_gives_zero_drift_and_the_turn_length():
    fit = fit_textbook(FitTarget(7.0, target_speed=3.0, turn_length=4.5))
    assert fit.ok and fit.reason == "fitted"
    assert fit.a0 == 0.8 and fit.beta_m_deg == 40.0
    # Between the facts' 20° (4.23 m) and 25° (5.51 m).
    assert 20.0 < fit.gamma_w_deg < 22.0 and 1.4 < fit.kappa < 1.7
    # An independent solve of two turns from V* at the turn boundary.
    sol = solve_reference(
        PaperSetup.paper(7.0, 40.0, fit.gamma_w_deg, fit.kappa, 0.8, v0=3.0), 2, 401
    )
    first, second = sol.turn_records()
    v_first = sol["v"][sol["turn"] == 0][-1]
    assert abs(v_first / 3.0 - 1.0) < 1e-4 and abs(sol["v"][-1] / 3.0 - 1.0) < 1e-4
    assert abs(first["x_end"] - 4.5) < 1e-3
    assert abs(second["x_end"] - first["x_end"] - 4.5) < 1e-3
    assert abs(fit.drift_per_turn) < 1e-6 and abs(fit.dx_per_turn - 4.5) < 1e-4
    assert fit.r_min == pytest.approx(first["r_min"], rel=1e-3)
    assert 0.0 < fit.max_lean_deg < 45.0 and 0.0 < fit.max_lateral_g < 1.0
    assert first["v_min"] < fit.v_mean < first["v_max"]
    assert fit.turn_time == pytest.approx(first["t_end"], rel=1e-6)


@pytest.mark.parametrize(("slope", "gamma_w", "kappa", "dx"), FACTS)
def test_zero_drift_kappa_matches_the_independent_facts(slope, gamma_w, kappa, dx):
    k = zero_drift_kappa(slope, gamma_w)
    tol = 0.01 if kappa == 1.700 else 0.006  # the facts' rounding
    assert k == pytest.approx(kappa, abs=tol)
    sol = solve_reference(PaperSetup.paper(slope, 40.0, gamma_w, k, 0.8, 3.0), 1, 2)
    assert abs(sol["v"][-1] / 3.0 - 1.0) < 1e-6
    assert float(sol["x"][-1]) == pytest.approx(dx, abs=0.006)


def test_wedge_limit_at_12_deg_returns_no_fit_and_the_nearest_parameters():
    fit = fit_textbook(FitTarget(12.0, 3.0, 4.5))
    assert not fit.ok and fit.reason.startswith("wedge limit")
    assert fit.gamma_w_deg == 30.0
    assert fit.kappa == pytest.approx(1.29, abs=0.006)  # the zero-drift κ at 30° (facts)
    assert abs(fit.drift_per_turn) < 1e-6
    assert fit.dx_per_turn == pytest.approx(4.04, abs=0.006) and fit.dx_per_turn < 4.5


def test_edge_limit_and_a_slope_too_steep_to_hold_the_speed():
    short = fit_textbook(FitTarget(12.0, 3.0, 3.0))
    assert not short.ok and short.reason.startswith("edge limit")
    assert short.psi_m_deg == pytest.approx(45.0) and abs(short.drift_per_turn) < 1e-6
    assert short.dx_per_turn > 3.0
    steep = fit_textbook(FitTarget(15.0, 3.0, 4.5))
    assert not steep.ok and "speed grows" in steep.reason
    assert steep.gamma_w_deg == 30.0 and steep.psi_m_deg == pytest.approx(45.0)
    assert steep.drift_per_turn > 0.0
    # At β_m = 85° even A_m = 0 (Eq. 31) loses speed with a 30° wedge on 7°.
    assert zero_drift_kappa(7.0, 30.0, beta_m_deg=85.0) is None
    long = fit_textbook(FitTarget(7.0, 3.0, 30.0, beta_m_deg=85.0))
    assert not long.ok and long.reason.startswith("A_m limit")
    assert long.gamma_w_deg < 30.0 and abs(long.drift_per_turn) < 1e-6


def test_v_squared_scaling():
    """Eq. 15 is linear in V: the drift ratio does not depend on V0, and x per turn (and
    R) scale with V0², so the fit depends on L*/V*² only."""
    fit = fit_textbook(FitTarget(7.0, 3.0, 4.5))
    slow, fast = _turns(fit, 3.0, 1)[0], _turns(fit, 6.0, 1)[0]
    assert fast["x_end"] / slow["x_end"] == pytest.approx(4.0, rel=1e-7)
    assert fast["r_min"] / slow["r_min"] == pytest.approx(4.0, rel=1e-6)
    assert fast["v_max"] / slow["v_max"] == pytest.approx(2.0, rel=1e-8)
    doubled = fit_textbook(FitTarget(7.0, 6.0, 18.0))
    assert (doubled.gamma_w_deg, doubled.kappa) == (fit.gamma_w_deg, fit.kappa)
    assert doubled.dx_per_turn == pytest.approx(4.0 * fit.dx_per_turn, rel=1e-12)
    assert doubled.drift_per_turn == fit.drift_per_turn
    assert abs(fast["x_end"] - 18.0) < 4e-3


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="target_speed"):
        fit_textbook(FitTarget(7.0, target_speed=0.0))
    with pytest.raises(ValueError, match="slope"):
        fit_textbook(FitTarget(50.0))


def test_bad_limits_raise_and_the_default_limits_are_the_envs():
    with pytest.raises(ValueError, match="max_wedge_deg"):
        FitLimits(90.0, 45.0)
    with pytest.raises(ValueError, match="max_edge_deg"):
        FitLimits(30.0, 81.0)
    params = TaskParams()
    assert ENV_LIMITS == FitLimits(math.degrees(params.max_attack), math.degrees(params.max_edge))
    assert FitTarget(7.0) == FitTarget(
        7.0, params.target_speed, params.target_turn_length, PAPER.beta_m_deg, PAPER.a0
    )


def test_zero_drift_kappa_holds_the_speed_of_the_papers_set_up():
    """The κ that training/reproduce_paper.py quotes (row 6): the paper's A0, γ_w, β_m, α."""
    k = zero_drift_kappa(PAPER.slope_deg, PAPER.gamma_w_deg, PAPER.beta_m_deg, PAPER.a0)
    sol = solve_reference(PaperSetup.paper(kappa=k), 1, 2)
    assert abs(sol["v"][-1] / PAPER.v0 - 1.0) < 1e-8
    assert k != pytest.approx(PAPER.kappa, abs=0.01)  # the paper's κ drifts (row 6)


def test_the_fit_imports_no_policy_or_cli_and_no_private_name():
    """wedge_env.fit sits below agents/ and training/ (the layering of the README)."""
    tree = ast.parse(Path(wedge_env.fit.__file__).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert not node.module.startswith(("wedge_env.agents", "wedge_env.training"))
            assert not any(alias.name.startswith("_") for alias in node.names), node.module
        elif isinstance(node, ast.Import):
            assert not any(a.name.startswith(("wedge_env.agents", "wedge_env.training"))
                           for a in node.names)  # fmt: skip
