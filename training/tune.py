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
from pathlib import Path
from typing import Any, Literal

import yaml

import wedge_env
from wedge_env.training.cli import UserError, one_line, run_cli
from wedge_env.training.hyperparams import HYPERPARAMS_DIR, read_file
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
    budget: tuple[Literal["wall", "cpu"], float] | None = None
    """The budget form of the objective, e.g. --budget wall 60: each trial trains until this
    many seconds (wall, or the process's CPU) from the start of its training have passed (or
    its n_timesteps are done); its value is the mean return of the model it ends with on
    objective_evals × eval_episodes episodes of the evaluation seeds.  The periodic
    evaluations still run (pruning) and count against the budget."""


def read_space(path: Path, env_id: str) -> dict[str, Any]:
    content = read_file(path, "search space")
    entry = content.get(env_id) if isinstance(content, dict) else None
    if not isinstance(entry, dict) or not {"fixed", "search"} <= set(entry):
        raise UserError(f"{path}: needs an entry {env_id} with 'fixed' and 'search' mappings")
    return entry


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
    study.set_user_attr("space", {"file": str(space_path), **space})
    if args.n_trials:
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
    if args.n_trials < 0 or not 0 <= args.seed < 2**32 or (args.timeout or 1) <= 0:
        raise UserError("--n-trials must be >= 0, --seed in [0, 2**32) and --timeout > 0")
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
        if not args.n_trials:  # only --best/--report: the study must exist
            return optuna.load_study(study_name=name, storage=storage, sampler=sampler)
        return optuna.create_study(
            study_name=name, storage=storage, sampler=sampler, pruner=pruner,
            direction="maximize", load_if_exists=True,
        )  # fmt: skip
    except KeyError:
        raise UserError(f"--n-trials 0: there is no study {name!r} in {storage}") from None
    except Exception as exc:  # an unusable URL or database: SQLAlchemy raises many kinds
        raise UserError(f"--storage {storage}: {type(exc).__name__}: {one_line(exc)}") from None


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
        values = {key: suggest(trial, key, spec) for key, spec in space["search"].items()}
        hp = hyperparams_of(space["fixed"], values)
        run_name = f"trial_{trial.number:03d}"
        hp_file = write_text(folder / f"{run_name}.yml", yaml.safe_dump({args.env_id: hp}))
        train_args = TrainArgs(
            algo=args.algo, env_id=args.env_id, seed=args.seed, hyperparams=hp_file,
            out=folder, name=run_name, eval_freq=int(trial_opts.get("eval_freq", 100_000)),
            eval_episodes=int(trial_opts.get("eval_episodes", 5)), tensorboard=False,
            progress_bar=False,
        )  # fmt: skip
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
            returns = evaluation_returns(load_run(folder / run_name), args.seed, episodes)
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
    """The full hyper-parameter entry of the study's best trial."""
    space = study.user_attrs["space"]
    params = study.best_trial.params
    values = {}
    for key, spec in space["search"].items():
        value = params[key]
        is_json = "choices" in spec and isinstance(value, str) and value not in spec["choices"]
        values[key] = json.loads(value) if is_json else value
    return hyperparams_of(space["fixed"], values)


def write_best(study: Any, env_id: str, path: Path) -> None:
    best, space_file = study.best_trial, Path(study.user_attrs["space"]["file"])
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
