"""Hyper-parameter search with Optuna: ``python -m wedge_env.training.tune --algo ppo``.

Each trial is one ``training.train`` run (its own run folder under OUT/STUDY/) with the
entry of the search-space file (``training/hyperparams/search/{algo}.yml``): its ``fixed``
hyper-parameters, and one value drawn by Optuna's TPE sampler for each ``search`` key.  The
objective is the mean of the last ``objective_evals`` evaluation returns (5 deterministic
episodes each, on the evaluation seeds of ``training.train``); after every evaluation the
median pruner may stop a trial that trails the median of the earlier ones.

    python -m wedge_env.training.tune --algo ppo --n-trials 24 --best best.yml
    python -m wedge_env.training.tune --algo ppo --storage postgresql://user@host/db

The study lives in ``--storage`` (default: SQLite, OUT/STUDY.db); the same command on more
machines with one RDB URL (PostgreSQL, MySQL) and the same ``--study-name`` shares the
study, each process running its own trials.  One process with the default seed samples the
same trials again: the study reproduces.  ``--best`` writes the best trial as a
hyper-parameter file (``training.train --hyperparams``, rl-zoo3 ``-conf``), ``--report``
a Markdown table of every trial (and its JSON next to it).

A search value is ``{low, high}`` (``log: true`` for a log scale; integers stay integers)
or ``{choices: [...]}``.  A dotted key sets a nested value (``policy_kwargs.net_arch``).
``n_minibatches`` is a PPO convenience: batch_size = n_envs × n_steps / n_minibatches.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import socket
import warnings
from pathlib import Path
from typing import Any, Literal

import yaml

import wedge_env
from wedge_env.training.cli import UserError, check_eval_env, one_line, run_cli
from wedge_env.training.hyperparams import HYPERPARAMS_DIR, check_limits, read_file
from wedge_env.training.report import fmt, markdown_table, writable_folder, write_json, write_text
from wedge_env.training.train import Algo, TrainArgs


@dataclasses.dataclass
class TuneArgs:
    """Search the hyper-parameters of ALGO on ENV_ID with Optuna (TPE, median pruning)."""

    algo: Algo = "ppo"
    env_id: str = wedge_env.ENV_ID
    space: Path | None = None
    """Search-space YAML keyed by env id; None: the packaged hyperparams/search/{algo}.yml."""
    n_trials: int = 20
    """Trials this process runs (more processes may share the study); 0: only --best/--report."""
    timeout: float | None = None
    """Start no new trial after this many seconds (the running one finishes)."""
    out: Path = Path("runs/tune")
    """Parent of the trials' run folders and of the default SQLite file."""
    study_name: str | None = None
    """None: {env_id}_{algo}."""
    storage: str | None = None
    """Optuna storage URL; None: sqlite:///OUT/STUDY.db."""
    seed: int = 0
    """Seed of the sampler and of every trial's training."""
    best: Path | None = None
    """Write the best trial's hyper-parameters here (YAML, keyed by env id)."""
    report: Path | None = None
    """Write every trial as a Markdown table here (and as JSON, same name, .json)."""
    heartbeat: int = 60
    """Seconds between a running trial's heartbeats in the storage: a trial silent for
    3 × this (its worker killed) is failed and queued again, up to 3 times; 0: off."""
    budget: tuple[Literal["wall", "cpu"], float] | None = None
    """The budget form of the objective, e.g. --budget wall 60: each trial trains until this
    many seconds (wall, or the process's CPU) from the start of its training have passed (or
    its n_timesteps are done); its value is the mean return of the model it ends with on
    objective_evals × eval_episodes episodes of the evaluation seeds.  The periodic
    evaluations still run (pruning) and count against the budget."""
    eval_env_id: str | None = None
    """Evaluate every trial on this id instead of ENV_ID, with the same env kwargs (its
    periodic evaluations, the pruning and the budget objective: train's --eval-env-id), e.g.
    a study on WedgeTurnRandomized-v2 scored at the paper task WedgeTurn-v2."""


