"""Map of the fitted textbook parameters over slope × target turn length.

``python -m wedge_env.training.fit_map [--out DIR]`` fits (γ_w, κ) with
:func:`wedge_env.fit.fit_textbook`
(zero speed drift per turn, Eq. 15, and Δx = L* per turn, Eq. 17, by the β-reference solver)
at the paper's speed as V*, its β_m as β* and its A_0 (Eq. 32; :data:`wedge_env.params.PAPER`)
within the default env's action limits, over slopes 4–12° × L* = 3–6 m, and writes
fitted_textbook.md, .json and .png (atomically) into DIR (default: ./results).

The fit depends on α, β* and L*/V*² only (see :mod:`wedge_env.fit`); slopes run in
parallel processes (``--jobs``), and within one slope the zero-drift curve is shared.

``--region PATH`` writes instead the feasible band of the task distribution
(:mod:`wedge_env.region`; ``--region wedge_env/feasible_region.json`` regenerates the shipped
one from the shipped table and a batched rollout of the fitted textbook, a few minutes).

``--table PATH`` writes instead the table of fits over slope × u = L*/V*² that the package
ships and interpolates (:mod:`wedge_env.fit_table`; ``--table wedge_env/fit_table.json``
regenerates the shipped one, a few minutes on two cores).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from wedge_env.params import PAPER, Slope
from wedge_env.training.cli import progress, run_cli
from wedge_env.training.report import (
    markdown_table,
    new_figure,
    rounded,
    save_figure,
    writable_folder,
    write_json,
    write_text,
)

if TYPE_CHECKING:
    from wedge_env.fit import FitLimits

COMMAND = "python -m wedge_env.training.fit_map"
SLOPES = tuple(float(s) for s in range(4, 13))
LENGTHS = tuple(3.0 + 0.5 * i for i in range(7))
TABLE_LENGTH = 4.5
#: V*, β* and A_0 of every fit: the paper's set-up (Section 3).
SPEED, BETA_M, A0 = PAPER.v0, PAPER.beta_m_deg, PAPER.a0
#: Goal of issue 8 for the residual speed drift of a fit.
DRIFT_GOAL = 1e-3


def _fits_for_slope(slope: float, lengths: tuple[float, ...]) -> list[dict[str, Any]]:
    from wedge_env.fit import ENV_LIMITS, FitTarget, fit_textbook  # scipy: not for --help

    return [
        fit_textbook(FitTarget(slope, SPEED, length, BETA_M, A0), ENV_LIMITS).to_dict()
        for length in lengths
    ]


def compute(
    slopes: tuple[float, ...], lengths: tuple[float, ...], jobs: int
) -> list[dict[str, Any]]:
    """Fits of every (slope, length), the table length included, slope-major."""
    lengths = tuple(sorted(set(lengths) | {TABLE_LENGTH}))
    if jobs <= 1:
        per_slope = [_fits_for_slope(s, lengths) for s in progress(slopes, desc="fit_map")]
    else:
        with ProcessPoolExecutor(max_workers=min(jobs, len(slopes))) as pool:
            fits = pool.map(_fits_for_slope, slopes, [lengths] * len(slopes))
            per_slope = list(progress(fits, total=len(slopes), desc="fit_map"))
    return [fit for fits in per_slope for fit in fits]


def _grid(fits: list[dict[str, Any]], slopes, lengths, key: str) -> np.ndarray:
    """(len(lengths), len(slopes)) values of ``key``; NaN where no fit exists."""
    at = {(f["slope_deg"], f["turn_length"]): f for f in fits}
    return np.array(
        [[at[s, L][key] if at[s, L]["ok"] else math.nan for s in slopes] for L in lengths]
    )


def render_figure(fits, slopes, lengths, limits: FitLimits, path: Path) -> None:
    max_wedge, max_edge = limits.max_wedge_deg, limits.max_edge_deg
    fig, axes = new_figure(
        1,
        2,
        width=11.0,
        row_height=4.2,
        title=f"Fitted textbook: zero drift and Δx = L* per turn (V* = {SPEED:g} m/s, "
        f"β* = {BETA_M:g}°, A₀ = {A0:g})\ngrey: no fit within γ_w ≤ {max_wedge:g}° "
        f"(W: needs a wider wedge) and κγ_w ≤ {max_edge:g}° (E: needs more edge)",
    )
    at = {(f["slope_deg"], f["turn_length"]): f for f in fits}
    for ax, key, label in zip(
        axes[0], ("gamma_w_deg", "kappa"), ("wedge angle γ_w [°]", "edging factor κ"), strict=True
    ):
        grid = _grid(fits, slopes, lengths, key)
        mesh = ax.pcolormesh(slopes, lengths, np.ma.masked_invalid(grid), shading="nearest")
        fig.colorbar(mesh, ax=ax, label=label)
        for s in slopes:
            for L in lengths:
                f = at[s, L]
                text = f"{f[key]:.3g}" if f["ok"] else ("W" if "wedge" in f["reason"] else "E")
                ax.text(s, L, text, ha="center", va="center", fontsize=7)
        ax.set(xlabel="slope α [°]", ylabel="target turn length L* [m]", title=label)
        ax.set_facecolor("0.85")
        ax.grid(False)
    save_figure(fig, path)


def render_markdown(fits, slopes, lengths, limits: FitLimits) -> str:
    max_wedge, max_edge = limits.max_wedge_deg, limits.max_edge_deg
    ok = [f for f in fits if f["ok"]]
    worst = max((abs(f["drift_per_turn"]) for f in ok), default=math.nan)
    cols = (("slope_deg", "slope [°]", "g"), ("gamma_w_deg", "γ_w [°]", ".3f"),
            ("kappa", "κ", ".4f"), ("psi_m_deg", "Ψ_m [°]", ".2f"),
            ("drift_per_turn", "drift/turn", "+.1e"), ("dx_per_turn", "Δx [m]", ".4f"),
            ("r_min", "R_min [m]", ".3f"), ("max_lean_deg", "max lean [°]", ".2f"),
            ("max_lateral_g", "max lateral acc. [g]", ".3f"), ("v_mean", "mean speed [m/s]", ".3f"),
            ("turn_time", "turn time [s]", ".3f"))  # fmt: skip
    rows = [[*(format(f[k], spec) for k, _, spec in cols),
             "ok" if f["ok"] else f["reason"].split(":")[0]]
            for f in fits if f["turn_length"] == TABLE_LENGTH]  # fmt: skip
    text = f"""# Fitted textbook parameters

