"""Reproduce the results of Komissarov (2022), "Mechanics of wedge turns", into ./results/paper/.

``python -m wedge_env.training.reproduce_paper [--out DIR] [--no-figures]`` writes
reproduction.json (per-turn
records of the paper's set-up and of the two degenerate (A0, κ) pairs, A_m, Ψ_m, Fig. 7's curve,
and each claim with its measurement, tolerance and computed verdict), REPRODUCTION.md (the claims
table) and Figs. 2, 3, 5, 6 and 7, all from the β-reference solver and the control functions, and
deterministically: re-running it on an unchanged tree gives no diff.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from wedge_env.control_functions import attack_share_left, critical_wedge_angle, load_left
from wedge_env.params import PAPER, PaperSetup
from wedge_env.training.cli import progress, run_cli
from wedge_env.training.report import (
    LEFT_TURN_COLOR,
    RIGHT_TURN_COLOR,
    add_direction_arrows,
    markdown_table,
    new_figure,
    rounded,
    save_figure,
    writable_folder,
    write_json,
    write_text,
)

if TYPE_CHECKING:
    from wedge_env.reference import ReferenceSolution

COMMAND = "python -m wedge_env.training.reproduce_paper"
#: The (A0, κ) pairs the paper calls "not much different" from the reference solution.
DEGENERATE_PAIRS = ((0.7, 1.78), (0.9, 1.57))
#: Fig. 7: slope angles [deg] of the critical-wedge table, and Ψ_m = κ γ_w with κ = 1.
CRITICAL_SLOPES_DEG = tuple(range(1, 26))
#: Significant digits kept in the JSON, so that last-bit differences between machines
#: (scipy, libm) do not show up as a diff.
DIGITS = 10


@dataclasses.dataclass
class Args:
    """Reproduce the results of Komissarov (2022) into a folder."""

    out: Path = Path("results/paper")
    """output folder (relative to the working directory)"""
    turns: int = 6
    """turns to integrate, at least 4 (Fig. 5 shows 4)"""
    figures: bool = True
    """write the figures (--no-figures: only the JSON and the Markdown)"""


def setup_for(a0: float = PAPER.a0, kappa: float = PAPER.kappa) -> PaperSetup:
    """The paper's set-up (:data:`wedge_env.params.PAPER`) with this (A0, κ)."""
    return PaperSetup.paper(a0=a0, kappa=kappa)


def pair_key(a0: float, kappa: float) -> str:
    return f"turns_a0_{a0:g}_kappa_{kappa:g}"


def fall_line_x(sol: ReferenceSolution) -> np.ndarray:
    """x where each turn crosses the fall line (β = 0), interpolated in β."""
    out = []
    for k in np.unique(sol["turn"]):
        beta, x = sol["beta"][sol["turn"] == k], sol["x"][sol["turn"] == k]
        out.append(float(np.interp(0.0, beta[np.argsort(beta)], x[np.argsort(beta)])))
    return np.array(out)


def turn_phases(sol: ReferenceSolution) -> list[dict[str, float]]:
    """Per turn, in x (Fig. 5's axis): where V peaks, as the fraction of the approach (from the
    turn's start to the fall line) still ahead of it (> 0: before the fall line); where μ_eff
    stands there between its turn minimum (0) and maximum (1); where μ_eff peaks, as the
    fraction of the rest of the turn (fall line to end) behind it (> 0: past the fall line)."""
    x0, out = fall_line_x(sol), []
    for k in np.unique(sol["turn"]):
        m = sol["turn"] == k
        x, mu, beta_deg = sol["x"][m], sol["mu_eff"][m], np.degrees(np.abs(sol["beta"][m]))
        i, j = int(np.argmax(sol["v"][m])), int(np.argmax(mu))
        out.append({"v_max_beta_deg": float(beta_deg[i]), "v_max_dx_before": float(x0[k] - x[i]),
                    "v_max_approach": float((x0[k] - x[i]) / (x0[k] - x[0])),
                    "mu_fraction": float((mu[i] - mu.min()) / (mu.max() - mu.min())),
                    "mu_peak_beta_deg": float(beta_deg[j]),
                    "mu_peak_after": float((x[j] - x0[k]) / (x[-1] - x0[k]))})  # fmt: skip
    return out


