"""The task audit: every rule's return, validity and geometry, and the ceiling measured by a
black-box search (``make audit``).

    python -m wedge_env.training.audit                      # search, then the table
    python -m wedge_env.training.audit --no-search          # the table from the committed best

1. **Search.**  For each task of :data:`TASKS` and each rule family of
   :data:`wedge_env.agents.families.FAMILIES`, CMA-ES (Optuna's ``CmaEsSampler``, backed by
   ``cmaes``) maximises the mean return over the search seeds 0..``search_seeds``−1.  A whole
   generation (every family's population × the seeds) runs side by side in one native vector
   env, with one batched ``predict`` per family and step.  The parameters live in the unit cube.
   Value = start + (u − ½)(high − low), clipped to the family's range.  CMA-ES starts at u = ½
   with σ = 1/6.  The start is each parameter's :class:`~wedge_env.agents.families.Range`
   start, except the free textbook's (γ_w, κ): they start at the fitted textbook's fit for
   the task (:mod:`wedge_env.fit`).  The tasks and families of a version search side by side
   in the same vector env (each row's task a reset option).
   The best trial per family and task is written to ``agents/best_known.json``.
2. **Table.**  Every rule runs on the held-out seeds 1000..1019 at the paper's task: the
   built-in policies, the exploit rules of :data:`~wedge_env.agents.scripted.EXPLOITS`, the
   env tests' rules (:data:`~wedge_env.agents.scripted.TEST_RULES`) and each family's best.
   Each family's best is also scored at the other tasks, beside the fitted textbook.
   Columns: return; valid share by the v1 measure (the path's turning rate ω = dβ/dt) and by
   the v2 measure (each ski's own yaw, on task versions that report it); geometry share
   (v1: steps with Ψ^(l) + Ψ^(r) < γ_w = γ^(r) − γ^(l), the ski tips crossing, Section 3,
   Eq. 29; v2: the share of steps whose edges the env projected); turn size Δx; and what the
   rule does (outside-ski load share, wedge, mean cos β, turn amplitude).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, NamedTuple

import gymnasium as gym
import numpy as np

from wedge_env.agents import BUILTIN, builtin_policy
from wedge_env.agents.families import BEST_KNOWN_FILE, FAMILIES, family_policy, task_key
from wedge_env.agents.run import superseded_ids_allowed
from wedge_env.agents.scripted import TEST_RULES, RulePolicy
from wedge_env.grid import AUDIT_TASKS
from wedge_env.params import TURN_END_FRACTION
from wedge_env.training.cli import invoked, progress, run_cli
from wedge_env.training.report import (
    fmt,
    markdown_table,
    rounded,
    writable_folder,
    write_json,
    write_text,
)

COMMAND = "python -m wedge_env.training.audit"
#: Where the search writes its best parameters (package data of wedge_env.agents).
BEST_KNOWN_PATH = Path(__file__).resolve().parent.parent / "agents" / BEST_KNOWN_FILE
#: The held-out seeds of the table (the committed comparison's, never searched on).
EVAL_SEED0 = 1000


class Task(NamedTuple):
    """A task of the audit: slope α [°], target speed V* [m/s], target turn length L* [m]."""

    slope_deg: float
    target_speed: float
    target_turn_length: float

    @property
    def kwargs(self) -> dict[str, float]:
        return dict(self._asdict())

    @property
    def key(self) -> str:
        return task_key(*self)


#: The paper's task and two corners of the evaluation grid (:data:`wedge_env.grid.AUDIT_TASKS`:
#: the gentle slow one and the steep fast one).
TASKS: dict[str, Task] = dict(
    zip(("paper", "gentle", "steep"), (Task(*dataclasses.astuple(t)) for t in AUDIT_TASKS),
        strict=True)
)  # fmt: skip


@dataclasses.dataclass
class Args:
    """Search the rule families for the best-known return and tabulate every rule."""

    out: Path = Path("results/audit")
    """output folder for audit.md / audit.json"""
    versions: tuple[str, ...] = ("v1", "v2")
    """task versions (WedgeTurn-<version>) to search and tabulate"""
    families: tuple[str, ...] = tuple(FAMILIES)
    """rule families to search"""
    tasks: tuple[str, ...] = tuple(TASKS)
    """tasks (names of TASKS) to search"""
    search: bool = True
    """run the search (--no-search: tabulate the committed parameters)"""
    generations: int = 8
    """CMA-ES generations per family and task (each run continues from the committed best)"""
    popsize: int = 9
    """CMA-ES population size"""
    search_seeds: int = 2
    """episodes (seeds 0..N-1) per candidate"""
    eval_seeds: int = 20
    """held-out episodes (seeds 1000..) per rule in the table"""
    seed: int = 0
    """seed of the CMA-ES sampler"""
    start: Literal["committed", "default"] = "committed"
    """where each search starts: the committed best of its family, task and version (where
    there is one), or the family's default start (the module docstring)"""
    table: bool = True
    """tabulate every rule after the search (--no-table: search only)"""
    best_known: Path = BEST_KNOWN_PATH
    """where the search writes (and the table reads) the best parameters"""
    render: bool = False
    """only rewrite audit.md from --out's audit.json (no rollouts)"""
    progress_bar: bool = True
    """show a progress bar (on a terminal)"""


