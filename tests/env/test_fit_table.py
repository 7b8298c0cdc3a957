"""The shipped fit table (wedge_env/fit_table.py): its interpolation is exact for cubics, it
holds drift ≤ 0.1 % per turn and Δx = L* off the nodes over the feasible map (fresh
reference solves), it agrees with the solve, and it declines where it must."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wedge_env import grid
from wedge_env.fit import ENV_LIMITS, FitLimits, FitTarget, fit_textbook
from wedge_env.fit_table import (
    FIELDS,
    TABLE_LIMITS,
    FitTable,
    feasibility,
    fitted,
    shipped_table,
    table_payload,
)
from wedge_env.params import PAPER, PaperSetup
from wedge_env.reference import solve_reference
from wedge_env.task import TaskParams, make_task_params

#: Goal of issue 19: drift ≤ 0.1 % per turn at the target size over the feasible map.
DRIFT_GOAL = 1e-3


@pytest.fixture(scope="module")
def table() -> FitTable:
    table = shipped_table()
    assert table is not None, "wedge_env/fit_table.json is missing: fit_map --table"
    return table


def _feasible_points(table: FitTable, n: int, seed: int) -> list[tuple[float, float, float]]:
    """``n`` (α, V*, L*) drawn over the distribution's box, off the table's nodes, where the
    fit is feasible within the grid version's limits (the distribution's)."""
    rng, out = np.random.default_rng(seed), []
    params = make_task_params(task_version=grid.GRID_VERSION)
    while len(out) < n:
        s, v, L = (float(rng.uniform(lo, hi)) for lo, hi in grid.RANGES.values())
        if feasibility(table.interpolate(s, L / v**2), params) == "ok":
            out.append((s, v, L))
    return out


def test_bicubic_interpolation_is_exact_for_a_cubic_and_declines_outside():
    slopes, units = (3.0, 4.0, 5.0, 6.5, 8.0), (0.2, 0.3, 0.45, 0.5, 0.6)

    def f(s: float, u: float) -> float:
        return 1.0 + s - 0.3 * s**3 * u + 2.0 * u**3 + s * s * u * u

    nodes = [{"ok": True, **{k: f(s, u) for k in FIELDS}} for s in slopes for u in units]
    nodes[-1] = {"ok": False, **{k: math.nan for k in FIELDS}}  # (8°, 0.6): no fit
    t = FitTable(table_payload(slopes, units, nodes))
    for s, u in ((3.3, 0.21), (5.7, 0.41), (4.0, 0.45), (7.9, 0.25)):
        assert t.interpolate(s, u)["psi_m_deg"] == pytest.approx(f(s, u), rel=1e-12)
    assert t.interpolate(7.5, 0.55) is None  # its stencil holds the missing node
    assert t.interpolate(2.9, 0.3) is None and t.interpolate(5.0, 0.61) is None
    assert t.interpolate(math.nan, 0.3) is None


def test_interpolated_fits_hold_zero_drift_and_the_turn_size_off_the_nodes(table):
    """Fresh one-turn reference solves (Eqs. 15–18) from V* with the table's (γ_w, κ)."""
    for s, v, L in _feasible_points(table, 12, seed=0):
        fit = table.lookup(FitTarget(s, v, L), ENV_LIMITS)
        assert fit is not None and fit.ok, (s, v, L)
        setup = PaperSetup.paper(s, fit.beta_m_deg, fit.gamma_w_deg, fit.kappa, fit.a0, v0=v)
        sol = solve_reference(setup, 1, 2)
        assert abs(sol["v"][-1] / v - 1.0) <= DRIFT_GOAL, (s, v, L)
        assert sol["x"][-1] == pytest.approx(L, rel=DRIFT_GOAL), (s, v, L)


def test_the_table_agrees_with_the_solve(table):
    for s, v, L in _feasible_points(table, 2, seed=1):
        solved = fit_textbook(FitTarget(s, v, L))
        looked_up = table.lookup(FitTarget(s, v, L), ENV_LIMITS)
        assert solved.ok and looked_up.reason == "fitted (table)"
        for key in ("gamma_w_deg", "kappa", "dx_per_turn", "r_min", "max_lean_deg", "v_mean"):
            assert getattr(looked_up, key) == pytest.approx(getattr(solved, key), rel=2e-4), key


def test_every_node_inside_the_wide_limits_is_a_zero_drift_fit(table):
    drift = table.values["drift"]
    assert np.isfinite(drift).mean() > 0.8
    assert np.nanmax(np.abs(drift)) < 1e-6
    assert np.nanmax(table.values["gamma_w_deg"]) <= TABLE_LIMITS.max_wedge_deg


def test_the_table_declines_where_the_solve_must_answer(table):
    at_paper = FitTarget(PAPER.slope_deg, 3.0, 4.5)
    assert table.lookup(at_paper, ENV_LIMITS) is not None
    assert table.lookup(FitTarget(7.0, 3.0, 4.5, beta_m_deg=35.0), ENV_LIMITS) is None
    assert table.lookup(FitTarget(7.0, 3.0, 4.5, a0=0.7), ENV_LIMITS) is None
    assert table.lookup(FitTarget(20.0, 3.0, 4.5), ENV_LIMITS) is None  # off the table
    # Beyond a limit the solve's nearest-feasible parameters apply (the wedge limit at 12°).
    steep = FitTarget(12.0, 3.0, 4.5)
    assert table.lookup(steep, ENV_LIMITS) is None
    assert fitted(steep, ENV_LIMITS) == fit_textbook(steep)
    assert table.lookup(steep, FitLimits(40.0, 55.0)) is not None  # wider limits: in the table


def test_feasibility_names_the_limit():
    params = TaskParams()
    ok = {"gamma_w_deg": 20.0, "psi_m_deg": 30.0, "max_lean_deg": 25.0, "max_tilt_deg": 27.0,
          "min_leg_margin_deg": 5.0, "min_mu_eff": 0.05}  # fmt: skip
    assert feasibility(ok, params) == "ok"
    assert feasibility(None, params) == "no fit"
    assert feasibility({**ok, "gamma_w_deg": 31.0}, params) == "wedge limit"
    assert feasibility({**ok, "psi_m_deg": 46.0}, params) == "edge limit"
    assert feasibility({**ok, "max_lean_deg": 40.0, "max_tilt_deg": 41.0}, params) == "lean limit"
    if getattr(params.rules, "full_tilt", False):  # v2: the full tilt and the leg geometry
        assert feasibility({**ok, "max_tilt_deg": 40.0}, params) == "lean limit"
        assert feasibility({**ok, "min_leg_margin_deg": -0.1}, params) == "leg geometry"
    else:
        assert feasibility({**ok, "max_tilt_deg": 40.0, "min_leg_margin_deg": -1.0}, params) == "ok"
    assert feasibility({**ok, "min_mu_eff": 0.0}, params) == "ok"  # validity, not a limit
