"""Compare policies on WedgeTurn-v0: the textbook, scripted baselines and saved SB3 models.

    python -m training.evaluate                       # also installed as `wedge-evaluate`
    python -m training.evaluate --model ppo_x=runs/WedgeTurn-v0_ppo_s0_20250101-120000
    python -m training.evaluate --policies textbook random --episodes 5 --no-figures

Every policy runs the same fixed evaluation episodes: ``--episodes`` (20) episodes reset
with seeds ``--seed0 .. --seed0 + episodes − 1`` (2000..2019), full length (the
registration's 1500-step limit unless ``--max-steps``), in the same env (``--env-kwargs``).
The seeds are clear of the training seeds (seed + i for env i) *and* of the evaluation
callback's seeds (seed + 1000, which pick each run's best model), so no episode scored here
was used for training or for model selection.

Policies:

- built-in: ``textbook`` (:class:`agents.TextbookPolicy`, the paper's Eqs. 22–34),
  ``straight_wedge``, ``neutral`` and ``random`` (:mod:`agents.scripted`; random is seeded
  with ``--seed0``);
- saved SB3 models (``--model NAME=PATH``, a model zip or a run directory, and every
  ``results/models/NAME/model.zip``), with the VecNormalize statistics saved beside them
  applied frozen (training=False), deterministic actions.  Names ``ALGO_sSEED`` (``ppo_s0``,
  ``ppo_s1``...) of one algorithm are also summarised together in a row ``ppo (3 seeds)``:
  mean over the seeds of the per-seed means, std and 95 % t-interval across seeds.

All policies step their episodes as a batch of scalar ``gym.make`` envs (one per seed) in
lockstep, so the batched ``predict`` of every policy runs once per step and every env is
exactly the registered env.  That takes about 1 s per policy.

Per policy it writes (atomically) ``results/comparison.json`` and ``results/comparison.md``:
return and reward components (sums over each episode of ``info["reward_<c>"]``): mean,
sample std and 95 % t-interval of the mean; turns completed; mean |β extreme| of the
completed turns (``info["turn_beta_extreme"]``) and its error from the target amplitude;
left/right asymmetry (mean |β extreme| and mean duration of left minus right turns); the
speed RMSE against the target speed over all steps; termination reasons (``truncated`` for
episodes that reached the time limit); and the mean controls at the fall line, outside vs
inside ski, which the figures (:mod:`training.figures`) show over β.
"""

from __future__ import annotations

import argparse
import math
import re
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from scipy import stats

import wedge_env  # noqa: F401  (registers WedgeTurn-v0)
from agents import NeutralPolicy, RandomPolicy, StraightWedgePolicy, TextbookPolicy
from training.config import (
    DEFAULT_ENV_ID,
    ConfigError,
    HyperparamsError,
    ModelLoadError,
    TrainingError,
    parse_key_values,
    resolve_hyperparams,
)
from training.report import write_json, write_text
from wedge_env.task import REWARD_COMPONENTS

PROG = "wedge-evaluate"
DEFAULT_EPISODES = 20
DEFAULT_SEED0 = 2000
"""First evaluation seed: clear of training (seed + i) and eval-callback (seed + 1000) seeds."""
DEFAULT_RESULTS_DIR = Path("results")
DEFAULT_MODELS_DIR = Path("results/models")
BUILTIN_POLICIES = ("textbook", "straight_wedge", "neutral", "random")
#: |β| below this counts as "at the fall line" for the control summaries [deg].
FALL_LINE_DEG = 5.0
#: Trace columns kept per step for the figures (info keys, SI units, radians).
TRACE_KEYS = (
    "t",
    "x",
    "y",
    "speed",
    "beta",
    "mu_eff",
    "load_left",
    "gamma_left",
    "gamma_right",
    "psi_left",
    "psi_right",
)
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]*")
_SEEDED = re.compile(r"(?P<group>.+)_s(?P<seed>\d+)")


class EvaluationError(TrainingError):
    """A user-facing error of the evaluation (unknown policy, bad option...)."""


# --------------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class EvalConfig:
    """The evaluation episodes every policy runs."""

    env_id: str = DEFAULT_ENV_ID
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of ``gym.make`` (the comparison env)."""
    episodes: int = DEFAULT_EPISODES
    seed0: int = DEFAULT_SEED0
    """Episode i is reset with seed ``seed0 + i``."""
    max_steps: int | None = None
    """Time limit; None keeps the registration's (1500 steps for WedgeTurn-v0)."""

    @property
    def seeds(self) -> list[int]:
        return [self.seed0 + i for i in range(self.episodes)]


@dataclass(frozen=True)
class PolicySpec:
    """A policy to evaluate: a built-in name, or a saved SB3 model under a name."""

    name: str
    path: Path | None = None
    """Model zip or run directory; None for the built-in policies."""


