"""Feasibility map of the task distribution: where the fitted textbook exists within the
action limits, its lean and its R_min, over (slope, V*, L*).

``python -m wedge_env.training.feasibility [--out DIR]`` reads the shipped fit table
(:mod:`wedge_env.fit_table`; the fit depends on α and u = L*/V*² only) and writes
feasibility.md, .json and .png (atomically) into DIR (default: results/feasibility): per
slope the feasible range of u, the table over slope × V* × L* levels, the share of the
distribution's box (:data:`wedge_env.grid.RANGES`) that is feasible, its corners and the
grid tasks.  Feasible (:func:`wedge_env.fit_table.feasibility`): the zero-drift fit exists
with γ_w ≤ max_attack and κγ_w ≤ max_edge (Eqs. 22, 29), and its lean is within max_lean
on the grid's task version.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from wedge_env import grid
from wedge_env.training.cli import UserError, run_cli
from wedge_env.training.report import (
    markdown_table,
    new_figure,
    rounded,
    save_figure,
    writable_folder,
    write_json,
    write_text,
)

COMMAND = "python -m wedge_env.training.feasibility"
#: Map axes: slopes [°] and unit turn lengths u = L*/V*² [s²/m] of the figure's lattice.
MAP_SLOPES = tuple(4.0 + 0.25 * i for i in range(33))
MAP_UNITS = tuple(0.27 + 0.005 * i for i in range(117))
#: The table's levels: slopes [°], V* [m/s], L* [m].
TABLE_SLOPES = tuple(float(s) for s in range(4, 13))
TABLE_SPEEDS = (2.5, 3.0, 3.5)
TABLE_LENGTHS = (3.5, 4.0, 4.5, 5.0, 5.5)
#: Points per axis of the lattice over the distribution's box (its feasible share).
BOX_POINTS = 21


#: The fitted textbook must be valid (v2's measure) on at least this share of an episode's
#: steps at a task of the band (:func:`valid_lower_ends`).
VALID_GOAL = 0.99
#: L* [m] at which the band's lower end is checked: the distribution's shortest turn.  At
#: the same u a shorter turn is slower and sharper (R ∝ V*²) against the skis' fixed length,
#: so its reversed side-slip share is larger: L* = 4 m is the worst case of the box.
VALID_LENGTH = 4.0
#: Lattice step and span [s²/m] of u above the fit's lower end on which validity is checked.
VALID_STEP_U, VALID_SPAN_U = 0.0025, 0.08
#: The seed of the validity rollouts (the grid's first).
VALID_SEED = 1000


def valid_lower_ends(nodes: list[tuple[float, float, float]]) -> list[float | None]:
    """Per (slope [°], u_lo, u_hi) node of the fit's band: the smallest u ≥ u_lo of a
    :data:`VALID_STEP_U` lattice from which the fitted textbook is valid on at least
    :data:`VALID_GOAL` of the steps at L* = :data:`VALID_LENGTH` (V* = √(L*/u)) at every
    lattice u up to u_lo + :data:`VALID_SPAN_U` (or u_hi); None: at none.  One batched
    rollout (1500 steps, seed :data:`VALID_SEED`) of the native vector env of v2."""
    import gymnasium as gym

    from wedge_env.agents import builtin_policy
    from wedge_env.task import MAX_EPISODE_STEPS

    rows = [(i, s, u_lo + VALID_STEP_U * k) for i, (s, u_lo, u_hi) in enumerate(nodes)
            for k in range(int(VALID_SPAN_U / VALID_STEP_U) + 1)
            if u_lo + VALID_STEP_U * k <= u_hi]  # fmt: skip
    units = np.array([u for _, _, u in rows])
    options = {"slope_deg": np.array([s for _, s, _ in rows]),
               "target_speed": np.sqrt(VALID_LENGTH / units),
               "target_turn_length": np.full(len(rows), VALID_LENGTH)}  # fmt: skip
    venv = gym.make_vec(f"WedgeTurn-{grid.GRID_VERSION}", num_envs=len(rows),
                        vectorization_mode="vector_entry_point")  # fmt: skip
    policy = builtin_policy("fitted", venv.unwrapped.params)
    obs, _ = venv.reset(seed=[VALID_SEED] * len(rows), options=options)
    valid = np.zeros(len(rows))
    steps = MAX_EPISODE_STEPS
    for _ in range(steps):
        obs, _, _, _, info = venv.step(policy.predict(obs)[0])
        valid += info["valid"]
    share = valid / steps
    out: list[float | None] = []
    for i in range(len(nodes)):
        mine = [(u, v) for (j, _, u), v in zip(rows, share, strict=True) if j == i]
        good = [u for k, (u, _) in enumerate(mine) if all(v >= VALID_GOAL for _, v in mine[k:])]
        out.append(round(good[0], 6) if good else None)
    return out


def task_params() -> Any:
    """The action limits of the grid's task version (its defaults)."""
    from wedge_env.task import make_task_params, TASK_VERSIONS  # noqa: I001

    version = grid.GRID_VERSION if grid.GRID_VERSION in TASK_VERSIONS else TASK_VERSIONS[-1]
    return make_task_params(task_version=version)


