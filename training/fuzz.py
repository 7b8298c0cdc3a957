"""Fuzz the scalar env against the native vector env: ``python -m wedge_env.training.fuzz``.

Each round draws a configuration from the parameter table (every keyword argument of
``wedge_env.task.config.KWARGS``, from its ``param(...)`` range: inside it, at its ends, now
and then outside it or infinite; an episode quantity fixed or as a ``(low, high)`` pair;
``initial_beta_deg`` fixed included), an env id among the registered WedgeTurn versions,
``max_episode_steps`` and reset options, then steps N scalar envs (Gymnasium's
SyncVectorEnv of ``gym.make``) and the native ``WedgeTurnVectorEnv`` of N envs side by side
on the same seeds and random actions (some beyond [-1, 1]), through autoresets.

Checked at every step: observations, rewards, terminations and truncations bit-identical;
no NaN or infinity; observations inside the observation space.  A configuration either
builds in both or is refused by both with the same ValueError (the documented error of a
bad keyword argument); any other exception is a failure.  Prints and writes (``--out``) the
figures as JSON: steps of each kind, configurations run and refused, failures, wall time.

    python -m wedge_env.training.fuzz --steps 1000000 --out results/fuzz.json
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections import Counter
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from wedge_env.task import TaskParams
from wedge_env.task.config import KWARGS, kwarg_defaults
from wedge_env.training.cli import UserError, run_cli
from wedge_env.training.report import writable_folder, write_json

COMMAND = "python -m wedge_env.training.fuzz"
#: Each keyword argument's ``param(...)`` metadata (range, unit, choices).
META = {f.metadata["kwarg"]: f.metadata for f in dataclasses.fields(TaskParams) if f.metadata}
#: Kwargs not drawn: the version comes from the env id; n_substeps is drawn in [1, 4] (cost);
#: feasible_tasks holds only for v2's default limits (tests/env/test_region.py).
NOT_DRAWN = ("task_version", "n_substeps", "feasible_tasks")


@dataclasses.dataclass
class Args:
    """Fuzz the scalar env against the native vector env over random configurations."""

    steps: int = 1_000_000
    """Scalar env steps (the native env takes as many, N envs per step)."""
    envs: int = 32
    """Envs side by side per configuration (N)."""
    rollout: int = 200
    """Steps per configuration."""
    seed: int = 0
    """Seed of the draws (configurations, actions, reset seeds)."""
    out: Path | None = None
    """Write the figures here as JSON."""


def env_ids() -> list[str]:
    """The registered WedgeTurn versions whose env is this package's."""
    return sorted(
        i
        for i, spec in gym.registry.items()
        if i.startswith("WedgeTurn-") and str(spec.entry_point).startswith("wedge_env.env")
    )


def _bound(value: Any, defaults: dict[str, Any]) -> float:
    """A range end: a number, or the name of the field whose default it is."""
    if isinstance(value, str):
        kwarg = next(k for k, name in KWARGS.items() if name == value)
        return float(defaults[kwarg])
    return float(value)


def draw_value(rng: np.random.Generator, kwarg: str, defaults: dict[str, Any]) -> Any:
    """One value of ``kwarg``: mostly inside its range, sometimes at an end, outside it (5 %)
    or infinite where allowed; an episode quantity as a pair 30 % of the time."""
    meta = META[kwarg]
    if meta["choices"]:  # a bool choice stays a bool (its string would always be refused)
        value = rng.choice(meta["choices"])
        return bool(value) if isinstance(meta["choices"][0], bool) else str(value)
    lo, hi = _bound(meta["lo"], defaults), _bound(meta["hi"], defaults)
    u = rng.random()
    if meta["allow_inf"] and u < 0.1:
        return math.inf
    if u < 0.05:
        return float(rng.choice([lo - 1.0, hi * 2.0 + 1.0]))  # outside: refused
    if u < 0.15:
        return float(hi if meta["hi_open"] is False else lo if not meta["lo_open"] else hi / 2)
    low, high = lo + 1e-6 * (hi - lo), hi - 1e-6 * (hi - lo)
    log = low > 0 and high / low > 100  # a wide range: log-uniform (stop_speed, rates)
    draw = (lambda k: np.exp(rng.uniform(np.log(low), np.log(high), k))) if log else (
        lambda k: rng.uniform(low, high, k))  # fmt: skip
    if meta["episode"] and rng.random() < 0.3:
        a, b = np.sort(draw(2))
        return (float(a), float(b))
    return float(draw(1)[0])