def make_env(cfg: EvalConfig, wrapper: Callable[[gym.Env], gym.Env] | None = None) -> gym.Env:
    """One evaluation env; bad env kwargs raise :class:`ConfigError`."""
    kwargs = dict(cfg.env_kwargs)
    if cfg.max_steps is not None:
        kwargs["max_episode_steps"] = cfg.max_steps
    try:
        env = gym.make(cfg.env_id, **kwargs)
    except gym.error.Error as exc:
        raise ConfigError(f"--env {cfg.env_id!r}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"--env-kwargs {cfg.env_kwargs}: {exc}") from None
    return wrapper(env) if wrapper is not None else env


def check_config(cfg: EvalConfig) -> None:
    """Fail early, before anything is run or written, on bad evaluation settings."""
    if cfg.episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {cfg.episodes}")
    if cfg.seed0 < 0:
        raise ConfigError(f"--seed0 must be >= 0, got {cfg.seed0}")
    if cfg.max_steps is not None and cfg.max_steps < 1:
        raise ConfigError(f"--max-steps must be >= 1, got {cfg.max_steps}")
    make_env(cfg).close()


# --------------------------------------------------------------------------- policies


@dataclass
class LoadedPolicy:
    """A policy ready to act: batched observations (N, 9) -> actions (N, k)."""

    name: str
    kind: str
    """"textbook", "scripted" or "sb3"."""
    act: Callable[[np.ndarray], np.ndarray]
    wrapper: Callable[[gym.Env], gym.Env] | None = None
    meta: dict[str, Any] = field(default_factory=dict)


def builtin_policy(name: str, cfg: EvalConfig) -> LoadedPolicy:
    """The built-in policy ``name`` (see :data:`BUILTIN_POLICIES`), built from the env."""
    env = make_env(cfg)
    try:
        if name == "textbook":
            policy: Any = TextbookPolicy.from_env(env)
        elif name == "straight_wedge":
            policy = StraightWedgePolicy.from_env(env)
        elif name == "neutral":
            policy = NeutralPolicy.from_env(env)
        elif name == "random":
            policy = RandomPolicy.from_env(env, seed=cfg.seed0)
        else:
            raise EvaluationError(unknown_policy_message(name))
    except ValueError as exc:  # e.g. a textbook wedge the env's action space cannot express
        raise ConfigError(f"--env-kwargs {cfg.env_kwargs}: {name}: {exc}") from None
    finally:
        env.close()
    kind = "textbook" if name == "textbook" else "scripted"
    return LoadedPolicy(name, kind, lambda obs: policy.predict(obs, deterministic=True)[0])


def unknown_policy_message(name: str) -> str:
    return (
        f"unknown policy {name!r}; built-in policies: {', '.join(BUILTIN_POLICIES)}; "
        "pass saved models with --model NAME=PATH or --models-dir DIR"
    )


def _model_wrapper(model_path: Path) -> tuple[Callable | None, dict[str, Any]]:
    """The env wrapper of the run's hyper-parameters and its config (None, {} without one)."""
    from training.train import _run_config_of

    config = _run_config_of(model_path) or {}
    hp_entry = config.get("hyperparams")
    run_args = config.get("args") or {}
    wrapper = None
    if isinstance(hp_entry, dict):
        source = f"{model_path.parent / 'config.yaml'}"
        try:
            hp = resolve_hyperparams(hp_entry, run_args.get("algo", "ppo"), source)
        except HyperparamsError as exc:
            raise ModelLoadError(str(exc)) from None
        if hp.frame_stack is not None:
            raise ModelLoadError(
                f"{source}: frame_stack={hp.frame_stack}; the evaluator steps unstacked "
                "observations and cannot evaluate frame-stacked models"
            )
        wrapper = hp.env_wrapper
    return wrapper, config


def sb3_policy(spec: PolicySpec, cfg: EvalConfig) -> LoadedPolicy:
    """Load a saved model with :func:`training.train.load_model` (its errors name the file)."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from training.train import _check_model_file, load_model

    assert spec.path is not None
    model_path, algo = _check_model_file(Path(spec.path), None)
    wrapper, config = _model_wrapper(model_path)
    torch.set_num_threads(1)  # small MLPs: one thread is fastest and leaves cores free
    target = DummyVecEnv([lambda: make_env(cfg, wrapper)])
    try:
        model, vec_normalize = load_model(model_path, target)
    finally:
        target.close()
    normalize = vec_normalize.normalize_obs if vec_normalize is not None else (lambda o: o)

    def act(obs: np.ndarray) -> np.ndarray:
        return model.predict(normalize(obs), deterministic=True)[0]

    from training.train import vecnormalize_path

    stats_path = vecnormalize_path(model_path)
    run_args = config.get("args") or {}
    meta = {
        "algo": algo,
        "path": _display_path(model_path),
        "vecnormalize": None if stats_path is None else _display_path(stats_path),
        "num_timesteps": int(model.num_timesteps),
        "trained_env_kwargs": run_args.get("env_kwargs") or {},
        "trained_seed": run_args.get("seed"),
    }
    return LoadedPolicy(spec.name, "sb3", act, wrapper, meta)


def load_policy(spec: PolicySpec, cfg: EvalConfig) -> LoadedPolicy:
    if spec.path is None:
        return builtin_policy(spec.name, cfg)
    return sb3_policy(spec, cfg)


def _display_path(path: Path) -> str:
    """``path`` relative to the working directory when it lies inside it (stable in results)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def discover_models(models_dir: Path) -> list[PolicySpec]:
    """``models_dir/NAME/model.zip`` and ``models_dir/NAME.zip`` as policies named NAME."""
    if not models_dir.is_dir():
        raise EvaluationError(f"--models-dir {models_dir}: not a directory")
    specs = [
        PolicySpec(d.name, d) for d in sorted(models_dir.iterdir()) if (d / "model.zip").is_file()
    ]
    specs += [PolicySpec(z.stem, z) for z in sorted(models_dir.glob("*.zip"))]
    return specs


def parse_model_args(items: Sequence[str]) -> list[PolicySpec]:
    """``NAME=PATH`` items of ``--model``."""
    specs = []
    for item in items:
        name, found, path = item.partition("=")
        if not found or not path:
            raise EvaluationError(f"--model: expected NAME=PATH, got {item!r}")
        specs.append(PolicySpec(name.strip(), Path(path)))
    return specs


def check_policy_specs(specs: Sequence[PolicySpec]) -> None:
    seen: set[str] = set()
    for spec in specs:
        if not _NAME.fullmatch(spec.name):
            raise EvaluationError(
                f"policy name {spec.name!r}: use letters, digits, '_', '.', '-' only"
            )
        if spec.path is None and spec.name not in BUILTIN_POLICIES:
            raise EvaluationError(unknown_policy_message(spec.name))
        if spec.path is not None and spec.name in BUILTIN_POLICIES:
            raise EvaluationError(
                f"--model {spec.name}={spec.path}: {spec.name!r} is a built-in name"
            )
        if spec.name in seen:
            raise EvaluationError(f"policy name {spec.name!r} given twice")
        seen.add(spec.name)


# --------------------------------------------------------------------------- rollouts


@dataclass
class Episode:
    """One evaluation episode of one policy."""

    seed: int
    ret: float
    components: dict[str, float]
    length: int
    turns_completed: int
    termination: str
    """A termination reason of the env, or "truncated"."""
    target_speed: float
    target_amplitude: float
    turns: list[tuple[int, float, float]]
    """Completed turns: (direction +1 left / −1 right, |β extreme| [rad], duration [s])."""
    trace: dict[str, np.ndarray]
    """Per step (after it): TRACE_KEYS, plus ``beta_seen`` / ``direction_seen``, the β and
    turn direction the policy acted on (before the step)."""


def rollout(policy: LoadedPolicy, cfg: EvalConfig) -> list[Episode]:
    """Run every evaluation episode of ``policy``: one env per seed, stepped in lockstep."""
    envs = [make_env(cfg, policy.wrapper) for _ in cfg.seeds]
    try:
        return _rollout(policy, envs, cfg.seeds)
    finally:
        for env in envs:
            env.close()


def _rollout(policy: LoadedPolicy, envs: list[gym.Env], seeds: list[int]) -> list[Episode]:
    n = len(envs)
    first = [env.reset(seed=seed) for env, seed in zip(envs, seeds, strict=True)]
    obs = np.stack([o for o, _ in first])
    last_info = [info for _, info in first]
    rets = np.zeros(n)
    comps = {c: np.zeros(n) for c in REWARD_COMPONENTS}
    traces: list[dict[str, list[float]]] = [
        {k: [] for k in (*TRACE_KEYS, "beta_seen", "direction_seen")} for _ in range(n)
    ]
    turns: list[list[tuple[int, float, float]]] = [[] for _ in range(n)]
    ends: list[str | None] = [None] * n
    lengths = np.zeros(n, dtype=int)
    active = list(range(n))
    while active:
        actions = np.asarray(policy.act(obs[active]))
        still = []
        for row, i in enumerate(active):
            o, r, terminated, truncated, info = envs[i].step(actions[row])
            obs[i] = o
            rets[i] += float(r)
            lengths[i] += 1
            for c in REWARD_COMPONENTS:
                comps[c][i] += float(info.get("reward_" + c, 0.0))
            tr = traces[i]
            tr["beta_seen"].append(last_info[i]["beta"])
            tr["direction_seen"].append(last_info[i]["turn_direction"])
            for k in TRACE_KEYS:
                tr[k].append(info[k])
            if "turn_beta_extreme" in info:
                turns[i].append(
                    (
                        int(info["turn_direction_done"]),
                        abs(float(info["turn_beta_extreme"])),
                        float(info["turn_duration"]),
                    )
                )
            last_info[i] = info
            if terminated or truncated:
                ends[i] = (
                    info.get("termination_reason", "terminated") if terminated else "truncated"
                )
            else:
                still.append(i)
        active = still
    return [
        Episode(
            seed=seeds[i],
            ret=float(rets[i]),
            components={c: float(comps[c][i]) for c in REWARD_COMPONENTS},
            length=int(lengths[i]),
            turns_completed=int(last_info[i]["turns_completed"]),
            termination=str(ends[i]),
            target_speed=float(first[i][1]["target_speed"]),
            target_amplitude=float(first[i][1]["target_amplitude"]),
            turns=turns[i],
            trace={k: np.asarray(v, dtype=float) for k, v in traces[i].items()},
        )
        for i in range(n)
    ]


# --------------------------------------------------------------------------- statistics


def _num(value: float | None, digits: int = 6) -> float | None:
    """A JSON-safe rounded float (None for NaN / missing), so reruns give no diff."""
    if value is None or not math.isfinite(value):
        return None
    return float(f"{value:.{digits}g}")


def mean_std_ci(values: Sequence[float]) -> tuple[float, float, tuple[float, float]]:
    """Mean, sample std (ddof = 1) and the 95 % t-interval of the mean (NaN for n < 2)."""
    x = np.asarray(values, dtype=float)
    mean = float(x.mean())
    if len(x) < 2:
        return mean, math.nan, (math.nan, math.nan)
    std = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.975, len(x) - 1)) * std / math.sqrt(len(x))
    return mean, std, (mean - half, mean + half)