def lean_of(at: dict[str, float], params: Any) -> float:
    """The lean [°] that ``params``' version limits: v2 the full tilt, v1 atan max|T|."""
    return at["max_tilt_deg"] if getattr(params.rules, "full_tilt", False) else at["max_lean_deg"]


def version_notes(params: Any) -> dict[str, str]:
    """What the version's feasibility counts, in words (wedge_env.fit_table.feasibility)."""
    rules = params.rules
    extra = ""
    if getattr(rules, "leg_geometry", False):
        extra = (", and the edge sum Ψ^(l) + Ψ^(r) stays at least the wedge γ^(r) − γ^(l) all "
                 "through the turn (the leg geometry, Section 3, which v2 projects onto). μ_eff "
                 "min is the turn's smallest μ_eff (Eq. 37); below v2's cutting floor "
                 f"min_cutting_mu = {getattr(params, 'min_cutting_mu', 0.0):g} (marked *) those "
                 "steps count as invalid (validity, not a limit on the controls)")  # fmt: skip
    lean = ("the full tilt atan max hypot(T, μ_eff) (T of Eq. 12 across the motion, μ_eff of "
            "Eq. 37 along it)" if getattr(rules, "full_tilt", False)
            else "atan max|T|, T of Eq. 12")  # fmt: skip
    return {"lean": lean, "v2_extra": extra}


def point(table: Any, params: Any, slope: float, speed: float, length: float) -> dict:
    """Feasibility, lean (:func:`lean_of`), R_min [m], γ_w, κ of the fit at (α, V*, L*)."""
    from wedge_env.fit_table import feasibility

    at = table.interpolate(slope, length / (speed * speed))
    row = {"slope_deg": slope, "target_speed": speed, "target_turn_length": length,
           "feasible": feasibility(at, params)}  # fmt: skip
    if at is not None:
        kappa = at["psi_m_deg"] / at["gamma_w_deg"]
        r_min = at["r_min"] * speed * speed
        row |= {"gamma_w_deg": at["gamma_w_deg"], "kappa": kappa,
                "max_lean_deg": lean_of(at, params), "r_min": r_min,
                "min_mu_eff": at["min_mu_eff"]}  # fmt: skip
    return row


def unit_ranges(table: Any, params: Any, slopes: tuple[float, ...]) -> list[dict[str, Any]]:
    """Per slope: the feasible u = L*/V*² range on the map lattice and what bounds it."""
    out = []
    for s in slopes:
        marks = [point(table, params, s, 1.0, u)["feasible"] for u in MAP_UNITS]
        ok = [u for u, m in zip(MAP_UNITS, marks, strict=True) if m == "ok"]
        low = marks[MAP_UNITS.index(ok[0]) - 1] if ok and ok[0] > MAP_UNITS[0] else "map edge"
        high = marks[MAP_UNITS.index(ok[-1]) + 1] if ok and ok[-1] < MAP_UNITS[-1] else "map edge"
        out.append({"slope_deg": s, "u_min": ok[0] if ok else None,
                    "u_max": ok[-1] if ok else None, "below": low, "above": high})  # fmt: skip
    return out


def box(table: Any, params: Any) -> dict[str, Any]:
    """The distribution's box: its feasible share on a lattice, its corners' feasibility."""
    axes = [np.linspace(lo, hi, BOX_POINTS) for lo, hi in grid.RANGES.values()]
    marks = [point(table, params, *map(float, p))["feasible"]
             for p in itertools.product(*axes)]  # fmt: skip
    corners = [point(table, params, *c) for c in itertools.product(*grid.RANGES.values())]
    counts = {m: marks.count(m) for m in sorted(set(marks))}
    return {"ranges": grid.RANGES, "lattice_points": len(marks), "counts": counts,
            "feasible_share": counts.get("ok", 0) / len(marks), "corners": corners}  # fmt: skip


#: Uniform draws over the box (seed 0) that measure the band's share of it (the acceptance).
ACCEPTANCE_DRAWS = 1_000_000


