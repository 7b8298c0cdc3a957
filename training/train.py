"""Train PPO, SAC or TD3 (Stable-Baselines3) on WedgeTurn-v1 or any Gymnasium env.

    wedge-train --algo ppo --seed 0          # = python -m wedge_env.training.train
    wedge-train --algo sac --env-kwargs '{"slope_deg": [5, 9]}'   # random slopes
    python -m wedge_env.training.train --algo ppo --resume runs/WedgeTurn-v1_ppo_s0_20270101-120000

Hyper-parameters are plain YAML keyed by env id, in rl-zoo3's format (training/hyperparams/;
default: the packaged training/hyperparams/{algo}.yml).  A hyper-parameter file cannot run
code: keys that would import code (env_wrapper, callback, ...) are refused.

The run folder OUT/NAME/ (every file written atomically, statistics before the model):

    config.yaml          algo, env, seed, n_envs, vec, resolved hyper-parameters, versions, result
    model.zip            the final model: also after SIGINT/SIGTERM or an error inside learn
    vecnormalize.npz     its VecNormalize statistics (runs that normalise)
    replay_buffer.npz    the SAC/TD3 replay buffer, for --resume
    SHA256SUMS           of every file above and evaluations.npz, monitor.csv (written last)
    best/                the best evaluation's model: a run folder (config.yaml, model.zip,
                         vecnormalize.npz, SHA256SUMS), staged and renamed into place
    checkpoints/STEPS/   a run folder with the replay buffer, staged the same way
    evaluations.npz      the evaluation history (EvalCallback's format)
    monitor.csv          training episodes (r, l, t, turns_completed)
    tb/                  TensorBoard: SB3's scalars and env/ metrics from the env's info
    FAILED               only in a run that failed before training: the reason

SIGINT (Ctrl-C) or SIGTERM ends training at the next env step; the model and statistics are
saved, further signals are ignored until the save is done, and the exit status is 128 + the
signal.  An error inside learn saves them too (exit 1).  Bad input exits 2 with one line.

--resume FOLDER (a run folder or RUN/checkpoints/STEPS) trains --n-timesteps further steps
into a new run folder, continuing num_timesteps, the VecNormalize statistics and the SAC/TD3
replay buffer, on the saved env id and env kwargs (another --env-id, or --env-kwargs merged
over the saved ones, only when given).  The spaces must match, n_envs stays the saved one,
and the statistics (when normalising) and the replay buffer must be in FOLDER.

Trust: --resume unpickles nothing (wedge_env.agents.run: SB3's pickled entries are rebuilt
from FOLDER/config.yaml, the statistics and the buffer are npz), and reads only FOLDER's
config.yaml, model.zip, vecnormalize.npz and replay_buffer.npz, each checked against
FOLDER/SHA256SUMS first.  --trust-pickle resumes a run made elsewhere in the old pickle
format (or without SHA256SUMS), running whatever its pickles hold.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import platform
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import gymnasium as gym
import numpy as np
import tyro
import yaml

import wedge_env
from wedge_env.training.cli import (
    UserError,
    check_eval_env,
    env_kwargs_arg,
    import_gym_packages,
    one_line,
    run_cli,
)
from wedge_env.training.hyperparams import (
    HYPERPARAMS_DIR,
    MAX_ENVS,
    check_limits,
    hyperparams_name,
    model_kwargs,
    normalize_kwargs,
    read_hyperparams,
)
from wedge_env.training.report import write_text

Algo = Literal["ppo", "sac", "td3"]
Vec = Literal["native", "dummy", "subproc"]
#: The periodic-evaluation env's seeds (seed + this): far from wedge_env.training.evaluate's fixed
#: comparison seeds (1000..), so that choosing the best model never sees them.
EVAL_SEED_OFFSET = 500_000
#: The most envs a resumed config.yaml may ask for (a tampered 10**8 would exhaust memory).
MAX_RESUMED_ENVS = MAX_ENVS


@dataclass
class TrainArgs:
    """Train a Stable-Baselines3 agent on a Gymnasium env into a new run folder."""

    algo: Algo = "ppo"
    """Stable-Baselines3 algorithm."""
    env_id: str = wedge_env.ENV_ID
    """Gymnasium env id; its entry of the hyper-parameter file is used."""
    gym_packages: tuple[str, ...] = ()
    """Modules to import before making the env (rl-zoo3's convention), e.g. the one that
    registers --env-id; importing runs their code."""
    seed: int = 0
    """Seed of the model and the envs (env i: seed + i; evaluation env i: seed + 500000 + i)."""
    n_timesteps: int | None = None
    """Env steps to train, all envs together (with --resume: further steps); None: the file's."""
    hyperparams: Path | None = None
    """Hyper-parameter YAML keyed by env id; None: the packaged hyperparams/{algo}.yml."""
    n_envs: int | None = None
    """Parallel envs; None: the file's (1 if absent)."""
    vec: Vec | None = None
    """native: the batched WedgeTurn env; dummy, subproc: SB3's; None: native for WedgeTurn ids."""
    env_kwargs: Annotated[
        str | dict[str, Any],
        tyro.conf.arg(constructor=str, metavar="JSON", help_behavior_hint="(default: {})"),
    ] = "{}"
    """JSON object of env arguments over the file's env_kwargs; [low, high]: drawn per episode."""
    out: Path = Path("runs")
    """Parent folder of the run folder (relative to the working directory)."""
    name: str | None = None
    """Run folder name; None: {env_id}_{algo}_s{seed}_{YYYYmmdd-HHMMSS}."""
    eval_freq: int | None = None
    """Evaluate on separate envs (one per episode, side by side) every this many env steps,
    keeping the best model; 0: never; None: ten per run (a tenth of n_timesteps, at least
    10000: on the default 1M-step PPO run they then take about 13 % of the time, measured
    by evaluations.npz's eval_s; one every 10000 steps took most of it)."""
    eval_episodes: int = 5
    """Episodes per evaluation."""
    eval_env_id: str | None = None
    """The env id the periodic evaluation runs on, with the run's env kwargs but its reward
    weights (the evaluation scores the registered reward; its spaces must be --env-id's),
    e.g. --env-id WedgeTurnRandomized-v2 --eval-env-id WedgeTurn-v2: train on the task
    distribution, keep the model best at the paper task; None: --env-id."""
    stop_at: float | None = None
    """End training at the first periodic evaluation whose mean return exceeds this (as
    jax_train's --stop-at; config.yaml's result then says stopped_by: stop_at); None: run
    all steps.  --resume does not restore it: give it again."""
    save_freq: int = 100_000
    """Save a checkpoint every this many env steps (a kill -9 loses at most that); 0: never."""
    tensorboard: bool = True
    """Write TensorBoard logs to RUN/tb."""
    progress_bar: bool = True
    """Show SB3's progress bar."""
    resume: Path | None = None
    """Run or checkpoint folder to continue (checked against its SHA256SUMS; no pickle read)."""
    trust_pickle: bool = False
    """With --resume: accept a run in the old pickle format or without SHA256SUMS (its pickles
    can run any code: runs you trust only)."""
    device: str = "cpu"
    """Torch device."""
    torch_threads: int = 1
    """Torch threads (small MLPs train fastest on one); 0: torch's default."""
    verbose: int = 0
    """SB3 verbosity: 0, 1 or 2."""


def check_args(args: TrainArgs) -> dict[str, Any]:
    """Refuse impossible arguments before any work; returns the parsed env kwargs."""
    if importlib.util.find_spec("stable_baselines3") is None:
        raise UserError("Stable-Baselines3 is not installed: pip install 'wedge-env[train]'")
    import_gym_packages(args.gym_packages)
    if args.algo not in get_args(Algo) or args.vec not in (None, *get_args(Vec)):
        raise UserError(f"unknown --algo {args.algo!r} or --vec {args.vec!r}: see --help")
    if not 0 <= args.seed < 2**32:
        raise UserError(f"--seed must be in [0, 2**32), got {args.seed}")
    bounds = {"n_timesteps": 1, "n_envs": 1, "eval_episodes": 1, "eval_freq": 0, "save_freq": 0}
    for name, low in {**bounds, "torch_threads": 0}.items():
        value = getattr(args, name)
        if value is not None and value < low:
            raise UserError(f"--{name.replace('_', '-')} must be >= {low}, got {value}")
    if args.n_envs is not None and args.n_envs > MAX_ENVS:
        raise UserError(f"--n-envs must be <= {MAX_ENVS}, got {args.n_envs}")
    if args.name is not None and (Path(args.name).name != args.name or args.name in ("", "..")):
        raise UserError(f"--name must be a plain folder name, got {args.name!r}")
    if args.stop_at is not None and (args.eval_freq == 0 or not math.isfinite(args.stop_at)):
        raise UserError(
            f"--stop-at needs periodic evaluations (--eval-freq > 0) and a finite return, "
            f"got --stop-at {args.stop_at} --eval-freq {args.eval_freq}"
        )
    if args.eval_env_id is not None and not args.resume:  # resumed: once the run's env is known
        check_eval_env(args.env_id, args.eval_env_id)
    return env_kwargs_arg(args.env_kwargs)


def make_run_folder(args: TrainArgs) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run = args.out / (
        args.name or f"{args.env_id.replace('/', '-')}_{args.algo}_s{args.seed}_{stamp}"
    )
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        run.mkdir()
    except FileExistsError:
        raise UserError(f"--out {args.out}: {run.name} exists, or --out is a file") from None
    except OSError as exc:
        raise UserError(f"--out {args.out}: cannot create {run.name} ({exc.strerror})") from None
    return run


def git_commit() -> str | None:
    try:
        git = ["git", "rev-parse", "HEAD"]
        out = subprocess.run(git, cwd=Path(__file__).parent, capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.decode().strip() if out.returncode == 0 else None


def main(args: TrainArgs, after_eval: Any = None, extra_callbacks: Sequence[Any] = ()) -> int:
    """Train as ``args`` says; returns the exit status (0, or 128 + the signal that stopped it).
    ``after_eval`` (an SB3 callback) runs after each evaluation, with the evaluation callback
    as its ``parent``; returning False ends training (how ``training.tune`` prunes).
    ``extra_callbacks`` run at every step after the others (``training.tune``'s budget).

    Raises ``UserError`` for bad input (``Interrupted`` for a signal before training), and
    re-raises an error inside learn after saving the model and its statistics."""
    env_kwargs = check_args(args)
    if args.resume:  # before the run folder: a refused resume leaves nothing
        env_kwargs = resume_env(args, env_kwargs)
    run = make_run_folder(args)
    print(f"run folder: {run}")
    from wedge_env.agents.run import MODEL  # agents imports scipy, SB3 torch: not for --help
    from wedge_env.training.callbacks import StopOnSignal

    stop = StopOnSignal()
    with stop.installed(), contextlib.ExitStack() as envs:
        model, callbacks, config = setup(args, env_kwargs, run, stop, envs, after_eval)
        callbacks.extend(extra_callbacks)
        stop.training = True
        error = learn_and_save(args, model, callbacks, config, run, stop)
    print(f"saved {run / MODEL} after {model.num_timesteps} steps")
    if error is not None:
        raise error
    return 128 + stop.signum if stop.signum else 0


@dataclass
class Experiment:
    """What the hyper-parameter step resolves: the entry of the file with the command line's
    overrides, and the env settings every later step uses."""

    spec: Any  # the env id's gymnasium EnvSpec
    path: Path  # the hyper-parameter file
    hp: dict[str, Any]  # its entry, with n_envs, n_timesteps and env_kwargs as resolved
    env_kwargs: dict[str, Any]
    n_envs: int
    norm: dict[str, Any] | None  # VecNormalize's arguments; None: no normalisation
    vec: str

    @property
    def where(self) -> str:
        return f"{self.path} [{self.spec.id}]"

    @property
    def wedge(self) -> bool:
        return str(self.spec.entry_point).startswith("wedge_env.")


def setup(
    args: TrainArgs,
    env_kwargs: dict[str, Any],
    run: Path,
    stop: Any,
    envs: contextlib.ExitStack,
    after_eval: Any = None,
) -> tuple[Any, list[Any], dict[str, Any]]:
    """The named steps before ``learn``: hyper-parameters → env → model → config → callbacks.
    Returns the model, its callbacks and the run's config; the envs close with ``envs``.  A
    failure leaves RUN/FAILED (or no run folder, if nothing was written yet)."""
    try:
        exp = hyperparameters(args, env_kwargs)
        venv = make_env(args, exp, run, stop)
        envs.callback(venv.close)
        model = make_model(args, exp, venv, run)
        config = write_config(args, exp, run)
        callbacks = make_callbacks(args, exp, run, envs, config, stop, after_eval)
    except BaseException as exc:
        if any(run.iterdir()):
            write_text(run / "FAILED", f"{type(exc).__name__}: {one_line(exc)}\n")
        else:
            run.rmdir()
        raise
    return model, callbacks, config


def hyperparameters(args: TrainArgs, env_kwargs: dict[str, Any]) -> Experiment:
    """Step 1: the file's entry for the env id, overridden by the command line, checked."""
    try:
        spec = gym.spec(args.env_id)
    except gym.error.Error as exc:
        raise UserError(f"--env-id {args.env_id}: {one_line(exc)}") from None
    path = args.hyperparams or HYPERPARAMS_DIR / f"{args.algo}.yml"
    hp, where = read_hyperparams(path, args.env_id), f"{path} [{args.env_id}]"
    if not args.resume:  # a resumed run's kwargs are complete (resume_env)
        env_kwargs = {**(hp.get("env_kwargs") or {}), **env_kwargs}
    try:  # bad kwargs fail here with the env's message, not in a worker
        gym.make(spec, **env_kwargs).close()
    except (TypeError, ValueError, gym.error.Error) as exc:
        raise UserError(f"--env-kwargs: {args.env_id} refused them: {one_line(exc)}") from None
    n_envs = args.n_envs or int(hp.get("n_envs", 1))
    norm = normalize_kwargs(hp, where)
    if args.resume:
        n_envs = resume_config(args, norm)["n_envs"]
    hp.update(n_envs=n_envs, n_timesteps=int(args.n_timesteps or hp.get("n_timesteps", 0)))
    hp.update({"env_kwargs": env_kwargs} if env_kwargs else {})
    if not hp["n_timesteps"]:
        raise UserError(f"{where}: no n_timesteps; add it or pass --n-timesteps")
    freq = eval_interval(args.eval_freq, hp["n_timesteps"])
    if args.stop_at is not None and freq > hp["n_timesteps"]:
        raise UserError(
            f"--stop-at: no periodic evaluation runs in {hp['n_timesteps']} steps (one every "
            f"{freq}: lower --eval-freq)"
        )
    check_limits(hp, where + " with the command line's values")
    exp = Experiment(spec, path, hp, env_kwargs, n_envs, norm, vec=args.vec or "")
    exp.vec = exp.vec or ("native" if exp.wedge else "dummy")
    return exp


def make_env(args: TrainArgs, exp: Experiment, run: Path, stop: Any) -> Any:
    """Step 2: the monitored training VecEnv (RUN/monitor.csv), not yet normalised."""
    from wedge_env.agents.sb3 import make_monitored_vec_env

    monitor = str(run / "monitor.csv")
    try:
        with stop.ignored_by_children():
            return make_monitored_vec_env(
                args.env_id, exp.n_envs, args.seed, exp.env_kwargs, exp.vec, monitor
            )
    except ValueError as exc:  # native for an env without a WedgeTurn vector env
        raise UserError(f"--vec {exp.vec}: {one_line(exc)}") from None


def make_model(args: TrainArgs, exp: Experiment, venv: Any, run: Path) -> Any:
    """Step 3: the algorithm on ``venv`` (normalised as the entry says), new or resumed."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from wedge_env.agents.run import algorithm

    try:
        torch.device(args.device)
    except RuntimeError as exc:
        raise UserError(f"--device {args.device}: {one_line(exc)}") from None
    if args.torch_threads:
        torch.set_num_threads(args.torch_threads)
    tb = str(run / "tb") if args.tensorboard else None
    if args.resume:
        model = resume_model(args, venv, exp.norm)
        model.tensorboard_log = tb
    else:
        venv = venv if exp.norm is None else VecNormalize(venv, **exp.norm)
        try:
            kwargs = model_kwargs(exp.hp, exp.where, int(np.prod(venv.action_space.shape)))
            model = algorithm(args.algo)(
                env=venv, seed=args.seed, device=args.device, tensorboard_log=tb, **kwargs
            )
        except (TypeError, ValueError, AssertionError, KeyError) as exc:
            raise UserError(f"{exp.where}: {args.algo} refused it: {one_line(exc)}") from None
    model.verbose = args.verbose
    return model


def write_config(args: TrainArgs, exp: Experiment, run: Path) -> dict[str, Any]:
    """Step 4: RUN/config.yaml, everything needed to rerun or load the run (plain data)."""
    import stable_baselines3
    import torch

    from wedge_env.agents.run import CONFIG

    versions = {m.__name__: str(m.__version__) for m in (gym, stable_baselines3, torch)}
    config = {
        "algo": args.algo,
        "env_id": args.env_id,
        "env_kwargs": exp.env_kwargs,
        "eval_env_id": args.eval_env_id or args.env_id,
        "stop_at": args.stop_at,
        "seed": args.seed,
        "n_envs": exp.n_envs,
        "vec": exp.vec,
        "n_timesteps": exp.hp["n_timesteps"],
        "normalize": exp.norm,
        "hyperparams_file": hyperparams_name(exp.path),
        "hyperparams": exp.hp,
        "resumed_from": args.resume and str(args.resume),
        "wedge_env_version": wedge_env.__version__,
        "git_commit": git_commit(),
        "versions": {"python": platform.python_version(), **versions},
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    config = json.loads(json.dumps(config))  # plain data: no YAML aliases, no tuples
    write_text(run / CONFIG, yaml.safe_dump(config, sort_keys=False))
    return config


def make_callbacks(
    args: TrainArgs,
    exp: Experiment,
    run: Path,
    envs: contextlib.ExitStack,
    config: dict[str, Any],
    stop: Any,
    after_eval: Any = None,
) -> list[Any]:
    """Step 5: the signal stop, env metrics (WedgeTurn), checkpoints, the periodic evaluation
    and the progress bar."""
    from stable_baselines3.common.callbacks import ProgressBarCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from wedge_env.training.callbacks import Checkpoints, EnvMetrics, Evaluation, SaveTo

    callbacks = [stop] + [EnvMetrics()] * exp.wedge
    if args.save_freq:
        every = max(args.save_freq // exp.n_envs, 1)
        text = yaml.safe_dump(config, sort_keys=False)
        callbacks.append(Checkpoints(run / "checkpoints", every, text, args.algo != "ppo"))
    freq = eval_interval(args.eval_freq, exp.hp["n_timesteps"])
    if freq:
        eval_env, k = make_eval_env(args, exp)
        envs.callback(eval_env.close)
        if exp.norm is not None:  # EvalCallback copies the training statistics each time
            frozen = {**exp.norm, "training": False, "norm_reward": False}
            eval_env = VecNormalize(eval_env, **frozen)
        callbacks.append(
            Evaluation(
                eval_env,
                run / "evaluations.npz",
                decision_interval=k,
                eval_freq=max(freq // exp.n_envs, 1),
                n_eval_episodes=args.eval_episodes,
                callback_on_new_best=SaveTo(run / "best", yaml.safe_dump(config, sort_keys=False)),
                callback_after_eval=after_eval,
                stop_at=args.stop_at,
                verbose=0,
            )
        )
    if args.progress_bar:
        callbacks.append(ProgressBarCallback())
    return callbacks


def eval_interval(eval_freq: int | None, n_timesteps: int) -> int:
    """Env steps between periodic evaluations: ``--eval-freq``, or by default a tenth of the
    run and at least 10000 (0: none)."""
    return max(10_000, n_timesteps // 10) if eval_freq is None else eval_freq


def make_eval_env(args: TrainArgs, exp: Experiment) -> tuple[Any, int]:
    """The periodic-evaluation env and the decision interval k of the policy on it.

    One env per episode, side by side (one batched ``predict`` per step; episode i is first
    reset with seed + 500000 + i).  A WedgeTurn run with a longer control interval (dt = k ×
    the default, n_substeps = k) is evaluated on the default task acting every k steps
    (:class:`wedge_env.agents.run.DecisionInterval`), so that its returns compare with the
    textbook at the env's own rate; otherwise on the training env.  Either way without a
    WedgeTurn run's ``reward_weights`` (training shaping,
    :func:`~wedge_env.agents.run.unshaped`): the evaluation, and with it ``best/`` and
    ``--stop-at``, scores the registered reward.
    ``--eval-env-id`` puts that id in place of the training's, with the same env kwargs."""
    from wedge_env.agents.run import interval_of, unshaped
    from wedge_env.agents.sb3 import make_monitored_vec_env

    k, env_id = 1, args.eval_env_id or args.env_id
    kwargs = unshaped(exp.env_kwargs) if exp.wedge else exp.env_kwargs
    with contextlib.suppress(ValueError):  # a dt that is no multiple: the training env
        k, kwargs = interval_of(env_id, exp.env_kwargs, args.env_id) if exp.wedge else (1, kwargs)
    seed, vec = args.seed + EVAL_SEED_OFFSET, "dummy" if exp.vec == "subproc" else exp.vec
    # The evaluation reads the finished episodes' info only: no step info for the others.
    return make_monitored_vec_env(
        env_id, args.eval_episodes, seed, kwargs, vec, step_info="ended"
    ), k


def evaluation_returns(
    policy: Any, seed: int, episodes: int, env_id: str | None = None
) -> np.ndarray:
    """Deterministic returns of a loaded run (``RunPolicy``) on ``episodes`` episodes of the
    evaluation seeds (seed + 500000 + i), side by side, on the default task acting every k
    steps where the run decides every k (a dt that is no multiple: on the run's own env),
    with the registered reward (a run's ``reward_weights`` dropped): the periodic
    evaluation's episodes, for a policy outside ``learn`` (``training.tune``'s budget objective,
    ``training.jax_train``).  ``env_id`` (train's ``--eval-env-id``) puts that id in place of
    the run's, with the same env kwargs."""
    from wedge_env.agents.run import DecisionInterval, unshaped
    from wedge_env.training.evaluate import rollout

    env_id = env_id or policy.env_id
    agent, kwargs = policy, unshaped(policy.env_kwargs)
    with contextlib.suppress(ValueError):  # a dt that is no multiple: the run's own env
        agent, kwargs = DecisionInterval.for_default_task(policy, env_id)
    seeds = [seed + EVAL_SEED_OFFSET + i for i in range(episodes)]
    return np.array([e["return"] for e in rollout(agent, env_id, kwargs, seeds)])


def learn_and_save(
    args: TrainArgs,
    model: Any,
    callbacks: list[Any],
    config: dict[str, Any],
    run: Path,
    stop: Any,
) -> Exception | None:
    """Steps 6 and 7: ``learn``, then the model, its statistics and the config's result
    saved whatever ended it (done, a signal, an error: returned)."""
    from wedge_env.training.callbacks import save_model

    started, error = time.time(), None
    try:
        model.learn(config["n_timesteps"], callbacks, reset_num_timesteps=not args.resume)
    except Exception as exc:
        error = exc
    stopped = one_line(error) if error else stop.signum and signal.Signals(stop.signum).name
    if not stopped and any(getattr(c, "reached_stop_at", False) for c in callbacks):
        stopped = "stop_at"
    config["result"] = {"num_timesteps": int(model.num_timesteps), "stopped_by": stopped}
    config["result"]["wall_time_s"] = round(time.time() - started, 2)
    text = yaml.safe_dump(config, sort_keys=False)
    save_model(model, run, text, args.algo != "ppo", extra=("evaluations.npz", "monitor.csv"))
    return error


def resume_files(args: TrainArgs, norm: Any) -> dict[str, str]:
    """The files of ``args.resume`` that resuming reads, by kind (config, model, stats,
    buffer); the old pickles stand in for the npz files only with --trust-pickle."""
    from wedge_env.agents.run import (
        CONFIG,
        MODEL,
        PICKLED_REPLAY_BUFFER,
        PICKLED_STATS,
        REPLAY_BUFFER,
        STATS,
    )

    kinds = {"config": CONFIG, "model": MODEL}
    for kind, name, pickled, needed in (("stats", STATS, PICKLED_STATS, norm is not None),
                                        ("buffer", REPLAY_BUFFER, PICKLED_REPLAY_BUFFER,
                                         args.algo != "ppo")):  # fmt: skip
        if needed:
            old = args.trust_pickle and not (args.resume / name).is_file()
            kinds[kind] = pickled if old and (args.resume / pickled).is_file() else name
    missing = [name for name in kinds.values() if not (args.resume / name).is_file()]
    if missing:
        raise UserError(
            f"--resume {args.resume}: {', '.join(missing)} missing (needed to continue)"
        )
    return kinds


def resume_env(args: TrainArgs, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The env of the run to resume: its saved env id, evaluation env id and env kwargs,
    unless the command line names another id (``--env-id``, ``--eval-env-id``) or kwargs
    (merged over the saved ones).  Sets ``args.env_id`` and ``args.eval_env_id`` (checked
    against the env); returns the env kwargs."""
    from wedge_env.agents.run import CONFIG, read_config, verify_files

    try:
        verify_files(args.resume, [CONFIG], args.trust_pickle)
        saved = read_config(args.resume)
    except ValueError as exc:
        raise UserError(f"--resume: {exc}") from None
    if args.env_id == wedge_env.ENV_ID and saved["env_id"] != args.env_id:
        print(f"--resume: on the run's env {saved['env_id']} (give --env-id for another)")
        args.env_id = saved["env_id"]
    if args.eval_env_id is None and saved.get("eval_env_id", saved["env_id"]) != saved["env_id"]:
        args.eval_env_id = saved["eval_env_id"]  # the run evaluated on another id: that one
    if args.eval_env_id is not None:
        check_eval_env(args.env_id, args.eval_env_id)
    return {**(saved.get("env_kwargs") or {}), **env_kwargs}


def resume_config(args: TrainArgs, norm: dict[str, Any] | None) -> dict[str, Any]:
    """The config of the run to resume, once its files are checked (before any env is built)."""
    from wedge_env.agents.run import read_config, verify_files

    folder = args.resume
    try:
        verify_files(folder, resume_files(args, norm).values(), args.trust_pickle)
        saved = read_config(folder)
    except ValueError as exc:
        raise UserError(f"--resume: {exc}") from None
    if saved["algo"] != args.algo:
        raise UserError(f"--resume {folder}: a {saved['algo']} run; pass --algo {saved['algo']}")
    n_envs = saved.get("n_envs")
    if not isinstance(n_envs, int) or not 1 <= n_envs <= MAX_RESUMED_ENVS:
        raise UserError(
            f"--resume {folder}: n_envs must be in [1, {MAX_RESUMED_ENVS}], got {n_envs!r}"
        )
    check_limits(saved.get("hyperparams") or {}, f"--resume {folder / 'config.yaml'}")
    if args.n_envs not in (None, n_envs):
        raise UserError(f"--resume {folder}: the run used n_envs {saved.get('n_envs')}")
    if bool(saved.get("normalize")) != (norm is not None):
        raise UserError(f"--resume {folder}: its normalize was {saved.get('normalize')}")
    return saved


def resume_model(args: TrainArgs, venv: Any, norm: dict[str, Any] | None) -> Any:
    """The model of ``args.resume`` on ``venv``, nothing unpickled (without --trust-pickle):
    spaces checked before anything wraps ``venv``, then its VecNormalize statistics and
    replay buffer loaded."""
    folder, files = args.resume, resume_files(args, norm)
    model = load_resumed(args, folder / files["model"], venv)
    if norm is not None:
        venv = resumed_stats(folder / files["stats"], venv)
        venv.training = True
    model.set_env(venv)
    model.set_random_seed(args.seed)
    if args.algo != "ppo":
        resume_buffer(folder / files["buffer"], model)
    return model


def load_resumed(args: TrainArgs, path: Path, venv: Any) -> Any:
    """The resumed run's model, its spaces checked against ``venv``'s (from the zip's plain
    JSON before it loads, and on the loaded model)."""
    from wedge_env.agents.run import load_model, read_config, serialized_entries

    folder, spaces = args.resume, (venv.observation_space, venv.action_space)
    other = "--resume {}: the model has another {} than {}"
    try:
        data, _ = serialized_entries(path)
        for key, space in zip(("observation_space", "action_space"), spaces, strict=True):
            hint = data.get(key, {}).get("_shape")  # plain JSON beside the pickle
            if isinstance(hint, list) and hint != list(space.shape):
                raise UserError(other.format(folder, key.replace("_", " "), args.env_id))
        model = load_model(path, read_config(folder), spaces,
                           device=args.device, trust_pickle=args.trust_pickle)  # fmt: skip
    except UserError:
        raise
    except Exception as exc:  # a corrupt or foreign zip: SB3 raises many kinds
        raise UserError(f"--resume: cannot load {path} ({one_line(exc)})") from None
    for space in ("observation_space", "action_space"):
        if getattr(model, space) != getattr(venv, space):
            raise UserError(other.format(folder, space.replace("_", " "), args.env_id))
    return model


def resumed_stats(path: Path, venv: Any) -> Any:
    """``venv`` wrapped in the resumed run's VecNormalize statistics (npz; the old pickle
    format only under --trust-pickle, which resume_files checked)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from wedge_env.agents.run import stats_from_npz

    try:
        if path.suffix == ".npz":
            return stats_from_npz(path.read_bytes(), venv, path)
        return VecNormalize.load(str(path), venv)  # --trust-pickle: the old format
    except Exception as exc:
        raise UserError(f"--resume: cannot load {path} ({one_line(exc)})") from None


def resume_buffer(path: Path, model: Any) -> None:
    """Fill ``model``'s replay buffer from the resumed run's (npz; a pickle only under
    --trust-pickle)."""
    import pickle

    from wedge_env.agents.run import buffer_from_npz

    try:
        if path.suffix == ".npz":
            buffer_from_npz(path.read_bytes(), model.replay_buffer, path)
        else:
            model.replay_buffer = pickle.loads(path.read_bytes())  # --trust-pickle
            model.replay_buffer.device = model.device
    except Exception as exc:
        raise UserError(f"--resume: cannot load {path} ({one_line(exc)})") from None


def cli(argv: Sequence[str] | None = None) -> None:
    """The ``wedge-train`` console script: exit 0, 1 (an error in training), 2 (bad input) or
    128 + the signal that stopped it."""
    try:
        sys.exit(run_cli(main, TrainArgs, "wedge-train", args=argv, description=__doc__))
    except Exception as exc:
        print(f"wedge-train: error: {type(exc).__name__}: {one_line(exc)}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    cli()
