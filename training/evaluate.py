"""Compare policies on the same fixed episodes: built-in policies, the training runs and the
controllers you name.

    python -m wedge_env.training.evaluate --run ppo_s0=runs/a --run ppo_s1=runs/b --which best
    python -m wedge_env.training.evaluate --policy my_module:Controller --policy mine=my_module:act

or from Python, on the official protocol (the committed comparison's seeds 1000..1019)::

    from wedge_env.training.evaluate import score
    result = score(my_controller)  # returns, IQM [CI], P(> textbook), textbook-normalised IQM

Episodes are reset with seeds ``--seed0`` + i; built-in policies run on ``--env-id``, runs on their
config.yaml's env, all with ``--env-kwargs`` (JSON) on top.  Only runs named with ``--run`` are
loaded, and loading one executes code from its files (pickles); likewise only the modules
named with ``--policy`` are imported (importing runs their code).  A controller (``--policy
MODULE:ATTR``, or :func:`score`) is an object with SB3's ``predict(obs)`` (returning
``(action, state)`` or the action), a class (instantiated as ``cls(env)`` when its constructor
takes a required positional argument, the policy's scalar env, else as ``cls()``), or a plain
callable ``obs -> action``; see :class:`Controller` for how batches reach it.

Statistics (rliable): the IQM of the returns, 95 % bootstrap CI over the episodes; a row
"GROUP (N seeds)" pools the runs GROUP_sN, its CI resampling the seeds within each episode
(stratified); P(> reference) on the same episode.  Beside the return, the normalised score
per episode, (R − R_straight)/(R_fitted − R_straight) on the same env, task and seed (0: the
straight wedge, 1: the fitted textbook; both are rolled out where they are not among the
policies), and its IQM.  ``--grid`` runs the fixed evaluation grid of :mod:`wedge_env.grid`
(its tasks × seeds as reset options, one batched rollout per policy) instead of seeds.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import json
import math
import re
import warnings
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import gymnasium as gym
import numpy as np
import tyro

import wedge_env
from wedge_env import grid
from wedge_env.agents import BUILTIN, builtin_policy
from wedge_env.training.cli import (
    UserError,
    env_kwargs_arg,
    import_gym_packages,
    invoked,
    progress,
    run_cli,
)
from wedge_env.training.report import (
    fmt,
    markdown_table,
    rounded,
    seeded_numpy,
    writable_folder,
    write_json,
    write_text,
)

PROG = "python -m wedge_env.training.evaluate"
#: Step info kept per episode (SI, radians, NaN where absent); *_seen: what the policy acted on.
STEP_KEYS = ("x", "y", "speed_error", "load_left", "gamma_left", "gamma_right", "psi_left",
             "psi_right", "valid", "turn_radius", "turn_dx", "beta_seen",
             "direction_seen")  # fmt: skip


@dataclasses.dataclass
class Args:
    """Evaluate built-in policies and the runs named with --run on the same episodes, and write
    comparison.md, comparison.json and figures/ into --out. A run loads without unpickling
    anything, each file checked against its SHA256SUMS (--trust-pickle: old pickled runs, whose
    pickles run code). No folder is scanned."""

    policies: tuple[str, ...] = ("textbook", "fitted", "straight", "random")
    """built-in policies: textbook, fitted, straight, neutral, random, exploit:NAME; all: every one
    (the task audit: every exploit rule beside the textbooks)"""
    run: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """a run directory as NAME=PATH or PATH (named after its folder); GROUP_sN names are pooled"""
    policy: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """your controller as NAME=MODULE:ATTR or MODULE:ATTR (named after ATTR): an object with
    predict(obs), a class (cls(env) if it takes an argument, else cls()) or a callable
    obs -> action; the module is imported (its code runs): name only modules you trust"""
    gym_packages: tuple[str, ...] = ()
    """modules to import before making any env (rl-zoo3's convention), e.g. ones that register
    the env id you give"""
    which: Literal["final", "best"] = "final"
    """each run's final model or the best of its periodic evaluations"""
    trust_pickle: bool = False
    """load --run folders in the old pickle format or without SHA256SUMS (their pickles can
    run any code: runs you trust only); otherwise runs load without unpickling anything"""
    episodes: int = 20
    seed0: int = 1000
    """episode i is reset with seed seed0 + i"""
    grid: bool = False
    """run every policy over the fixed evaluation grid (wedge_env.grid: its tasks × seeds, set
    by reset options) instead of --episodes/--seed0"""
    env_id: str | None = None
    """env of every policy; None: the default task for the built-ins, its own env for a run"""
    env_kwargs: str = "{}"
    """JSON object of gymnasium.make keyword arguments, e.g. '{"slope_deg": [4, 12]}'"""
    reference: str | None = None
    """the policy (or group) that the probability of improvement compares with; None: textbook,
    where it is evaluated"""
    reps: int = 2000
    """bootstrap resamples of the CIs (a quarter of them for the probability of improvement)"""
    out: Path = Path("runs/evaluation")
    """output folder (relative to the working directory; runs/ is git-ignored); comparison.*
    and figures/ are replaced (the repo's committed comparison is regenerated with --out
    results)"""
    figures: bool = True
    default_task: bool = False
    """runs trained with a longer control interval (dt = k × the default, n_substeps = k) act
    every k steps of the default task, instead of running on their own env; a run's reward
    weights (training shaping) are dropped, so every policy scores the registered reward"""
    sweep_slopes: tuple[float, ...] = ()
    """slopes [°] at which every policy also runs --sweep-episodes episodes (generalisation)"""
    sweep_episodes: int = 5
    notes: Path | None = None
    """a Markdown file whose text comparison.md quotes under 'What the agents learned'"""
    progress: bool = True
    """progress bars on a terminal (never when stderr is not one)"""


def make_env(env_id: str, env_kwargs: dict[str, Any]) -> gym.Env:
    try:
        env = gym.make(env_id, **{**env_kwargs, "render_mode": None})
    except (gym.error.Error, TypeError, ValueError) as exc:
        raise UserError(f"cannot make {env_id} with {env_kwargs}: {exc}") from None
    if not isinstance(env.unwrapped, wedge_env.WedgeTurnEnv):
        raise UserError(f"{env_id} is not a WedgeTurn env")
    return env


@dataclasses.dataclass(frozen=True)
class Policy:
    """A policy of the comparison and the env it runs on."""

    name: str
    kind: Literal["builtin", "run", "custom"]
    agent: Any  # anything with SB3's ``predict``
    env_id: str
    env_kwargs: dict[str, Any]
    path: str | None = None  # a run's folder, or a controller's MODULE:ATTR

    @property
    def decision_interval(self) -> int:
        """Env steps per decision (a run acting on the default task, ``--default-task``, or
        trained with ``action_repeat``)."""
        return getattr(self.agent, "k", None) or getattr(self.agent, "action_repeat", 1)

    def row(self) -> dict[str, Any]:
        """Where the policy ran, as the comparison's row starts."""
        row = {"kind": self.kind, "env_id": self.env_id, "env_kwargs": self.env_kwargs}
        row |= {"path": self.path} if self.path is not None else {}
        k = self.decision_interval
        return row | ({"decision_interval": k} if k > 1 else {})


def builtin_policies(args: Args, kwargs: dict[str, Any]) -> list[Policy]:
    """The built-in policies that ``--policies`` names ("all": every one not named)."""
    policies = []
    others = [b for b in BUILTIN if b not in args.policies]
    env_id = args.env_id or wedge_env.ENV_ID
    for name in [n for p in args.policies for n in (others if p == "all" else [p])]:
        try:
            agent = builtin_policy(name, make_env(env_id, kwargs).unwrapped.params, args.seed0)
        except ValueError as exc:  # an unknown name, or controls the action space cannot express
            raise UserError(f"{name}: {exc}" if name in BUILTIN else str(exc)) from None
        policies.append(Policy(name, "builtin", agent, env_id, kwargs))
    return policies


def run_policy(text: str, args: Args, kwargs: dict[str, Any]) -> Policy:
    """The run that ``--run TEXT`` (NAME=PATH or PATH) names, on its own env (``--env-id``
    and ``--env-kwargs`` on top), or acting on the default task (``--default-task``)."""
    name, sep, path = text.partition("=")
    name, path = (name, path) if sep else (Path(text).name, text)
    if not re.fullmatch(r"[A-Za-z0-9][\w.-]*", name) or not Path(path, "config.yaml").is_file():
        raise UserError(f"--run {text}: give NAME=RUN_DIR, a run directory with config.yaml")
    from wedge_env.agents.run import DecisionInterval, load_run  # SB3 and torch: only now

    try:
        run = load_run(Path(path), which=args.which, trust_pickle=args.trust_pickle)
    except Exception as exc:  # a file the user named: any failure to load it is theirs
        raise UserError(f"--run {text}: {type(exc).__name__}: {exc}") from None
    agent, run_kwargs = run, run.env_kwargs
    env_id = args.env_id or run.env_id
    if args.default_task:
        try:
            agent, run_kwargs = DecisionInterval.for_default_task(run, env_id)
        except ValueError as exc:
            raise UserError(f"--run {text}: --default-task: {exc}") from None
    return Policy(name, "run", agent, env_id, {**run_kwargs, **kwargs}, path)


class Controller:
    """A user's controller as the SB3-style batched ``predict`` that :func:`rollout` calls.

    ``target`` is the user's ``predict`` (``sb3=True``: called with the keyword arguments
    ``state``, ``episode_start`` and ``deterministic`` that its signature accepts; it returns
    ``(action, state)`` or the action) or a plain callable ``obs -> action`` (``sb3=False``).
    Batches: a ``predict`` is first given the whole batch (N, n), SB3's convention; if that
    fails or does not return N actions of the action's shape, it and a plain callable get one
    observation (n,) at a time (each env keeping its own ``state``)."""

    def __init__(self, target: Any, action_shape: tuple[int, ...], sb3: bool) -> None:
        self.target, self.action_shape, self.sb3 = target, tuple(action_shape), sb3
        self.batched: bool | None = None if sb3 else False
        try:
            parameters = inspect.signature(target).parameters.values()
        except (TypeError, ValueError):  # a builtin without a signature: the observation only
            parameters = []
        self.accepts = {p.name for p in parameters} | (
            {"state", "episode_start", "deterministic"}
            if any(p.kind is p.VAR_KEYWORD for p in parameters)
            else set()
        )
        self.state: Any = None
        self.states: dict[int, Any] = {}

    def call(self, obs: np.ndarray, state: Any, start: Any) -> tuple[np.ndarray, Any]:
        if not self.sb3:
            return np.asarray(self.target(obs), dtype=np.float32), None
        given = {"state": state, "episode_start": start, "deterministic": True}
        out = self.target(obs, **{k: v for k, v in given.items() if k in self.accepts})
        action, state = out if isinstance(out, tuple) and len(out) == 2 else (out, None)
        return np.asarray(action, dtype=np.float32), state

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:  # fmt: skip
        obs = np.asarray(observation)
        batch, starts = np.atleast_2d(obs), episode_start
        if self.batched is None:  # decided on the first batch of two or more observations
            try:
                actions, state = self.call(batch, self.state, starts)
                whole = actions.shape == (len(batch), *self.action_shape)
            except Exception:  # a controller of one observation at a time
                whole = False
            if len(batch) > 1:
                self.batched = whole
            if whole:
                self.state = state
                return (actions[0] if obs.ndim == 1 else actions), None
        if self.batched:
            actions, self.state = self.call(batch, self.state, starts)
        else:
            rows = []
            for i, row in enumerate(batch):
                start = None if starts is None else np.asarray(starts)[i : i + 1]
                action, self.states[i] = self.call(row, self.states.get(i), start)
                rows.append(np.reshape(action, self.action_shape))
            actions = np.stack(rows)
        return (actions[0] if obs.ndim == 1 else actions), None


def controller(obj: Any, env: gym.Env) -> Controller:
    """The user's controller ``obj`` (an object with ``predict``, a class or a callable) for
    ``env``: a class is instantiated as ``cls(env)`` when its constructor takes a required
    positional argument, else as ``cls()``."""
    if isinstance(obj, type):
        try:
            takes = [p for p in inspect.signature(obj).parameters.values()
                     if p.default is p.empty
                     and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]  # fmt: skip
        except (TypeError, ValueError):
            takes = []
        obj = obj(env) if takes else obj()
    shape = env.action_space.shape or ()
    if callable(getattr(obj, "predict", None)):
        return Controller(obj.predict, shape, sb3=True)
    if callable(obj):
        return Controller(obj, shape, sb3=False)
    raise UserError(f"{obj!r} has no predict(obs) and is not callable")


def custom_policy(text: str, args: Args, kwargs: dict[str, Any]) -> Policy:
    """The controller that ``--policy TEXT`` (NAME=MODULE:ATTR or MODULE:ATTR) names, on
    ``--env-id`` (default: the default task) with ``--env-kwargs``; imports only MODULE."""
    name, sep, target = text.partition("=") if "=" in text else ("", "", text)
    module, colon, attr = target.partition(":")
    name = name if sep else attr.rpartition(".")[2]
    if not (colon and module and attr and re.fullmatch(r"[A-Za-z0-9][\w.-]*", name)):
        raise UserError(f"--policy {text}: give MODULE:ATTR or NAME=MODULE:ATTR")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except Exception as exc:  # the user's module: any failure to import it is theirs
        raise UserError(f"--policy {text}: {type(exc).__name__}: {exc}") from None
    env_id = args.env_id or wedge_env.ENV_ID
    try:
        agent = controller(obj, make_env(env_id, kwargs))
    except UserError as exc:
        raise UserError(f"--policy {text}: {exc}") from None
    except Exception as exc:  # the user's constructor
        raise UserError(f"--policy {text}: {type(exc).__name__}: {exc}") from None
    return Policy(name, "custom", agent, env_id, kwargs, target)


def load_policies(args: Args, kwargs: dict[str, Any]) -> list[Policy]:
    """Every policy with the env it runs on; every error comes before the first rollout."""
    policies = builtin_policies(args, kwargs) + [run_policy(t, args, kwargs) for t in args.run]
    policies += [custom_policy(t, args, kwargs) for t in args.policy]
    dry_step(policies, args.seed0)
    return policies


def dry_step(policies: list[Policy], seed: int) -> None:
    """Distinct names, and one action of each policy, so that a model or controller for other
    spaces fails before the first rollout."""
    if len({p.name for p in policies}) < len(policies) or not policies:
        raise UserError(f"give distinct policy names, got {[p.name for p in policies]}")
    for p in policies:
        env = make_env(p.env_id, p.env_kwargs)
        obs = env.reset(seed=seed)[0]
        try:
            action = np.asarray(p.agent.predict(obs[None])[0])
            if action.shape[1:] != env.action_space.shape:
                raise ValueError(f"its action has shape {action.shape[1:]}, not "
                                 f"{env.action_space.shape}")  # fmt: skip
        except Exception as exc:
            raise UserError(f"{p.name} cannot act in {p.env_id}: {exc}") from None


def rollout(agent: Any, env_id: str, kwargs: dict[str, Any], seeds: Sequence[int],
            options: dict[str, Any] | None = None) -> list[dict]:  # fmt: skip
    """One episode per seed, side by side on the native vector env (env i reset with
    ``seeds[i]`` and ``options``, whose arrays hold one value per env: the scalar env's
    episode of that seed and options), one batched ``predict`` per step.  A finished env
    keeps its last row in the batch, so a stateful policy's rows stay aligned."""
    n = len(seeds)
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    obs, seen = venv.reset(seed=list(seeds), options=options)
    target_speed = seen["target_speed"]
    eps = [{"seed": s, "return": 0.0, "slope": float(seen["slope"][i]),
            "amplitude": float(seen["target_amplitude"][i]),
            "target_speed": float(target_speed[i]),
            "turn_length": float(seen["target_turn_length"][i]), **{k: [] for k in STEP_KEYS}}
           for i, s in enumerate(seeds)]  # fmt: skip
    running, start = np.ones(n, dtype=bool), np.ones(n, dtype=bool)
    while running.any():
        actions = np.asarray(agent.predict(obs, episode_start=start, deterministic=True)[0])
        start[:] = False
        new_obs, reward, terminated, truncated, info = venv.step(actions)
        info |= {"speed_error": info["speed"] - target_speed, "_speed_error": info["_speed"],
                 "beta_seen": seen["beta"], "_beta_seen": seen["_beta"],
                 "direction_seen": seen["turn_direction"],
                 "_direction_seen": seen["_turn_direction"]}  # fmt: skip
        columns = {k: np.where(info["_" + k], info[k], math.nan) if k in info
                   else np.full(n, math.nan) for k in STEP_KEYS}  # fmt: skip
        ended = running & (terminated | truncated)
        for i in np.flatnonzero(running):
            eps[i]["return"] += float(reward[i])
            for k in STEP_KEYS:
                eps[i][k].append(float(columns[k][i]))
        for i in np.flatnonzero(ended):
            end = info["termination_reason"][i] if terminated[i] else "truncated"
            eps[i].update(end=end, turns=int(info["turns_completed"][i]))
        obs[running], running = new_obs[running], running & ~ended
        seen = info
    venv.close()
    for e in eps:
        e.update({k: np.asarray(v, dtype=float) for k, v in e.items() if isinstance(v, list)})
    return eps


def _percentile(values: np.ndarray, q: float = 50.0) -> float:
    present = values[~np.isnan(values)]  # NaN: a step without the quantity (R may be inf)
    return float(np.percentile(present, q)) if present.size else math.nan


def summarize(episodes: Sequence[dict]) -> dict[str, Any]:
    """The metrics of one policy, pooled over its episodes (and seeds, for a group)."""
    steps = {k: np.concatenate([e[k] for e in episodes]) for k in STEP_KEYS}
    returns = np.array([e["return"] for e in episodes])
    return {
        "episodes": len(episodes),
        "return_mean": float(returns.mean()),
        "return_std": float(returns.std(ddof=1)) if len(returns) > 1 else math.nan,
        "turns_mean": float(np.mean([e["turns"] for e in episodes])),
        "turn_dx_median": _percentile(steps["turn_dx"]),
        "speed_rmse": float(np.sqrt(np.mean(steps["speed_error"] ** 2))),
        "valid_share": float(np.mean(steps["valid"])),
        "radius_median": _percentile(steps["turn_radius"]),
        "radius_p5": _percentile(steps["turn_radius"], 5.0),
        "terminations": dict(sorted(Counter(e["end"] for e in episodes).items())),
    }


def interval_estimates(scores: dict[str, Any], metric: str, reps: int) -> dict[str, list[float]]:
    """[point, CI low, CI high] per entry: rliable's 95 % stratified-bootstrap interval, seeded
    per entry (an entry's interval does not depend on the others beside it).  ``metric``
    "iqm" takes (runs × tasks) return matrices; "poi" (X, Y) pairs, for P(X > Y)."""
    from rliable import library, metrics  # imports pandas and arch: only for the statistics

    fn = metrics.probability_of_improvement if metric == "poi" else metrics.aggregate_iqm
    out = {}
    for key, value in scores.items():
        with warnings.catch_warnings(), seeded_numpy(0):  # arch deprecates rliable's RandomState
            warnings.simplefilter("ignore", FutureWarning)
            point, ci = library.get_interval_estimates(
                {key: value}, lambda *x: np.array([fn(*x)]), reps=reps,
                random_state=np.random.RandomState(0),
            )  # fmt: skip
        out[key] = [float(np.ravel(point[key])[0]), *map(float, np.ravel(ci[key]))]
    return out


def compare(policies: list[Policy], args: Args) -> tuple[dict, dict[str, list[dict]]]:
    """Roll out every policy; the comparison document and the episodes of each row."""
    seeds, options = episode_plan(args)
    episodes, rows, groups = {}, {}, {}
    for p in policies:
        if p.kind == "run" and (match := re.fullmatch(r"(.+)_s\d+", p.name)):
            groups.setdefault(match[1], []).append(p.name)
    labels = {f"{g} ({len(m)} seeds)": m for g, m in groups.items() if len(m) > 1}
    reference = args.reference or "textbook"  # the default may be absent: then no P(> ...)
    if args.reference and reference not in [*(p.name for p in policies), *labels]:
        raise UserError(f"--reference {reference!r} is none of the policies or groups")
    bar = progress(policies, enabled=args.progress, desc="evaluate", unit="policy")
    for p in bar:
        bar.set_postfix_str(p.name)
        episodes[p.name] = rollout(p.agent, p.env_id, p.env_kwargs, seeds, options)
        rows[p.name] = p.row()
    for label, members in labels.items():
        rows[label] = {"kind": "group", "members": members}
        episodes[label] = [e for m in members for e in episodes[m]]
    scores = {}  # (runs × episodes) returns of each row
    for name, row in rows.items():
        row.update(summarize(episodes[name]), returns=[e["return"] for e in episodes[name]])
        scores[name] = np.reshape(row["returns"], (-1, len(seeds)))
    # One run: the bootstrap resamples its episodes; a group: its seeds within each episode.
    iqm = {n: s.reshape(-1, 1) if len(s) == 1 else s for n, s in scores.items()}
    for name, value in interval_estimates(iqm, "iqm", args.reps).items():
        rows[name]["iqm"] = value
    if (ref := scores.get(reference)) is not None:
        pairs = {n: (s, ref) for n, s in scores.items() if n != reference}
        single = {n: v for n, v in pairs.items() if len(v[0]) == 1}  # one run: no CI
        for name, value in interval_estimates(single, "poi", 1).items():
            rows[name]["p_improvement"] = [value[0], math.nan, math.nan]
        boot = {n: v for n, v in pairs.items() if n not in single}
        for name, value in interval_estimates(boot, "poi", max(args.reps // 4, 1)).items():
            rows[name]["p_improvement"] = value
    add_scores(policies, episodes, rows, (seeds, options), args.reps)
    doc = {"seeds": seeds, "which": args.which, "reference": reference, "policies": rows}
    if args.grid:
        doc["grid"] = [{"task": t.name, **t.options(), "seed": s} for t, s in grid.grid_episodes()]
    doc["task"] = task_of(vars(policies[0]))  # task_of reads name, env_id, env_kwargs
    return doc, episodes


def episode_plan(args: Args) -> tuple[list[int], dict[str, np.ndarray] | None]:
    """The seeds (and per-env reset options) of the comparison's episodes: the fixed grid
    (``--grid``, :mod:`wedge_env.grid`) or seeds ``seed0`` + i."""
    if args.grid:
        return grid.grid_reset()
    return [args.seed0 + i for i in range(args.episodes)], None


#: The normalised score's references: 0 for the straight wedge, 1 for the fitted textbook.
SCORE_ZERO, SCORE_ONE = "straight", "fitted"
#: Env kwargs that change only what a policy observes, not the task: the references of the
#: score ski without them (v2's observation, whose physical values are exact), so that every
#: row of one task and seed is scored against the same 0 and 1.
OBSERVATION_KWARGS = ("range_obs",)


def reference_kwargs(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``env_kwargs`` without :data:`OBSERVATION_KWARGS`: the references' env."""
    return {k: v for k, v in env_kwargs.items() if k not in OBSERVATION_KWARGS}


def reference_returns(p: Policy, policies: list[Policy], episodes: dict[str, list[dict]],
                      plan: tuple[list[int], Any]) -> dict[str, np.ndarray]:  # fmt: skip
    """The straight wedge's and the fitted textbook's returns on ``p``'s env (without its
    :data:`OBSERVATION_KWARGS`) and episodes: the built-in rows' where they ran on that env,
    else rolled out now; NaN where a reference cannot act there (the fitted textbook in
    ``action_mode="paper"``)."""
    out = {}
    kwargs = reference_kwargs(p.env_kwargs)
    for name in (SCORE_ZERO, SCORE_ONE):
        same = [q for q in policies if q.kind == "builtin" and q.name == name
                and (q.env_id, q.env_kwargs) == (p.env_id, kwargs)]  # fmt: skip
        if same:
            eps = episodes[same[0].name]
        else:
            params = make_env(p.env_id, kwargs).unwrapped.params
            try:
                agent = builtin_policy(name, params)
            except ValueError:
                return {n: np.full(len(plan[0]), math.nan) for n in (SCORE_ZERO, SCORE_ONE)}
            eps = rollout(agent, p.env_id, kwargs, *plan)
        out[name] = np.array([e["return"] for e in eps])
    return out


def add_scores(policies: list[Policy], episodes: dict[str, list[dict]], rows: dict[str, Any],
               plan: tuple[list[int], Any], reps: int) -> None:  # fmt: skip
    """Each row's normalised score per episode, ``scores``: (R − R_straight)/(R_fitted −
    R_straight) on the same env, task and seed (0: the straight wedge, 1: the fitted
    textbook), and its IQM with rliable's 95 % CI, ``score_iqm`` (a group: stratified over
    its seeds, as the return's)."""
    refs: dict[str, dict[str, np.ndarray]] = {}
    for p in policies:
        key = json.dumps([p.env_id, reference_kwargs(p.env_kwargs)], sort_keys=True, default=str)
        if key not in refs:
            refs[key] = reference_returns(p, policies, episodes, plan)
        zero, one = refs[key][SCORE_ZERO], refs[key][SCORE_ONE]
        returns = np.array(rows[p.name]["returns"])
        rows[p.name]["scores"] = ((returns - zero) / (one - zero)).tolist()
    matrices = {}
    for name, row in rows.items():
        if row["kind"] == "group":
            row["scores"] = [x for m in row["members"] for x in rows[m]["scores"]]
            matrices[name] = np.reshape(row["scores"], (len(row["members"]), -1))
        else:
            matrices[name] = np.reshape(row["scores"], (-1, 1))
    scored = {n: m for n, m in matrices.items() if np.isfinite(m).all()}
    for name in matrices:
        rows[name]["score_iqm"] = [math.nan] * 3
    for name, value in interval_estimates(scored, "iqm", reps).items():
        rows[name]["score_iqm"] = value


def task_of(policy: dict[str, Any]) -> dict[str, Any]:
    """The targets and validity limits of ``policy``'s env ([low, high]: drawn per episode)."""
    env = make_env(policy["env_id"], policy["env_kwargs"])
    p = env.unwrapped.params
    task = {"policy": policy["name"], "env_id": policy["env_id"], "dt": p.dt,
            "max_episode_steps": env.spec.max_episode_steps}  # fmt: skip
    deg = 180 / math.pi
    for name, scale in (("slope", deg), ("target_speed", 1.0), ("target_amplitude", deg),
                        ("target_turn_length", 1.0)):  # fmt: skip
        task[name] = (np.asarray(p.setting(name)) * scale).tolist()  # a value or [low, high]
    limits = {"max_reversed_slip": p.max_reversed_slip, "ski_length": p.ski_length}
    if p.rules.ski_yaw_validity:  # v2: each ski's own yaw, and the near-carving floor
        limits["min_cutting_mu"] = p.min_cutting_mu
    return task | limits


def sweep(policies: list[Policy], args: Args, rows: dict[str, Any]) -> dict[str, Any]:
    """Return and speed RMSE of every policy (and group) at each of ``args.sweep_slopes``."""
    seeds = [args.seed0 + i for i in range(args.sweep_episodes)]
    out: dict[str, Any] = {"slopes_deg": list(args.sweep_slopes), "seeds": seeds, "policies": {}}
    bar = progress(total=len(policies) * len(args.sweep_slopes), enabled=args.progress,
                   desc="slope sweep", unit="cell")  # fmt: skip
    for p in policies:
        cells = []
        for slope in args.sweep_slopes:
            bar.update()
            kwargs = {**p.env_kwargs, "slope_deg": float(slope)}
            s = summarize(rollout(p.agent, p.env_id, kwargs, seeds))
            cells.append({k: s[k] for k in ("return_mean", "speed_rmse", "valid_share")})
        out["policies"][p.name] = cells
    bar.close()
    for name, row in rows.items():  # a group: the mean over its seeds, and their range
        if row["kind"] == "group":
            members = [out["policies"][m] for m in row["members"]]
            out["policies"][name] = [
                {**{k: float(np.mean([m[i][k] for m in members])) for k in members[0][i]},
                 "return_range": [min(m[i]["return_mean"] for m in members),
                                  max(m[i]["return_mean"] for m in members)]}
                for i in range(len(args.sweep_slopes))
            ]  # fmt: skip
    return out


def learning_curve(path: str) -> dict[str, np.ndarray] | None:
    """A run's periodic evaluations (RUN/evaluations.npz: EvalCallback's format plus wall_s),
    checked against RUN/SHA256SUMS; None (with a line saying why) for a missing, unlisted,
    tampered or corrupt one."""
    import zipfile

    from wedge_env.agents.run import verify_files

    npz = Path(path, "evaluations.npz")
    try:  # no pickles: allow_pickle=False
        verify_files(path, [npz.name])
        with np.load(npz, allow_pickle=False) as data:
            steps, results = data["timesteps"], data["results"]
            curve = {"steps": steps, "returns": results.reshape(len(steps), -1).mean(axis=1)}
            for key in ("wall_s", "env_steps"):  # env_steps: jax_train's, in task steps
                if key in data:
                    curve[key] = data[key]
            return curve
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        print(f"{npz}: no learning curve ({' '.join(str(exc).split())})")
        return None


def time_to_beat(doc: dict[str, Any], targets: Sequence[str] = ("textbook", "fitted")) -> None:
    """Per run and target: the env steps and wall seconds of the first periodic evaluation whose
    mean return exceeds the target's mean return here; per group: median, min, max over its
    seeds (None where a seed never did)."""
    rows = doc["policies"]
    lines = {t: rows[t]["return_mean"] for t in targets if t in rows}
    for row in rows.values():
        if row["kind"] == "run" and (curve := learning_curve(row["path"])) is not None:
            per = {"steps": row.get("decision_interval", 1), "wall_s": 1}  # steps of the task
            env_steps = curve.pop("env_steps", None)  # jax_train's: counted per stage
            if env_steps is not None and np.isfinite(env_steps).all():
                curve["steps"], per["steps"] = env_steps, 1
            row["curve"] = {k: v.tolist() for k, v in curve.items()}
            beat = {}
            for target, level in lines.items():
                above = np.flatnonzero(curve["returns"] > level)
                first = int(above[0]) if above.size else None
                beat[target] = {k: None if first is None else float(curve[k][first]) * per[k]
                                for k in ("steps", "wall_s") if k in curve}  # fmt: skip
            row["time_to_beat"] = beat
    for row in rows.values():
        if row["kind"] == "group":
            members = [rows[m].get("time_to_beat") for m in row["members"]]
            if all(members):
                row["time_to_beat"] = {
                    t: {k: spread([m[t].get(k) for m in members]) for k in members[0][t]}
                    for t in lines
                }


def spread(values: list[float | None]) -> dict[str, Any]:
    done = [v for v in values if v is not None]
    stats = {"median": float(np.median(values)) if len(done) == len(values) else None}
    return {**stats, "min": min(done, default=None), "max": max(done, default=None),
            "beaten": f"{len(done)}/{len(values)}"}  # fmt: skip


def beat_table(doc: dict[str, Any]) -> str:
    rows = [(n, r["time_to_beat"]) for n, r in doc["policies"].items() if "time_to_beat" in r]
    if not rows:
        return ""

    def cell(v: Any) -> str:
        if isinstance(v, dict):
            if v["median"] is None and v["min"] is None:
                return f"never ({v['beaten']})"
            mid = "–" if v["median"] is None else fmt(round(v["median"]))
            return f"{mid} [{fmt(round(v['min']))}, {fmt(round(v['max']))}] ({v['beaten']})"
        return "never" if v is None else fmt(round(v))

    targets = list(rows[0][1])
    header = ["policy"] + [f"{w} to beat {t}" for t in targets for w in ("env steps", "wall s")]
    table = [[n] + [cell(b[t].get(k)) for t in targets for k in ("steps", "wall_s")]
             for n, b in rows]  # fmt: skip
    return (
        "\n## Time to beat the textbooks\n\nThe first periodic evaluation during training (5 "
        "deterministic episodes on the training run's evaluation seeds) whose mean return "
        "exceeds the target's mean return in the table above; env steps of the evaluated task "
        "(a run that acts every k steps counts k per decision); wall seconds from the start of "
        "training, evaluations included. Groups: median [min, max] over the seeds (beaten/all; "
        "no median unless every seed beat it).\n\n" + markdown_table(header, table)
    )


def sweep_table(doc: dict[str, Any]) -> str:
    if "sweep" not in doc:
        return ""
    sw = doc["sweep"]
    header = ["policy"] + [f"{fmt(s)}°" for s in sw["slopes_deg"]]
    ret = [[n] + [fmt(c["return_mean"]) for c in cells] for n, cells in sw["policies"].items()]
    rmse = [[n] + [fmt(c["speed_rmse"]) for c in cells] for n, cells in sw["policies"].items()]
    return (
        f"\n## Generalisation over the slope\n\nEvery policy at each slope (`slope_deg`), seeds "
        f"{sw['seeds'][0]}..{sw['seeds'][-1]}, other settings as above; groups: the mean over "
        f"the seeds. Mean return:\n\n{markdown_table(header, ret)}\nSpeed RMSE [m/s]:\n\n"
        f"{markdown_table(header, rmse)}"
    )


def task_line(t: dict[str, Any]) -> str:
    own_yaw = " (each ski's own yaw, v2)" if "min_cutting_mu" in t else ""
    cutting = (
        f", and its cutting braking μ_eff (Eq. 37) at least {fmt(t['min_cutting_mu'])}"
        if "min_cutting_mu" in t
        else ""
    )

    def show(v: Any, unit: str) -> str:
        return (
            f"{fmt(v[0])}–{fmt(v[1])}{unit} (drawn per episode)"
            if isinstance(v, list)
            else f"{fmt(v)}{unit}"
        )

    return (
        f"Task ({t['env_id']}, the env of {t['policy']}): slope {show(t['slope'], '°')}, target "
        f"speed V* {show(t['target_speed'], ' m/s')}, swing β* {show(t['target_amplitude'], '°')}, "
        f"turn size L* {show(t['target_turn_length'], ' m')} of x per turn; "
        f"{t['max_episode_steps']} steps of {fmt(t['dt'])} s. A step is valid when its reversed "
        f"side-slip share{own_yaw} is at most {fmt(t['max_reversed_slip'])} and its turn radius R "
        f"at least the ski length "
        f"{fmt(t['ski_length'])} m{cutting}. Built-ins: textbook is the paper's control "
        "functions (Eqs. 22–34, κ 1.67, A0 0.8), fitted the same with (γ_w, κ) fitted to the "
        "task; exploit:NAME are the scripted rules of agents/scripted.py that stand in for what "
        "an optimiser finds (tests/training/test_exploits.py: each scores below the textbook or "
        "skis well)."
    )


def markdown(doc: dict[str, Any]) -> str:
    ref = doc["reference"]
    header = ["policy", "return mean ± std", "IQM [95 % CI]", "score IQM [95 % CI]",
              f"P(> {ref})", "turns",
              "Δx/turn [m]", "speed RMSE [m/s]", "valid", "R [m]", "R p5 [m]",
              "episodes end"]  # fmt: skip
    rows, envs = [], []  # the comparison; where each policy ran
    for name, r in doc["policies"].items():
        poi = r.get("p_improvement", [math.nan] * 3)
        p_cell = fmt(poi[0]) + ("" if math.isnan(poi[1]) else f" [{fmt(poi[1])}, {fmt(poi[2])}]")
        rows.append([
            f"**{name}**" if r["kind"] == "group" else name,
            f"{fmt(r['return_mean'])} ± {fmt(r['return_std'])}",
            f"{fmt(r['iqm'][0])} [{fmt(r['iqm'][1])}, {fmt(r['iqm'][2])}]",
            f"{fmt(r['score_iqm'][0])} [{fmt(r['score_iqm'][1])}, {fmt(r['score_iqm'][2])}]",
            p_cell,
            r["turns_mean"], r["turn_dx_median"], r["speed_rmse"],
            "–" if math.isnan(r["valid_share"]) else f"{100 * r['valid_share']:.1f} %",
            r["radius_median"], r["radius_p5"],
            ", ".join(f"{k} {v}" for k, v in r["terminations"].items()),
        ])  # fmt: skip
        if r["kind"] != "group":
            every = (
                f" (acts every {r['decision_interval']} steps)" if "decision_interval" in r else ""
            )
            envs.append([name, r["env_id"], json.dumps(r["env_kwargs"]),
                         r.get("path", "built-in") + every])  # fmt: skip
    where = markdown_table(["policy", "env", "env kwargs", "source"], envs, "llll")
    return (
        f"# Policy comparison\n\nGenerated by `{doc['command']}`; do not edit by hand.\n\n"
        f"{task_line(doc['task'])}\n\n"
        f"{episodes_line(doc)}; runs: the {doc['which']} model, deterministic. IQM: 95 % "
        "bootstrap CI over the episodes, for a bold row (runs GROUP_sN) over the seeds within each "
        "episode (rliable). Score: the return normalised per episode, 0 for the straight wedge "
        "and 1 for the fitted textbook on the same task and seed. "
        f"P(> {ref}): the chance to beat {ref} on the same episode. Δx/turn, "
        "R (turn radius, Eq. 39): medians (R p5: its 5th percentile); valid: the share of valid "
        "steps.\n\n"
        f"{markdown_table(header, rows)}{beat_table(doc)}{sweep_table(doc)}"
        f"{doc.get('notes', '')}\n## Policies\n\n{where}"
    )


def episodes_line(doc: dict[str, Any]) -> str:
    seeds = doc["seeds"]
    if "grid" not in doc:
        return f"Seeds {seeds[0]}..{seeds[-1]}"
    tasks = list(dict.fromkeys(e["task"] for e in doc["grid"]))
    return (f"The evaluation grid (wedge_env.grid): {len(tasks)} tasks (slope/V*/L*: "
            f"{', '.join(tasks)}) × seeds {', '.join(map(str, sorted(set(seeds))))}")  # fmt: skip


def check(args: Args) -> tuple[dict[str, Any], str]:
    """Refuse bad arguments before any work (``demo`` calls it before training); returns the
    env kwargs and the notes' text."""
    kwargs = env_kwargs_arg(args.env_kwargs)
    import_gym_packages(args.gym_packages)
    for name, low in (("episodes", 1), ("reps", 1), ("sweep_episodes", 1), ("seed0", 0)):
        if getattr(args, name) < low:
            raise UserError(
                f"--{name.replace('_', '-')} must be >= {low}, got {getattr(args, name)}"
            )
    for folder in (args.out, args.out / "figures") if args.figures else (args.out,):
        writable_folder(folder, "--out")
    try:
        notes = "" if args.notes is None else args.notes.read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"--notes {args.notes}: {getattr(exc, 'strerror', None) or exc}") from None
    for slope in args.sweep_slopes:  # an impossible slope fails now, not after the rollouts
        make_env(args.env_id or wedge_env.ENV_ID, {**kwargs, "slope_deg": float(slope)}).close()
    return kwargs, notes


def main(args: Args, command: str | None = None) -> dict[str, Any]:
    """Evaluate, write the tables, then the figures; ``command`` is what the files name."""
    kwargs, notes = check(args)
    notes = notes and f"\n## What the agents learned\n\n{notes}\n"
    policies = load_policies(args, kwargs)
    doc, episodes = compare(policies, args)
    time_to_beat(doc)
    if args.sweep_slopes:
        doc["sweep"] = sweep(policies, args, doc["policies"])
    doc = {"command": command or f"wedge_env.training.evaluate.main({args!r})", **doc}
    if notes:
        doc["notes"] = notes
    written = [write_json(args.out / "comparison.json", rounded(doc)),
               write_text(args.out / "comparison.md", markdown(doc))]  # fmt: skip
    if args.figures:
        from wedge_env.training import figures  # matplotlib: only when figures are written

        written += figures.write_figures(doc, episodes, args.out / "figures")
    print("\n".join(f"wrote {path}" for path in written))
    print(summary(doc))
    return rounded(doc)


def summary(doc: dict[str, Any]) -> str:
    """The short table printed at the end: policy, mean return, IQM [95 % CI]."""
    rows = [[name, fmt(r["return_mean"]), f"{fmt(r['iqm'][0])} [{fmt(r['iqm'][1])}, "
             f"{fmt(r['iqm'][2])}]"] for name, r in doc["policies"].items()]  # fmt: skip
    return markdown_table(["policy", "mean return", "IQM [95 % CI]"], rows, "lrr")


#: The references that :func:`score` runs beside the controller
REFERENCES = ("textbook", "fitted", "straight", "random")
#: Task versions on which :func:`score`'s ``normalized`` is the per-episode score (IQM of
#: (R − R_straight)/(R_fitted − R_straight)); before them (IQM − random's)/(textbook's − random's).
EPISODE_SCORE_VERSIONS = ("v2",)


def score(policy: Any, *, name: str | None = None, episodes: int = 20, seed0: int = 1000,
          env_id: str | None = None, env_kwargs: dict[str, Any] | None = None,
          reps: int = 2000, progress: bool = False,
          grid: bool = False) -> dict[str, Any]:  # fmt: skip
    """Score a controller on the official protocol: the committed comparison's episodes
    (seeds ``seed0`` + i, i < ``episodes``; the default task unless ``env_id``/``env_kwargs``),
    or the fixed evaluation grid (``grid``, :mod:`wedge_env.grid`), beside the textbook, the
    fitted textbook, the straight wedge and random on the same episodes.

    ``policy`` is "MODULE:ATTR" (as ``--policy``), an object with ``predict(obs)``, a class
    (``cls(env)`` or ``cls()``) or a callable ``obs -> action`` (see :class:`Controller`).
    Returns ``name``, ``seeds``, ``returns`` (per episode), ``return_mean``, ``iqm`` and each
    reference's ``iqm`` ([point, 95 % CI low, high], rliable), ``p_improvement`` (P(> textbook)
    on the same episode, with its CI), ``scores`` (per episode: 0 the straight wedge, 1 the
    fitted textbook on the same task and seed) and ``score_iqm``, ``normalized`` and
    ``row`` (every metric of the comparison).  ``normalized`` is, on WedgeTurn-v2 and later
    (:data:`EPISODE_SCORE_VERSIONS`), the IQM of the per-episode scores (``score_iqm[0]``);
    on v1 and v0 it keeps its earlier definition, (IQM − random's) / (textbook's − random's):
    0 is random, 1 the textbook."""
    args = Args(policies=REFERENCES, episodes=episodes, seed0=seed0, env_id=env_id,
                env_kwargs=json.dumps(env_kwargs or {}), reps=reps, figures=False,
                progress=progress, grid=grid)  # fmt: skip
    kwargs = env_kwargs_arg(args.env_kwargs)
    for flag, value, low in (("episodes", episodes, 1), ("reps", reps, 1), ("seed0", seed0, 0)):
        if value < low:
            raise UserError(f"{flag} must be >= {low}, got {value}")
    mine = scored_policy(policy, name, args, kwargs)
    policies = [*builtin_policies(args, kwargs), mine]
    dry_step(policies, seed0)
    doc = compare(policies, args)[0]
    rows = doc["policies"]
    row, ref, low = rows[mine.name], rows["textbook"]["iqm"][0], rows["random"]["iqm"][0]
    version = make_env(mine.env_id, mine.env_kwargs).unwrapped.params.version
    per_episode = version in EPISODE_SCORE_VERSIONS
    return {
        "name": mine.name,
        "seeds": doc["seeds"],
        "returns": row["returns"],
        "return_mean": row["return_mean"],
        "iqm": row["iqm"],
        "p_improvement": row["p_improvement"],
        "scores": row["scores"],
        "score_iqm": row["score_iqm"],
        "normalized": row["score_iqm"][0] if per_episode else (row["iqm"][0] - low) / (ref - low),
        "references": {
            n: {k: rows[n][k] for k in ("return_mean", "iqm", "score_iqm")} for n in REFERENCES
        },
        "row": row,
    }


def scored_policy(policy: Any, name: str | None, args: Args, kwargs: dict[str, Any]) -> Policy:
    """The controller that :func:`score` scores, as a comparison's policy."""
    if isinstance(policy, str):
        return custom_policy(policy if name is None else f"{name}={policy}", args, kwargs)
    env_id = args.env_id or wedge_env.ENV_ID
    label = name or getattr(policy, "__name__", type(policy).__name__)
    agent = controller(policy, make_env(env_id, kwargs))
    source = getattr(policy, "__qualname__", type(policy).__qualname__)
    source = f"{getattr(policy, '__module__', type(policy).__module__)}:{source}"
    return Policy(label, "custom", agent, env_id, kwargs, source)


def cli() -> None:
    run_cli(lambda a: main(a, command=invoked(PROG)), Args, PROG)


if __name__ == "__main__":
    cli()