# -- rolling out groups of rows in one vector env ------------------------------------------------
class Group(NamedTuple):
    """Rows of a batch: a policy (batched ``predict``), the seed of each of its rows, and the
    task they ski (None: the env's own)."""

    policy: Any
    seeds: Sequence[int]
    task: Task | None = None


def _reset_options(groups: Sequence[Group]) -> dict[str, np.ndarray] | None:
    """Per-env reset options of groups on different tasks (None where none names one)."""
    if all(g.task is None for g in groups):
        return None
    tasks = [g.task or TASKS["paper"] for g in groups for _ in g.seeds]
    return {k: np.array([t.kwargs[k] for t in tasks]) for k in Task._fields}


def _step_metrics(info: dict[str, Any], params: Any) -> dict[str, np.ndarray]:
    """Per-env values of the table's step metrics (NaN where the version lacks one)."""
    n = len(info["speed"])
    wedge = info["gamma_right"] - info["gamma_left"]  # γ_w of Eq. 22
    if "geometry_projected" in info:  # v2: the env projected the edges onto the geometry
        geometry = np.asarray(info["geometry_projected"], dtype=float)
    else:  # Ψ^(l) + Ψ^(r) < γ_w: the ski tips would cross (Section 3, Eq. 29)
        geometry = (info["psi_left"] + info["psi_right"] < wedge - 1e-9).astype(float)
    if "reversed_slip_path" in info:  # v2 reports both measures
        valid_v1 = (info["turn_radius"] >= params.ski_length) & (
            info["reversed_slip_path"] <= params.max_reversed_slip
        )
        valid_v2 = np.asarray(info["valid"], dtype=float)
    else:
        valid_v1, valid_v2 = info["valid"], np.full(n, math.nan)
    outside = np.where(info["turn_direction"] > 0.0, info["load_right"], info["load_left"])
    return {
        "valid_v1": np.asarray(valid_v1, dtype=float),
        "valid_v2": valid_v2,
        "geometry": geometry,
        "outside_load": outside,
        "wedge_deg": np.degrees(wedge),
        "cos_beta": np.cos(info["beta"]),
    }


class _Record:
    """Per-env sums of the step metrics and the completed turns, over the running steps."""

    def __init__(self, n: int) -> None:
        self.steps = np.zeros(n)
        self.sums: dict[str, np.ndarray] = {}
        self.turns: list[list[tuple[float, float]]] = [[] for _ in range(n)]
        self.ends: list[str] = [""] * n

    def add(self, info: dict[str, Any], running: np.ndarray, params: Any) -> None:
        self.steps += running
        for k, v in _step_metrics(info, params).items():
            self.sums[k] = self.sums.get(k, 0.0) + np.where(running, v, 0.0)
        for i in np.flatnonzero(running & info.get("_turn_dx", np.zeros_like(running))):
            self.turns[i].append((float(info["turn_dx"][i]), abs(info["turn_beta_extreme"][i])))


