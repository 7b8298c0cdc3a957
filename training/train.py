"""Train PPO, SAC or TD3 on WedgeTurn-v0 (or any Gymnasium env) with Stable-Baselines3.

    python -m training.train --algo ppo --seed 0            # also installed as `wedge-train`
    python -m training.train --algo sac --total-timesteps 20000 --env-kwargs slope_deg=10

Hyper-parameters come from rl-zoo3-format YAML keyed by env id (`training/hyperparams/{algo}.yml`
by default, see `training.config`), so the same file also works with
``python -m rl_zoo3.train --algo ppo --env WedgeTurn-v0 --gym-packages wedge_env -conf FILE``.

A run writes `{log_dir}/{env}_{algo}_s{seed}_{YYYYmmdd-HHMMSS}/`:

    config.yaml           the arguments, the resolved hyper-parameters, versions and the outcome
    model.zip             final model (also after Ctrl-C)
    vecnormalize.pkl      its VecNormalize statistics, when the run normalises
    best_model.zip        best model of the periodic evaluations, with best_vecnormalize.pkl
    checkpoints/          rl_model_{N}_steps.zip and rl_model_vecnormalize_{N}_steps.pkl
    eval/evaluations.npz  evaluation history (EvalCallback)
    monitor/, eval_monitor/  Monitor CSVs of the training and evaluation envs
    tb/                   TensorBoard logs

`load_model(path)` loads any of these models back with its VecNormalize statistics.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import io
import json
import os
import pickle
import platform
import re
import shlex
import shutil
import sys
import tempfile
import time
import warnings
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import stable_baselines3
import torch
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import (
    BaseCallback,
    CheckpointCallback,
    EvalCallback,
    ProgressBarCallback,
)
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    SubprocVecEnv,
    VecEnv,
    VecFrameStack,
    VecMonitor,
    VecNormalize,
)

import wedge_env  # noqa: F401  (registers the wedge envs)
from training.config import (
    ALGOS,
    VEC_KINDS,
    ConfigError,
    Hyperparams,
    HyperparamsError,
    ModelLoadError,
    TrainArgs,
    TrainingError,
    check_algo,
    default_hyperparams_file,
    load_hyperparams,
    parse_key_values,
    resolve_hyperparams,
)

PROG = "wedge-train"
EVAL_SEED_OFFSET = 1000
"""The evaluation env is seeded with seed + this, so it does not replay training episodes."""
CONFIG_NAME = "config.yaml"


@dataclass(frozen=True)
class RunResult:
    """Where a finished (or interrupted) run put its outputs."""

    run_dir: Path
    model_path: Path
    vecnormalize_path: Path | None
    """Final VecNormalize statistics; None when the run does not normalise."""
    best_model_path: Path | None
    """Best model of the periodic evaluations; None when none ran."""
    num_timesteps: int
    interrupted: bool
    """True when Ctrl-C (KeyboardInterrupt) stopped training early; the model is still saved."""
    wall_time_s: float


# --------------------------------------------------------------------------- atomic writes


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write `data` to `path` through a temporary file in the same folder and `os.replace`,
    so a reader never sees a half-written file (also when the writer is interrupted)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_model_files(model: BaseAlgorithm, model_path: Path, stats_path: Path) -> Path | None:
    """Save `model` and, if its env is normalised, the VecNormalize statistics, atomically.

    Returns the statistics path, or None when there is no VecNormalize.
    """
    buffer = io.BytesIO()
    model.save(buffer)
    atomic_write_bytes(model_path, buffer.getvalue())
    vec_normalize = model.get_vec_normalize_env()
    if vec_normalize is None:
        return None
    # VecNormalize.save pickles the wrapper (its __getstate__ drops the wrapped env).
    atomic_write_bytes(stats_path, pickle.dumps(vec_normalize))
    return stats_path


def _write_config(path: Path, config: dict[str, Any]) -> None:
    text = yaml.safe_dump(_plain(config), sort_keys=False, default_flow_style=False)
    atomic_write_bytes(path, text.encode())


def _plain(value: Any) -> Any:
    """YAML-safe copy: paths and classes as text, tuples as lists."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if value is None or isinstance(value, bool):
        return value
    for kind in (int, float, str):  # also their subclasses (numpy floats, TorchVersion)
        if isinstance(value, kind):
            return kind(value)
    if isinstance(value, type):
        return f"{value.__module__}.{value.__qualname__}"
    return str(value)


