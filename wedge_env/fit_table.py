"""The zero-drift fit (:mod:`wedge_env.fit`) tabulated over (slope, L*/V*²) and interpolated.

A fit costs a few seconds of root finding on the reference solver (Eqs. 15–18).  By the
scaling of :mod:`wedge_env.fit` (Eq. 15 is linear in V) it depends on the slope α, β_m, A_0
and the unit turn length u = L*/V*² only, so at the paper's β_m = 40° and A_0 = 0.8 one
table over (α, u) covers every (α, V*, L*).  :data:`TABLE_FILE` (package data) holds, at each
node, the fitted γ_w and Ψ_m = κγ_w (Eq. 29) with the turn's statistics at 1 m/s, solved with
the wide limits :data:`TABLE_LIMITS` so that the surface stays smooth across the action
space's limits: a node is a fit of the unconstrained problem, and whether a point is
feasible within an env's limits is read from the interpolated γ_w and Ψ_m.

## Interpolation

Bicubic Lagrange interpolation (4 × 4 nodes around the point, the stencil shifted inward at
the table's edges) of γ_w, Ψ_m and the statistics.  Measured on the default grid (1° × 0.05
m/(m/s)²), cubic interpolation leaves a drift of about 1e-5 per turn where linear leaves
about 1e-3 (the drift moves by ≈ 1.2 % per % of γ_w); tests/env/test_fit_table.py checks
drift ≤ 0.1 % per turn and Δx = L* off the nodes against fresh solves.

:func:`lookup` returns None (the caller then solves) outside the table, where a stencil
node has no fit, for another β_m or A_0, and where the interpolated fit lies within
:data:`LIMIT_MARGIN_DEG` of (or beyond) the given limits: there :func:`fit_textbook`'s
nearest-feasible fallback applies.  Regenerate with ``python -m wedge_env.training.fit_map
--table`` (results/README.md).
"""

from __future__ import annotations

import functools
import json
import math
from importlib import resources
from typing import Any

import numpy as np

from wedge_env.fit import FitLimits, FitTarget, TextbookFit, TurnStats, fit_textbook, scaled_fit
from wedge_env.params import PAPER
from wedge_env.task import TaskParams

#: The package data file of the table (JSON, in the wheel).
TABLE_FILE = "fit_table.json"
#: Limits of the tabulated fits: wider than any default action space, so that the nodes
#: around an env's limits are fits too (the surface is smooth there).
TABLE_LIMITS = FitLimits(max_wedge_deg=45.0, max_edge_deg=60.0)
#: A point whose interpolated γ_w or Ψ_m is within this of the env's limit is solved
#: instead (there the fit may switch to a limit's nearest-feasible parameters).
LIMIT_MARGIN_DEG = 0.05
#: Node axes of the shipped table: slopes [°] and unit turn lengths u = L*/V*² [s²/m].
SLOPES = tuple(float(s) for s in range(3, 14))
UNIT_LENGTHS = tuple(round(0.25 + 0.05 * i, 10) for i in range(15))
#: Per-node quantities; lengths and times at 1 m/s (scale by V*² and V*, see wedge_env.fit).
FIELDS = ("gamma_w_deg", "psi_m_deg", *TurnStats._fields)


def node_fit(slope_deg: float, unit_length: float) -> dict[str, Any]:
    """One node: the fit at (α, u) with V* = 1 m/s, L* = u, the paper's β_m and A_0, and
    its turn's statistics at 1 m/s (:class:`~wedge_env.fit.TurnStats`); NaN: no fit."""
    fit = fit_textbook(FitTarget(slope_deg, 1.0, unit_length, PAPER.beta_m_deg, PAPER.a0),
                       TABLE_LIMITS)  # fmt: skip
    values = fit.to_dict() | {"drift": fit.drift_per_turn, "dx": fit.dx_per_turn}
    return {"ok": fit.ok, **{k: float(values[k]) if fit.ok else math.nan for k in FIELDS}}


def table_payload(slopes: tuple[float, ...], units: tuple[float, ...], nodes: list[dict]):
    """The table file's content from ``nodes`` (slope-major over ``slopes`` × ``units``)."""
    grid = {k: [[n[k] for n in nodes[i * len(units) : (i + 1) * len(units)]]
                for i in range(len(slopes))] for k in FIELDS}  # fmt: skip
    return {
        "beta_m_deg": PAPER.beta_m_deg,
        "a0": PAPER.a0,
        "max_wedge_deg": TABLE_LIMITS.max_wedge_deg,
        "max_edge_deg": TABLE_LIMITS.max_edge_deg,
        "slopes_deg": list(slopes),
        "unit_lengths": list(units),
        "values": {
            k: [[None if math.isnan(v) else v for v in row] for row in g] for k, g in grid.items()
        },
    }