def run_groups(
    env_id: str, groups: Sequence[Group], kwargs: dict[str, Any] | None = None, record: bool = False
) -> tuple[np.ndarray, _Record | None]:
    """One episode per row, every group's rows side by side in one native vector env
    ``gym.make_vec(env_id, **kwargs)``, each group on its task (a reset option): the returns
    (rows in group order) and, with ``record``, the step metrics.  A finished row keeps
    stepping (its reward no longer counts)."""
    seeds = [s for g in groups for s in g.seeds]
    n = len(seeds)
    mode = "vector_entry_point"
    with superseded_ids_allowed():  # the audit runs the superseded versions on purpose
        venv = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, **(kwargs or {}))
    params = venv.unwrapped.params
    obs, _ = venv.reset(seed=seeds, options=_reset_options(groups))
    bounds = np.cumsum([0, *(len(g.seeds) for g in groups)])
    returns, running = np.zeros(n), np.ones(n, dtype=bool)
    start = np.ones(n, dtype=bool)
    rec = _Record(n) if record else None
    actions = np.zeros((n, venv.single_action_space.shape[0]), dtype=np.float32)
    while running.any():
        for g, lo, hi in zip(groups, bounds[:-1], bounds[1:], strict=True):
            actions[lo:hi] = g.policy.predict(obs[lo:hi], episode_start=start[lo:hi])[0]
        start[:] = False
        obs, reward, terminated, truncated, info = venv.step(actions)
        returns += np.where(running, reward, 0.0)
        if rec is not None:
            rec.add(info, running, params)
            for i in np.flatnonzero(running & (terminated | truncated)):
                rec.ends[i] = str(info["termination_reason"][i]) if terminated[i] else "truncated"
        running &= ~(terminated | truncated)
    venv.close()
    return returns, rec


# -- the search ---------------------------------------------------------------------------------
def start_point(family: str, task: Task) -> dict[str, float]:
    """Where the search of ``family`` starts at ``task`` (the module docstring)."""
    start = {k: r.start for k, r in FAMILIES[family].items()}
    if family == "free_textbook":
        from wedge_env.agents.fitted import FittedTextbookPolicy  # scipy: on first use
        from wedge_env.task import TaskParams

        p = TaskParams(version="v1", **_si(task))
        fit = FittedTextbookPolicy(p).fit(p.slope, p.target_amplitude, *task[1:])
        start |= {"wedge_deg": fit.gamma_w_deg, "kappa": fit.kappa}
    return start


def _si(task: Task) -> dict[str, float]:
    return {"slope": math.radians(task.slope_deg), "target_speed": task.target_speed,
            "target_turn_length": task.target_turn_length}  # fmt: skip


def decode(family: str, start: dict[str, float], u: np.ndarray) -> dict[str, np.ndarray]:
    """Parameter arrays (one value per row of ``u``, shape (P, k)) of unit-cube points."""
    out = {}
    for j, (name, r) in enumerate(FAMILIES[family].items()):
        out[name] = np.clip(start[name] + (u[:, j] - 0.5) * (r.high - r.low), r.low, r.high)
    return out


class _Search:
    """One Optuna CMA-ES study per family at one task."""

    def __init__(self, family: str, task: Task, args: Args, committed: dict | None = None) -> None:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.family, self.task, self.names = family, task, list(FAMILIES[family])
        self.start = start_point(family, task) if committed is None else committed["params"]
        self.previous = committed
        sampler = optuna.samplers.CmaEsSampler(seed=args.seed, popsize=args.popsize)
        self.study = optuna.create_study(direction="maximize", sampler=sampler)
        # The first trial of a study is sampled independently: make it the start (u = ½).
        self.study.enqueue_trial(dict.fromkeys(self.names, 0.5))
        self.trials: list[Any] = []

    def ask(self, n: int) -> np.ndarray:
        self.trials = [self.study.ask() for _ in range(n)]
        return np.array([[t.suggest_float(k, 0.0, 1.0) for k in self.names] for t in self.trials])

    def tell(self, values: np.ndarray) -> None:
        for t, v in zip(self.trials, values, strict=True):
            self.study.tell(t, float(v))

    def best(self) -> dict[str, Any]:
        t = self.study.best_trial
        u = np.array([[t.params[k] for k in self.names]])
        params = {k: float(v[0]) for k, v in decode(self.family, self.start, u).items()}
        before = self.previous or {}
        return {"params": params, "search_return": float(t.value), "start": self.start,
                "trials": len(self.study.trials) + before.get("trials", 0),
                "rounds": before.get("rounds", 1 if before else 0) + 1}  # fmt: skip