def _stat_block(values: Sequence[float]) -> dict[str, Any]:
    mean, std, (lo, hi) = mean_std_ci(values)
    return {"mean": _num(mean), "std": _num(std), "ci95": [_num(lo), _num(hi)]}


def fall_line_controls(episodes: Sequence[Episode]) -> dict[str, float | None]:
    """Mean controls where |β| < FALL_LINE_DEG, outside ski vs inside ski [deg, share].

    In a left turn (β increasing) the right ski is the outside ski, and vice versa.
    """
    tr = {k: np.concatenate([e.trace[k] for e in episodes]) for k in episodes[0].trace}
    at = np.abs(tr["beta_seen"]) < math.radians(FALL_LINE_DEG)
    if not at.any():
        return dict.fromkeys(
            ("outside_load", "outside_attack_deg", "inside_attack_deg", "outside_edge_deg",
             "inside_edge_deg", "samples"),
        )  # fmt: skip
    left = tr["direction_seen"][at] > 0
    load_l = tr["load_left"][at]
    g_l, g_r = np.abs(tr["gamma_left"][at]), np.abs(tr["gamma_right"][at])
    p_l, p_r = tr["psi_left"][at], tr["psi_right"][at]

    def mean(a: np.ndarray) -> float | None:
        return _num(float(a.mean()), 4)

    return {
        "outside_load": mean(np.where(left, 1.0 - load_l, load_l)),
        "outside_attack_deg": mean(np.degrees(np.where(left, g_r, g_l))),
        "inside_attack_deg": mean(np.degrees(np.where(left, g_l, g_r))),
        "outside_edge_deg": mean(np.degrees(np.where(left, p_r, p_l))),
        "inside_edge_deg": mean(np.degrees(np.where(left, p_l, p_r))),
        "samples": int(at.sum()),
    }