# --------------------------------------------------------------------------- environments


def check_env_id(env_id: str) -> gym.envs.registration.EnvSpec:
    """The registered spec of `env_id`, or a `ConfigError` saying how to register it."""
    try:
        return gym.spec(env_id)
    except gym.error.Error as exc:
        wedge = sorted(k for k in gym.registry if "Wedge" in k) or ["none registered yet"]
        raise ConfigError(
            f"unknown env id {env_id!r} ({exc}); wedge envs: {', '.join(wedge)}; "
            "use --gym-packages PACKAGE to register envs from another package"
        ) from None


def native_vec_env_factory() -> Callable[..., VecEnv]:
    """The SB3 VecEnv adapter of the native batched env (`wedge_env.vector`), or a `ConfigError`."""
    try:
        from wedge_env.vector import make_sb3_vec_env  # type: ignore[attr-defined]
    except ImportError as exc:
        raise ConfigError(
            "--vec native needs wedge_env.vector.make_sb3_vec_env, which is not available "
            f"({exc}); use --vec dummy or --vec subproc"
        ) from None
    return make_sb3_vec_env


def make_native_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any]) -> VecEnv:
    """`--vec native`: the only place that knows the adapter's name and signature."""
    # Unmonitored: build_vec_env adds the VecMonitor with the run's CSV file.
    factory = native_vec_env_factory()
    return factory(n_envs, seed=seed, env_kwargs=env_kwargs, monitor=False, env_id=env_id)


def build_vec_env(
    args: TrainArgs,
    hp: Hyperparams,
    *,
    n_envs: int,
    seed: int,
    monitor_dir: Path | None,
    vec: str,
    vec_monitor: bool = False,
) -> VecEnv:
    """The monitored vector env of a run, before VecNormalize and frame stacking.

    The envs of `dummy`/`subproc` get one Monitor each; with `vec_monitor` (always for
    `native`) the whole VecEnv gets one VecMonitor instead.
    """
    spec = check_env_id(args.env_id)
    if vec == "native" or vec_monitor:
        if vec == "native":
            if hp.env_wrapper is not None:
                raise ConfigError(f"{hp.source}: env_wrapper cannot wrap the native vector env")
            venv: VecEnv = make_native_vec_env(args.env_id, n_envs, seed, dict(args.env_kwargs))
        else:
            wrap = hp.env_wrapper or (lambda env: env)
            make = partial(gym.make, spec, **args.env_kwargs)
            venv = DummyVecEnv([lambda: wrap(make()) for _ in range(n_envs)])
            venv.seed(seed)
        if monitor_dir is not None:
            monitor_dir.mkdir(parents=True, exist_ok=True)
        filename = None if monitor_dir is None else str(monitor_dir / "vec")
        venv = VecMonitor(venv, filename=filename, **hp.monitor_kwargs)
    else:
        # A spec (not an id) travels to subprocesses that never imported wedge_env.
        venv = make_vec_env(
            partial(gym.make, spec),
            n_envs=n_envs,
            seed=seed,
            env_kwargs=dict(args.env_kwargs),
            monitor_dir=None if monitor_dir is None else str(monitor_dir),
            monitor_kwargs=hp.monitor_kwargs,
            wrapper_class=hp.env_wrapper,
            vec_env_cls=SubprocVecEnv if vec == "subproc" else DummyVecEnv,
        )
    if hp.vec_env_wrapper is not None:
        venv = hp.vec_env_wrapper(venv)
    return venv


def _finish_env(
    venv: VecEnv, hp: Hyperparams, *, eval_env: bool, stats_path: Path | None = None
) -> VecEnv:
    """Add VecNormalize (fresh, or loaded from `stats_path`) and frame stacking, like rl-zoo3.

    The evaluation env neither updates the statistics (EvalCallback copies the training
    env's before each evaluation) nor normalises rewards, so it reports true returns.
    """
    if stats_path is not None:
        venv = _load_vecnormalize(stats_path, venv)
        venv.training = not eval_env
        if eval_env:
            venv.norm_reward = False
    elif hp.normalize_kwargs is not None:
        kwargs = dict(hp.normalize_kwargs)
        if eval_env:
            kwargs.update(training=False, norm_reward=False)
        venv = VecNormalize(venv, **kwargs)
    if hp.frame_stack is not None:
        venv = VecFrameStack(venv, hp.frame_stack)
    return venv