def speed_ratio_per_turn(setup: PaperSetup) -> float:
    """V at the end of a turn over V at its start: Eq. 15 is linear in V (G and F do not
    depend on it), so this ratio is the same for every turn and every V0."""
    from wedge_env.reference import solve_reference

    return float(solve_reference(setup, 1, samples_per_turn=2)["v"][-1] / setup.initial.v0)


def relative_difference(records: list[dict], reference: list[dict], key: str) -> float:
    """Largest |a − b| / |b| of one record key over all turns."""
    return max(abs(a[key] - b[key]) / abs(b[key]) for a, b in zip(records, reference, strict=True))


#: Tolerances.  A number the paper states plainly is reproduced when the measurement rounds to
#: it: within half a unit of its last quoted digit (34° ± 0.5°).  One it states as approximate
#: ("≈ 4.5 m", "not much different") within ±APPROX.  A qualitative claim is read as the
#: numbers in its row's tolerance.  Up to PARTLY times the tolerance a claim is *partly*
#: reproduced; beyond, *not reproduced*.
APPROX, PARTLY = 0.10, 2.0
VERDICTS = ("reproduced", "partly", "not reproduced", "not checkable")
Measured = Mapping[str, float]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, the numbers measured for it, and how they are judged.

    ``shown`` is a str.format template over ``measured``; ``compare`` gives the worst deviation
    of ``measured`` from the paper in units of the tolerance, None where the paper gives no
    number to compare with.
    """

    text: str
    paper: str
    measured: dict[str, float]
    shown: str
    tolerance: str
    compare: Callable[[Measured], float] | None
    note: str = ""

    @property
    def deviation(self) -> float | None:
        return None if self.compare is None else float(self.compare(self.measured))

    @property
    def verdict(self) -> str:
        return verdict(self.deviation)


def verdict(deviation: float | None) -> str:
    """The verdict for a deviation in units of the tolerance (None: nothing to compare)."""
    if deviation is None:
        return "not checkable"
    if deviation <= 1.0:
        return "reproduced"
    return "partly" if deviation <= PARTLY else "not reproduced"


def near(**bounds: tuple[float, float]) -> Callable[[Measured], float]:
    """Compare ``key=(target, tolerance)``: the worst |measured − target| / tolerance."""
    return lambda m: max(abs(m[k] - target) / tol for k, (target, tol) in bounds.items())


def just_before(m: Measured) -> float:
    """Row 5: V peaks before the fall line, in the half of the approach nearer to it, where
    μ_eff is half way between its extremes (± APPROX)."""
    ahead = m["v_max_approach"] / 0.5 if m["v_max_approach"] >= 0.0 else math.inf
    return max(ahead, abs(m["mu_fraction"] - 0.5) / APPROX)


@dataclass(frozen=True)
class Measurements:
    """What the claims of :func:`paper_claims` are judged on, measured on a reproduction."""

    recs: list[dict[str, float]]
    #: Each per-turn record key as an array over the turns.
    rec: dict[str, np.ndarray]
    #: x advance of each turn [m], and x where each turn crosses the fall line [m].
    advance: np.ndarray
    x0: np.ndarray
    #: :func:`turn_phases`, averaged over the turns.
    phases: dict[str, float]
    #: V_end/V_start of one turn (Eq. 15), and the κ at which it is 1.
    ratio: float
    kappa0: float
    #: Within-turn speed swing V_max − V_min and mid-speed (V_min + V_max)/2 per turn.
    swing: np.ndarray
    mean_v: np.ndarray
    #: Per degenerate pair, the largest relative difference of each record key.
    diffs: list[dict[str, float]]


def measure(rep: Reproduction) -> Measurements:
    """The numbers the paper's claims are compared with."""
    from wedge_env.fit import zero_drift_kappa  # scipy.optimize: not for --help

    recs, setup, sol, c = rep.reference.turn_records(), rep.setup, rep.reference, rep.setup.control
    rec = {k: np.array([r[k] for r in recs]) for k in recs[0]}
    phases = turn_phases(sol)
    keys = ("x_end", "t_end", "v_min", "v_max", "mu_eff_max", "r_min")
    return Measurements(
        recs=recs,
        rec=rec,
        advance=np.diff(np.concatenate([[0.0], rec["x_end"]])),
        x0=fall_line_x(sol),
        phases={k: float(np.mean([p[k] for p in phases])) for k in phases[0]},
        ratio=speed_ratio_per_turn(setup),
        kappa0=zero_drift_kappa(setup.slope.alpha_deg, c.gamma_w_deg, c.beta_m_deg, c.a0),
        swing=rec["v_max"] - rec["v_min"],
        mean_v=0.5 * (rec["v_min"] + rec["v_max"]),
        diffs=[{k: relative_difference(p.turn_records(), recs, k) for k in keys}
               for p in rep.pairs.values()],
    )  # fmt: skip


