"""Fidelity of the time-stepped textbook policy against the β-reference solver.

``python -m training.fidelity`` runs :class:`agents.TextbookPolicy` in WedgeTurn-v0 from
the paper's set-up (slope 7°, V0 = 3 m/s, β0 = −0.9999·40°, target speed 3 m/s) at
several control intervals, with the phase look-ahead and with the naive transition, and
compares 6 turns with :func:`wedge_env.reference.solve_reference`.  It writes
results/fidelity.md and results/fidelity.json (atomically).

Metrics (max over the 6 turns):
- ``x_err_pct``: |x − x_ref| / x_ref at each turn end [%];
- ``v_err_pct``: |V − V_ref| / V_ref at the reference's sample times (env speed
  interpolated linearly between steps) [%];
- ``beta_err_deg``: |β extreme| − β_m [°];
- ``t_err_s``: turn-end time error [s].

A turn end of the env run is the extreme of β, located by a parabola through the three
samples around the discrete extreme (t, then x interpolated at that t).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import wedge_env
from agents.textbook import TextbookPolicy
from training.report import write_text
from wedge_env.params import PaperSetup
from wedge_env.reference import ReferenceSolution, solve_reference

COMMAND = "python -m training.fidelity"
DTS = (0.1, 0.05, 0.02, 0.01)
N_TURNS = 6
#: The paper's set-up as reset options (Section 3).
PAPER_OPTIONS = {
    "slope_deg": 7.0,
    "initial_speed": 3.0,
    "initial_beta_deg": -0.9999 * 40.0,
    "target_speed": 3.0,
}
#: Targets of issue 4 at the default control rate.
TARGETS = {"x_err_pct": 2.0, "v_err_pct": 1.0, "beta_err_deg": 0.5}
RESULTS = Path(__file__).resolve().parent.parent / "results"


def _turn_ends(t: np.ndarray, x: np.ndarray, beta: np.ndarray, n_turns: int, beta_m: float):
    """(t, x, |β|) at the first ``n_turns`` alternating β extremes beyond ±β_m/2."""
    ends = []
    sign, i = 1.0, 1
    while len(ends) < n_turns and i < len(beta) - 1:
        y0, y1, y2 = sign * beta[i - 1], sign * beta[i], sign * beta[i + 1]
        if y1 >= y0 and y1 >= y2 and y1 > 0.5 * beta_m:
            den = y0 - 2.0 * y1 + y2
            s = 0.5 * (y0 - y2) / den if den != 0.0 else 0.0
            s = min(max(s, -0.5), 0.5)
            t_end = t[i] + s * (t[i + 1] - t[i] if s > 0 else t[i] - t[i - 1])
            ends.append((t_end, float(np.interp(t_end, t, x)), y1))
            sign = -sign
        i += 1
    return ends


def run_fidelity(
    dt: float = 0.02,
    transition: str = "lookahead",
    action_mode: str = "physical",
    n_turns: int = N_TURNS,
    reference: ReferenceSolution | None = None,
) -> dict[str, Any]:
    """Run the textbook policy from the paper's set-up and measure it against the reference.

    Returns the metrics of the module docstring, ``turns`` (completed, ≤ n_turns) and
    ``ok`` (all targets met).  A run that does not complete ``n_turns`` turns has NaN
    errors and ``failure`` naming why.
    """
    ref = reference if reference is not None else solve_reference(PaperSetup.paper(), n_turns)
    records = ref.turn_records()[:n_turns]
    beta_m = ref.setup.control.beta_m
    env = gym.make("WedgeTurn-v0", dt=dt, action_mode=action_mode)
    try:
        policy = TextbookPolicy.from_env(env, transition=transition)
        obs, info = env.reset(seed=0, options=PAPER_OPTIONS)
        rows = [(0.0, 0.0, info["speed"], info["beta"])]
        failure = ""
        for _ in range(math.ceil((records[-1]["t_end"] + 1.0) / dt)):
            action, _ = policy.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            rows.append((info["t"], info["x"], info["speed"], info["beta"]))
            if terminated or truncated:
                failure = info.get("termination_reason", "truncated")
                break
    finally:
        env.close()
    t, x, v, beta = (np.array(c) for c in zip(*rows, strict=True))
    ends = _turn_ends(t, x, beta, n_turns, beta_m)
    result: dict[str, Any] = {
        "dt": dt,
        "transition": transition,
        "action_mode": action_mode,
        "turns": len(ends),
    }
    if len(ends) < n_turns:
        result.update(
            x_err_pct=math.nan,
            v_err_pct=math.nan,
            beta_err_deg=math.nan,
            t_err_s=math.nan,
            ok=False,
            failure=failure or f"only {len(ends)} of {n_turns} turns linked (stalled traverse)",
        )
        return result
    mask = ref["t"] <= min(t[-1], records[-1]["t_end"])
    v_env = np.interp(ref["t"][mask], t, v)
    result.update(
        x_err_pct=100.0
        * max(abs(e[1] - r["x_end"]) / r["x_end"] for e, r in zip(ends, records, strict=True)),
        v_err_pct=100.0 * float(np.max(np.abs(v_env - ref["v"][mask]) / ref["v"][mask])),
        beta_err_deg=max(abs(math.degrees(e[2] - beta_m)) for e in ends),
        t_err_s=max(abs(e[0] - r["t_end"]) for e, r in zip(ends, records, strict=True)),
    )
    result["ok"] = all(result[k] <= lim for k, lim in TARGETS.items())
    return result


def _fmt(value: float, spec: str) -> str:
    return "failed" if math.isnan(value) else format(value, spec)


def _verdict(result: dict[str, Any]) -> str:
    if result["ok"]:
        return "yes"
    return f"no ({result['failure']})" if "failure" in result else "no"


def render_markdown(results: list[dict[str, Any]], default_dt: float) -> str:
    lines = [
        "# Textbook policy fidelity against the reference solver",
        "",
        f"Generated by `{COMMAND}`.",
        "",
        "The textbook policy (`agents/textbook.py`) runs in WedgeTurn-v0 from the paper's set-up",
        "(reset options `slope_deg=7, initial_speed=3, initial_beta_deg=-0.9999*40, "
        "target_speed=3`),",
        f"{N_TURNS} turns, compared with `wedge_env.reference.solve_reference` (Eqs. 15–18 "
        "integrated over β).",
        "Errors are the maximum over the turns: turn-end x (relative), speed at the reference's",
        "sample times (relative), |β extreme| − β_m, and turn-end time.  Targets at the default",
        f"dt = {default_dt:g} s: x ≤ {TARGETS['x_err_pct']:g} %, speed ≤ "
        f"{TARGETS['v_err_pct']:g} %, β extremes ≤ {TARGETS['beta_err_deg']:g}°.",
        "",
        "| transition | action mode | dt [s] | turns | x error [%] | max speed error [%] "
        "| β-extreme error [°] | turn-end t error [s] | targets met |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        lines.append(
            f"| {r['transition']} | {r['action_mode']} | {r['dt']:g} | {r['turns']} "
            f"| {_fmt(r['x_err_pct'], '.2f')} | {_fmt(r['v_err_pct'], '.2f')} "
            f"| {_fmt(r['beta_err_deg'], '.3f')} | {_fmt(r['t_err_s'], '.3f')} "
            f"| {_verdict(r)} |"
        )
    lines += [
        "",
        "## How the turn transition is handled",
        "",
        "The reference switches from one turn's control functions (Eqs. 24/25, 33/34) to the",
        "next at exactly β = ±0.9999 β_m.  The env holds each action for dt (zero-order hold).",
        "",
        "- **naive**: the controls at the current β (clamped to ±0.9999 β_m), the turn",
        "  direction from the observation.  The env flips that direction at the end of the first",
        "  step with direction·β ≥ 0.9999 β_m, so every transition stalls for up to a control",
        "  interval; at the extreme F(±β_m) = 0 (Eq. 21), so an overshoot leaves the skier in a",
        "  near-stationary traverse, which ends the run at the corridor edge.",
        "- **lookahead** (the default): the policy works in the turn phase p, with",
        "  b = β/β_m = −d cos p and the signed root σ = d sin p of Eqs. 24–25, so that the",
        "  controls are smooth in p and p advances monotonically; the reference's switch is a",
        "  jump of p from π − p₀ to p₀ (p₀ = arccos 0.9999) with d → −d.  Each step it recovers p",
        "  from the observed β and direction, predicts p at the midpoint of the coming interval",
        "  with an RK2 step of the analytic phase rate ṗ = g F/(V β_m σ) (Eqs. 12, 20; F from",
        "  `wedge_env.physics.F` on the textbook controls, finite at the switch, where ḃ/σ from",
        "  the observed dβ/dt would be 0/0), applies the switch when that prediction passes",
        "  π − p₀ (inside the interval, not at the next step boundary), and holds the controls of",
        "  the predicted midpoint.  It is stateless: it reads only the observation.",
        "",
        "Note that the switch at 0.9999 β_m matters: a continuous-time run that turns through",
        "the exact extreme ±β_m spends about 20 ms per transition between ±0.9999 β_m and ±β_m",
        "(there dβ/dt ∝ σ), and after 6 turns differs from the reference by about 4 % in speed.",
        "The policy reproduces the reference's convention.",
        "",
        "Remaining error: the look-ahead holds the post-switch controls for the whole switching",
        "step, so β near the extreme ends that step slightly off the reference, and because",
        "p is read back from β where dβ/dp ∝ σ is small, this shows up as a phase error of a",
        "fraction of a step per transition, not shrinking below ≈ 0.2 % in speed between",
        "dt = 0.02 and 0.005 s.  At dt ≥ 0.05 s the midpoint prediction itself dominates.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(
        prog=COMMAND, description="Textbook-policy fidelity against the reference solver."
    )
    parser.add_argument("--out", type=Path, default=RESULTS, help="output directory")
    parser.add_argument(
        "--dt", type=float, nargs="+", default=list(DTS), help="control intervals [s]"
    )
    args = parser.parse_args(argv)
    default_dt = wedge_env.WedgeTurnEnv().params.dt
    ref = solve_reference(PaperSetup.paper(), N_TURNS)
    dts = sorted(set(args.dt) | {default_dt}, reverse=True)
    results = []
    for transition in ("lookahead", "naive"):
        for dt in dts:
            results.append(run_fidelity(dt, transition, reference=ref))
    results.append(run_fidelity(default_dt, "lookahead", "paper", reference=ref))
    for r in results:
        print(
            f"{r['transition']:9s} {r['action_mode']:8s} dt={r['dt']:<5g} turns={r['turns']} "
            f"x={_fmt(r['x_err_pct'], '.2f')}% v={_fmt(r['v_err_pct'], '.2f')}% "
            f"beta={_fmt(r['beta_err_deg'], '.3f')}° t={_fmt(r['t_err_s'], '.3f')}s"
        )
    payload = {
        "command": COMMAND,
        "default_dt": default_dt,
        "n_turns": N_TURNS,
        "reset_options": PAPER_OPTIONS,
        "targets": TARGETS,
        "results": [
            {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
            for r in results
        ],
    }
    write_text(args.out / "fidelity.json", json.dumps(payload, indent=2) + "\n")
    write_text(args.out / "fidelity.md", render_markdown(results, default_dt))
    return results


if __name__ == "__main__":
    main()