Generated by `{COMMAND}` (wedge_env/fit.py).  The paper's control functions (Eqs. 22–34) with
A₀ = {A0:g} and β_m = β*, with the wedge angle γ_w (Eq. 22) and the edging factor κ (Ψ_m = κγ_w,
Eq. 29) fitted by the β-reference solver (Eqs. 15–18) so that a turn starting at V* ends at V*
(zero drift) and advances Δx = L* down the fall line.  V* = {SPEED:g} m/s, β* = {BETA_M:g}°;
limits γ_w ≤ {max_wedge:g}°, κγ_w ≤ {max_edge:g}°.  The fit depends on L*/V*² only (Eq. 15 is
linear in V), so the map holds for any V* with L* scaled by (V*/3 m/s)².

## At L* = {TABLE_LENGTH:g} m

{markdown_table([c[1] for c in cols] + ["fit"], rows, "l" * 12)}
Largest residual drift of the fitted cells: {worst:.1e} per turn (goal ≤ {DRIFT_GOAL:.0e}).

R_min is the smallest R = V/|β̇| (Eq. 39) of the turn; the lean is atan(max|T|), T the turning
sum of Eq. 12; the lateral acceleration is g·max|F| (Eqs. 12, 20).
"""
    grids = (
        ("gamma_w_deg", "γ_w [°]", ".2f"),
        ("kappa", "κ", ".3f"),
        ("max_lean_deg", "max lean [°]", ".1f"),
        ("r_min", "R_min [m]", ".2f"),
    )
    for key, title, spec in grids:
        values = _grid(fits, slopes, lengths, key)
        grid = [[f"{L:g}", *("—" if math.isnan(v) else format(v, spec) for v in row)]
                for L, row in zip(lengths, values, strict=True)]  # fmt: skip
        header = ["L* [m] \\ slope [°]", *(f"{s:g}" for s in slopes)]
        text += f"\n## {title} over slope × L* (—: no fit within the limits)\n\n"
        text += markdown_table(header, grid, "l" * len(header))
    return text + "\n![map](fitted_textbook.png)\n"


@dataclasses.dataclass
class Args:
    """Fit the textbook over a grid of slopes and target turn lengths and map it."""

    out: Path = Path("results")
    """output folder (relative to the working directory)"""
    slopes: tuple[float, ...] = tuple(SLOPES)
    """slopes [°]"""
    lengths: tuple[float, ...] = tuple(LENGTHS)
    """target turn lengths L* [m]"""
    jobs: int = os.cpu_count() or 1
    """worker processes"""
    table: Path | None = None
    """write the interpolation table of wedge_env.fit_table (its slopes × unit turn lengths)
    to this JSON file instead of the map"""
    region: Path | None = None
    """write the feasible band of wedge_env.region (per 0.25° slope, read from the shipped
    fit table) to this JSON file instead of the map"""


def check(args: Args) -> None:
    """Raise ValueError or OSError on a bad argument, before any work."""
    for slope in args.slopes:
        Slope.from_deg(slope)
    if not args.slopes or not args.lengths or args.jobs < 1:
        raise ValueError("give at least one --slopes and --lengths value, and --jobs >= 1")
    if not all(math.isfinite(L) and L > 0 for L in args.lengths):
        raise ValueError(f"--lengths must be positive numbers [m], got {args.lengths}")
    writable_folder(args.out)


def _table_slope(slope: float, units: tuple[float, ...]) -> list[dict[str, Any]]:
    from wedge_env.fit_table import node_fit  # scipy: not for --help

    return [node_fit(slope, u) for u in units]


def write_table(path: Path, jobs: int, slopes: tuple[float, ...] | None = None,
                units: tuple[float, ...] | None = None) -> dict[str, Any]:  # fmt: skip
    """The fit table of :mod:`wedge_env.fit_table` over ``slopes`` × ``units`` (default: the
    shipped table's node axes), written to ``path``."""
    from wedge_env.fit_table import SLOPES, UNIT_LENGTHS, table_payload

    slopes, units = slopes or SLOPES, units or UNIT_LENGTHS
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, min(jobs, len(slopes)))) as pool:
        fits = pool.map(_table_slope, slopes, [units] * len(slopes))
        nodes = [n for ns in progress(fits, total=len(slopes), desc="fit table") for n in ns]
    payload = {"command": f"{COMMAND} --table {path}", **table_payload(slopes, units, nodes)}
    write_json(path, payload)
    ok = sum(n["ok"] for n in nodes)
    print(f"{ok}/{len(nodes)} nodes fitted in {time.perf_counter() - start:.1f} s -> {path}")
    return payload


