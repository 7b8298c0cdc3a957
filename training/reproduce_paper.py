"""Reproduce the results section of Komissarov (2022), "Mechanics of wedge turns".

    python -m training.reproduce_paper                 # writes results/paper/
    python -m training.reproduce_paper --out-dir /tmp/paper --no-figures

Writes, into the output folder:

    reproduction.json             per-turn records of the paper's set-up and of the two
                                  degenerate (A0, κ) pairs, A_m, Ψ_m, Fig. 7's curve
    REPRODUCTION.md               each quantitative claim of the paper beside the measurement
    fig3_control_functions.png    A_γ^(l), A_N^(l), A_N^(r) over β (the paper's Fig. 3)
    fig5_kinematics.png           β, γ, V, μ_eff, R against x (Fig. 5)
    fig6_trajectory.png           the centre-of-mass trajectory (Fig. 6)
    fig7_critical_wedge.png       critical wedge angle against slope angle (Fig. 7)

Everything comes from the β-reference solver (``wedge_env.reference``) and the control
functions; no formula of the model is re-typed here.  The output is deterministic: re-running
the command on an unchanged tree gives no diff.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq

from wedge_env.control_functions import attack_share_left, critical_wedge_angle, load_left
from wedge_env.params import PaperSetup
from wedge_env.reference import ATOL, RTOL, ReferenceSolution, solve_reference

COMMAND = "python -m training.reproduce_paper"
DEFAULT_OUT_DIR = Path("results/paper")
#: The paper's set-up (Section 3): α = 7°, β_m = 40°, γ_w = 20°, V0 = 3 m/s, A0 = 0.8, κ = 1.67.
PAPER = {"slope_deg": 7.0, "beta_m_deg": 40.0, "gamma_w_deg": 20.0, "v0": 3.0}
A0, KAPPA = 0.8, 1.67
#: The (A0, κ) pairs the paper calls "not much different" from the reference solution.
DEGENERATE_PAIRS = ((0.7, 1.78), (0.9, 1.57))
#: Fig. 7: slope angles [deg] of the critical-wedge table, and Ψ_m = κ γ_w with κ = 1.
CRITICAL_SLOPES_DEG = tuple(range(1, 26))
#: Significant digits kept in the JSON, so that last-bit differences between machines
#: (scipy, libm) do not show up as a diff.
DIGITS = 10


def setup_for(a0: float = A0, kappa: float = KAPPA) -> PaperSetup:
    return PaperSetup.paper(a0=a0, kappa=kappa, **PAPER)


def pair_key(a0: float, kappa: float) -> str:
    return f"turns_a0_{a0:g}_kappa_{kappa:g}"


def _round(value: float) -> float:
    return float(f"{value:.{DIGITS}g}")


def _rounded_records(solution: ReferenceSolution) -> list[dict[str, float]]:
    return [
        {k: (v if k == "turn" else _round(v)) for k, v in rec.items()}
        for rec in solution.turn_records()
    ]


# --------------------------------------------------------------------------- measurements


def _turn_mask(sol: ReferenceSolution, k: int) -> np.ndarray:
    return sol["turn"] == k


def fall_line_x(sol: ReferenceSolution) -> np.ndarray:
    """x where each turn crosses the fall line (β = 0), interpolated in β."""
    out = []
    for k in np.unique(sol["turn"]):
        m = _turn_mask(sol, k)
        beta, x = sol["beta"][m], sol["x"][m]
        order = np.argsort(beta)
        out.append(float(np.interp(0.0, beta[order], x[order])))
    return np.array(out)


def speed_maxima(sol: ReferenceSolution) -> list[dict[str, float]]:
    """Per turn: β at the speed maximum, how far (in x) before the fall line it lies, and where
    μ_eff stands there between its turn minimum (0) and maximum (1)."""
    x0 = fall_line_x(sol)
    out = []
    for k in np.unique(sol["turn"]):
        m = _turn_mask(sol, k)
        i = int(np.argmax(sol["v"][m]))
        mu = sol["mu_eff"][m]
        out.append(
            {
                "beta_deg": math.degrees(sol["beta"][m][i]),
                "dx_before_fall_line": float(x0[k] - sol["x"][m][i]),
                "mu_fraction": float((mu[i] - mu.min()) / (mu.max() - mu.min())),
                "mu_peak_beta_deg": math.degrees(sol["beta"][m][int(np.argmax(mu))]),
            }
        )
    return out


def speed_ratio_per_turn(setup: PaperSetup) -> float:
    """V at the end of a turn over V at its start.

    Eq. 15 is linear in V (G and F do not depend on it), so this ratio is the same for every
    turn and every V0: the speed changes geometrically unless it is exactly 1.
    """
    rec = solve_reference(setup, 1, samples_per_turn=2)
    return float(rec["v"][-1] / setup.initial.v0)


def zero_drift_kappa(a0: float = A0) -> float:
    """κ at which a turn ends at the speed it started with (no drift of V), for this A0."""
    return float(
        brentq(lambda k: math.log(speed_ratio_per_turn(setup_for(a0, k))), 1.3, 2.2, xtol=1e-6)
    )


def relative_difference(
    records: list[dict[str, float]], reference: list[dict[str, float]], key: str
) -> float:
    """Largest |a − b| / |b| of one record key over all turns."""
    return max(abs(a[key] - b[key]) / abs(b[key]) for a, b in zip(records, reference, strict=True))


@dataclass(frozen=True)
class Reproduction:
    """Everything the JSON, the Markdown and the figures are made from."""

    setup: PaperSetup
    reference: ReferenceSolution
    pairs: dict[tuple[float, float], ReferenceSolution]
    critical_wedge_deg: dict[str, float]
    n_turns: int


def compute(n_turns: int = 6) -> Reproduction:
    setup = setup_for()
    pairs = {pair: solve_reference(setup_for(*pair), n_turns) for pair in DEGENERATE_PAIRS}
    crit = critical_wedge_angle(np.radians(np.array(CRITICAL_SLOPES_DEG, dtype=float)), 1.0)
    return Reproduction(
        setup=setup,
        reference=solve_reference(setup, n_turns),
        pairs=pairs,
        critical_wedge_deg={
            str(a): _round(math.degrees(g)) for a, g in zip(CRITICAL_SLOPES_DEG, crit, strict=True)
        },
        n_turns=n_turns,
    )


def to_json(rep: Reproduction) -> dict[str, Any]:
    out: dict[str, Any] = {
        "command": COMMAND,
        "turns": _rounded_records(rep.reference),
        "a_m": _round(rep.setup.a_m),
        "psi_m_deg": _round(rep.setup.control.psi_m_deg),
    }
    for pair, sol in rep.pairs.items():
        out[pair_key(*pair)] = _rounded_records(sol)
    out["critical_wedge_deg"] = rep.critical_wedge_deg
    return out


# --------------------------------------------------------------------------- the claims table


def _fmt_range(values: Sequence[float], digits: int = 2) -> str:
    return f"{min(values):.{digits}f}–{max(values):.{digits}f}"


def claims_markdown(rep: Reproduction) -> str:
    recs = rep.reference.turn_records()
    n = len(recs)
    x_end = np.array([r["x_end"] for r in recs])
    advance = np.diff(np.concatenate([[0.0], x_end]))
    x0 = fall_line_x(rep.reference)
    half_cycle = np.diff(x0)
    full_cycle = x0[2:] - x0[:-2]
    maxima = speed_maxima(rep.reference)
    ratio = speed_ratio_per_turn(rep.setup)
    kappa0 = zero_drift_kappa()
    v_min = [r["v_min"] for r in recs]
    v_max = [r["v_max"] for r in recs]
    amplitude = [r["v_max"] - r["v_min"] for r in recs]
    mean_v = 0.5 * (np.array(v_min) + np.array(v_max))
    mu_lo = min(r["mu_eff_min"] for r in recs)
    mu_hi = max(r["mu_eff_max"] for r in recs)
    r_min = [r["r_min"] for r in recs]
    crit5 = rep.critical_wedge_deg["5"]
    pair_rows = []
    for pair, sol in rep.pairs.items():
        other = sol.turn_records()
        diffs = {
            key: relative_difference(other, recs, key)
            for key in ("x_end", "t_end", "v_min", "v_max", "mu_eff_max", "r_min")
        }
        worst = max(diffs, key=diffs.get)  # type: ignore[arg-type]
        pair_rows.append(
            f"(A0, κ) = {pair}: largest difference over {n} turns {100 * diffs[worst]:.1f} % "
            f"({worst}); x_end {100 * diffs['x_end']:.1f} %, t_end {100 * diffs['t_end']:.1f} %, "
            f"v_max {100 * diffs['v_max']:.1f} %, μ_eff max {100 * diffs['mu_eff_max']:.1f} %, "
            f"R min {100 * diffs['r_min']:.1f} %"
        )
    setup = rep.setup
    rows = [
        (
            "Ψ_m = κ γ_w ≈ 34° (Section 3)",
            "34°",
            f"κ γ_w = 1.67 × 20° = {setup.control.psi_m_deg:.1f}°",
            "reproduced (the paper rounds 33.4° up)",
        ),
        (
            "Distance between two points of the same turn phase ≈ 4.5 m",
            "≈ 4.5 m",
            f"x advance per turn {_fmt_range(advance)} m (mean {advance.mean():.2f} m); "
            f"between consecutive fall-line crossings {_fmt_range(half_cycle)} m; "
            f"between crossings of the same turn direction (a full left-right cycle) "
            f"{_fmt_range(full_cycle)} m",
            "reproduced, reading 'same phase' as the same point of consecutive (mirror-image) "
            f"turns, i.e. the half cycle; not reproduced if it means the full cycle "
            f"(≈ {full_cycle.mean():.1f} m). "
            f"The spacing grows {100 * (ratio**2 - 1):.1f} % per turn with V² (see the drift row)",
        ),
        (
            "μ_eff varies between 0.05 and 0.2 (Eq. 37, Fig. 5)",
            "0.05–0.2",
            f"{mu_lo:.3f}–{mu_hi:.3f} in every turn",
            "reproduced",
        ),
        (
            "μ_eff rises towards the fall line and falls after passing it",
            "peak at the fall line",
            f"peak at β = {abs(maxima[0]['mu_peak_beta_deg']):.1f}° past the fall line",
            f"reproduced; the peak lags the fall line by {abs(maxima[0]['mu_peak_beta_deg']):.1f}°",
        ),
        (
            "Speed maxima just before the fall line, where μ_eff is about half way between "
            "its extremes",
            "qualitative",
            f"V is largest at β = ∓{abs(maxima[0]['beta_deg']):.1f}°, before the fall line "
            f"({maxima[0]['dx_before_fall_line']:.2f} m in x before it), where μ_eff is "
            f"{100 * maxima[0]['mu_fraction']:.0f} % of the way from its minimum to its maximum",
            "reproduced for the μ_eff phase; 'just before' is generous: "
            f"{maxima[0]['dx_before_fall_line'] / advance.mean():.0%} of a turn's x advance "
            f"({abs(maxima[0]['beta_deg']) / setup.control.beta_m_deg:.0%} of β_m) early",
        ),
        (
            "No strong systematic drift of V with x at A0 = 0.8, κ = 1.67",
            "no strong drift",
            f"V grows by a factor {ratio:.4f} per turn ({100 * (ratio - 1):+.2f} %/turn, "
            f"+{mean_v[-1] - mean_v[0]:.3f} m/s over {n} turns), against a within-turn swing of "
            f"{np.mean(amplitude):.3f} m/s. Eq. 15 is linear in V, so the ratio is the same for "
            f"every turn and V0; zero drift needs κ = {kappa0:.3f} at A0 = 0.8",
            f"partly: small per turn, but systematic; over {n} turns it reaches "
            f"{(mean_v[-1] - mean_v[0]) / np.mean(amplitude):.0%} of the within-turn swing",
        ),
        (
            "The pairs (0.7, 1.78) and (0.9, 1.57) are 'not much different' from the "
            "reference solution",
            "qualitative",
            "; ".join(pair_rows),
            "reproduced (differences of a few per cent)",
        ),
        (
            "Critical wedge angle γ_w = 33° at α = 5° (Eq. 41, Ψ_m = γ_w, Fig. 7)",
            "33°",
            f"{crit5:.2f}°",
            "reproduced (33.6° reads as 33° off the plot)",
        ),
        (
            "Amplitude of the speed variation about half of the experiment's",
            "half of the (unstated) experimental amplitude",
            f"V swings by {_fmt_range(amplitude, 3)} m/s within a turn "
            f"(±{50 * np.mean(amplitude) / mean_v.mean():.1f} % of the mean); V ranges "
            f"{min(v_min):.2f}–{max(v_max):.2f} m/s",
            "not checkable: the paper gives no number for either amplitude",
        ),
        (
            "Curvature radius at its minima twice lower than measured",
            "half of the (unstated) measured minima",
            f"R minima {_fmt_range(r_min)} m, at the fall line; R → ∞ at the transitions",
            "not checkable: no number in the paper for either; the model side is reported",
        ),
    ]
    spacing = [
        f"| {k} | {r['t_end']:.3f} | {r['x_end']:.3f} | {adv:.3f} | {r['y_end']:+.3f} | "
        f"{r['v_min']:.3f} | {r['v_max']:.3f} | {r['mu_eff_min']:.3f} | {r['mu_eff_max']:.3f} | "
        f"{r['r_min']:.3f} |"
        for k, (r, adv) in enumerate(zip(recs, advance, strict=True))
    ]
    lines = [
        "# Reproduction of Komissarov (2022), Mechanics of wedge turns",
        "",
        f"Generated by `{COMMAND}`; do not edit by hand.",
        "",
        f"Set-up (Section 3): α = {setup.slope.alpha_deg:g}°, "
        f"β_m = {setup.control.beta_m_deg:g}°, γ_w = {setup.control.gamma_w_deg:g}°, "
        f"V0 = {setup.initial.v0:g} m/s, A0 = {setup.control.a0:g}, κ = {setup.control.kappa:g} "
        f"(Ψ_m = {setup.control.psi_m_deg:.1f}°, A_m = {setup.a_m:.4f} from Eq. 31); "
        f"{n} turns from β = −0.9999 β_m, x = y = 0. Solver: `wedge_env.reference."
        f"solve_reference` (Eqs. 15–18 in β, DOP853, rtol {RTOL:g}, atol {ATOL:g}), "
        "which a time-stepped RK4 run matches to about 1e-7 (tests/test_reference.py).",
        "",
        "Verdicts: *reproduced* (the number or statement holds), *partly* (holds with a "
        "qualification), *not reproduced*, or *not checkable* (the paper states the claim "
        "against experimental numbers it does not give).",
        "",
        "| Claim of the paper | Paper | Reproduction | Verdict |",
        "| --- | --- | --- | --- |",
        *(f"| {c} | {p} | {m} | {v} |" for c, p, m, v in rows),
        "",
        "## Per-turn records of the paper's set-up (SI units)",
        "",
        "| turn | t_end [s] | x_end [m] | Δx [m] | y_end [m] | V min [m/s] | V max [m/s] "
        "| μ_eff min | μ_eff max | R min [m] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *spacing,
        "",
        "Figures: `fig3_control_functions.png` (Fig. 3), `fig5_kinematics.png` (Fig. 5), "
        "`fig6_trajectory.png` (Fig. 6), `fig7_critical_wedge.png` (Fig. 7). "
        "The paper's experimental curves (Sahashi and Ichino) are not reproduced: there are no "
        "tabulated data.",
        "",
    ]
    return "\n".join(lines)


# --------------------------------------------------------------------------- figures


def figure_control_functions(rep: Reproduction, path: Path) -> None:
    from training.plotting import (
        LEFT_TURN_COLOR,
        RIGHT_TURN_COLOR,
        add_direction_arrows,
        new_figure,
        save_figure,
    )

    c, am = rep.setup.control, rep.setup.a_m
    fig, axes = new_figure(
        1,
        2,
        width=10.0,
        row_height=4.0,
        title="Control functions of the paper (Fig. 3): A0 = 0.8, κ = 1.67, α = 7°, β_m = 40°",
    )
    ax_g, ax_n = axes[0]
    b = np.linspace(-c.beta_m, c.beta_m, 401)
    deg = np.degrees(b)
    for direction, color, name in ((1, LEFT_TURN_COLOR, "left"), (-1, RIGHT_TURN_COLOR, "right")):
        # The left turn runs with β increasing, the right turn with β decreasing.
        order = slice(None) if direction == 1 else slice(None, None, -1)
        share = attack_share_left(b, direction, c.beta_m)
        ax_g.plot(
            deg, share, color=color, label=f"{name} turn (Eq. {24 if direction == 1 else 25})"
        )
        add_direction_arrows(ax_g, deg[order], share[order], color=color)
        load_l = load_left(b, direction, c.beta_m, c.a0, am)
        ax_n.plot(deg, load_l, color=color, label=f"$A_N^{{(l)}}$, {name} turn")
        ax_n.plot(deg, 1.0 - load_l, color=color, ls="--", label=f"$A_N^{{(r)}}$, {name} turn")
        add_direction_arrows(ax_n, deg[order], load_l[order], color=color)
        add_direction_arrows(ax_n, deg[order], 1.0 - load_l[order], color=color)
    ax_g.set(
        xlabel="traverse angle β [deg]",
        ylabel=r"$A_\gamma^{(l)}$ (share of $\gamma_w$ on the left ski)",
        title="angle-of-attack share, Eqs. 24–25",
        ylim=(-0.03, 1.03),
    )
    ax_n.set(
        xlabel="traverse angle β [deg]",
        ylabel="load share $A_N$",
        title="load distribution, Eqs. 33–34",
        ylim=(-0.03, 1.3),
    )
    ax_g.legend(loc="center")
    ax_n.legend(loc="upper center", ncols=2)
    save_figure(fig, path)


def figure_kinematics(rep: Reproduction, path: Path) -> None:
    from training.plotting import LEFT_TURN_COLOR, RIGHT_TURN_COLOR, new_figure, save_figure

    sol = rep.reference
    fig, axes = new_figure(
        5,
        1,
        width=8.0,
        row_height=1.9,
        sharex=True,
        title=f"Kinematics over {rep.n_turns} turns (Fig. 5): "
        "A0 = 0.8, κ = 1.67, α = 7°, V0 = 3 m/s",
    )
    ax_b, ax_g, ax_v, ax_mu, ax_r = axes[:, 0]
    x = sol["x"]
    ax_b.plot(x, np.degrees(sol["beta"]), color="k")
    ax_b.set(ylabel="β [deg]", title="traverse angle")
    ax_g.plot(
        x, np.degrees(sol["gamma_left"]), color=LEFT_TURN_COLOR, label=r"left ski $\gamma^{(l)}$"
    )
    ax_g.plot(
        x, np.degrees(sol["gamma_right"]), color=RIGHT_TURN_COLOR, label=r"right ski $\gamma^{(r)}$"
    )
    ax_g.set(ylabel="γ [deg]", title="angles of attack", ylim=(-24.0, 34.0))
    ax_g.legend(loc="upper right", ncols=2)
    ax_v.plot(x, sol["v"], color="k")
    ax_v.set(ylabel="V [m/s]", title="speed")
    ax_mu.plot(x, sol["mu_eff"], color="k")
    ax_mu.set(ylabel=r"$\mu_{\rm eff}$ [–]", title="effective friction coefficient, Eq. 37")
    ax_r.plot(x, sol["r"], color="k")
    ax_r.set(
        ylabel="R [m]",
        title="curvature radius, Eq. 39 (→ ∞ at the transitions)",
        ylim=(0.0, 12.0),
        xlabel="distance down the fall line x [m]",
    )
    ends = [r["x_end"] for r in sol.turn_records()][:-1]
    for ax in axes[:, 0]:
        for xe in ends:
            ax.axvline(xe, color="0.6", lw=0.8, ls=":")
    save_figure(fig, path)


def figure_trajectory(rep: Reproduction, path: Path) -> None:
    from training.plotting import LEFT_TURN_COLOR, RIGHT_TURN_COLOR, new_figure, save_figure

    sol = rep.reference
    fig, axes = new_figure(
        1,
        1,
        width=10.0,
        row_height=2.3,
        title="Centre-of-mass trajectory (Fig. 6): A0 = 0.8, κ = 1.67 (equal axes)",
    )
    ax = axes[0, 0]
    for k in np.unique(sol["turn"]):
        m = _turn_mask(sol, k)
        left = k % 2 == 0  # the run starts with a left turn
        ax.plot(
            sol["x"][m],
            sol["y"][m],
            color=LEFT_TURN_COLOR if left else RIGHT_TURN_COLOR,
            label=("left turns" if left else "right turns") if k < 2 else None,
        )
    ax.plot(0.0, 0.0, "ko", ms=4, label="start")
    ax.set_aspect("equal")
    ax.set(
        xlabel="x, down the fall line [m]",
        ylabel="y, across [m]",
        ylim=(-1.8, 2.8),
    )
    ax.legend(loc="upper right", ncols=3)
    save_figure(fig, path)


def figure_critical_wedge(rep: Reproduction, path: Path) -> None:
    from training.plotting import new_figure, save_figure

    fig, axes = new_figure(
        1, 1, width=6.0, row_height=4.0, title="Critical wedge angle (Fig. 7, Eq. 41, Ψ_m = γ_w)"
    )
    ax = axes[0, 0]
    alpha = np.linspace(0.2, 25.0, 300)
    ax.plot(alpha, np.degrees(critical_wedge_angle(np.radians(alpha), 1.0)), color="k")
    slopes = [float(a) for a in rep.critical_wedge_deg]
    ax.plot(slopes, list(rep.critical_wedge_deg.values()), "o", ms=3, color="tab:blue",
            label="reproduction.json (1°…25°)")  # fmt: skip
    crit5 = rep.critical_wedge_deg["5"]
    ax.annotate(
        f"α = 5°: γ_w = {crit5:.1f}° (paper: 33°)",
        xy=(5.0, crit5),
        xytext=(9.0, 25.0),
        arrowprops={"arrowstyle": "->"},
    )
    ax.set(
        xlabel="slope angle α [deg]",
        ylabel="critical wedge angle γ_w [deg]",
        xlim=(0.0, 25.5),
        ylim=(0.0, None),
    )
    ax.text(7.0, 62.0, "wider wedge:\nslows down and stops", ha="center", fontsize=9)
    ax.text(18.0, 40.0, "narrower wedge:\nspeeds up", ha="center", fontsize=9)
    ax.legend(loc="lower right")
    save_figure(fig, path)


FIGURES = {
    "fig3_control_functions.png": figure_control_functions,
    "fig5_kinematics.png": figure_kinematics,
    "fig6_trajectory.png": figure_trajectory,
    "fig7_critical_wedge.png": figure_critical_wedge,
}


# --------------------------------------------------------------------------- command line


def run(out_dir: Path = DEFAULT_OUT_DIR, n_turns: int = 6, figures: bool = True) -> dict[str, Any]:
    """Compute the reproduction and write its files into ``out_dir``; returns the JSON dict."""
    from training.plotting import write_json, write_text

    rep = compute(n_turns)
    result = to_json(rep)
    out_dir = Path(out_dir)
    write_json(out_dir / "reproduction.json", result)
    write_text(out_dir / "REPRODUCTION.md", claims_markdown(rep))
    if figures:
        for name, draw in FIGURES.items():
            draw(rep, out_dir / name)
    return result


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m training.reproduce_paper",
        description="Reproduce the results of Komissarov (2022) into results/paper/.",
    )
    parser.add_argument(
        "--out-dir", type=Path, default=DEFAULT_OUT_DIR, help="output folder (%(default)s)"
    )
    parser.add_argument(
        "--turns", type=int, default=6, help="turns to integrate, at least 4 (%(default)s)"
    )
    parser.add_argument(
        "--no-figures", action="store_true", help="write only the JSON and the Markdown"
    )
    args = parser.parse_args(argv)
    if args.turns < 4:
        parser.error("--turns must be at least 4 (Fig. 5 shows at least 4 turns)")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    run(args.out_dir, args.turns, figures=not args.no_figures)
    print(f"wrote {args.out_dir}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