def read_space(path: Path, env_id: str) -> dict[str, Any]:
    """The search-space entry of ``env_id`` in ``path``, its form checked, and the trial at
    each end of every search range (each choice) within the hyper-parameter limits."""
    content = read_file(path, "search space")
    entry = content.get(env_id) if isinstance(content, dict) else None
    if not isinstance(entry, dict) or not {"fixed", "search"} <= set(entry):
        raise UserError(f"{path}: needs an entry {env_id} with 'fixed' and 'search' mappings")
    fixed, search, trial = entry["fixed"], entry["search"], entry.get("trial", {})
    if not all(isinstance(part, dict) for part in (fixed, search, trial)):
        raise UserError(f"{path} [{env_id}]: fixed, search and trial must be mappings")
    for key, value in trial.items():
        if key not in TRIAL_KEYS or not isinstance(value, int) or value < 1:
            raise UserError(f"{path} [{env_id}]: trial: {key} must be one of {TRIAL_KEYS}, >= 1")
    minibatches = search_values(search.get("n_minibatches", {"choices": [1]}), "n_minibatches")
    if "n_minibatches" in search and (
        not {"n_envs", "n_steps"} <= set(fixed)
        or not all(isinstance(v, int) and v >= 1 for v in minibatches)
    ):
        raise UserError(
            f"{path} [{env_id}]: n_minibatches needs fixed n_envs and n_steps, and integers >= 1"
        )
    for key, spec in search.items():
        for value in search_values(spec, f"{path} [{env_id}]: search: {key}"):
            check_limits(hyperparams_of(fixed, {key: value}), f"{path} [{env_id}] ({key}={value})")
    return entry


TRIAL_KEYS = ("eval_freq", "eval_episodes", "objective_evals", "startup_trials")


def search_values(spec: Any, where: str) -> list[Any]:
    """The choices of a search key, or the ends of its range; UserError for another form."""
    if isinstance(spec, dict) and isinstance(spec.get("choices"), list) and spec["choices"]:
        return spec["choices"]
    ends = [spec.get("low"), spec.get("high")] if isinstance(spec, dict) else []
    if len(ends) == 2 and all(isinstance(v, int | float) and not isinstance(v, bool) for v in ends):
        if ends[0] <= ends[1] and (ends[0] > 0 or not spec.get("log")):
            return ends
    raise UserError(f"{where}: expected {{low, high[, log]}} (low <= high) or {{choices: [...]}}")


def suggest(trial: Any, name: str, spec: dict[str, Any]) -> Any:
    """One value of search key ``name``; choices that are not scalars go through JSON."""
    if "choices" in spec:
        choices = spec["choices"]
        if all(isinstance(c, bool | int | float | str) for c in choices):
            return trial.suggest_categorical(name, choices)
        return json.loads(trial.suggest_categorical(name, [json.dumps(c) for c in choices]))
    low, high, log = spec["low"], spec["high"], bool(spec.get("log", False))
    if isinstance(low, int) and isinstance(high, int):
        return trial.suggest_int(name, low, high, log=log)
    return trial.suggest_float(name, float(low), float(high), log=log)