def paper_claims(rep: Reproduction) -> list[Claim]:
    """The quantitative claims of the paper's Section 3, measured on ``rep``."""
    m = measure(rep)
    return [*turn_claims(rep, m), *speed_claims(rep, m), *comparison_claims(rep, m)]


def turn_claims(rep: Reproduction, m: Measurements) -> list[Claim]:
    """Rows 1–4: the leg angle, the turn spacing and μ_eff over a turn."""
    c, ph, x0 = rep.setup.control, m.phases, m.x0
    gamma_w, dx_ad = c.gamma_w_deg, APPROX * 4.5
    # fmt: off
    return [
        Claim(f"κ = {PAPER.kappa:g} corresponds to Ψ_m = 34° (Eq. 29, Section 3)", "34°",
              {"psi_m_deg": c.psi_m_deg},
              f"κ γ_w = {c.kappa:g} × {gamma_w:g}° = {{psi_m_deg:.2f}}°",
              "±0.5° (rounds to 34°)", near(psi_m_deg=(34.0, 0.5)),
              f"Ψ_m = 34° needs κ = {34.0 / gamma_w:.2f}; the zero-drift κ of row 6 gives "
              f"{m.kappa0 * gamma_w:.2f}°"),
        Claim("Distance between two points of the same turn phase ≈ 4.5 m (Section 3)",
              "≈ 4.5 m", {"advance_min": m.advance.min(), "advance_max": m.advance.max()},
              "x advance per turn {advance_min:.2f}–{advance_max:.2f} m",
              f"±{APPROX:.0%} (±{dx_ad:.2f} m), every turn",
              near(advance_min=(4.5, dx_ad), advance_max=(4.5, dx_ad)),
              f"'same phase' read as consecutive (mirror-image) turns; consecutive fall-line "
              f"crossings are {np.diff(x0).min():.2f}–{np.diff(x0).max():.2f} m apart, those of "
              f"the same direction (a full cycle) {(x0[2:] - x0[:-2]).mean():.2f} m. The spacing "
              f"grows {m.ratio**2 - 1:.1%} per turn with V² (row 6)"),
        Claim("μ_eff varies between 0.05 and 0.2 (Eq. 37, Fig. 5)", "0.05–0.2",
              {"mu_min": m.rec["mu_eff_min"].min(), "mu_max": m.rec["mu_eff_max"].max()},
              "{mu_min:.4f}–{mu_max:.4f} over all turns",
              "±0.005 and ±0.05 (round to 0.05 and 0.2)",
              near(mu_min=(0.05, 0.005), mu_max=(0.2, 0.05))),
        Claim("μ_eff increases on approach to the fall line and decreases after passing it "
              "(Section 3)", "peak at the fall line", {"mu_peak_after": ph["mu_peak_after"]},
              "peak {mu_peak_after:.1%} of the fall-line-to-turn-end x past the fall line",
              f"±{APPROX:.0%} of that distance", near(mu_peak_after=(0.0, APPROX)),
              f"the peak is at β = {ph['mu_peak_beta_deg']:.1f}° past the fall line"),
    ]
    # fmt: on


