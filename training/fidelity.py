"""The time-stepped env against the β-reference solver: `python -m wedge_env.training.fidelity`.

**Textbook policy.** `wedge_env.agents.textbook.TextbookPolicy` with the paper's controls
(β_m = 40°,
γ_w = 20°, A0 = 0.8, κ = 1.67) runs from the paper's set-up (the reset options
`PAPER_OPTIONS`) at several control intervals dt, with the phase look-ahead and the naive
transition (see `agents/textbook.py` for how each handles the switch at ±0.9999 β_m under the
zero-order hold), and is compared over the first turns with `wedge_env.reference.
solve_reference` (Eqs. 15–18 integrated over β).  Errors, each the maximum over the turns:
turn-end x and speed at the reference's samples (relative, the env's speed interpolated
between steps), |β extreme| − β_m, and turn-end t.  An env turn ends at the extreme of β,
located by a parabola through the three samples around the discrete one.  WedgeTurn-v1 also
limits the control rates, keeps each ski's |γ| above a minimum and limits the lean atan|T|,
which the paper's controls do not obey everywhere; WedgeTurn-v0 has none of these.

**Integration error.** max(|ΔV| [m/s], |Δβ| [rad], |Δx|, |Δy| [m]) at the end of the paper's
first turn, stepped as the env steps (`held_turn`: the controls of the paper at β at each
step's start, held over the step).  *env*: `physics.rk4` with the given sub-steps against the
reference; *zero-order hold*: the same hold with `FINE_SUBSTEPS` sub-steps against the
reference, the error of holding the controls; *RK4*: *env* against that, RK4's own error.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from wedge_env import ENV_ID
from wedge_env.control_functions import control_functions
from wedge_env.params import PAPER, TURN_END_FRACTION, PaperSetup
from wedge_env.physics import State, force_coefficients, rk4
from wedge_env.task import TaskParams
from wedge_env.training.cli import run_cli
from wedge_env.training.report import (
    markdown_table,
    rounded,
    writable_folder,
    write_json,
    write_text,
)

COMMAND = "python -m wedge_env.training.fidelity"
#: The paper's set-up (Section 3) as reset options, β0 at the reference's turn start.
PAPER_OPTIONS = dict(
    slope_deg=PAPER.slope_deg,
    initial_speed=PAPER.v0,
    initial_beta_deg=-TURN_END_FRACTION * PAPER.beta_m_deg,
    target_speed=PAPER.v0,
)
#: Tolerances at the default dt, which the look-ahead policy meets in WedgeTurn-v0.
TARGETS = {"x_err_pct": 2.0, "v_err_pct": 1.0, "beta_err_deg": 0.5}
KEYS = ("transition", "action_mode", "dt", "turns", *TARGETS, "t_err_s")
HEADER = (
    "env (kwargs)|transition|action mode|dt [s]|turns|x error [%]|speed error [%]|"
    "β-extreme error [°]|turn-end t error [s]|within tolerance"
).split("|")
#: The integration study: steps [s] (one RK4 sub-step each), sub-steps at dt = 0.02 s.
INTEGRATION_DTS = (0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002)
SUBSTEPS = (1, 2, 4, 8, 16)
#: WedgeTurn-v1 without its rate limits (1e6 per second: never reached; JSON has no inf), to
#: tell their share of its errors.
NO_RATE_LIMITS = dict(max_load_rate=1e6, max_attack_rate_deg=1e6, max_edge_rate_deg=1e6)
#: Sub-steps at which RK4's own error is negligible against the hold's (dt ≤ 0.2 s).
FINE_SUBSTEPS = 64


@dataclasses.dataclass
class Args:
    """Measure the time-stepped env against the β-reference solver."""

    out: Path = Path("results")
    """folder for fidelity.md and fidelity.json"""
    dt: tuple[float, ...] = (0.1, 0.05, 0.02, 0.01)
    """control intervals of the textbook runs [s]; the env's default is always added"""
    turns: int = 6
    """turns compared with the reference"""
    env_ids: tuple[str, ...] = (ENV_ID, "WedgeTurn-v0")
    """envs the textbook policy runs in"""