class FitTable:
    """The tabulated fits over (α, u = L*/V*²): :meth:`lookup` interpolates one."""

    def __init__(self, payload: dict[str, Any]) -> None:
        self.beta_m_deg, self.a0 = float(payload["beta_m_deg"]), float(payload["a0"])
        self.slopes = np.asarray(payload["slopes_deg"], dtype=np.float64)
        self.units = np.asarray(payload["unit_lengths"], dtype=np.float64)
        shape = (len(self.slopes), len(self.units))
        self.values = {
            k: np.array([[math.nan if v is None else v for v in row] for row in rows],
                        dtype=np.float64).reshape(shape)
            for k, rows in payload["values"].items()
        }  # fmt: skip
        for k in FIELDS:
            if k not in self.values:
                raise ValueError(f"fit table: no {k!r} values")

    def interpolate(self, slope_deg: float, unit_length: float) -> dict[str, float] | None:
        """Every field at (α, u) by bicubic Lagrange interpolation; None outside the table
        or where a stencil node has no fit."""
        ia = _stencil(self.slopes, slope_deg)
        iu = _stencil(self.units, unit_length)
        if ia is None or iu is None:
            return None
        wa = _weights(self.slopes[ia], slope_deg)
        wu = _weights(self.units[iu], unit_length)
        out = {}
        for k, grid in self.values.items():
            block = grid[np.ix_(ia, iu)]
            if not np.isfinite(block).all():
                return None
            out[k] = float(wa @ block @ wu)
        return out

    def lookup(self, target: FitTarget, limits: FitLimits) -> TextbookFit | None:
        """The fit of ``target`` within ``limits`` from the table, or None where the table
        does not answer (module docstring): then :func:`fit_textbook` must solve."""
        if target.beta_m_deg != self.beta_m_deg or target.a0 != self.a0:
            return None
        v = target.target_speed
        at = self.interpolate(target.slope_deg, target.turn_length / (v * v))
        if at is None:
            return None
        if (at["gamma_w_deg"] > limits.max_wedge_deg - LIMIT_MARGIN_DEG
                or at["psi_m_deg"] > limits.max_edge_deg - LIMIT_MARGIN_DEG):  # fmt: skip
            return None
        stats = TurnStats(*(at[k] for k in TurnStats._fields))
        kappa = at["psi_m_deg"] / at["gamma_w_deg"]
        return scaled_fit(target, at["gamma_w_deg"], kappa, stats, True, "fitted (table)")


def _stencil(nodes: np.ndarray, x: float) -> np.ndarray | None:
    """Indices of the 4 nodes around ``x`` (shifted inward at the edges); None outside."""
    if not (math.isfinite(x) and nodes[0] <= x <= nodes[-1]) or len(nodes) < 4:
        return None
    i = int(np.searchsorted(nodes, x, side="right")) - 2
    i = min(max(i, 0), len(nodes) - 4)
    return np.arange(i, i + 4)


def _weights(xs: np.ndarray, x: float) -> np.ndarray:
    """Lagrange weights of the cubic through ``xs`` at ``x``."""
    w = np.ones(len(xs))
    for i in range(len(xs)):
        for j in range(len(xs)):
            if i != j:
                w[i] *= (x - xs[j]) / (xs[i] - xs[j])
    return w


@functools.lru_cache(maxsize=1)
def shipped_table() -> FitTable | None:
    """The table shipped with the package; None if the file is absent (a source checkout
    before ``fit_map --table``): every fit is then solved."""
    try:
        text = resources.files("wedge_env").joinpath(TABLE_FILE).read_text(encoding="utf-8")
    except (FileNotFoundError, OSError):
        return None
    return FitTable(json.loads(text))


#: Why a fit is not feasible within an env's limits (:func:`feasibility`), or "ok".
FEASIBILITY = (
    "ok",
    "no fit",
    "wedge limit",
    "edge limit",
    "lean limit",
    "leg geometry",
    "cutting floor",
)