def speed_claims(rep: Reproduction, m: Measurements) -> list[Claim]:
    """Rows 5–6: where V peaks, and its drift from turn to turn."""
    c, ph, swing, mean_v = rep.setup.control, m.phases, m.swing, m.mean_v
    # fmt: off
    return [
        Claim("Speed maxima just before the fall line, around the phase where μ_eff is about "
              "half way between its extreme values (Section 3)", "qualitative",
              {"v_max_approach": ph["v_max_approach"], "mu_fraction": ph["mu_fraction"]},
              "V max {v_max_approach:.1%} of the way back from the fall line to the turn's "
              "start; μ_eff there {mu_fraction:.1%} of the way from its minimum to its maximum",
              f"'just before': 0–50% (nearer the fall line than the turn's start); 'about half "
              f"way': 50% ± {APPROX:.0%}", just_before,
              f"V peaks at β = ∓{ph['v_max_beta_deg']:.1f}° "
              f"({ph['v_max_beta_deg'] / c.beta_m_deg:.0%} of β_m), "
              f"{ph['v_max_dx_before']:.2f} m in x before the fall line"),
        Claim(f"No strong systematic variation of V with x at A0 = {PAPER.a0:g}, "
              f"κ = {PAPER.kappa:g} (Section 3)",
              "no strong drift", {"drift": float(np.mean(np.diff(mean_v) / swing[:-1]))},
              "mean V changes by {drift:+.1%} of the within-turn swing per turn",
              f"±{APPROX:.0%} of the swing per turn", near(drift=(0.0, APPROX)),
              f"V grows by a factor {m.ratio:.4f} per turn (+{mean_v[-1] - mean_v[0]:.3f} m/s "
              f"over {len(m.recs)} turns, against a swing of {swing.mean():.3f} m/s); Eq. 15 is "
              f"linear in V, so the factor is the same for every turn and V0. Zero drift needs "
              f"κ = {m.kappa0:.3f} at A0 = {c.a0:g}"),
    ]
    # fmt: on


def comparison_claims(rep: Reproduction, m: Measurements) -> list[Claim]:
    """Rows 7–10: the degenerate pairs, Fig. 7, and the claims against the experiment."""
    rec, swing, diffs = m.rec, m.swing, m.diffs
    pair_note = "; ".join(f"(A0, κ) = {pair}: " + ", ".join(f"{k} {v:.1%}" for k, v in d.items())
                          for pair, d in zip(rep.pairs, diffs, strict=True))  # fmt: skip
    # fmt: off
    return [
        Claim("The pairs (0.7, 1.78) and (0.9, 1.57) are 'not much different' from the "
              "reference solution (Section 3)", "not much different",
              {"a0_07": max(diffs[0].values()), "a0_09": max(diffs[1].values())},
              "largest difference of a per-turn record {a0_07:.1%} for (0.7, 1.78), "
              "{a0_09:.1%} for (0.9, 1.57)", f"≤ {APPROX:.0%} (relative, every record and turn)",
              near(a0_07=(0.0, APPROX), a0_09=(0.0, APPROX)), pair_note),
        Claim("Critical wedge angle γ_w = 33° at α = 5° (Eq. 41 with Ψ_m = γ_w, Fig. 7)", "33°",
              {"gamma_w_deg": rep.critical_wedge_deg["5"]}, "{gamma_w_deg:.2f}°",
              "±0.5° (rounds to 33°)", near(gamma_w_deg=(33.0, 0.5))),
        Claim("Amplitude of the speed variation about half of the experiment's (Section 3)",
              "half of an unstated amplitude", {"lo": swing.min(), "hi": swing.max()},
              "V swings by {lo:.3f}–{hi:.3f} m/s within a turn", "— (no number to compare)",
              None, f"±{swing.mean() / m.mean_v.mean() / 2:.1%} of the mean; V ranges "
              f"{rec['v_min'].min():.2f}–{rec['v_max'].max():.2f} m/s"),
        Claim("Curvature radius at its minima twice lower than measured (Eq. 39, Section 3)",
              "half of unstated minima", {"lo": rec["r_min"].min(), "hi": rec["r_min"].max()},
              "R minima {lo:.2f}–{hi:.2f} m, at the fall line (R → ∞ at the transitions)",
              "— (no number to compare)", None),
    ]
    # fmt: on


@dataclass(frozen=True)
class Reproduction:
    """Everything the JSON, the Markdown and the figures are made from."""

    setup: PaperSetup
    reference: ReferenceSolution
    pairs: dict[tuple[float, float], ReferenceSolution]
    critical_wedge_deg: dict[str, float]
    n_turns: int
    claims: tuple[Claim, ...] = ()