def _close(venv: VecEnv | None) -> None:
    if venv is None:
        return
    try:
        venv.close()
    except (EOFError, BrokenPipeError, ConnectionResetError):
        pass  # Subprocess workers that Ctrl-C already stopped.


# --------------------------------------------------------------------------- callbacks


class SaveBestModel(BaseCallback):
    """`EvalCallback.callback_on_new_best`: save best_model.zip and its VecNormalize atomically."""

    def __init__(self, run_dir: Path) -> None:
        super().__init__()
        self.run_dir = run_dir

    def _on_step(self) -> bool:
        save_model_files(
            self.model, self.run_dir / "best_model.zip", self.run_dir / "best_vecnormalize.pkl"
        )
        return True


def _callbacks(
    args: TrainArgs, hp: Hyperparams, run_dir: Path, n_envs: int
) -> tuple[list[BaseCallback], VecEnv | None]:
    callbacks: list[BaseCallback] = []
    if args.progress_bar:
        callbacks.append(ProgressBarCallback())
    if args.checkpoint_freq > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(args.checkpoint_freq // n_envs, 1),
                save_path=str(run_dir / "checkpoints"),
                name_prefix="rl_model",
                save_vecnormalize=True,
            )
        )
    eval_venv = None
    if args.eval_freq > 0:
        eval_venv = build_vec_env(
            args,
            hp,
            n_envs=1,
            seed=args.seed + EVAL_SEED_OFFSET,
            monitor_dir=run_dir / "eval_monitor",
            vec="dummy",
            # EvalCallback syncs VecNormalize only along identical wrapper chains.
            vec_monitor=args.vec == "native",
        )
        eval_venv = _finish_env(eval_venv, hp, eval_env=True)
        callbacks.append(
            EvalCallback(
                eval_venv,
                callback_on_new_best=SaveBestModel(run_dir),
                n_eval_episodes=args.eval_episodes,
                eval_freq=max(args.eval_freq // n_envs, 1),
                log_path=str(run_dir / "eval"),
                deterministic=True,
                verbose=args.verbose,
            )
        )
    return callbacks, eval_venv


def _close_progress_bars(callbacks: Sequence[BaseCallback]) -> None:
    """On Ctrl-C SB3 skips `on_training_end`; close the bar so the terminal is left clean."""
    for callback in callbacks:
        if isinstance(callback, ProgressBarCallback) and hasattr(callback, "pbar"):
            callback.pbar.close()


# --------------------------------------------------------------------------- training


def resolve_vec(args: TrainArgs) -> str:
    """The vector env kind that `auto` stands for: the native batched env where it exists."""
    if args.vec != "auto":
        return args.vec
    return "native" if args.env_id == "WedgeTurn-v0" else "dummy"


def check_args(args: TrainArgs) -> None:
    """Reject impossible `TrainArgs` before anything is built."""
    check_algo(args.algo)
    if args.vec not in VEC_KINDS:
        raise ConfigError(
            f"unknown vec-env kind {args.vec!r}: choose one of {', '.join(VEC_KINDS)}"
        )
    for name in ("total_timesteps", "n_envs"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise ConfigError(f"{name} must be >= 1, got {value}")
    for name in ("eval_freq", "checkpoint_freq", "torch_threads"):
        if getattr(args, name) < 0:
            raise ConfigError(f"{name} must be >= 0, got {getattr(args, name)}")
    if args.eval_episodes < 1:
        raise ConfigError(f"eval_episodes must be >= 1, got {args.eval_episodes}")
    if args.run_name is not None and not re.fullmatch(r"[\w.\-]+", args.run_name):
        raise ConfigError(f"run_name must be a plain folder name, got {args.run_name!r}")
    spec = check_env_id(args.env_id)
    try:  # One env up front: bad kwargs fail here, not inside subprocess workers.
        gym.make(spec, **args.env_kwargs).close()
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"--env-kwargs: {args.env_id} rejected {args.env_kwargs}: {exc}"
        ) from None
    if resolve_vec(args) == "native":
        native_vec_env_factory()


def make_run_dir(args: TrainArgs) -> Path:
    """Create `{log_dir}/{env}_{algo}_s{seed}_{YYYYmmdd-HHMMSS}` (suffixed -2, -3... if taken)."""
    name = args.run_name or (
        f"{args.env_id.replace('/', '-')}_{args.algo}_s{args.seed}_{time.strftime('%Y%m%d-%H%M%S')}"
    )
    args.log_dir.mkdir(parents=True, exist_ok=True)
    for attempt in range(1, 1000):
        run_dir = args.log_dir / (name if attempt == 1 else f"{name}-{attempt}")
        try:
            run_dir.mkdir()
        except FileExistsError:
            continue
        return run_dir
    raise ConfigError(f"{args.log_dir}: could not create a fresh run directory for {name}")


def train(
    args: TrainArgs, callbacks: Sequence[BaseCallback] = (), command: str | None = None
) -> RunResult:
    """Run one training as configured by `args` and save everything in a new run directory.

    `callbacks` are added to the run's own (progress bar, checkpoints, evaluation). Ctrl-C
    (KeyboardInterrupt) ends training early; the model and its statistics are still saved.
    """
    check_args(args)
    args = dataclasses.replace(args, vec=resolve_vec(args))
    hp = load_hyperparams(args)
    total_timesteps = args.total_timesteps or hp.n_timesteps
    algo_cls = ALGOS[args.algo]
    if args.torch_threads > 0:
        torch.set_num_threads(args.torch_threads)

    run_dir = make_run_dir(args)
    config = _run_config(args, hp, total_timesteps, command)
    _write_config(run_dir / CONFIG_NAME, config)

    venv: VecEnv | None = None
    eval_venv: VecEnv | None = None
    try:
        try:
            venv = build_vec_env(
                args,
                hp,
                n_envs=hp.n_envs,
                seed=args.seed,
                monitor_dir=run_dir / "monitor",
                vec=args.vec,
            )
            if args.trained_agent is not None:
                model = _continue_from(args, hp, venv, run_dir)
            else:
                venv = _finish_env(venv, hp, eval_env=False)
                model = _new_model(algo_cls, args, hp, venv, run_dir)
            venv = model.get_env()
            run_callbacks, eval_venv = _callbacks(args, hp, run_dir, hp.n_envs)
        except TrainingError:
            # Nothing was trained: leave no run directory behind.
            shutil.rmtree(run_dir, ignore_errors=True)
            raise
        all_callbacks = [*run_callbacks, *callbacks]
        start = time.perf_counter()
        interrupted = False
        try:
            with warnings.catch_warnings():
                # SB3's bar is tqdm.rich, which warns that it is experimental on every run.
                warnings.filterwarnings("ignore", message="rich is experimental")
                model.learn(
                    total_timesteps=total_timesteps,
                    callback=all_callbacks,
                    tb_log_name=args.algo.upper(),
                    reset_num_timesteps=args.trained_agent is None,
                )
        except KeyboardInterrupt:
            interrupted = True
            _close_progress_bars(all_callbacks)
        wall_time_s = time.perf_counter() - start
        stats_path = save_model_files(model, run_dir / "model.zip", run_dir / "vecnormalize.pkl")
    finally:
        _close(venv)
        _close(eval_venv)

    best = run_dir / "best_model.zip"
    result = RunResult(
        run_dir=run_dir,
        model_path=run_dir / "model.zip",
        vecnormalize_path=stats_path,
        best_model_path=best if best.is_file() else None,
        num_timesteps=model.num_timesteps,
        interrupted=interrupted,
        wall_time_s=wall_time_s,
    )
    config["result"] = {
        "num_timesteps": result.num_timesteps,
        "interrupted": interrupted,
        "wall_time_s": round(wall_time_s, 3),
    }
    _write_config(run_dir / CONFIG_NAME, config)
    return result


def _run_config(
    args: TrainArgs, hp: Hyperparams, total_timesteps: int, command: str | None
) -> dict[str, Any]:
    return {
        "command": command,
        "args": dataclasses.asdict(args),
        "hyperparams_file": str(args.hyperparams_file or default_hyperparams_file(args.algo)),
        # The entry as rl-zoo3 would save it (config.yml), overrides merged.
        "hyperparams": hp.raw,
        "resolved": {
            "total_timesteps": total_timesteps,
            "n_envs": hp.n_envs,
            "normalize": hp.normalize_kwargs,
            "frame_stack": hp.frame_stack,
            "model_kwargs": hp.model_kwargs,
        },
        "versions": {
            "python": platform.python_version(),
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "gymnasium": gym.__version__,
        },
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def _new_model(
    algo_cls: type[BaseAlgorithm], args: TrainArgs, hp: Hyperparams, venv: VecEnv, run_dir: Path
) -> BaseAlgorithm:
    kwargs = dict(hp.model_kwargs)
    noise = hp.action_noise(venv.action_space)
    if noise is not None:
        kwargs["action_noise"] = noise
    try:
        return algo_cls(
            env=venv,
            seed=args.seed,
            device=args.device,
            verbose=args.verbose,
            tensorboard_log=str(run_dir / "tb") if args.tensorboard else None,
            **kwargs,
        )
    except (TypeError, ValueError, AssertionError, KeyError) as exc:
        raise HyperparamsError(
            f"{hp.source}: {args.algo} rejected the hyper-parameters: {exc}"
        ) from exc


def _continue_from(args: TrainArgs, hp: Hyperparams, venv: VecEnv, run_dir: Path) -> BaseAlgorithm:
    """Load `args.trained_agent` with its statistics onto the fresh training env."""
    assert args.trained_agent is not None
    path, algo = _check_model_file(Path(args.trained_agent), args.algo)
    venv = _finish_env(venv, hp, eval_env=False, stats_path=vecnormalize_path(path))
    model = _load_algo(path, algo, args.device)
    _check_spaces(model, venv, path)
    model.set_env(venv)
    model.set_random_seed(args.seed)
    model.verbose = args.verbose
    if args.tensorboard:
        model.tensorboard_log = str(run_dir / "tb")
    return model


# --------------------------------------------------------------------------- loading


def vecnormalize_path(model_path: Path) -> Path | None:
    """The VecNormalize statistics saved beside `model_path`, or None if there are none."""
    stem = model_path.with_suffix("").name
    folder = model_path.parent
    candidates = [folder / f"{stem.removesuffix('model')}vecnormalize.pkl"]
    checkpoint = re.fullmatch(r"(?P<prefix>.+)_(?P<steps>\d+)_steps", stem)
    if checkpoint:
        candidates.insert(
            0, folder / f"{checkpoint['prefix']}_vecnormalize_{checkpoint['steps']}_steps.pkl"
        )
    candidates.append(folder / stem / "vecnormalize.pkl")  # rl-zoo3's layout
    return next((c for c in candidates if c.is_file()), None)


def _run_config_of(model_path: Path) -> dict[str, Any] | None:
    """The config.yaml of the run that saved `model_path` (beside it or one folder up)."""
    for folder in (model_path.parent, model_path.parent.parent):
        path = folder / CONFIG_NAME
        if path.is_file():
            try:
                config = yaml.safe_load(path.read_text())
            except yaml.YAMLError as exc:
                raise ModelLoadError(f"{path}: run config is not valid YAML: {exc}") from None
            return config if isinstance(config, dict) else None
    return None


def _check_model_file(path: Path, algo: str | None) -> tuple[Path, str]:
    """Check that `path` is an SB3 model zip and find its algorithm (or check `algo`)."""
    if path.is_dir():
        path = path / "model.zip"
    if not path.is_file():
        raise ModelLoadError(f"model file {path} not found")
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError, UnicodeDecodeError, OSError) as exc:
        raise ModelLoadError(
            f"{path}: not a Stable-Baselines3 model (corrupt or another format): {exc}"
        ) from None
    # Each algorithm saves attributes the others lack.
    markers = {"ppo": "clip_range", "td3": "policy_delay", "sac": "target_entropy"}
    found = next((name for name, key in markers.items() if key in data), None)
    if found is None:
        raise ModelLoadError(f"{path}: saved by an algorithm other than {', '.join(ALGOS)}")
    if algo is not None and algo != found:
        check_algo(algo)
        raise ModelLoadError(f"{path}: this is a {found} model, not {algo}")
    return path, found


def _load_algo(path: Path, algo: str, device: str) -> BaseAlgorithm:
    try:
        return ALGOS[algo].load(path, device=device)
    except (ValueError, KeyError, RuntimeError, EOFError, pickle.UnpicklingError) as exc:
        raise ModelLoadError(f"{path}: cannot load the {algo} model: {exc}") from None


def _check_spaces(model: BaseAlgorithm, env: VecEnv | gym.Env, path: Path) -> None:
    for what in ("observation_space", "action_space"):
        ours, theirs = getattr(model, what), getattr(env, what)
        if ours != theirs:
            raise ModelLoadError(
                f"{path}: the model was trained for another {what.replace('_', ' ')}: "
                f"model {ours} vs env {theirs}"
            )


def _load_vecnormalize(path: Path, venv: VecEnv) -> VecNormalize:
    try:
        return VecNormalize.load(str(path), venv)
    except (ValueError, AssertionError) as exc:
        raise ModelLoadError(f"{path}: VecNormalize statistics do not fit the env: {exc}") from None
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError) as exc:
        raise ModelLoadError(f"{path}: corrupt VecNormalize statistics: {exc}") from None