def feasibility(at: dict[str, float] | None, params: TaskParams) -> str:
    """Whether the interpolated fit ``at`` (:meth:`FitTable.interpolate`) is feasible within
    ``params``' limits, i.e. the env can apply its controls unchanged: "ok", or the first
    limit it breaks (:data:`FEASIBILITY`): no zero-drift fit in the table; γ_w > max_attack
    (Eq. 22); Ψ_m = κγ_w > max_edge (Eq. 29); where the version limits the lean, a lean above
    max_lean (v1: atan max|T|, Eq. 12; v2: the full tilt atan max hypot(T, μ_eff)); on v2,
    an edge sum below the wedge somewhere in the turn (the leg geometry, Section 3, which v2
    projects onto); on v2, a smallest μ_eff (Eq. 37) of the turn below min_cutting_mu (the
    cutting floor: the env counts those steps as invalid, so the fitted textbook would not
    be a valid reference there)."""
    if at is None:
        return "no fit"
    rules, limits = params.rules, FitLimits.of(params)
    lean = at["max_tilt_deg"] if getattr(rules, "full_tilt", False) else at["max_lean_deg"]
    broken = (
        ("wedge limit", at["gamma_w_deg"] > limits.max_wedge_deg),
        ("edge limit", at["psi_m_deg"] > limits.max_edge_deg),
        ("lean limit", rules.lean_limit and lean > math.degrees(params.max_lean)),
        ("leg geometry", getattr(rules, "leg_geometry", False) and at["min_leg_margin_deg"] < 0),
        (
            "cutting floor",
            getattr(rules, "ski_yaw_validity", False) and at["min_mu_eff"] < params.min_cutting_mu,
        ),
    )
    return next((name for name, hit in broken if hit), "ok")


#: Step [s²/m] of the u lattice on which :func:`feasible_band` finds the band's ends.
BAND_STEP_U = 0.001
#: The settings (env kwargs) the shipped band is computed for: v2's defaults, β* = 40°.
BAND_KWARGS = {"task_version": "v2"}


def slope_band(table: FitTable, params: TaskParams, slope_deg: float) -> tuple[float, float] | None:
    """The feasible u interval at ``slope_deg`` on a :data:`BAND_STEP_U` lattice over the
    table's u range, each end moved inward by :data:`~wedge_env.region.MARGIN_U`; None: none
    (or empty after the margin).  Raises ValueError where the feasible u is not one interval."""
    from wedge_env.region import MARGIN_U

    first, last = float(table.units[0]), float(table.units[-1])
    units = [
        round(first + BAND_STEP_U * i, 6) for i in range(round((last - first) / BAND_STEP_U) + 1)
    ]
    ok = [feasibility(table.interpolate(slope_deg, u), params) == "ok" for u in units]
    starts = [i for i in range(len(ok)) if ok[i] and (i == 0 or not ok[i - 1])]
    if len(starts) > 1:
        raise ValueError(f"the feasible u at {slope_deg:g}° is not one interval")
    if not starts:
        return None
    lo = units[starts[0]]
    hi = units[len(ok) - 1 - ok[::-1].index(True)]
    lo, hi = round(lo + MARGIN_U, 6), round(hi - MARGIN_U, 6)
    return (lo, hi) if lo < hi else None


def feasible_band(table: FitTable, params: TaskParams, slopes: tuple[float, ...]) -> dict:
    """The region file's content (:func:`wedge_env.region.region_payload`): the band at each
    of ``slopes`` where there is one (the nodes must be one run of slopes)."""
    from wedge_env.region import region_payload, settings_of

    found = [(s, b) for s in slopes if (b := slope_band(table, params, s)) is not None]
    kept = [s for s, _ in found]
    if kept != [s for s in slopes if kept[0] <= s <= kept[-1]]:
        raise ValueError(f"the feasible slopes {kept} are not one run of nodes")
    return region_payload(kept, [b[0] for _, b in found], [b[1] for _, b in found],
                          settings_of(params))  # fmt: skip


def fitted(target: FitTarget, limits: FitLimits) -> TextbookFit:
    """The fit of ``target`` within ``limits``: interpolated from the shipped table where it
    answers, else solved by :func:`fit_textbook` (module docstring)."""
    table = shipped_table()
    fit = None if table is None else table.lookup(target, limits)
    return fit_textbook(target, limits) if fit is None else fit


__all__ = ["BAND_KWARGS", "FEASIBILITY", "TABLE_FILE", "TABLE_LIMITS", "FitTable", "feasibility",
           "feasible_band", "fitted", "node_fit", "shipped_table", "slope_band",
           "table_payload"]  # fmt: skip