def hyperparams_of(fixed: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """The trial's hyper-parameter entry: ``fixed`` with the drawn ``values`` set in it."""
    hp = json.loads(json.dumps(fixed))
    for name, value in values.items():
        if name == "n_minibatches":
            continue
        *parents, leaf = name.split(".")
        node = hp
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    if "n_minibatches" in values:
        hp["batch_size"] = hp["n_envs"] * hp["n_steps"] // values["n_minibatches"]
    return hp


def main(args: TuneArgs) -> Any:
    """Run ``args.n_trials`` trials; returns the Optuna study."""
    space_path = args.space or HYPERPARAMS_DIR / "search" / f"{args.algo}.yml"
    space = read_space(space_path, args.env_id)
    name, storage = check(args)
    study = open_study(args, name, storage, space.get("trial", {}))
    if args.n_trials:
        same_space(study, {"file": str(space_path), **space}, space_path)
        same_objective(study, args)
        objective = make_objective(args, space, args.out / name, storage)
        study.optimize(objective, n_trials=args.n_trials, timeout=args.timeout, catch=())
    if args.best is not None:
        if not any(t.state.name == "COMPLETE" for t in study.trials):
            raise UserError(f"--best: study {name!r} in {storage} has no finished trial")
        write_best(study, args.env_id, args.best)
    if args.report is not None:
        write_report(study, args.report)
    return study


def check(args: TuneArgs) -> tuple[str, str]:
    """Refuse bad arguments before hours of trials; the study's name and storage URL."""
    name = args.study_name or f"{args.env_id.replace('/', '-')}_{args.algo}"
    folder = args.out / name
    if Path(name).name != name or name in ("", ".", ".."):
        raise UserError(f"--study-name must be a plain name, got {name!r}")
    timeout_ok = args.timeout is None or 0 < args.timeout < float("inf")
    if args.n_trials < 0 or not 0 <= args.seed < 2**32 or not timeout_ok or args.heartbeat < 0:
        raise UserError(
            "--n-trials and --heartbeat must be >= 0, --seed in [0, 2**32) and --timeout > 0"
        )
    if args.eval_env_id is not None:
        check_eval_env(args.env_id, args.eval_env_id)
    writable_folder(folder, "--out")
    for flag, path in (("--best", args.best), ("--report", args.report)):
        if path is not None:
            writable_folder(path.parent, flag)
    return name, args.storage or f"sqlite:///{folder.with_suffix('.db')}"


def open_study(args: TuneArgs, name: str, storage: str, trial_opts: dict[str, Any]) -> Any:
    """The study in ``storage`` (created unless only --best/--report is asked for), with the
    TPE sampler and the median pruner."""
    import optuna

    startup = int(trial_opts.get("startup_trials", 6))
    sampler = optuna.samplers.TPESampler(seed=args.seed, n_startup_trials=startup)
    pruner = optuna.pruners.MedianPruner(n_startup_trials=startup, n_warmup_steps=2)
    try:
        rdb = rdb_storage(storage, args.heartbeat)
        if not args.n_trials:  # only --best/--report: the study must exist
            study = optuna.load_study(study_name=name, storage=rdb, sampler=sampler)
            fail_stale_trials(study)  # a killed worker's trial: FAIL (and queued again)
            return study
        return optuna.create_study(
            study_name=name, storage=rdb, sampler=sampler, pruner=pruner,
            direction="maximize", load_if_exists=True,
        )  # fmt: skip
    except KeyError:
        raise UserError(f"--n-trials 0: there is no study {name!r} in {storage}") from None
    except Exception as exc:  # an unusable URL or database: SQLAlchemy raises many kinds
        raise UserError(f"--storage {storage}: {type(exc).__name__}: {one_line(exc)}") from None


#: How often a trial whose worker died (its heartbeat stopped) is queued again.
MAX_RETRIES = 3


def rdb_storage(url: str, heartbeat: int) -> Any:
    """Optuna's RDB storage of ``url`` with heartbeats every ``heartbeat`` s (0: none): a
    RUNNING trial without one for 3 × that is failed by the next worker that starts a trial
    (or by ``--n-trials 0``), and RetryHeartbeatStaleTrialCallback (Optuna 5's name of
    RetryFailedTrialCallback) queues a copy with the same values."""
    import optuna

    if not heartbeat:
        return optuna.storages.RDBStorage(url)
    with warnings.catch_warnings():  # heartbeat_interval is marked experimental
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if hasattr(optuna.storages, "RetryHeartbeatStaleTrialCallback"):  # Optuna >= 4.9
            retry = optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRIES)
            callback = {"heartbeat_stale_trial_callback": retry}
        else:
            retry = optuna.storages.RetryFailedTrialCallback(max_retry=MAX_RETRIES)
            callback = {"failed_trial_callback": retry}
        return optuna.storages.RDBStorage(
            url, heartbeat_interval=heartbeat, grace_period=3 * heartbeat, **callback
        )