def load_model(
    path: str | Path,
    env: gym.Env | VecEnv | str | None = None,
    *,
    algo: str | None = None,
    device: str = "cpu",
) -> tuple[BaseAlgorithm, VecNormalize | None]:
    """Load a saved model and the VecNormalize statistics saved beside it.

    `path` is a model zip or a run directory (its model.zip). `env` is the env the model
    will act in: an env, a VecEnv or an env id; None rebuilds the run's env from its
    config.yaml (env id, env kwargs, env_wrapper). The model's observation and action spaces
    must match it. The statistics come back as a `VecNormalize` around that env, frozen for
    evaluation (training=False, norm_reward=False), or None when the run did not normalise:
    evaluate with `evaluate_policy(model, vec_normalize or env)`.
    Every problem raises `ModelLoadError` naming the file.
    """
    path, found_algo = _check_model_file(Path(path), algo)
    model = _load_algo(path, found_algo, device)
    config = _run_config_of(path)
    target = _target_env(env, config, path)
    stats = vecnormalize_path(path)
    if target is None:
        if stats is not None:
            raise ModelLoadError(
                f"{path}: has VecNormalize statistics {stats.name} but no run config.yaml to "
                "rebuild its env from; pass env="
            )
        return model, None
    _check_spaces(model, target, path)
    if stats is None:
        return model, None
    vec_normalize = _load_vecnormalize(stats, target)
    vec_normalize.training = False
    vec_normalize.norm_reward = False
    return model, vec_normalize