def compute(n_turns: int = 6) -> Reproduction:
    from wedge_env.reference import solve_reference

    setup, slopes = setup_for(), np.radians(np.array(CRITICAL_SLOPES_DEG, dtype=float))
    crit = np.degrees(critical_wedge_angle(slopes, 1.0))
    rep = Reproduction(
        setup, solve_reference(setup, n_turns),
        {pair: solve_reference(setup_for(*pair), n_turns)
         for pair in progress(DEGENERATE_PAIRS, desc="reference solutions")},
        rounded({str(a): float(g) for a, g in zip(CRITICAL_SLOPES_DEG, crit, strict=True)}, DIGITS),
        n_turns,
    )  # fmt: skip
    return replace(rep, claims=tuple(paper_claims(rep)))


def to_json(rep: Reproduction) -> dict[str, Any]:
    """The contents of reproduction.json (a deviation that is not checkable, or infinitely
    far, as a phase on the wrong side of the fall line, is null)."""

    out = {"command": COMMAND, "turns": rep.reference.turn_records(), "a_m": rep.setup.a_m,
           "psi_m_deg": rep.setup.control.psi_m_deg}  # fmt: skip
    out |= {pair_key(*pair): sol.turn_records() for pair, sol in rep.pairs.items()}
    out["critical_wedge_deg"] = rep.critical_wedge_deg
    out["claims"] = [{"claim": c.text, "paper": c.paper, "measured": c.measured,
                      "tolerance": c.tolerance, "deviation": c.deviation, "verdict": c.verdict}
                     for c in rep.claims]  # fmt: skip
    return rounded(out, DIGITS)


def claim_rows(claims: tuple[Claim, ...]) -> list[list[Any]]:
    """The claims table of REPRODUCTION.md, one row per claim."""
    return [[i, c.text, c.paper, c.shown.format(**c.measured), c.tolerance,
             "—" if c.deviation is None else f"{c.deviation:.2f}", c.verdict]
            for i, c in enumerate(claims, 1)]  # fmt: skip


def turn_rows(recs: list[dict[str, float]]) -> list[list[Any]]:
    """The per-turn table of REPRODUCTION.md, with each turn's x advance."""
    advance = np.diff(np.concatenate([[0.0], [r["x_end"] for r in recs]]))
    keys = ("v_min", "v_max", "mu_eff_min", "mu_eff_max", "r_min")
    return [[k, *(f"{v:.3f}" for v in (r["t_end"], r["x_end"], dx)), f"{r['y_end']:+.3f}",
             *(f"{r[key]:.3f}" for key in keys)]
            for k, (r, dx) in enumerate(zip(recs, advance, strict=True))]  # fmt: skip


def claims_markdown(rep: Reproduction) -> str:
    from wedge_env.reference import ATOL, RTOL

    setup, c = rep.setup, rep.setup.control
    claims, turns = claim_rows(rep.claims), turn_rows(rep.reference.turn_records())
    notes = "".join(f"- Row {i}: {c.note}.\n" for i, c in enumerate(rep.claims, 1) if c.note)
    return f"""# Reproduction of Komissarov (2022), Mechanics of wedge turns

Generated by `{COMMAND}`; do not edit by hand.

Set-up (Section 3): α = {setup.slope.alpha_deg:g}°, β_m = {c.beta_m_deg:g}°, γ_w = \
{c.gamma_w_deg:g}°, V0 = {setup.initial.v0:g} m/s, A0 = {c.a0:g}, κ = {c.kappa:g} (Ψ_m = \
{c.psi_m_deg:.1f}°, A_m = {setup.a_m:.4f} from Eq. 31); {rep.n_turns} turns from β = −0.9999 \
β_m, x = y = 0. Solver: `wedge_env.reference.solve_reference` (Eqs. 15–18 in β, DOP853, rtol \
{RTOL:g}, atol {ATOL:g}), which a time-stepped RK4 run matches to about 1e-7 \
(tests/env/test_reference.py).

Verdicts are computed from the measurement (`Claim.verdict` in `training/reproduce_paper.py`). \
*Deviation* is the worst distance of the measurement from the paper's value in units of the \
tolerance: *reproduced* up to 1, *partly* up to {PARTLY:g}, *not reproduced* beyond; *not \
checkable* where the paper states the claim against experimental numbers it does not give. A \
number the paper states plainly must round to it (half a unit of its last digit), one it \
states as approximate must lie within ±{APPROX:.0%}, and a qualitative claim is read as the \
numbers in its Tolerance column. Phases are measured in x, the axis of Fig. 5, as fractions of \
the part of the turn they lie in, averaged over the turns.

{markdown_table(["#", "Claim of the paper", "Paper", "Measured", "Tolerance", "Deviation",
                 "Verdict"], claims, "rllllrl")}
Notes:

{notes}
## Per-turn records of the paper's set-up (SI units)

{markdown_table(["turn", "t_end [s]", "x_end [m]", "Δx [m]", "y_end [m]", "V min [m/s]",
                 "V max [m/s]", "μ_eff min", "μ_eff max", "R min [m]"], turns)}
Figures: `fig2_coordinates.png` (Fig. 2), `fig3_control_functions.png` (Fig. 3), \
`fig5_kinematics.png` (Fig. 5), `fig6_trajectory.png` (Fig. 6), `fig7_critical_wedge.png` \
(Fig. 7). The paper's experimental curves (Sahashi and Ichino) are not reproduced: there are \
no tabulated data.
"""  # fmt: skip