def fail_stale_trials(study: Any) -> None:
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)


def same_space(study: Any, space: dict[str, Any], path: Path) -> None:
    """Store the search space in a new study; refuse another one for an existing study (its
    trials' values would not fit it, nor --best)."""
    stored = study.user_attrs.get("space")
    if stored is None:
        study.set_user_attr("space", space)
    elif {k: v for k, v in stored.items() if k != "file"} != json.loads(
        json.dumps({k: v for k, v in space.items() if k != "file"})
    ):
        raise UserError(
            f"--space {path}: study {study.study_name!r} was made with another search space "
            f"({stored.get('file')}); use that one or another --study-name"
        )


def same_objective(study: Any, args: TuneArgs) -> None:
    """Store how a new study's trials are scored (--eval-env-id, --budget); refuse other
    values for an existing study (its trials' values would not compare, nor --best).  A
    study made before these were stored gets them from the first process that runs it."""
    objective = {
        "eval_env_id": args.eval_env_id,
        "budget": None if args.budget is None else [args.budget[0], float(args.budget[1])],
    }
    stored = study.user_attrs.get("objective")
    if stored is None:
        study.set_user_attr("objective", objective)
    elif stored != objective:
        raise UserError(
            f"study {study.study_name!r} scores its trials with --eval-env-id "
            f"{stored['eval_env_id']} --budget {stored['budget']}, not --eval-env-id "
            f"{objective['eval_env_id']} --budget {objective['budget']}; use those or another "
            "--study-name"
        )


def make_objective(args: TuneArgs, space: dict[str, Any], folder: Path, storage: str) -> Any:
    """The objective: one ``training.train`` run per trial (OUT/STUDY/trial_NNN), its value
    the mean of the last ``objective_evals`` evaluations, pruned after any of them."""
    import optuna

    from wedge_env.agents.run import load_run, read_config
    from wedge_env.training.callbacks import Pruning
    from wedge_env.training.train import evaluation_returns
    from wedge_env.training.train import main as train

    trial_opts = space.get("trial", {})
    keep = int(trial_opts.get("objective_evals", 2))

    def objective(trial: optuna.Trial) -> float:
        trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")
        values = {key: suggest(trial, key, spec) for key, spec in space["search"].items()}
        hp = hyperparams_of(space["fixed"], values)
        run_name = f"trial_{trial.number:03d}"
        hp_file = write_text(folder / f"{run_name}.yml", yaml.safe_dump({args.env_id: hp}))
        train_args = TrainArgs(
            algo=args.algo, env_id=args.env_id, seed=args.seed, hyperparams=hp_file,
            out=folder, name=run_name, eval_freq=int(trial_opts.get("eval_freq", 100_000)),
            eval_episodes=int(trial_opts.get("eval_episodes", 5)), tensorboard=False,
            progress_bar=False, save_freq=0,  # a killed trial is run again, not resumed
            eval_env_id=args.eval_env_id,
        )  # fmt: skip
        trial.set_user_attr("hyperparams", hp)
        pruning = Pruning(trial)
        budget = [] if args.budget is None else [budget_stop(*args.budget)]
        status = train(train_args, after_eval=pruning, extra_callbacks=budget)
        config = read_config(folder / run_name)
        trial.set_user_attr("wall_time_s", config["result"]["wall_time_s"])
        trial.set_user_attr("num_timesteps", config["result"]["num_timesteps"])
        trial.set_user_attr("evaluations", pruning.evaluations)
        if status != 0:  # a signal stopped training: stop the study (its trials are stored)
            stopped = UserError(f"stopped in trial {trial.number}; {storage} keeps the others")
            stopped.exit_code = status
            raise stopped
        if pruning.pruned:
            raise optuna.TrialPruned()
        if args.budget is not None:
            episodes = keep * train_args.eval_episodes
            returns = evaluation_returns(
                load_run(folder / run_name), args.seed, episodes, args.eval_env_id
            )
            value = float(returns.mean())
            trial.set_user_attr("budget_return", value)
            return value
        if not pruning.evaluations:
            raise UserError("no evaluation ran: n_timesteps < eval_freq in the search space")
        return sum(pruning.evaluations[-keep:]) / len(pruning.evaluations[-keep:])

    return objective