def _target_env(
    env: gym.Env | VecEnv | str | None, config: dict[str, Any] | None, path: Path
) -> VecEnv | None:
    run_args = (config or {}).get("args") or {}
    if isinstance(env, VecEnv):
        return env
    if isinstance(env, gym.Env):
        return DummyVecEnv([lambda: env])
    env_id = env if isinstance(env, str) else run_args.get("env_id")
    if env_id is None:
        return None
    spec = check_env_id(env_id)
    same_env = env_id == run_args.get("env_id")
    env_kwargs = (run_args.get("env_kwargs") or {}) if same_env else {}
    wrapper = None
    if same_env and config and isinstance(config.get("hyperparams"), dict):
        try:
            hp = resolve_hyperparams(
                config["hyperparams"], run_args.get("algo", "ppo"), f"{path.parent / CONFIG_NAME}"
            )
        except HyperparamsError as exc:
            raise ModelLoadError(str(exc)) from None
        wrapper = hp.env_wrapper
    return make_vec_env(
        partial(gym.make, spec), n_envs=1, env_kwargs=env_kwargs, wrapper_class=wrapper
    )


# --------------------------------------------------------------------------- command line


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `python -m training.train` / `wedge-train`."""
    d = TrainArgs()
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Train PPO, SAC or TD3 (Stable-Baselines3) on WedgeTurn-v0 or any Gymnasium env. "
            "Hyper-parameters come from rl-zoo3-format YAML keyed by env id."
        ),
        epilog=(
            "A run writes LOG_DIR/{env}_{algo}_s{seed}_{YYYYmmdd-HHMMSS}/ with config.yaml, "
            "model.zip, vecnormalize.pkl, best_model.zip, checkpoints/, eval/, monitor CSVs and "
            "tb/. Ctrl-C stops training and still saves a loadable model (exit status 130); "
            "bad input exits with status 2 and a message naming the file and the problem."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    add = parser.add_argument
    add("--algo", choices=sorted(ALGOS), default=d.algo, help="RL algorithm")
    add("--env", dest="env_id", default=d.env_id, help="Gymnasium env id")
    add("--seed", type=int, default=d.seed, help="random seed (env i gets seed + i)")
    add(
        "-n",
        "--total-timesteps",
        type=int,
        default=None,
        help="env steps to train for; default: n_timesteps of the hyper-parameter file",
    )
    add("--n-envs", type=int, default=None, help="parallel envs; default: n_envs of the file")
    add(
        "--env-kwargs",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="gymnasium.make keyword arguments; values are Python literals (ast.literal_eval)",
    )
    add(
        "--hyperparams",
        "-conf",
        "--conf-file",
        dest="hyperparams_file",
        type=Path,
        default=None,
        metavar="FILE",
        help="rl-zoo3-format YAML keyed by env id; default: training/hyperparams/{algo}.yml",
    )
    add(
        "-params",
        "--hp",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="override entries of the hyper-parameter file (like rl-zoo3's --hyperparams)",
    )
    add("--vec", choices=VEC_KINDS, default=d.vec, help="vector env implementation")
    add("--eval-freq", type=int, default=d.eval_freq, help="evaluate every N env steps; 0: never")
    add("--eval-episodes", type=int, default=d.eval_episodes, help="episodes per evaluation")
    add(
        "--checkpoint-freq",
        type=int,
        default=d.checkpoint_freq,
        help="save a checkpoint every N env steps; 0: never",
    )
    add("--log-dir", type=Path, default=d.log_dir, help="parent folder of the run directory")
    add("--run-name", default=None, help="run directory name; default: {env}_{algo}_s{seed}_{time}")
    add(
        "--progress-bar",
        action=argparse.BooleanOptionalAction,
        default=d.progress_bar,
        help="show a progress bar",
    )
    add(
        "--tensorboard",
        action=argparse.BooleanOptionalAction,
        default=d.tensorboard,
        help="write TensorBoard logs to RUN_DIR/tb",
    )
    add("--device", default=d.device, help="torch device")
    add("--torch-threads", type=int, default=d.torch_threads, help="torch threads; 0: default")
    add(
        "-i",
        "--trained-agent",
        type=Path,
        default=None,
        metavar="MODEL_ZIP",
        help="continue training this model (its VecNormalize statistics are loaded too)",
    )
    add(
        "--gym-packages",
        nargs="+",
        default=[],
        metavar="MODULE",
        help="import these modules first, to register their envs",
    )
    add("-v", "--verbose", type=int, default=d.verbose, help="SB3 verbosity (0, 1, 2)")
    return parser


def args_from_namespace(ns: argparse.Namespace) -> TrainArgs:
    """`TrainArgs` from parsed command-line arguments."""
    fields = {f.name for f in dataclasses.fields(TrainArgs)}
    values = {k: v for k, v in vars(ns).items() if k in fields}
    values["env_kwargs"] = parse_key_values(ns.env_kwargs, "--env-kwargs")
    values["hyperparams_override"] = parse_key_values(ns.hp, "--hp")
    return TrainArgs(**values)


def main(argv: Sequence[str] | None = None) -> int:
    """Parse `argv`, train, print where the outputs went; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    ns = parser.parse_args(argv)
    try:
        for package in ns.gym_packages:
            try:
                importlib.import_module(package)
            except ImportError as exc:
                raise ConfigError(f"--gym-packages: cannot import {package}: {exc}") from None
        args = args_from_namespace(ns)
        result = train(args, command=shlex.join([PROG, *argv]))
    except TrainingError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    status = "interrupted after" if result.interrupted else "trained for"
    print(f"{status} {result.num_timesteps} steps in {result.wall_time_s:.1f} s")
    print(f"run directory: {result.run_dir}")
    print(f"model:         {result.model_path}")
    if result.vecnormalize_path is not None:
        print(f"VecNormalize:  {result.vecnormalize_path}")
    if result.best_model_path is not None:
        print(f"best model:    {result.best_model_path}")
    return 130 if result.interrupted else 0  # 128 + SIGINT, the shell's code for Ctrl-C


def cli() -> None:
    """Entry point of the `wedge-train` console script."""
    sys.exit(main())


if __name__ == "__main__":
    cli()
