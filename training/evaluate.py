"""Compare policies on the same fixed episodes: built-in policies and the training runs you name.

    python -m wedge_env.training.evaluate --run ppo_s0=runs/a --run ppo_s1=runs/b --which best

Episodes are reset with seeds ``--seed0`` + i; built-in policies run on ``--env-id``, runs on their
config.yaml's env, all with ``--env-kwargs`` (JSON) on top.  Only runs named with ``--run`` are
loaded, and loading one executes code from its files (pickles).  Statistics (rliable): the IQM of
the returns, 95 % bootstrap CI over the episodes; a row "GROUP (N seeds)" pools the runs GROUP_sN,
its CI resampling the seeds within each episode (stratified); P(> reference) on the same episode.
"""

from __future__ import annotations

import dataclasses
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
from wedge_env.agents import BUILTIN, builtin_policy
from wedge_env.training.cli import UserError, env_kwargs_arg, invoked, run_cli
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
    comparison.md, comparison.json and figures/ into --out. A run's files are pickles: loading
    one executes code from them, so name only runs you trust. No folder is scanned."""

    policies: tuple[str, ...] = ("textbook", "fitted", "straight", "random")
    """built-in policies: textbook, fitted, straight, neutral, random, exploit:NAME; all: every one
    (the task audit: every exploit rule beside the textbooks)"""
    run: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """a run directory as NAME=PATH or PATH (named after its folder); GROUP_sN names are pooled"""
    which: Literal["final", "best"] = "final"
    """each run's final model or the best of its periodic evaluations"""
    trust_pickle: bool = False
    """load --run folders in the old pickle format or without SHA256SUMS (their pickles can
    run any code: runs you trust only); otherwise runs load without unpickling anything"""
    episodes: int = 20
    seed0: int = 1000
    """episode i is reset with seed seed0 + i"""
    env_id: str | None = None
    """env of every policy; None: the default task for the built-ins, its own env for a run"""
    env_kwargs: str = "{}"
    """JSON object of gymnasium.make keyword arguments, e.g. '{"slope_deg": [4, 12]}'"""
    reference: str | None = None
    """the policy (or group) that the probability of improvement compares with; None: textbook,
    where it is evaluated"""
    reps: int = 2000
    """bootstrap resamples of the CIs (a quarter of them for the probability of improvement)"""
    out: Path = Path("evaluation")
    """output folder (relative to the working directory); comparison.* and figures/ are replaced
    (the repo's committed comparison is regenerated with --out results)"""
    figures: bool = True
    default_task: bool = False
    """runs trained with a longer control interval (dt = k × the default, n_substeps = k) act
    every k steps of the default task, instead of running on their own env"""
    sweep_slopes: tuple[float, ...] = ()
    """slopes [°] at which every policy also runs --sweep-episodes episodes (generalisation)"""
    sweep_episodes: int = 5
    notes: Path | None = None
    """a Markdown file whose text comparison.md quotes under 'What the agents learned'"""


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
    kind: Literal["builtin", "run"]
    agent: Any  # anything with SB3's ``predict``
    env_id: str
    env_kwargs: dict[str, Any]
    path: str | None = None  # a run's folder

    @property
    def decision_interval(self) -> int:
        """Env steps per decision (a run acting on the default task, ``--default-task``)."""
        return getattr(self.agent, "k", 1)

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
    if args.default_task:
        try:
            agent, run_kwargs = DecisionInterval.for_default_task(run)
        except ValueError as exc:
            raise UserError(f"--run {text}: --default-task: {exc}") from None
    env_id = args.env_id or run.env_id
    return Policy(name, "run", agent, env_id, {**run_kwargs, **kwargs}, path)


def load_policies(args: Args, kwargs: dict[str, Any]) -> list[Policy]:
    """Every policy with the env it runs on; every error comes before the first rollout."""
    policies = builtin_policies(args, kwargs) + [run_policy(t, args, kwargs) for t in args.run]
    if len({p.name for p in policies}) < len(policies) or not policies:
        raise UserError(f"give distinct policy names, got {[p.name for p in policies]}")
    for p in policies:  # one dry step, so that a model for other spaces fails here
        obs = make_env(p.env_id, p.env_kwargs).reset(seed=args.seed0)[0]
        try:
            p.agent.predict(obs[None])
        except Exception as exc:
            raise UserError(f"{p.name} cannot act in {p.env_id}: {exc}") from None
    return policies