def budget_stop(clock: str, seconds: float) -> Any:
    """An SB3 callback that ends training once ``seconds`` of ``clock`` (wall, or the process's
    CPU) have passed since training started (the budget form of the objective)."""
    import time

    from stable_baselines3.common.callbacks import BaseCallback

    now = time.perf_counter if clock == "wall" else time.process_time

    class BudgetStop(BaseCallback):
        def _on_training_start(self) -> None:
            self.started = now()

        def _on_step(self) -> bool:
            return now() - self.started < seconds

    return BudgetStop()


def best_hyperparams(study: Any) -> dict[str, Any]:
    """The full hyper-parameter entry of the study's best trial (as its trial stored it; in an
    older study, rebuilt from the study's search space)."""
    best = study.best_trial
    if isinstance(best.user_attrs.get("hyperparams"), dict):
        return best.user_attrs["hyperparams"]
    space = study.user_attrs.get("space") or {}
    params = best.params
    if not isinstance(space.get("search"), dict) or not set(space["search"]) <= set(params):
        raise UserError(f"--best: study {study.study_name!r} holds no search space of its trials")
    values = {}
    for key, spec in space["search"].items():
        value = params[key]
        is_json = "choices" in spec and isinstance(value, str) and value not in spec["choices"]
        values[key] = json.loads(value) if is_json else value
    return hyperparams_of(space["fixed"], values)


def write_best(study: Any, env_id: str, path: Path) -> None:
    best = study.best_trial
    space_file = Path((study.user_attrs.get("space") or {}).get("file", "?"))
    with contextlib.suppress(ValueError):  # the path as the repo names it, where it can
        space_file = space_file.relative_to(Path.cwd())
    header = (
        f"# Best trial of the Optuna study {study.study_name!r}: trial {best.number}, "
        f"objective {best.value:.2f}\n# (python -m wedge_env.training.tune; "
        f"search space {space_file})\n"
    )
    text = yaml.safe_dump({env_id: best_hyperparams(study)}, sort_keys=False)
    write_text(path, header + text)


def cell(value: Any) -> str:
    return "–" if value is None else fmt(round(value, 1) if isinstance(value, float) else value)


def write_report(study: Any, path: Path) -> None:
    """Every trial: its state, objective, last evaluation, steps, wall time and values."""
    trials = []
    for t in study.trials:
        evals = t.user_attrs.get("evaluations", [])
        trials.append({
            "trial": t.number, "state": t.state.name.lower(), "objective": t.value,
            "last_eval": evals[-1] if evals else None, "evaluations": evals,
            "steps": t.user_attrs.get("num_timesteps"), "wall_s": t.user_attrs.get("wall_time_s"),
            "params": t.params,
        })  # fmt: skip
    done = [t for t in study.trials if t.state.name == "COMPLETE"]
    best = max(done, key=lambda t: t.value).number if done else None
    head = ["trial", "state", "objective", "last eval", "steps", "wall [s]", "values"]
    rows = [
        [f"**{r['trial']}**" if r["trial"] == best else r["trial"], r["state"],
         cell(r["objective"]), cell(r["last_eval"]), cell(r["steps"]), cell(r["wall_s"]),
         ", ".join(f"{k}={fmt(v)}" for k, v in r["params"].items())]
        for r in trials
    ]  # fmt: skip
    text = f"# Optuna study {study.study_name} ({len(trials)} trials; best in bold)\n\n"
    write_text(path, text + markdown_table(head, rows) + "\n")
    write_json(
        path.with_suffix(".json"), {"study": study.study_name, "best": best, "trials": trials}
    )


def cli() -> None:
    run_cli(main, TuneArgs, "python -m wedge_env.training.tune", description=__doc__)


if __name__ == "__main__":
    cli()