def band(ranges: dict[str, tuple[float, float]] = grid.RANGES) -> dict[str, Any]:
    """The shipped band (wedge_env/feasible_region.json) and the share of uniform draws
    over the box of ``ranges`` that it holds: the acceptance of one candidate of
    ``feasible_tasks``' rejection, and the odds that all its candidates miss."""
    from wedge_env.params import DEG
    from wedge_env.region import CANDIDATES, inside, shipped_region

    r, rng = shipped_region(), np.random.default_rng(0)
    s, v, L = (rng.uniform(lo, hi, ACCEPTANCE_DRAWS) for lo, hi in ranges.values())
    share = float(inside(s * DEG, v, L, np).mean())
    return {"acceptance": share, "draws": ACCEPTANCE_DRAWS, "candidates": CANDIDATES,
            "mean_candidates": 1.0 / share, "miss_odds": (1.0 - share) ** CANDIDATES,
            "limits": r.limits,
            "nodes": [{"slope_deg": a, "u_min": b, "u_max": c} for a, b, c in
                      zip(r.slopes_deg.tolist(), r.u_min.tolist(), r.u_max.tolist(),
                          strict=True)]}  # fmt: skip


def render_figure(table: Any, params: Any, path: Path) -> None:
    from wedge_env.fit_table import feasibility
    from wedge_env.region import shipped_region

    r = shipped_region()
    slopes, units = np.array(MAP_SLOPES), np.array(MAP_UNITS)
    lean = np.full((len(units), len(slopes)), math.nan)
    rmin = np.full_like(lean, math.nan)
    for (i, u), (j, s) in itertools.product(enumerate(units), enumerate(slopes)):
        at = table.interpolate(float(s), float(u))
        if feasibility(at, params) == "ok":
            lean[i, j], rmin[i, j] = lean_of(at, params), at["r_min"] * 9.0
    (lo, hi), (v_lo, v_hi) = grid.RANGES["target_turn_length"], grid.RANGES["target_speed"]
    fig, axes = new_figure(1, 2, width=11.0, row_height=4.4,
                           title="Fitted textbook: feasible (α, u = L*/V*²), grey: infeasible; "
                           "dashed: the distribution's box, white: the shipped band")  # fmt: skip
    for ax, grid_values, label in zip(axes[0], (lean, rmin),
                                      ("max lean [°]", "R_min at V* = 3 m/s [m]"),
                                      strict=True):  # fmt: skip
        mesh = ax.pcolormesh(slopes, units, np.ma.masked_invalid(grid_values), shading="nearest")
        fig.colorbar(mesh, ax=ax, label=label)
        s_lo, s_hi = grid.RANGES["slope_deg"]
        for u in (lo / v_hi**2, hi / v_lo**2):
            ax.plot([s_lo, s_hi], [u, u], "k--", lw=1)
        for s in (s_lo, s_hi):
            ax.plot([s, s], [lo / v_hi**2, hi / v_lo**2], "k--", lw=1)
        for t in grid.GRID:
            ax.plot(t.slope_deg, t.target_turn_length / t.target_speed**2, "k.", ms=3)
        for nodes in (r.u_min, r.u_max):
            ax.plot(r.slopes_deg, nodes, "w-", lw=1.2)
        ax.set(xlabel="slope α [°]", ylabel="u = L*/V*² [s²/m]", title=label)
        ax.set_facecolor("0.85")
        ax.grid(False)
    save_figure(fig, path)