def _generation(env_id: str, searches: list[_Search], n: int, seeds: list[int]) -> None:
    """Ask ``n`` candidates of every search (each on its task), roll them all out in one vector
    env, and tell each candidate its mean return over ``seeds``."""
    groups = []
    params = _task_params(env_id, TASKS["paper"])  # the policies read the task from the obs
    for s in searches:
        values = decode(s.family, s.start, s.ask(n))
        rows = {k: np.repeat(v, len(seeds)) for k, v in values.items()}
        groups.append(Group(family_policy(s.family, params, **rows), seeds * n, s.task))
    returns, _ = run_groups(env_id, groups)
    for i, s in enumerate(searches):
        s.tell(returns[i * n * len(seeds) : (i + 1) * n * len(seeds)].reshape(n, -1).mean(axis=1))


def _task_params(env_id: str, task: Task) -> Any:
    """The task parameters of ``gym.make(env_id, **task.kwargs)``, without making an env."""
    from wedge_env.task import make_task_params

    return make_task_params(**{**gym.spec(env_id).kwargs, **task.kwargs})


def search(args: Args, committed: dict[str, Any]) -> dict[str, Any]:
    """Run every (version, task, family) search, the tasks and families of a version side by
    side, from the ``committed`` best (``--start committed``); the best per version, family
    and task."""
    seeds = list(range(args.search_seeds))
    found: dict[str, Any] = {}
    bar = progress(total=len(args.versions) * (args.generations + 1), enabled=args.progress_bar,
                   desc="CMA-ES", unit="gen")  # fmt: skip
    for version in args.versions:
        env_id, start = f"WedgeTurn-{version}", time.perf_counter()
        old = committed.get(version, {}) if args.start == "committed" else {}
        searches = [_Search(f, TASKS[t], args, old.get(f, {}).get(TASKS[t].key))
                    for t in args.tasks for f in args.families]  # fmt: skip
        _generation(env_id, searches, 1, seeds)  # the start points
        bar.update(1)
        for _ in range(args.generations):
            _generation(env_id, searches, args.popsize, seeds)
            bar.update(1)
        for s in searches:
            best = s.best() | {"task": s.task._asdict(), "search_seeds": seeds}
            best["wall_s"] = time.perf_counter() - start + (s.previous or {}).get("wall_s", 0.0)
            found.setdefault(version, {}).setdefault(s.family, {})[s.task.key] = best
    bar.close()
    return found


# -- the table ----------------------------------------------------------------------------------
def rules(params: Any, best: dict[str, Any], task: Task, version: str) -> dict[str, Any]:
    """The rules of the table at ``task``, by name: at the paper's task every built-in policy
    and test rule, elsewhere the textbooks; and each family's best found at ``task``."""
    names = [b for b in BUILTIN if not b.startswith("best:")]
    if task != TASKS["paper"]:
        names = ["textbook", "fitted"]
    out: dict[str, Any] = {name: builtin_policy(name, params, seed=0) for name in names}
    if task == TASKS["paper"]:
        out |= {f"test:{k}": RulePolicy(params, **v) for k, v in TEST_RULES.items()}
    for family, tasks in best.get(version, {}).items():
        if task.key in tasks:
            out[f"best:{family}"] = family_policy(family, params, **tasks[task.key]["params"])
    return out