def set_up(rep: Reproduction, *names: str) -> str:
    """The named numbers of the reproduction's set-up as a figure title shows them
    (``a0``, ``kappa``, ``alpha``, ``beta_m``, ``v0``), e.g. "A0 = 0.8, κ = 1.67"."""
    setup, c = rep.setup, rep.setup.control
    shown = {"a0": f"A0 = {c.a0:g}", "kappa": f"κ = {c.kappa:g}",
             "alpha": f"α = {setup.slope.alpha_deg:g}°", "beta_m": f"β_m = {c.beta_m_deg:g}°",
             "v0": f"V0 = {setup.initial.v0:g} m/s"}  # fmt: skip
    return ", ".join(shown[n] for n in names)


def figure_coordinates(rep: Reproduction, path: Path) -> None:
    """Fig. 2, seen from above the slope (k̂ towards the viewer, Eq. 5): x down the fall line, y
    to the skier's left, β the direction of motion from the fall line and γ each ski's angle from
    the direction of motion, both counter-clockwise; the tips together, γ^(l) < 0 < γ^(r)."""

    fig, axes = new_figure(1, 1, width=6.4, row_height=5.6)
    ax = axes[0, 0]

    def to_plot(x: float, y: float) -> tuple[float, float]:
        return y, -x  # x runs down the page, y to the right (the skier's left)

    def arrow(x0, y0, x1, y1, colour):
        (px, py), (qx, qy) = to_plot(x0, y0), to_plot(x1, y1)
        ax.annotate("", (qx, qy), (px, py), arrowprops={"arrowstyle": "-|>", "color": colour,
                                                       "lw": 1.8})  # fmt: skip

    beta, gamma, ski, gap = math.radians(25.0), math.radians(14.0), 1.0, 0.16
    arrow(-0.4, 0.0, 2.6, 0.0, "0.45")
    ax.text(*to_plot(2.75, -0.3), "x: fall line", color="0.3")
    arrow(0.0, -0.4, 0.0, 2.2, "0.45")
    ax.text(*to_plot(-0.25, 1.7), "y (skier's left)", color="0.3")
    mx, my = 2.3 * math.cos(beta), 2.3 * math.sin(beta)
    arrow(0.0, 0.0, mx, my, "tab:blue")
    ax.text(*to_plot(mx + 0.15, my + 0.05), "motion m̂", color="tab:blue")
    ax.text(*to_plot(1.45, 0.2), "β", color="tab:blue", fontsize=14)
    for label, side, g, colour in (("left ski, γ⁽ˡ⁾ < 0", 1.0, -gamma, "tab:green"),
                                   ("right ski, γ⁽ʳ⁾ > 0", -1.0, gamma, "tab:red")):  # fmt: skip
        heading = beta + g
        tip = (0.55 * math.cos(beta), 0.55 * math.sin(beta))
        tail = (tip[0] - ski * math.cos(heading), tip[1] - ski * math.sin(heading))
        tail = (tail[0] - side * gap * math.sin(beta), tail[1] + side * gap * math.cos(beta))
        (ax_, ay_), (bx_, by_) = to_plot(*tail), to_plot(*tip)
        ax.plot([ax_, bx_], [ay_, by_], color=colour, lw=6, solid_capstyle="round")
        ax.text(ax_ + (0.12 if side > 0 else -1.55), ay_ + 0.1, label, color=colour)
    ax.text(-2.1, -3.55,
            "Loading, edging and side-slipping the RIGHT ski turns you LEFT\n"
            "(β increases, Eq. 12); the left ski turns you right.  Attack and\n"
            "edge angles brake: μ_eff = Σ A_N |sin γ| tan Ψ (Eq. 37).", fontsize=9)  # fmt: skip
    ax.set_xlim(-2.2, 2.6)
    ax.set_ylim(-3.7, 0.8)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("Coordinates (Fig. 2), seen from above the slope")
    save_figure(fig, path)