#: Slope nodes [°] of the feasible band (wedge_env.region): the fit table's range at 0.25°.
REGION_SLOPES = tuple(3.0 + 0.25 * i for i in range(41))


def write_region(path: Path) -> dict[str, Any]:
    """The feasible band of :mod:`wedge_env.region` over :data:`REGION_SLOPES` for v2's
    default limits (:data:`wedge_env.fit_table.BAND_KWARGS`), written to ``path``: the fit's
    band from the shipped table (``u_min_fit``, ``u_max``), its lower end raised to where
    the fitted textbook is valid (:func:`wedge_env.training.feasibility.valid_lower_ends`)."""
    from wedge_env.fit_table import BAND_KWARGS, feasible_band, shipped_table
    from wedge_env.task import make_task_params
    from wedge_env.training.feasibility import VALID_GOAL, VALID_LENGTH, valid_lower_ends

    table = shipped_table()
    if table is None:
        raise ValueError("no fit table: run --table wedge_env/fit_table.json first")
    band = feasible_band(table, make_task_params(**BAND_KWARGS), REGION_SLOPES)
    nodes = list(zip(band["slopes_deg"], band["u_min"], band["u_max"], strict=True))
    valid = valid_lower_ends(nodes)
    kept = [i for i, v in enumerate(valid) if v is not None]
    if kept != list(range(kept[0], kept[-1] + 1)):
        raise ValueError(f"the valid slopes are not one run of nodes: {valid}")
    band |= {"u_min_fit": [band["u_min"][i] for i in kept],
             "u_min": [max(band["u_min"][i], valid[i]) for i in kept],
             **{k: [band[k][i] for i in kept] for k in ("slopes_deg", "u_max")}}  # fmt: skip
    band["limits"] |= {"valid_goal": VALID_GOAL, "valid_from_length": VALID_LENGTH}
    payload = {"command": f"{COMMAND} --region {path}", **band}
    write_json(path, payload)
    s = payload["slopes_deg"]
    print(f"feasible band on {s[0]:g}–{s[-1]:g}° ({len(s)} nodes) -> {path}")
    return payload


def main(args: Args) -> list[dict[str, Any]]:
    check(args)
    if args.table is not None:
        write_table(args.table, args.jobs)
        return []
    if args.region is not None:
        write_region(args.region)
        return []
    slopes, lengths = tuple(sorted(args.slopes)), tuple(sorted(args.lengths))
    start = time.perf_counter()
    fits = compute(slopes, lengths, args.jobs)
    from wedge_env.fit import ENV_LIMITS as limits  # scipy: not for --help

    payload = {
        "command": COMMAND,
        "target_speed": SPEED,
        "beta_m_deg": BETA_M,
        "a0": A0,
        "max_wedge_deg": limits.max_wedge_deg,
        "max_edge_deg": limits.max_edge_deg,
        "slopes_deg": list(slopes),
        "turn_lengths": list(lengths),
        "table_turn_length": TABLE_LENGTH,
        "fits": fits,
    }
    write_json(args.out / "fitted_textbook.json", rounded(payload, 10))  # NaN: null
    write_text(args.out / "fitted_textbook.md", render_markdown(fits, slopes, lengths, limits))
    render_figure(fits, slopes, lengths, limits, args.out / "fitted_textbook.png")
    print(f"{len(fits)} fits in {time.perf_counter() - start:.1f} s -> {args.out}")
    return fits


def cli() -> None:
    run_cli(main, Args, COMMAND, check=check, errors=(ValueError, OSError))


if __name__ == "__main__":
    cli()