def draw_config(rng: np.random.Generator) -> tuple[str, dict[str, Any], dict[str, Any]]:
    """An env id, its make kwargs and reset options."""
    defaults = kwarg_defaults()
    kwargs = {
        k: draw_value(rng, k, defaults)
        for k in KWARGS
        if k not in NOT_DRAWN and rng.random() < 0.35
    }
    kwargs["n_substeps"] = int(rng.integers(1, 5))
    if "dt" not in kwargs or rng.random() < 0.5:  # keep most episodes long enough to matter
        kwargs["dt"] = float(rng.choice([0.01, 0.02, 0.05, 0.1]))
    kwargs["max_episode_steps"] = int(rng.integers(20, 400))
    options = {}
    if rng.random() < 0.3:  # a fixed initial beta and other episode values at reset
        options["initial_beta_deg"] = float(rng.uniform(-89.0, 89.0))
    if rng.random() < 0.3:
        options["slope_deg"] = float(rng.uniform(1.0, 30.0))
    return str(rng.choice(env_ids())), kwargs, options


def build(env_id: str, kwargs: dict[str, Any], n: int) -> tuple[Any, Any, str | None]:
    """The scalar (sync) and native vector envs, or the ValueError that refused the kwargs
    (the same one from both: anything else raises)."""
    errors = []
    envs = []
    for mode in ("sync", None):
        extra = {"vectorization_mode": mode} if mode else {}
        try:
            envs.append(gym.make_vec(env_id, num_envs=n, **extra, **kwargs))
            errors.append(None)
        except ValueError as exc:
            envs.append(None)
            errors.append(" ".join(str(exc).split()))
    if errors[0] != errors[1]:
        for env in envs:
            if env is not None:
                env.close()
        raise AssertionError(f"{env_id} {kwargs}: scalar {errors[0]!r}, vector {errors[1]!r}")
    return envs[0], envs[1], errors[0]


def compare(ref: Any, nat: Any, rng: np.random.Generator, steps: int, options: dict) -> Counter:
    """Step both envs ``steps`` times on the same actions; raises on the first difference."""
    seed = int(rng.integers(2**31))
    obs_r, _ = ref.reset(seed=seed, options=options or None)
    obs_n, _ = nat.reset(seed=seed, options=options or None)
    check_equal("reset", obs_r, obs_n, nat)
    seen = Counter()
    shape = nat.action_space.shape
    for t in range(steps):
        scale = 3.0 if rng.random() < 0.2 else 1.0
        action = rng.uniform(-scale, scale, shape).astype(np.float32)
        r, n = ref.step(action), nat.step(action)
        for name, a, b in zip(("obs", "reward", "terminated", "truncated"), r, n, strict=False):
            check_equal(f"step {t} {name}", a, b, nat if name == "obs" else None)
        if not np.all(np.isfinite(n[1])):
            raise AssertionError(f"step {t}: a reward is not finite: {n[1]}")
        seen["terminated"] += int(np.sum(n[2]))
        seen["truncated"] += int(np.sum(n[3]))
    seen["steps"] = steps * nat.num_envs
    return seen


def check_equal(where: str, a: Any, b: Any, space_of: Any = None) -> None:
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype or not np.array_equal(a, b):
        diff = np.max(np.abs(a.astype(float) - b.astype(float))) if a.shape == b.shape else "-"
        raise AssertionError(f"{where}: scalar and vector differ (max |diff| {diff})")
    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        raise AssertionError(f"{where}: not finite: {a}")
    if space_of is not None and not space_of.observation_space.contains(b):
        raise AssertionError(f"{where}: outside the observation space")