def figure_control_functions(rep: Reproduction, path: Path) -> None:
    c, am = rep.setup.control, rep.setup.a_m
    title = (
        f"Control functions of the paper (Fig. 3): {set_up(rep, 'a0', 'kappa', 'alpha', 'beta_m')}"
    )
    fig, axes = new_figure(1, 2, width=10.0, row_height=4.0, title=title)
    ax_g, ax_n = axes[0]
    b = np.linspace(-c.beta_m, c.beta_m, 401)
    deg = np.degrees(b)
    for direction, color, name in ((1, LEFT_TURN_COLOR, "left"), (-1, RIGHT_TURN_COLOR, "right")):
        # The left turn runs with β increasing, the right turn with β decreasing.
        order = slice(None) if direction == 1 else slice(None, None, -1)
        share = attack_share_left(b, direction, c.beta_m)
        eq = 24 if direction == 1 else 25
        ax_g.plot(deg, share, color=color, label=f"{name} turn (Eq. {eq})")
        add_direction_arrows(ax_g, deg[order], share[order], color=color)
        load_l = load_left(b, direction, c.beta_m, c.a0, am)
        ax_n.plot(deg, load_l, color=color, label=f"$A_N^{{(l)}}$, {name} turn")
        ax_n.plot(deg, 1.0 - load_l, color=color, ls="--", label=f"$A_N^{{(r)}}$, {name} turn")
        add_direction_arrows(ax_n, deg[order], load_l[order], color=color)
        add_direction_arrows(ax_n, deg[order], 1.0 - load_l[order], color=color)
    ax_g.set(xlabel="traverse angle β [deg]", ylim=(-0.03, 1.03),
             ylabel=r"$A_\gamma^{(l)}$ (share of $\gamma_w$ on the left ski)",
             title="angle-of-attack share, Eqs. 24–25")  # fmt: skip
    ax_n.set(xlabel="traverse angle β [deg]", ylabel="load share $A_N$",
             title="load distribution, Eqs. 33–34", ylim=(-0.03, 1.3))  # fmt: skip
    ax_g.legend(loc="center")
    ax_n.legend(loc="upper center", ncols=2)
    save_figure(fig, path)


def figure_kinematics(rep: Reproduction, path: Path) -> None:
    sol, x = rep.reference, rep.reference["x"]
    fig, axes = new_figure(5, 1, width=8.0, row_height=1.9, sharex=True,
                           title=f"Kinematics over {rep.n_turns} turns (Fig. 5): "
                           f"{set_up(rep, 'a0', 'kappa', 'alpha', 'v0')}")  # fmt: skip
    ax_b, ax_g, ax_v, ax_mu, ax_r = axes[:, 0]
    ax_b.plot(x, np.degrees(sol["beta"]), color="k")
    ax_b.set(ylabel="β [deg]", title="traverse angle")
    ax_g.plot(x, np.degrees(sol["gamma_left"]), color=LEFT_TURN_COLOR,
              label=r"left ski $\gamma^{(l)}$")  # fmt: skip
    ax_g.plot(x, np.degrees(sol["gamma_right"]), color=RIGHT_TURN_COLOR,
              label=r"right ski $\gamma^{(r)}$")  # fmt: skip
    ax_g.set(ylabel="γ [deg]", title="angles of attack", ylim=(-24.0, 34.0))
    ax_g.legend(loc="upper right", ncols=2)
    ax_v.plot(x, sol["v"], color="k")
    ax_v.set(ylabel="V [m/s]", title="speed")
    ax_mu.plot(x, sol["mu_eff"], color="k")
    ax_mu.set(ylabel=r"$\mu_{\rm eff}$ [–]", title="effective friction coefficient, Eq. 37")
    ax_r.plot(x, sol["r"], color="k")
    ax_r.set(ylabel="R [m]", title="curvature radius, Eq. 39 (→ ∞ at the transitions)",
             ylim=(0.0, 12.0), xlabel="distance down the fall line x [m]")  # fmt: skip
    for ax in axes[:, 0]:
        for xe in [r["x_end"] for r in sol.turn_records()][:-1]:
            ax.axvline(xe, color="0.6", lw=0.8, ls=":")
    save_figure(fig, path)