def render_markdown(doc: dict[str, Any]) -> str:
    b, lim, band_doc = doc["box"], doc["limits"], doc["band"]
    from wedge_env.region import MARGIN_U

    band_margin = f"{MARGIN_U:g}"
    band_rows = [[f"{n['slope_deg']:g}", f"{n['u_min']:.4f}", f"{n['u_max']:.4f}"]
                 for n in band_doc["nodes"]]  # fmt: skip
    ranges = ", ".join(f"{k} {lo:g}–{hi:g}" for k, (lo, hi) in b["ranges"].items())
    urows = [[f"{r['slope_deg']:g}", "—" if r["u_min"] is None else f"{r['u_min']:.3f}",
              "—" if r["u_max"] is None else f"{r['u_max']:.3f}", r["below"], r["above"]]
             for r in doc["unit_ranges"]]  # fmt: skip

    floor = doc["limits"].get("min_cutting_mu") if doc["limits"]["v2_extra"] else None

    def mu(r: dict) -> str:
        if "min_mu_eff" not in r:
            return "—"
        below = floor is not None and r["min_mu_eff"] < floor
        return f"{r['min_mu_eff']:.4f}" + (" *" if below else "")

    def cells(rows: list[dict]) -> list[list[str]]:
        return [[f"{r['slope_deg']:g}", f"{r['target_speed']:g}", f"{r['target_turn_length']:g}",
                 r["feasible"], *(f"{r[k]:.{d}f}" if k in r else "—" for k, d in
                                  (("gamma_w_deg", 2), ("kappa", 3), ("max_lean_deg", 1),
                                   ("r_min", 2))), mu(r)] for r in rows]  # fmt: skip

    head = ["slope [°]", "V* [m/s]", "L* [m]", "fit", "γ_w [°]", "κ", "lean [°]", "R_min [m]",
            "μ_eff min"]  # fmt: skip
    counts = ", ".join(f"{k} {v}" for k, v in b["counts"].items())
    intro = " ".join(
        f"""Generated by `{COMMAND}` from the shipped fit table (wedge_env/fit_table.json,
bicubic interpolation; `python -m wedge_env.training.fit_map --table` regenerates it).  The
fitted textbook (wedge_env/fit.py: zero drift and Δx = L* per turn on the β-reference solver,
β* = 40°, A₀ = 0.8) depends on the slope and u = L*/V*² only.  Feasible: the fit exists with
γ_w ≤ {lim["max_attack_deg"]:g}° and κγ_w ≤ {lim["max_edge_deg"]:g}° (Eqs. 22, 29), and its
lean is at most max_lean = {lim["max_lean_deg"]:.2f}° (task version {lim["version"]}; the lean
is {lim["lean"]}){lim["v2_extra"]}.  Its drift is that of the fit, below 1e-3 per turn
wherever it is feasible (tests/env/test_fit_table.py).  R_min (Eq. 39) scales with V*².
Where a task is not feasible, the fitted textbook uses the fit's nearest feasible
parameters (wedge_env/fit.py) and the env's limits act on them.""".split()
    )
    return f"""# Feasibility of the task distribution

{textwrap.fill(intro, 100)}

## The distribution's box ({ranges})

{b["feasible_share"]:.1%} of a {BOX_POINTS}³ lattice over the box is feasible ({counts}).
The distribution (``feasible_tasks``) draws from the shipped band (wedge_env/feasible_region.json,
below): it holds {band_doc["acceptance"]:.1%} of {band_doc["draws"]:,} uniform draws over the box
(seed 0), so a reset takes {band_doc["mean_candidates"]:.2f} candidates on average and all
{band_doc["candidates"]} candidates miss with odds {band_doc["miss_odds"]:.1e} (then the box's
most central feasible task is used).  Every drawn task is feasible by construction.
Corners:

{markdown_table(head, cells(b["corners"]), "l" * len(head))}
## The grid (wedge_env.grid)

{markdown_table(head, cells(doc["grid"]), "l" * len(head))}
## Feasible u = L*/V*² per slope

{markdown_table(["slope [°]", "u min", "u max", "below u min", "above u max"], urows, "lllll")}
## The shipped band (wedge_env/feasible_region.json)

Per slope node the u = L*/V*² that the distribution draws: the fit's feasible interval on a
0.001 lattice, each end {band_margin} inward, and its lower end raised to where the fitted
textbook is valid on at least {band_doc["limits"]["valid_goal"]:.0%} of an episode's steps at
L* = {band_doc["limits"]["valid_from_length"]:g} m (the distribution's shortest turn; `python
-m wedge_env.training.fit_map --region wedge_env/feasible_region.json`).  Linear in the
slope between the nodes.

{markdown_table(["slope [°]", "u min", "u max"], band_rows, "lll")}
## Over slope × V* × L*

{markdown_table(head, cells(doc["table"]), "l" * len(head))}
![map](feasibility.png)
"""


@dataclasses.dataclass
class Args:
    """Map where the fitted textbook is feasible over the task distribution."""

    out: Path = Path("results/feasibility")
    """output folder (relative to the working directory)"""


def main(args: Args) -> dict[str, Any]:
    writable_folder(args.out)
    from wedge_env.fit_table import shipped_table

    table, params = shipped_table(), task_params()
    if table is None:
        raise UserError("no fit table: run python -m wedge_env.training.fit_map --table first")
    levels = itertools.product(TABLE_SLOPES, TABLE_SPEEDS, TABLE_LENGTHS)
    doc = {
        "command": COMMAND,
        "limits": {
            "version": params.version,
            "max_attack_deg": math.degrees(params.max_attack),
            "max_edge_deg": math.degrees(params.max_edge),
            "max_lean_deg": math.degrees(params.max_lean),
            "min_cutting_mu": getattr(params, "min_cutting_mu", None),
            **version_notes(params),
        },
        "unit_ranges": unit_ranges(table, params, TABLE_SLOPES),
        "box": box(table, params),
        "band": band(),
        "grid": [point(table, params, *dataclasses.astuple(t)) for t in grid.GRID],
        "table": [point(table, params, *p) for p in levels],
    }
    write_json(args.out / "feasibility.json", rounded(doc, 6))
    write_text(args.out / "feasibility.md", render_markdown(doc))
    render_figure(table, params, args.out / "feasibility.png")
    print(f"feasible share of the box: {doc['box']['feasible_share']:.1%}, in the band: "
          f"{doc['band']['acceptance']:.1%} -> {args.out}")  # fmt: skip
    return doc


def cli() -> None:
    run_cli(main, Args, COMMAND, errors=(ValueError, OSError))


if __name__ == "__main__":
    cli()