def summarize(returns: np.ndarray, rec: _Record, rows: slice) -> dict[str, Any]:
    """One rule's metrics over its episodes (the rows ``rows`` of a batch)."""
    steps = rec.steps[rows].sum()
    share = {k: float(v[rows].sum() / steps) for k, v in rec.sums.items()}
    turns = [t for ts in rec.turns[rows] for t in ts]
    dx, amp = (np.array([t[j] for t in turns]) for j in (0, 1))
    r = returns[rows]
    return {
        "return_mean": float(r.mean()),
        "return_std": float(r.std(ddof=1)) if len(r) > 1 else math.nan,
        "return_min": float(r.min()),
        **share,
        "turns_mean": len(turns) / len(r),
        "turn_dx_median": float(np.median(dx)) if turns else math.nan,
        "amplitude_deg_median": float(np.degrees(np.median(amp))) if turns else math.nan,
        "ends": dict(sorted(Counter(rec.ends[rows]).items())),
    }


def evaluate_rules(env_id: str, task: Task, policies: dict[str, Any], n_seeds: int) -> dict:
    """Every policy on the held-out seeds, side by side in one vector env."""
    seeds = list(range(EVAL_SEED0, EVAL_SEED0 + n_seeds))
    groups = [Group(p, seeds) for p in policies.values()]
    returns, rec = run_groups(env_id, groups, task.kwargs, record=True)
    assert rec is not None
    return {name: summarize(returns, rec, slice(i * n_seeds, (i + 1) * n_seeds))
            for i, name in enumerate(policies)}  # fmt: skip


def switch_deg(family: str, params: dict[str, float], task: Task) -> float:
    """|β| [°] where the family's best starts the next turn: its own switching angle, or the
    env's turn end at 0.9999 β* where that comes first (the rule then follows the env's d)."""
    amp = math.degrees(_task_params("WedgeTurn-v1", task).target_amplitude)
    if family == "bang_bang":
        own = amp - params["margin_deg"]
    else:
        own = TURN_END_FRACTION * (amp + params["beta_m_offset_deg"])  # 0.9999 β_m
    return min(own, TURN_END_FRACTION * amp)


def tabulate(args: Args, best: dict[str, Any]) -> dict[str, Any]:
    """The table's rows per version: every rule at the paper task, the best at each task."""
    doc: dict[str, Any] = {}
    bar = progress(total=len(args.versions) * len(TASKS), enabled=args.progress_bar,
                   desc="table", unit="task")  # fmt: skip
    for version in args.versions:
        env_id = f"WedgeTurn-{version}"
        per_task = {}
        for name, task in TASKS.items():
            params = _task_params(env_id, task)
            every = rules(params, best, task, version)
            per_task[name] = {"task": task._asdict(), "rules": evaluate_rules(
                env_id, task, every, args.eval_seeds)}  # fmt: skip
            bar.update(1)
        doc[version] = per_task
    bar.close()
    return doc


def best_rows(doc: dict[str, Any], best: dict[str, Any]) -> list[list[Any]]:
    """The best-known table: per version and task, the references and each family's best."""
    rows = []
    for version, per_task in doc.items():
        for name, entry in per_task.items():
            task, r = Task(**entry["task"]), entry["rules"]
            fams = [k for k in r if k.startswith("best:")]
            if not fams:
                continue
            top = max(fams, key=lambda k: r[k]["return_mean"])
            fam = top.removeprefix("best:")
            m = r[top]
            rows.append([version, f"{name} ({task.slope_deg:g}°, {task.target_speed:g} m/s, "
                         f"{task.target_turn_length:g} m)", r["textbook"]["return_mean"],
                         r["fitted"]["return_mean"],
                         *(r[f"best:{f}"]["return_mean"] if f"best:{f}" in r else math.nan
                           for f in FAMILIES),
                         f"**{fmt(m['return_mean'])}** ({fam})", pct(m["valid_v1"]),
                         pct(m["valid_v2"]), pct(m["geometry"]), m["turn_dx_median"],
                         m["outside_load"], m["wedge_deg"],
                         switch_deg(fam, best[version][fam][task.key]["params"], task),
                         m["amplitude_deg_median"], m["cos_beta"]])  # fmt: skip
    return rows


def pct(share: float) -> str:
    """A share of steps as a percentage with one decimal ("–" where not measured)."""
    return "–" if math.isnan(share) else f"{100 * share:.1f} %"