def run(args: Args) -> dict[str, Any]:
    """Fuzz until ``args.steps`` scalar steps; the figures, with each failure (a difference,
    a non-finite value, an undocumented error) named by its configuration."""
    rng = np.random.default_rng(args.seed)
    totals: Counter = Counter()
    refused: Counter = Counter()
    failures: list[str] = []
    started = time.process_time(), time.perf_counter()
    while totals["steps"] < args.steps:
        env_id, kwargs, options = draw_config(rng)
        totals["configs"] += 1
        try:
            totals += one_config(args, rng, env_id, kwargs, options, refused)
        except Exception as exc:  # anything but the documented ValueError is a failure
            failures.append(f"{env_id} {kwargs} options {options}: {type(exc).__name__}: {exc}")
            totals["steps"] += args.rollout * args.envs  # it still ends
    cpu, wall = time.process_time() - started[0], time.perf_counter() - started[1]
    return {
        "command": f"{COMMAND} --steps {args.steps} --envs {args.envs} --seed {args.seed}",
        "env_ids": env_ids(),
        "scalar_steps": totals["compared"],
        "vector_steps": totals["compared"],
        "configs": totals["configs"],
        "configs_refused": sum(refused.values()),
        "refused_by": dict(refused.most_common()),
        "option_sets_refused": totals["refused_options"],
        "configs_with_fixed_initial_beta": totals["fixed_initial_beta"],
        "terminations": totals["terminated"],
        "truncations": totals["truncated"],
        "failures": len(failures),
        "first_failures": failures[:10],
        "cpu_s": round(cpu, 1),
        "wall_s": round(wall, 1),
    }


def one_config(args: Args, rng: np.random.Generator, env_id: str, kwargs: dict[str, Any],
               options: dict[str, Any], refused: Counter) -> Counter:  # fmt: skip
    """Build and compare one configuration; its counts."""
    ref, nat, error = build(env_id, kwargs, args.envs)
    if error is not None:
        refused[error.split(" must ")[0].split(":")[0][:40]] += 1
        return Counter()
    try:
        seen = compare(ref, nat, rng, args.rollout, options)
    except ValueError as exc:  # a reset option the config cannot take: both must refuse
        check_option_refusal(env_id, kwargs, options, exc)
        return Counter(refused_options=1)
    finally:
        ref.close(), nat.close()
    fixed_beta = "initial_beta_deg" in options or isinstance(kwargs.get("initial_beta_deg"), float)
    seen["fixed_initial_beta"] = int(fixed_beta)
    seen["compared"] = seen["steps"]
    return seen


def check_option_refusal(env_id: str, kwargs: dict, options: dict, exc: ValueError) -> None:
    """A reset refused by one env must be refused by the other alone, with the same text."""
    messages = []
    for mode in ("sync", None):
        extra = {"vectorization_mode": mode} if mode else {}
        env = gym.make_vec(env_id, num_envs=1, **extra, **kwargs)
        try:
            env.reset(seed=0, options=options)
            messages.append(None)
        except ValueError as err:
            messages.append(" ".join(str(err).split()))
        finally:
            env.close()
    if messages[0] != messages[1] or messages[0] is None:
        raise AssertionError(f"{env_id} {kwargs} options {options}: {messages} ({exc})")


def main(args: Args) -> dict[str, Any]:
    if args.steps < 1 or args.envs < 1 or args.rollout < 1:
        raise UserError("--steps, --envs and --rollout must be >= 1")
    if args.out is not None:
        writable_folder(args.out.parent, "--out")
    figures = run(args)
    print(json.dumps(figures, indent=2))
    if args.out is not None:
        write_json(args.out, figures)
    if figures["failures"]:
        raise SystemExit(1)
    return figures


def cli() -> None:
    run_cli(main, Args, COMMAND)


if __name__ == "__main__":
    cli()