def figure_trajectory(rep: Reproduction, path: Path) -> None:
    sol = rep.reference
    title = f"Centre-of-mass trajectory (Fig. 6): {set_up(rep, 'a0', 'kappa')} (equal axes)"
    fig, axes = new_figure(1, 1, width=10.0, row_height=2.3, title=title)
    ax = axes[0, 0]
    for k in np.unique(sol["turn"]):
        m, left = sol["turn"] == k, k % 2 == 0  # the run starts with a left turn
        ax.plot(sol["x"][m], sol["y"][m], color=LEFT_TURN_COLOR if left else RIGHT_TURN_COLOR,
                label=("left turns" if left else "right turns") if k < 2 else None)  # fmt: skip
    ax.plot(0.0, 0.0, "ko", ms=4, label="start")
    ax.set_aspect("equal")
    ax.set(xlabel="x, down the fall line [m]", ylabel="y, across [m]", ylim=(-1.8, 2.8))
    ax.legend(loc="upper right", ncols=3)
    save_figure(fig, path)


def figure_critical_wedge(rep: Reproduction, path: Path) -> None:
    fig, axes = new_figure(1, 1, width=6.0, row_height=4.0,
                           title="Critical wedge angle (Fig. 7, Eq. 41, Ψ_m = γ_w)")  # fmt: skip
    ax, alpha, crit5 = axes[0, 0], np.linspace(0.2, 25.0, 300), rep.critical_wedge_deg["5"]
    ax.plot(alpha, np.degrees(critical_wedge_angle(np.radians(alpha), 1.0)), color="k")
    ax.plot([float(a) for a in rep.critical_wedge_deg], list(rep.critical_wedge_deg.values()),
            "o", ms=3, color="tab:blue", label="reproduction.json (1°…25°)")  # fmt: skip
    ax.annotate(f"α = 5°: γ_w = {crit5:.1f}° (paper: 33°)", xy=(5.0, crit5), xytext=(9.0, 25.0),
                arrowprops={"arrowstyle": "->"})  # fmt: skip
    ax.set(xlabel="slope angle α [deg]", ylabel="critical wedge angle γ_w [deg]",
           xlim=(0.0, 25.5), ylim=(0.0, None))  # fmt: skip
    ax.text(7.0, 62.0, "wider wedge:\nslows down and stops", ha="center", fontsize=9)
    ax.text(18.0, 40.0, "narrower wedge:\nspeeds up", ha="center", fontsize=9)
    ax.legend(loc="lower right")
    save_figure(fig, path)


FIGURES = {
    "fig2_coordinates.png": figure_coordinates,
    "fig3_control_functions.png": figure_control_functions,
    "fig5_kinematics.png": figure_kinematics,
    "fig6_trajectory.png": figure_trajectory,
    "fig7_critical_wedge.png": figure_critical_wedge,
}


def check(args: Args) -> None:
    """Raise ValueError or OSError on a bad argument, before any work."""
    if args.turns < 4:
        raise ValueError(f"--turns must be at least 4 (Fig. 5 shows 4 turns), got {args.turns}")
    writable_folder(args.out)


def main(args: Args) -> dict[str, Any]:
    """Compute the reproduction and write its files into ``args.out`` (tables first)."""
    check(args)
    rep = compute(args.turns)
    result = to_json(rep)
    write_json(args.out / "reproduction.json", result)
    write_text(args.out / "REPRODUCTION.md", claims_markdown(rep))
    for name, draw in progress(FIGURES.items() if args.figures else (), desc="figures"):
        draw(rep, args.out / name)
    print(f"wrote {args.out}/")
    return result


def cli() -> None:
    run_cli(main, Args, COMMAND, check=check, errors=(ValueError, OSError))


if __name__ == "__main__":
    cli()