def rollout(agent: Any, env_id: str, kwargs: dict[str, Any], seeds: Sequence[int]) -> list[dict]:
    """One episode per seed, side by side on the native vector env (env i reset with
    ``seeds[i]``: the scalar env's episode of that seed), one batched ``predict`` per step.
    A finished env keeps its last row in the batch, so a stateful policy's rows stay aligned."""
    n = len(seeds)
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    obs, seen = venv.reset(seed=list(seeds))
    target_speed = seen["target_speed"]
    eps = [{"seed": s, "return": 0.0, "slope": float(seen["slope"][i]),
            "amplitude": float(seen["target_amplitude"][i]), **{k: [] for k in STEP_KEYS}}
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
    """[point, CI low, CI high] per entry: rliable's 95 % stratified-bootstrap interval, seeded.
    ``metric`` "iqm" takes (runs × tasks) return matrices; "poi" (X, Y) pairs, for P(X > Y)."""
    from rliable import library, metrics  # imports pandas and arch: only for the statistics

    fn = metrics.probability_of_improvement if metric == "poi" else metrics.aggregate_iqm
    with warnings.catch_warnings(), seeded_numpy(0):  # arch deprecates rliable's RandomState
        warnings.simplefilter("ignore", FutureWarning)
        point, ci = library.get_interval_estimates(
            scores, lambda *x: np.array([fn(*x)]), reps=reps, random_state=np.random.RandomState(0)
        )
    return {k: [float(np.ravel(point[k])[0]), *map(float, np.ravel(ci[k]))] for k in scores}


def compare(policies: list[Policy], args: Args) -> tuple[dict, dict[str, list[dict]]]:
    """Roll out every policy; the comparison document and the episodes of each row."""
    seeds = [args.seed0 + i for i in range(args.episodes)]
    episodes, rows, groups = {}, {}, {}
    for p in policies:
        if p.kind == "run" and (match := re.fullmatch(r"(.+)_s\d+", p.name)):
            groups.setdefault(match[1], []).append(p.name)
    labels = {f"{g} ({len(m)} seeds)": m for g, m in groups.items() if len(m) > 1}
    reference = args.reference or "textbook"  # the default may be absent: then no P(> ...)
    if args.reference and reference not in [*(p.name for p in policies), *labels]:
        raise UserError(f"--reference {reference!r} is none of the policies or groups")
    for p in policies:
        episodes[p.name] = rollout(p.agent, p.env_id, p.env_kwargs, seeds)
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
    doc = {"seeds": seeds, "which": args.which, "reference": reference, "policies": rows}
    doc["task"] = task_of(vars(policies[0]))  # task_of reads name, env_id, env_kwargs
    return doc, episodes


def task_of(policy: dict[str, Any]) -> dict[str, Any]:
    """The targets and validity limits of ``policy``'s env ([low, high]: drawn per episode)."""
    env = make_env(policy["env_id"], policy["env_kwargs"])
    p, ranges = env.unwrapped.params, {n: [lo, hi] for n, lo, hi in env.unwrapped.params.randomize}
    task = {"policy": policy["name"], "env_id": policy["env_id"], "dt": p.dt,
            "max_episode_steps": env.spec.max_episode_steps}  # fmt: skip
    deg = 180 / math.pi
    for name, scale in (("slope", deg), ("target_speed", 1.0), ("target_amplitude", deg),
                        ("target_turn_length", 1.0)):  # fmt: skip
        task[name] = (
            [v * scale for v in ranges[name]] if name in ranges else getattr(p, name) * scale
        )
    return task | {"max_reversed_slip": p.max_reversed_slip, "ski_length": p.ski_length}


def sweep(policies: list[Policy], args: Args, rows: dict[str, Any]) -> dict[str, Any]:
    """Return and speed RMSE of every policy (and group) at each of ``args.sweep_slopes``."""
    seeds = [args.seed0 + i for i in range(args.sweep_episodes)]
    out: dict[str, Any] = {"slopes_deg": list(args.sweep_slopes), "seeds": seeds, "policies": {}}
    for p in policies:
        cells = []
        for slope in args.sweep_slopes:
            kwargs = {**p.env_kwargs, "slope_deg": float(slope)}
            s = summarize(rollout(p.agent, p.env_id, kwargs, seeds))
            cells.append({k: s[k] for k in ("return_mean", "speed_rmse", "valid_share")})
        out["policies"][p.name] = cells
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
    """A run's periodic evaluations (RUN/evaluations.npz: EvalCallback's format plus wall_s)."""
    npz = Path(path, "evaluations.npz")
    try:  # no pickles: allow_pickle=False
        with np.load(npz, allow_pickle=False) as data:
            steps, results = data["timesteps"], data["results"]
            curve = {"steps": steps, "returns": results.reshape(len(steps), -1).mean(axis=1)}
            if "wall_s" in data:
                curve["wall_s"] = data["wall_s"]
            return curve
    except (OSError, ValueError, KeyError) as exc:
        print(f"{npz}: no learning curve ({exc})")
        return None


def time_to_beat(doc: dict[str, Any], targets: Sequence[str] = ("textbook", "fitted")) -> None:
    """Per run and target: the env steps and wall seconds of the first periodic evaluation whose
    mean return exceeds the target's mean return here; per group: median, min, max over its
    seeds (None where a seed never did)."""
    rows = doc["policies"]
    lines = {t: rows[t]["return_mean"] for t in targets if t in rows}
    for row in rows.values():
        if row["kind"] == "run" and (curve := learning_curve(row["path"])) is not None:
            row["curve"] = {k: v.tolist() for k, v in curve.items()}
            beat = {}
            per = {"steps": row.get("decision_interval", 1), "wall_s": 1}  # steps of the task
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
        f"side-slip share is at most {fmt(t['max_reversed_slip'])} and its turn radius R at least "
        f"the ski length "
        f"{fmt(t['ski_length'])} m. Built-ins: textbook is the paper's control functions (Eqs. "
        "22–34, κ 1.67, A0 0.8), fitted the same with (γ_w, κ) fitted to the task; exploit:NAME "
        "are the scripted rules of agents/scripted.py that stand in for what an optimiser finds "
        "(tests/training/test_exploits.py: each scores below the textbook or skis well)."
    )