def rule_rows(rules_: dict[str, Any]) -> list[list[Any]]:
    return [[name, m["return_mean"], m["return_std"], pct(m["valid_v1"]), pct(m["valid_v2"]),
             pct(m["geometry"]), m["turns_mean"], m["turn_dx_median"], m["amplitude_deg_median"],
             m["outside_load"], m["wedge_deg"], m["cos_beta"],
             ", ".join(f"{k} {v}" for k, v in m["ends"].items())]
            for name, m in rules_.items()]  # fmt: skip


def param_table(best: dict[str, Any], versions: Sequence[str], family: str) -> str:
    """The best parameters of ``family`` per version and task (one column per parameter)."""
    names = list(FAMILIES[family])
    rows = [[version, key, *(e["params"][k] for k in names), e["search_return"], e["trials"]]
            for version in versions
            for key, e in best.get(version, {}).get(family, {}).items()]  # fmt: skip
    return markdown_table(["version", "task", *names, "search return", "trials"], rows)


def markdown(doc: dict[str, Any], best: dict[str, Any], meta: dict[str, Any]) -> str:
    fams = [f"best {f}" for f in FAMILIES]
    parts = [
        "# Task audit: every rule, and the best-known return\n",
        f"Generated by `{meta['command']}` (wedge_env/training/audit.py).  Returns are means over "
        f"the held-out seeds {EVAL_SEED0}..{EVAL_SEED0 + meta['eval_seeds'] - 1} (the search used "
        f"seeds 0..{meta['search_seeds'] - 1}).  valid v1: share of steps valid by the path's "
        "turning rate ω = dβ/dt; valid v2: by each ski's own yaw (versions that report it); "
        "geometry: share of steps with Ψ^(l) + Ψ^(r) < γ_w (tips crossing, Eq. 29) on v1, of "
        "steps the env projected onto the leg geometry on v2.  load: the outside ski's mean load "
        "share; wedge: mean γ^(r) − γ^(l) [°]; switch: |β| where the rule starts the next turn "
        "[°]; amp: median turn amplitude [°].\n",
        "## Best-known return at three tasks\n",
        markdown_table(["version", "task", "textbook", "fitted", *fams, "best-known",
                        "valid v1", "valid v2", "geometry", "Δx [m]", "load", "wedge [°]",
                        "switch [°]", "amp [°]", "mean cos β"], best_rows(doc, best)),
    ]  # fmt: skip
    for version, per_task in doc.items():
        parts += [f"## Every rule at the paper task ({version})\n", markdown_table(
            ["rule", "return", "std", "valid v1", "valid v2", "geometry", "turns", "Δx [m]",
             "amp [°]", "load", "wedge [°]", "mean cos β", "ends"],
            rule_rows(per_task["paper"]["rules"]))]  # fmt: skip
    for family, ranges in FAMILIES.items():
        docs = "; ".join(f"{k}: {r.doc}, {fmt(r.low)}..{fmt(r.high)}" for k, r in ranges.items())
        parts += [f"## The best {family} parameters\n", f"{docs}.\n",
                  param_table(best, list(doc), family)]  # fmt: skip
    parts.append(search_note(meta, best))
    return "\n".join(parts)


def search_note(meta: dict[str, Any], best: dict[str, Any]) -> str:
    """What the search behind the table's parameters cost: this run's, and in all."""
    s = meta.get("search")
    lines = ["## Search\n"]
    if s:
        lines.append(
            f"This run: CMA-ES (Optuna {s['optuna']} CmaEsSampler, cmaes {s['cmaes']}), "
            f"{s['generations']} generations of {s['popsize']} per family and task after the "
            f"start point, {s['search_seeds']} seeds per candidate, families "
            f"{', '.join(s['families'])}, tasks {', '.join(s['tasks'])}, versions "
            f"{', '.join(s['versions'])}: {s['episodes']} episodes in {s['wall_s']:.0f} s "
            f"(the table: {meta['table_wall_s']:.0f} s).\n"
        )
    else:
        lines.append(f"This run searched nothing (`--no-search`; the table: "
                     f"{meta['table_wall_s']:.0f} s).\n")  # fmt: skip
    rows = [[version, family, key, e.get("rounds", 1), e["trials"], e.get("wall_s", math.nan)]
            for version, fams in best.items() for family, tasks in fams.items()
            for key, e in tasks.items()]  # fmt: skip
    lines.append("The committed parameters (agents/best_known.json), over all rounds of the "
                 "search (wall time: each round with every family and task):\n")  # fmt: skip
    header = ["version", "family", "task", "rounds", "trials", "wall [s]"]
    lines.append(markdown_table(header, rows))
    return "\n".join(lines)


