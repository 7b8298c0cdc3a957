"""Audit of the WedgeTurn-v1 task: does a high score mean good skiing?

    python -m wedge_env.training.task_audit                 # writes results/task_audit.md and .json
    python -m wedge_env.training.task_audit --out /tmp/a --seeds 2

Runs every built-in policy (the paper's textbook, the fitted textbook, the scripted
baselines) and every exploit rule of :data:`wedge_env.agents.scripted.EXPLOITS` on the default task
for fixed seeds, and tabulates per policy: return, turns, turn size (median x-advance per
turn), turn radius (median and 5th percentile of R = V/|dβ/dt|, Eq. 39), the share of
valid steps (the env's validity measure), the speed RMSE and how episodes ended.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import wedge_env
from wedge_env.agents import (
    FittedTextbookPolicy,
    NeutralPolicy,
    RandomPolicy,
    StraightWedgePolicy,
    TextbookPolicy,
)
from wedge_env.agents.scripted import EXPLOITS, exploit
from wedge_env.training.config import parse_args
from wedge_env.training.report import markdown_table, rounded, write_json, write_text

COMMAND = "python -m wedge_env.training.task_audit"


@dataclasses.dataclass
class Args:
    """Audit the default task with every built-in and exploit policy."""

    out: Path = Path("results")
    """folder for task_audit.md and task_audit.json (created if missing)"""
    seeds: int = 5
    """episodes per policy, seeds 0..seeds-1"""
    env_id: str = wedge_env.ENV_ID
    """the env to audit"""


def policies() -> dict[str, Callable[[Any], Any]]:
    """name -> factory(task params) of every audited policy, in table order."""
    table: dict[str, Callable[[Any], Any]] = {
        "textbook (paper, κ 1.67)": lambda p: TextbookPolicy(p, beta_m_deg=None),
        "textbook (fitted)": FittedTextbookPolicy,
        "straight wedge": StraightWedgePolicy,
        "neutral": NeutralPolicy,
        "random": lambda p: RandomPolicy(p, seed=0),
    }
    for name in EXPLOITS:
        table[f"exploit: {name}"] = lambda p, name=name: exploit(name, p)
    return table


def rollout(env: gym.Env, policy: Any, seed: int) -> dict[str, Any]:
    """One episode; the per-episode metrics of the audit."""
    obs, info = env.reset(seed=seed)
    target = info["target_speed"]
    ret, steps, valid = 0.0, 0, 0
    radius, speed_err, dx = [], [], []
    start = True
    reason = "truncated"
    while True:
        action, _ = policy.predict(obs, episode_start=np.array([start]))
        start = False
        obs, reward, terminated, truncated, info = env.step(action)
        ret += float(reward)
        steps += 1
        valid += bool(info["valid"])
        radius.append(info["turn_radius"])
        speed_err.append(info["speed"] - target)
        if "turn_dx" in info:
            dx.append(info["turn_dx"])
        if terminated or truncated:
            reason = info.get("termination_reason", "truncated")
            break
    return {
        "return": ret,
        "turns": int(info["turns_completed"]),
        "turn_dx": dx,
        "radius": radius,
        "valid_share": valid / steps,
        "speed_rmse": math.sqrt(float(np.mean(np.square(speed_err)))),
        "end": reason,
    }


def audit(env_id: str, seeds: int) -> dict[str, dict[str, Any]]:
    """Per policy: the mean and spread of the audit metrics over ``seeds`` episodes."""
    env = gym.make(env_id)
    params = env.unwrapped.params
    out = {}
    for name, make in policies().items():
        policy = make(params)
        eps = [rollout(env, policy, seed) for seed in range(seeds)]
        dx = np.concatenate([e["turn_dx"] for e in eps]) if any(e["turn_dx"] for e in eps) else []
        radius = np.concatenate([e["radius"] for e in eps])
        returns = np.array([e["return"] for e in eps])
        out[name] = {
            "return_mean": float(returns.mean()),
            "return_std": float(returns.std()),
            "turns": float(np.mean([e["turns"] for e in eps])),
            "turn_dx_median": float(np.median(dx)) if len(dx) else math.nan,
            "radius_median": float(np.median(radius)),
            "radius_p5": float(np.percentile(radius, 5)),
            "valid_share": float(np.mean([e["valid_share"] for e in eps])),
            "speed_rmse": float(np.mean([e["speed_rmse"] for e in eps])),
            "ends": dict(Counter(e["end"] for e in eps)),
        }
    env.close()
    return out


def report(results: dict[str, dict[str, Any]], env_id: str, seeds: int) -> str:
    params = gym.make(env_id).unwrapped.params
    rows = [
        [
            name,
            f"{r['return_mean']:.1f} ± {r['return_std']:.1f}",
            r["turns"],
            r["turn_dx_median"],
            r["radius_median"],
            r["radius_p5"],
            f"{100 * r['valid_share']:.1f} %",
            r["speed_rmse"],
            ", ".join(f"{k} {v}" for k, v in sorted(r["ends"].items())),
        ]
        for name, r in results.items()
    ]
    header = ["policy", "return", "turns", "Δx/turn [m]", "R median [m]", "R p5 [m]", "valid",
              "speed RMSE [m/s]", "episodes end"]  # fmt: skip
    return (
        f"# Task audit of {env_id}\n\n"
        f"Generated by `{COMMAND}` ({seeds} episodes per policy, seeds 0–{seeds - 1}, "
        f"{wedge_env.MAX_EPISODE_STEPS} steps = 30 s).  Default task: slope "
        f"{math.degrees(params.slope):g}°, V* = {params.target_speed:g} m/s, β* = "
        f"{math.degrees(params.target_amplitude):g}°, L* = {params.target_turn_length:g} m "
        "per turn.  Valid: the share of steps inside the snow-machining model's validity "
        f"(reversed slip ≤ {params.max_reversed_slip:g}, R ≥ ski length "
        f"{params.ski_length:g} m).  The exploit rules (`agents/scripted.py`) stand in for "
        "what an optimiser finds; tests/training/test_exploits.py asserts that each scores below "
        "the paper's textbook or earns its score with valid turns of the target size.\n\n"
        + markdown_table(header, rows)
    )


def main(args: Args) -> dict[str, dict[str, Any]]:
    args.out.mkdir(parents=True, exist_ok=True)
    results = audit(args.env_id, args.seeds)
    meta = {"command": COMMAND, "env_id": args.env_id, "seeds": list(range(args.seeds))}
    write_json(args.out / "task_audit.json", rounded({**meta, "policies": results}))
    write_text(args.out / "task_audit.md", report(results, args.env_id, args.seeds))
    return results


def cli() -> None:

    main(parse_args(Args, COMMAND))


if __name__ == "__main__":
    cli()