def summarize(policy: LoadedPolicy, episodes: Sequence[Episode]) -> dict[str, Any]:
    """The JSON entry of one policy."""
    ret_mean, ret_std, (lo, hi) = mean_std_ci([e.ret for e in episodes])
    turn_rows = [(d, b, t, e.target_amplitude) for e in episodes for d, b, t in e.turns]
    beta_abs = np.degrees([b for _, b, _, _ in turn_rows]) if turn_rows else np.array([])
    targets = np.degrees([a for *_, a in turn_rows]) if turn_rows else np.array([])

    def side(direction: int, column: int) -> float:
        vals = [row[column] for row in turn_rows if row[0] == direction]
        return float(np.mean(vals)) if vals else math.nan

    speed_err = np.concatenate([e.trace["speed"] - e.target_speed for e in episodes])
    terminations: dict[str, int] = {}
    for e in episodes:
        terminations[e.termination] = terminations.get(e.termination, 0) + 1
    entry: dict[str, Any] = {
        "kind": policy.kind,
        "return_mean": _num(ret_mean),
        "return_std": _num(ret_std),
        "return_ci95": [_num(lo), _num(hi)],
        "episodes": len(episodes),
        "components": {
            c: _stat_block([e.components[c] for e in episodes]) for c in REWARD_COMPONENTS
        },
        "episode_length_mean": _num(float(np.mean([e.length for e in episodes]))),
        "turns_mean": _num(float(np.mean([e.turns_completed for e in episodes]))),
        "beta_extreme_abs_mean_deg": _num(float(beta_abs.mean())) if len(beta_abs) else None,
        "beta_extreme_error_deg": _num(float((beta_abs - targets).mean()))
        if len(beta_abs)
        else None,
        "beta_extreme_abs_error_mean_deg": (
            _num(float(np.abs(beta_abs - targets).mean())) if len(beta_abs) else None
        ),
        "asymmetry_deg": _num(math.degrees(side(1, 1) - side(-1, 1))),
        "asymmetry_duration_s": _num(side(1, 2) - side(-1, 2)),
        "speed_rmse": _num(float(np.sqrt(np.mean(speed_err**2)))),
        "terminations": dict(sorted(terminations.items())),
        "fall_line": fall_line_controls(episodes),
    }
    entry.update(policy.meta)
    return entry