def _turn_ends(t: np.ndarray, x: np.ndarray, beta: np.ndarray, n_turns: int, beta_m: float):
    """(t, x, |β|) at the first ``n_turns`` alternating β extremes beyond ±β_m/2."""
    ends, sign = [], 1.0
    for i in range(1, len(beta) - 1):
        y0, y1, y2 = sign * beta[i - 1 : i + 2]
        if len(ends) < n_turns and y1 >= max(y0, y2) and y1 > 0.5 * beta_m:
            den = y0 - 2.0 * y1 + y2
            s = min(max(0.5 * (y0 - y2) / den if den else 0.0, -0.5), 0.5)
            t_end = t[i] + s * (t[i + 1] - t[i] if s > 0 else t[i] - t[i - 1])
            ends.append((t_end, float(np.interp(t_end, t, x)), y1))
            sign = -sign
    return ends


def run_fidelity(
    dt: float = 0.02,
    transition: str = "lookahead",
    action_mode: str = "physical",
    n_turns: int = 6,
    reference: Any = None,
    env_id: str = "WedgeTurn-v0",
    env_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The textbook policy in ``env_id`` (made with ``env_kwargs``) from the paper's set-up
    against the reference: the errors of the module docstring (NaN, with ``failure``, when
    fewer than ``n_turns`` turns complete), ``turns`` and ``ok`` (all :data:`TARGETS` met)."""
    from wedge_env.agents.textbook import (
        TextbookPolicy,  # agents imports scipy.optimize: not for --help
    )
    from wedge_env.reference import solve_reference

    ref = solve_reference(PaperSetup.paper(), n_turns) if reference is None else reference
    records, beta_m = ref.turn_records()[:n_turns], ref.setup.control.beta_m
    env = gym.make(env_id, dt=dt, action_mode=action_mode, **(env_kwargs or {}))
    policy = TextbookPolicy(env.unwrapped.params, transition=transition)
    obs, info = env.reset(seed=0, options=PAPER_OPTIONS)
    rows, failure = [(0.0, 0.0, info["speed"], info["beta"])], ""
    for _ in range(math.ceil((records[-1]["t_end"] + 1.0) / dt)):
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        rows.append((info["t"], info["x"], info["speed"], info["beta"]))
        if terminated or truncated:
            failure = info.get("termination_reason") or "truncated"
            break
    env.close()
    t, x, v, beta = (np.array(c) for c in zip(*rows, strict=True))
    ends = _turn_ends(t, x, beta, n_turns, beta_m)
    out: dict[str, Any] = dict(env_id=env_id, env_kwargs=env_kwargs or {}, transition=transition)
    out.update(action_mode=action_mode, dt=dt, turns=len(ends))
    if len(ends) < n_turns:
        out["failure"] = failure or f"only {len(ends)} of {n_turns} turns linked"
        return {**out, **dict.fromkeys(KEYS[4:], math.nan), "ok": False}
    pairs = list(zip(ends, records, strict=True))
    mask = ref["t"] <= min(t[-1], records[-1]["t_end"])
    out["x_err_pct"] = 100.0 * max(abs(e[1] - r["x_end"]) / r["x_end"] for e, r in pairs)
    out["v_err_pct"] = 100.0 * np.max(np.abs(np.interp(ref["t"][mask], t, v) / ref["v"][mask] - 1))
    out["beta_err_deg"] = max(abs(math.degrees(e[2] - beta_m)) for e in ends)
    out["t_err_s"] = max(abs(e[0] - r["t_end"]) for e, r in pairs)
    return {**out, "ok": all(out[k] <= tol for k, tol in TARGETS.items())}


def held_turn(setup: PaperSetup, t_end: float, dt: float, n_sub: int) -> np.ndarray:
    """(V, β, x, y) at ``t_end`` of the paper's first (left) turn stepped as the env steps,
    with ``n_sub`` RK4 sub-steps; dt shrinks so that whole steps end at ``t_end``."""
    alpha, init, n = setup.slope.alpha, setup.initial, max(1, math.ceil(t_end / dt - 1e-9))
    s = State(init.v0, init.beta0, init.x0, init.y0)
    for _ in range(n):
        controls = control_functions(s.beta, 1, setup.control, alpha)
        s = rk4(s, alpha, *force_coefficients(controls), t_end / n, n_sub).state
    return np.array(s)


def integration_error(dts=INTEGRATION_DTS, substeps=SUBSTEPS) -> dict[str, Any]:
    """The errors *env*, *zero-order hold* and *RK4* of the module docstring."""
    from wedge_env.reference import solve_reference

    setup, ref = PaperSetup.paper(), solve_reference(PaperSetup.paper(), 1)
    t_end, exact = float(ref["t"][-1]), np.array([ref[k][-1] for k in ("v", "beta", "x", "y")])

    def row(dt: float, n_sub: int) -> dict[str, float]:
        env, held = (held_turn(setup, t_end, dt, n) for n in (n_sub, FINE_SUBSTEPS))
        err = [np.max(np.abs(a - b)) for a, b in ((env, exact), (held, exact), (env, held))]
        return dict(dt=dt, n_substeps=n_sub, env=err[0], hold=err[1], rk4=err[2])

    by_dt, by_substeps = [row(dt, 1) for dt in dts], [row(0.02, n) for n in substeps]
    return dict(t_end=t_end, by_dt=by_dt, by_substeps=by_substeps)


def markdown(payload: dict[str, Any]) -> str:
    p, integ = TaskParams(), payload["integration"]
    rows = []
    for r in payload["results"]:
        env = " ".join([r["env_id"], *(f"{k}={v:g}" for k, v in r["env_kwargs"].items())])
        ok = "yes" if r["ok"] else ("no: " + r["failure"] if "failure" in r else "no")
        rows.append([env, *(r[k] for k in KEYS), ok])
    err = ["dt [s]", "sub-steps", "env", "zero-order hold", "RK4"]
    by_dt, by_sub = ([list(r.values()) for r in integ[k]] for k in ("by_dt", "by_substeps"))
    angles = ("max_attack_rate", "max_edge_rate", "min_attack", "max_lean")
    deg = {k: f"{math.degrees(getattr(p, k)):g}°" for k in angles}
    return (
        f"# The time-stepped env against the β-reference solver\n\nGenerated by `{COMMAND}`.\n"
        + __doc__.split("\n", 1)[1]
        + f"\n## Textbook policy\n\n{payload['n_turns']} turns, reset options `{PAPER_OPTIONS}`. "
        f"Tolerance at the default dt = {p.dt:g} s: x ≤ {TARGETS['x_err_pct']:g} %, speed ≤ "
        f"{TARGETS['v_err_pct']:g} %, β extremes ≤ {TARGETS['beta_err_deg']:g}°.  WedgeTurn-v1's "
        f"limits: |dA_N/dt| ≤ {p.max_load_rate:g}/s, |dγ/dt| ≤ {deg['max_attack_rate']}/s, "
        f"|dΨ/dt| ≤ {deg['max_edge_rate']}/s, |γ| ≥ {deg['min_attack']}, lean ≤ {deg['max_lean']}."
        f"\n\n{markdown_table(HEADER, rows, 'llll' + 'r' * 5 + 'l')}\n## Integration error\n\n"
        f"At the end of the first turn, t = {integ['t_end']:.4f} s.\n\n"
        f"{markdown_table(err, by_dt)}\n{markdown_table(err, by_sub)}"
    )  # fmt: skip


def check(args: Args) -> None:
    """Raise ValueError / OSError / gym.error.Error on a bad argument, before any work."""
    writable_folder(args.out)
    if args.turns < 1:
        raise ValueError(f"--turns must be at least 1, got {args.turns}")
    if not args.env_ids or not args.dt:
        raise ValueError("give at least one --env-ids and one --dt")
    for env_id in args.env_ids:
        if not str(gym.spec(env_id).entry_point).startswith("wedge_env."):
            raise ValueError(f"--env-ids {env_id}: not a WedgeTurn env")
    for dt in args.dt:
        TaskParams(dt=dt)


def main(args: Args) -> dict[str, Any]:
    from wedge_env.reference import solve_reference

    check(args)
    ref, default = solve_reference(PaperSetup.paper(), args.turns), TaskParams().dt
    dts = sorted({*args.dt, default}, reverse=True)
    runs = [(dt, tr, "physical") for tr in ("lookahead", "naive") for dt in dts]
    runs.append((default, "lookahead", "paper"))
    results = [run_fidelity(*run, args.turns, ref, env) for env in args.env_ids for run in runs]
    if ENV_ID in args.env_ids:
        results.append(
            run_fidelity(default, "lookahead", "physical", args.turns, ref, ENV_ID, NO_RATE_LIMITS)
        )
    payload = dict(command=COMMAND, default_dt=default, n_turns=args.turns, targets=TARGETS)
    payload.update(reset_options=PAPER_OPTIONS, results=results, integration=integration_error())
    write_json(args.out / "fidelity.json", rounded(payload))
    write_text(args.out / "fidelity.md", markdown(payload))
    print(f"wrote {args.out}/fidelity.md and fidelity.json")
    return payload


def cli() -> None:
    run_cli(main, Args, COMMAND, check=check, errors=(ValueError, OSError, gym.error.Error))


if __name__ == "__main__":
    cli()