def markdown(doc: dict[str, Any]) -> str:
    ref, seeds = doc["reference"], doc["seeds"]
    header = ["policy", "return mean ± std", "IQM [95 % CI]", f"P(> {ref})", "turns",
              "Δx/turn [m]", "speed RMSE [m/s]", "valid", "R [m]", "R p5 [m]",
              "episodes end"]  # fmt: skip
    rows, envs = [], []  # the comparison; where each policy ran
    for name, r in doc["policies"].items():
        poi = r.get("p_improvement", [math.nan] * 3)
        p_cell = fmt(poi[0]) + ("" if math.isnan(poi[1]) else f" [{fmt(poi[1])}, {fmt(poi[2])}]")
        rows.append([
            f"**{name}**" if r["kind"] == "group" else name,
            f"{fmt(r['return_mean'])} ± {fmt(r['return_std'])}",
            f"{fmt(r['iqm'][0])} [{fmt(r['iqm'][1])}, {fmt(r['iqm'][2])}]", p_cell,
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
        f"Seeds {seeds[0]}..{seeds[-1]}; runs: the {doc['which']} model, deterministic. IQM: 95 % "
        "bootstrap CI over the episodes, for a bold row (runs GROUP_sN) over the seeds within each "
        f"episode (rliable). P(> {ref}): the chance to beat {ref} on the same episode. Δx/turn, "
        "R (turn radius, Eq. 39): medians (R p5: its 5th percentile); valid: the share of valid "
        "steps.\n\n"
        f"{markdown_table(header, rows)}{beat_table(doc)}{sweep_table(doc)}"
        f"{doc.get('notes', '')}\n## Policies\n\n{where}"
    )


def check(args: Args) -> tuple[dict[str, Any], str]:
    """Refuse bad arguments before any work (``demo`` calls it before training); returns the
    env kwargs and the notes' text."""
    kwargs = env_kwargs_arg(args.env_kwargs)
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
    return rounded(doc)


def cli() -> None:
    run_cli(lambda a: main(a, command=invoked(PROG)), Args, PROG)


if __name__ == "__main__":
    cli()