def group_of(name: str) -> str | None:
    """``ppo`` for ``ppo_s0``; None for names without a seed suffix."""
    match = _SEEDED.fullmatch(name)
    return match["group"] if match else None


def aggregate(members: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """One row over seeds: statistics across the members' (per-seed) means."""

    def values(key: str) -> list[float]:
        return [m[key] for m in members.values() if m.get(key) is not None]

    def mean_of(key: str) -> float | None:
        v = values(key)
        return _num(float(np.mean(v))) if v else None

    ret_mean, ret_std, (lo, hi) = mean_std_ci(values("return_mean"))
    terminations: dict[str, int] = {}
    for m in members.values():
        for k, v in m["terminations"].items():
            terminations[k] = terminations.get(k, 0) + v
    components = {
        c: _stat_block([m["components"][c]["mean"] for m in members.values()])
        for c in REWARD_COMPONENTS
    }
    fall = {
        k: _num(float(np.mean([m["fall_line"][k] for m in members.values()])), 4)
        if all(m["fall_line"][k] is not None for m in members.values())
        else None
        for k in next(iter(members.values()))["fall_line"]
    }
    return {
        "kind": "aggregate",
        "members": list(members),
        "return_mean": _num(ret_mean),
        "return_std": _num(ret_std),
        "return_ci95": [_num(lo), _num(hi)],
        "episodes": sum(m["episodes"] for m in members.values()),
        "components": components,
        "episode_length_mean": mean_of("episode_length_mean"),
        "turns_mean": mean_of("turns_mean"),
        "beta_extreme_abs_mean_deg": mean_of("beta_extreme_abs_mean_deg"),
        "beta_extreme_error_deg": mean_of("beta_extreme_error_deg"),
        "beta_extreme_abs_error_mean_deg": mean_of("beta_extreme_abs_error_mean_deg"),
        "asymmetry_deg": mean_of("asymmetry_deg"),
        "asymmetry_duration_s": mean_of("asymmetry_duration_s"),
        "speed_rmse": mean_of("speed_rmse"),
        "terminations": dict(sorted(terminations.items())),
        "fall_line": fall,
    }


def add_aggregates(policies: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """``policies`` plus a row ``GROUP (N seeds)`` after each group of >= 2 seeded models."""
    groups: dict[str, dict[str, dict[str, Any]]] = {}
    for name, entry in policies.items():
        group = group_of(name)
        if group is not None and entry["kind"] == "sb3":
            groups.setdefault(group, {})[name] = entry
    out: dict[str, dict[str, Any]] = {}
    for name, entry in policies.items():
        out[name] = entry
        group = group_of(name)
        members = groups.get(group or "", {})
        if len(members) >= 2 and name == list(members)[-1]:
            out[f"{group} ({len(members)} seeds)"] = aggregate(members)
    return out


# --------------------------------------------------------------------------- the comparison


@dataclass
class Comparison:
    """Everything one evaluation produced: the JSON document and the raw episodes."""

    document: dict[str, Any]
    episodes: dict[str, list[Episode]]
    """Per evaluated policy (not the aggregates), for the figures."""
    training_curves: dict[str, list[Path]] = field(default_factory=dict)
    """Per curve label: the evaluations.npz files of its runs (one per seed)."""


def evaluate(
    specs: Sequence[PolicySpec],
    cfg: EvalConfig,
    *,
    command: str | None = None,
    log: Callable[[str], None] | None = print,
) -> Comparison:
    """Evaluate ``specs`` on the episodes of ``cfg``; bad input raises a TrainingError."""
    check_config(cfg)
    check_policy_specs(specs)
    loaded = [load_policy(spec, cfg) for spec in specs]  # all errors before the first rollout
    entries: dict[str, dict[str, Any]] = {}
    episodes: dict[str, list[Episode]] = {}
    for policy in loaded:
        start = time.perf_counter()
        episodes[policy.name] = rollout(policy, cfg)
        entries[policy.name] = summarize(policy, episodes[policy.name])
        if log is not None:
            log(
                f"  {policy.name:<16} return {entries[policy.name]['return_mean']:9.2f}"
                f"   ({time.perf_counter() - start:.1f} s)"
            )
    env = make_env(cfg)
    corridor = getattr(getattr(env.unwrapped, "params", None), "corridor_half_width", None)
    env.close()
    document = {
        "policies": add_aggregates(entries),
        "seeds": cfg.seeds,
        "env_id": cfg.env_id,
        "env_kwargs": dict(cfg.env_kwargs),
        "max_episode_steps": cfg.max_steps or gym.spec(cfg.env_id).max_episode_steps,
        "reward_components": list(REWARD_COMPONENTS),
        "fall_line_deg": FALL_LINE_DEG,
        "corridor_half_width_m": corridor,
        "command": command,
    }
    return Comparison(document, episodes)


def _fmt(value: float | None, digits: int = 2) -> str:
    if value is None:
        return "–"
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and not text.strip("-0.") else text  # no "-0.0"


def _ci(pair: list[float | None], digits: int = 1) -> str:
    lo, hi = pair
    return "–" if lo is None or hi is None else f"[{lo:.{digits}f}, {hi:.{digits}f}]"


def _pm(mean: float | None, std: float | None, digits: int = 1) -> str:
    return _fmt(mean, digits) + ("" if std is None else f" ± {std:.{digits}f}")


def comparison_table(document: dict[str, Any]) -> str:
    """The main Markdown table (also printed by the command)."""
    lines = [
        "| policy | episodes | return (mean ± std) | 95 % CI | turns | mean abs β extreme [°] "
        "| error [°] | L−R abs β extreme [°] | L−R turn duration [s] | speed RMSE [m/s] "
        "| terminations |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for name, p in document["policies"].items():
        label = f"**{name}**" if p["kind"] == "aggregate" else name
        ends = ", ".join(f"{k} {v}" for k, v in p["terminations"].items())
        lines.append(
            f"| {label} | {p['episodes']} | {_pm(p['return_mean'], p['return_std'])} "
            f"| {_ci(p['return_ci95'])} | {_fmt(p['turns_mean'], 1)} "
            f"| {_fmt(p['beta_extreme_abs_mean_deg'], 1)} | {_fmt(p['beta_extreme_error_deg'], 1)} "
            f"| {_fmt(p['asymmetry_deg'], 1)} | {_fmt(p['asymmetry_duration_s'], 2)} "
            f"| {_fmt(p['speed_rmse'], 2)} | {ends} |"
        )
    return "\n".join(lines)


def components_table(document: dict[str, Any]) -> str:
    comps = document["reward_components"]
    lines = [
        "| policy | " + " | ".join(comps) + " |",
        "|---|" + "---:|" * len(comps),
    ]
    for name, p in document["policies"].items():
        cells = []
        for c in comps:
            block = p["components"][c]
            lo, hi = block["ci95"]
            half = None if lo is None or hi is None else (hi - lo) / 2
            cells.append(_fmt(block["mean"]) + ("" if half is None else f" ± {half:.2f}"))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fall_line_table(document: dict[str, Any]) -> str:
    lines = [
        "| policy | outside-ski load share | outside attack [°] | inside attack [°] "
        "| outside edge [°] | inside edge [°] | samples |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, p in document["policies"].items():
        f = p["fall_line"]
        lines.append(
            f"| {name} | {_fmt(f['outside_load'])} | {_fmt(f['outside_attack_deg'], 1)} "
            f"| {_fmt(f['inside_attack_deg'], 1)} | {_fmt(f['outside_edge_deg'], 1)} "
            f"| {_fmt(f['inside_edge_deg'], 1)} | {f.get('samples') or '–'} |"
        )
    return "\n".join(lines)


def learned_differences(document: dict[str, Any]) -> list[str]:
    """Sentences comparing each learned policy with the textbook (computed from the JSON)."""
    pols = document["policies"]
    ref = pols.get("textbook")
    learned = [n for n, p in pols.items() if p["kind"] in ("sb3", "aggregate")]
    if ref is None or not learned:
        return [
            "No learned policy was evaluated beside the textbook: train and collect models "
            "(`python -m training.collect --train ppo sac --seeds 0 1 2 --evaluate`) or pass "
            "`--model NAME=PATH`."
        ]
    out = []
    r = ref["fall_line"]
    quantities = (
        ("outside_load", "outside-ski load share", "", 0.03, 2),
        ("outside_attack_deg", "outside-ski attack", "°", 1.0, 1),
        ("inside_attack_deg", "inside-ski attack", "°", 1.0, 1),
        ("outside_edge_deg", "outside-ski edge", "°", 1.0, 1),
        ("inside_edge_deg", "inside-ski edge", "°", 1.0, 1),
    )
    for name in learned:
        p = pols[name]
        f = p["fall_line"]
        parts = []
        for key, label, unit, tol, digits in quantities:
            a, b = f.get(key), r.get(key)
            if a is None or b is None:
                continue
            word = "about the same" if abs(a - b) < tol else ("more" if a > b else "less")
            parts.append(f"{label} {a:.{digits}f}{unit} vs {b:.{digits}f}{unit} ({word})")
        ret = f"return {_fmt(p['return_mean'], 1)} vs {_fmt(ref['return_mean'], 1)}"
        turns = f"{_fmt(p['turns_mean'], 1)} vs {_fmt(ref['turns_mean'], 1)} turns"
        beta = (
            f"mean abs β extreme {_fmt(p['beta_extreme_abs_mean_deg'], 1)}° vs "
            f"{_fmt(ref['beta_extreme_abs_mean_deg'], 1)}°"
        )
        speed = f"speed RMSE {_fmt(p['speed_rmse'])} vs {_fmt(ref['speed_rmse'])} m/s"
        fall = "; ".join(parts) if parts else "never at the fall line"
        out.append(
            f"- **{name}** (vs textbook): {ret}; {turns}; {beta}; {speed}. "
            f"At the fall line: {fall}."
        )
    return out


def comparison_markdown(document: dict[str, Any], figures: Sequence[str] = ()) -> str:
    seeds = document["seeds"]
    env = document["env_id"] + (
        f" with {document['env_kwargs']}" if document["env_kwargs"] else " (default kwargs)"
    )
    parts = [
        "# Learned vs textbook control on WedgeTurn-v0",
        "",
        f"Generated by `{document['command']}`; do not edit by hand.",
        "",
        f"Every policy ran the same {len(seeds)} episodes of {env}, reset with seeds "
        f"{seeds[0]}..{seeds[-1]}, up to {document['max_episode_steps']} steps each; SB3 "
        "models act deterministically with their VecNormalize statistics frozen. Returns are "
        "undiscounted sums of the env reward; ± is the sample std over episodes and the CI the "
        "95 % t-interval of the mean. Rows in bold summarise several seeds of one algorithm: "
        "the mean, std and CI are taken across the per-seed means. β extremes are those of the "
        "completed turns (`info['turn_beta_extreme']`); the error is mean abs β extreme minus "
        "the target amplitude; L−R is left turns minus right turns. Speed RMSE is against the "
        "target speed over all steps.",
        "",
        comparison_table(document),
        "",
        "## Reward components",
        "",
        "Mean per episode ± half-width of the 95 % CI (sum over the episode of "
        "`info['reward_<component>']`).",
        "",
        components_table(document),
        "",
        "## What did the agents learn that the textbook doesn't do?",
        "",
        f"Mean controls where |β| < {document['fall_line_deg']:g}° (the fall line), over all "
        "steps of all episodes. In a left turn the right ski is the outside ski. Attack angles "
        "are magnitudes |γ|.",
        "",
        fall_line_table(document),
        "",
        *learned_differences(document),
    ]
    if figures:
        parts += ["", "## Figures", ""]
        parts += [f"- [`{f}`]({f})" for f in figures]
    return "\n".join(parts) + "\n"


def write_comparison(
    comparison: Comparison,
    results_dir: Path = DEFAULT_RESULTS_DIR,
    *,
    figures: bool = True,
    log: Callable[[str], None] | None = print,
) -> list[Path]:
    """Write comparison.json, comparison.md and (optionally) the figures, atomically."""
    results_dir = Path(results_dir)
    written: list[Path] = []
    figure_paths: list[Path] = []
    if figures:
        from training.figures import write_figures

        figure_paths = write_figures(comparison, results_dir / "figures")
    rel = [str(p.relative_to(results_dir)) for p in figure_paths]
    write_json(results_dir / "comparison.json", comparison.document)
    write_text(results_dir / "comparison.md", comparison_markdown(comparison.document, rel))
    written += [results_dir / "comparison.json", results_dir / "comparison.md", *figure_paths]
    if log is not None:
        for path in written:
            log(f"wrote {path}")
    return written


def training_curve_sources(specs: Sequence[PolicySpec]) -> dict[str, list[Path]]:
    """evaluations.npz of each model (beside it, or its run's eval/), grouped like the rows."""
    curves: dict[str, list[Path]] = {}
    for spec in specs:
        if spec.path is None:
            continue
        folder = spec.path if spec.path.is_dir() else spec.path.parent
        for candidate in (folder / "evaluations.npz", folder / "eval" / "evaluations.npz"):
            if candidate.is_file():
                curves.setdefault(group_of(spec.name) or spec.name, []).append(candidate)
                break
    return curves


# --------------------------------------------------------------------------- command line


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Evaluate the textbook policy, scripted baselines and saved SB3 models on the same "
            "fixed WedgeTurn-v0 episodes; write results/comparison.md, results/comparison.json "
            "and results/figures/*.png, and print the comparison table."
        ),
        epilog=(
            "Bad input (unknown policy, missing or corrupt model, a model for another "
            "observation or action space, bad env kwargs) exits with status 2 and a message "
            "naming the file and the problem. Nothing half-written is left in the results folder."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    add = parser.add_argument
    add(
        "--policies",
        nargs="*",
        default=list(BUILTIN_POLICIES),
        metavar="NAME",
        help=f"built-in policies to evaluate ({', '.join(BUILTIN_POLICIES)}); none: only models",
    )
    add(
        "--model",
        action="append",
        default=[],
        metavar="NAME=PATH",
        help="a saved SB3 model (zip or run directory) to evaluate as NAME; repeatable",
    )
    add(
        "--models-dir",
        type=Path,
        default=None,
        help=f"evaluate every DIR/NAME/model.zip as NAME; default: {DEFAULT_MODELS_DIR} if "
        "it exists",
    )
    add("--no-models-dir", action="store_true", help="do not evaluate the models directory")
    add("--episodes", type=int, default=DEFAULT_EPISODES, help="episodes per policy")
    add("--seed0", type=int, default=DEFAULT_SEED0, help="episode i is reset with seed SEED0 + i")
    add(
        "--max-steps",
        type=int,
        default=None,
        help="episode time limit in steps; default: the registration's (1500)",
    )
    add("--env", dest="env_id", default=DEFAULT_ENV_ID, help="Gymnasium env id")
    add(
        "--env-kwargs",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="gymnasium.make keyword arguments (Python literals) of the comparison env",
    )
    add(
        "--curves",
        nargs="+",
        type=Path,
        default=[],
        metavar="RUN_DIR",
        help="extra run directories whose eval/evaluations.npz go into the training-curve figure",
    )
    add("--results-dir", type=Path, default=DEFAULT_RESULTS_DIR, help="output folder")
    add("--no-figures", action="store_true", help="write the tables only")
    return parser


def specs_from_args(ns: argparse.Namespace) -> list[PolicySpec]:
    specs = [PolicySpec(name) for name in ns.policies]
    specs += parse_model_args(ns.model)
    if not ns.no_models_dir:
        if ns.models_dir is not None:
            specs += discover_models(ns.models_dir)
        elif DEFAULT_MODELS_DIR.is_dir():
            specs += discover_models(DEFAULT_MODELS_DIR)
    if not specs:
        raise EvaluationError("nothing to evaluate: give --policies NAME... or --model NAME=PATH")
    return specs


def curves_for(specs: Sequence[PolicySpec], run_dirs: Sequence[Path]) -> dict[str, list[Path]]:
    curves = training_curve_sources(specs)
    for run_dir in run_dirs:
        npz = run_dir / "eval" / "evaluations.npz"
        if not npz.is_file():
            npz = run_dir / "evaluations.npz"
        if not npz.is_file():
            raise EvaluationError(f"--curves {run_dir}: no eval/evaluations.npz in it")
        label = _run_label(run_dir)
        known = {p.resolve() for paths in curves.values() for p in paths}
        if npz.resolve() not in known:
            curves.setdefault(label, []).append(npz)
    return curves


def _run_label(run_dir: Path) -> str:
    """The algorithm of a run directory (from its config.yaml), else the folder name."""
    from training.train import _run_config_of

    try:
        config = _run_config_of(run_dir / "model.zip") or {}
    except ModelLoadError:
        config = {}
    return str((config.get("args") or {}).get("algo") or run_dir.name)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ns = build_parser().parse_args(argv)
    start = time.perf_counter()
    try:
        cfg = EvalConfig(
            env_id=ns.env_id,
            env_kwargs=parse_key_values(ns.env_kwargs, "--env-kwargs"),
            episodes=ns.episodes,
            seed0=ns.seed0,
            max_steps=ns.max_steps,
        )
        specs = specs_from_args(ns)
        curves = curves_for(specs, ns.curves)
        print(f"evaluating {len(specs)} policies on {cfg.episodes} episodes (seeds "
              f"{cfg.seeds[0]}..{cfg.seeds[-1]})")  # fmt: skip
        comparison = evaluate(
            specs, cfg, command=" ".join(["python -m training.evaluate", shlex.join(argv)]).strip()
        )
        comparison.training_curves = curves
        write_comparison(comparison, ns.results_dir, figures=not ns.no_figures)
    except TrainingError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    print()
    print(comparison_table(comparison.document))
    print(f"\nelapsed {time.perf_counter() - start:.1f} s")
    return 0


def cli() -> None:
    """Entry point of the `wedge-evaluate` console script."""
    sys.exit(main())


if __name__ == "__main__":
    cli()