def check(args: Args) -> None:
    """Raise ValueError on a bad argument, before any work."""
    for v in args.versions:
        if f"WedgeTurn-{v}" not in gym.registry:
            raise ValueError(f"--versions {v}: WedgeTurn-{v} is not registered")
    for name, known in (("families", FAMILIES), ("tasks", TASKS)):
        bad = set(getattr(args, name)) - set(known)
        if bad:
            raise ValueError(f"--{name} {sorted(bad)}: known are {list(known)}")
    if min(args.generations, args.popsize, args.search_seeds, args.eval_seeds) < 1:
        raise ValueError("--generations, --popsize, --search-seeds, --eval-seeds must be >= 1")
    if not args.search and not args.best_known.exists():
        raise ValueError(f"--no-search needs {args.best_known}; run the search first")
    writable_folder(args.out)


def main(args: Args) -> dict[str, Any]:
    check(args)
    if args.render:
        # rounded() writes NaN (a quantity not measured) as null
        payload = json.loads((args.out / "audit.json").read_text(), object_hook=_nan_for_null)
        write_text(args.out / "audit.md", markdown(*(payload[k] for k in
                   ("results", "best_known", "meta"))))  # fmt: skip
        return payload
    meta: dict[str, Any] = {"command": invoked(COMMAND), "eval_seeds": args.eval_seeds,
                            "search_seeds": args.search_seeds}  # fmt: skip
    best = json.loads(args.best_known.read_text()) if args.best_known.exists() else {}
    if args.search:
        import cmaes
        import optuna

        start = time.perf_counter()
        found = search(args, best)
        for version, fams in found.items():
            for family, tasks in fams.items():
                best.setdefault(version, {}).setdefault(family, {}).update(tasks)
        keys = {t.key for t in TASKS.values()}  # tasks no longer audited (an earlier grid)
        best = {v: {f: {k: e for k, e in ts.items() if k in keys} for f, ts in fams.items()}
                for v, fams in best.items()}  # fmt: skip
        write_json(args.best_known, rounded(best, 8))
        episodes = (len(args.versions) * len(args.tasks) * len(args.families) *
                    args.search_seeds * (1 + args.generations * args.popsize))  # fmt: skip
        meta["search"] = {"optuna": optuna.__version__, "cmaes": cmaes.__version__,
                          "wall_s": time.perf_counter() - start, "episodes": episodes,
                          **{k: getattr(args, k) for k in ("generations", "popsize",
                             "search_seeds", "families", "tasks", "versions")}}  # fmt: skip
    if not args.table:
        return {"meta": meta, "best_known": best}
    start = time.perf_counter()
    doc = tabulate(args, best)
    meta["table_wall_s"] = time.perf_counter() - start
    payload = {"meta": meta, "best_known": best, "results": doc}
    write_json(args.out / "audit.json", rounded(payload, 6))
    write_text(args.out / "audit.md", markdown(doc, best, meta))
    print(summary(doc, best))
    return payload


def _nan_for_null(obj: dict[str, Any]) -> dict[str, Any]:
    return {k: math.nan if v is None else v for k, v in obj.items()}


def summary(doc: dict[str, Any], best: dict[str, Any]) -> str:
    return "\n".join(f"{r[0]} {r[1]}: textbook {fmt(r[2])}, fitted {fmt(r[3])}, best-known "
                     f"{r[4 + len(FAMILIES)]}" for r in best_rows(doc, best))  # fmt: skip


def cli() -> None:
    run_cli(main, Args, COMMAND, check=check, errors=(ValueError, OSError))


if __name__ == "__main__":
    cli()
