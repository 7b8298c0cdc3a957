"""Training configuration: the `TrainArgs` dataclass and rl-zoo3-format hyper-parameter files.

A hyper-parameter file is YAML keyed by env id, exactly as in rl-zoo3's ``hyperparams/{algo}.yml``,
so the same file works with ``python -m rl_zoo3.train --gym-packages wedge_env -conf FILE``::

    WedgeTurn-v0:
      n_timesteps: !!float 2e5          # YAML reads 2e5 without a dot as text: tag it
      policy: 'MlpPolicy'
      n_envs: 8
      normalize: "{'norm_obs': True, 'norm_reward': False}"
      learning_rate: lin_3e-4           # linear schedule from 3e-4 to 0
      policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"

The rl-zoo3 meta keys (``n_timesteps``, ``n_envs``, ``normalize``, ``env_wrapper``,
``vec_env_wrapper``, ``frame_stack``, ``noise_type``, ``noise_std``, ``monitor_kwargs``) are
consumed here; every other key must be a constructor argument of the algorithm. rl-zoo3 ``eval``s
its string values; we parse them with a small AST evaluator that accepts literals, ``dict(...)``
and attributes of ``nn``/``th``/``torch`` only, so a hyper-parameter file cannot run code.
"""

from __future__ import annotations

import ast
import difflib
import importlib
import inspect
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import yaml
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import (
    ActionNoise,
    NormalActionNoise,
    OrnsteinUhlenbeckActionNoise,
)
from stable_baselines3.common.utils import LinearSchedule

ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}
"""Algorithms the CLI trains, by their rl-zoo3 names."""

DEFAULT_ENV_ID = "WedgeTurn-v0"
HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
VEC_KINDS = ("auto", "dummy", "subproc", "native")

# rl-zoo3 keys that configure the run rather than the algorithm's constructor.
_META_KEYS = frozenset(
    {
        "n_timesteps",
        "n_envs",
        "normalize",
        "env_wrapper",
        "vec_env_wrapper",
        "frame_stack",
        "noise_type",
        "noise_std",
        "monitor_kwargs",
    }
)
# rl-zoo3 keys we recognise but do not implement: say so rather than "unknown key".
_UNSUPPORTED_KEYS = {
    "callback": "add callbacks in code via train(args, callbacks=[...])",
    "replay_buffer_class": "HER and custom replay buffers are not used for this env",
}
# Constructor arguments that the run sets itself; a file must not override them.
_RESERVED_CTOR_ARGS = frozenset(
    {"self", "env", "seed", "verbose", "device", "tensorboard_log", "_init_setup_model"}
)
# rl-zoo3 turns string values of these keys into linear schedules: "lin_3e-4".
_SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
# rl-zoo3 evaluates string values of these keys as Python expressions.
_EXPRESSION_KEYS = ("policy_kwargs", "replay_buffer_kwargs", "monitor_kwargs")
_FLOAT_TEXT = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


class TrainingError(Exception):
    """A user-facing error of the training tools; the message names the file and the problem."""


class ConfigError(TrainingError):
    """Bad command-line or `TrainArgs` values (unknown algorithm, env id, vec-env kind...)."""


class HyperparamsError(TrainingError):
    """A hyper-parameter file that is missing, not YAML, lacks the env id, or has bad keys."""


class ModelLoadError(TrainingError):
    """A model file that is missing, corrupt, or made for other spaces than the target env."""


@dataclass
class TrainArgs:
    """Everything one training run needs; `python -m training.train --help` mirrors it."""

    algo: str = "ppo"
    """Algorithm: one of `ALGOS` (ppo, sac, td3)."""
    env_id: str = DEFAULT_ENV_ID
    """Gymnasium env id; its entry in the hyper-parameter file is used."""
    seed: int = 0
    """Seed of the model, the action space and env i (seeded with seed + i)."""
    total_timesteps: int | None = None
    """Env steps to train for (all envs together); None takes `n_timesteps` from the file."""
    n_envs: int | None = None
    """Parallel envs; None takes `n_envs` from the file (1 if absent)."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of `gymnasium.make(env_id, **env_kwargs)`, for training and evaluation."""
    hyperparams_file: Path | None = None
    """rl-zoo3-format YAML keyed by env id; None is `training/hyperparams/{algo}.yml`."""
    hyperparams_override: dict[str, Any] = field(default_factory=dict)
    """Hyper-parameters replacing the file's entries (rl-zoo3's `--hyperparams key:value`)."""
    vec: str = "auto"
    """Vector env: `dummy` (one process), `subproc` (one process per env), `native` (the
    batched env of `wedge_env.vector`, through its SB3 adapter; 1.1-1.5x the PPO throughput of
    `dummy` in results/benchmarks.md) or `auto` (`native` for WedgeTurn-v0, else `dummy`)."""
    eval_freq: int = 10_000
    """Evaluate every this many env steps (all envs together); 0 disables evaluation."""
    eval_episodes: int = 5
    """Episodes per evaluation."""
    checkpoint_freq: int = 0
    """Save a checkpoint every this many env steps (all envs together); 0 disables them."""
    log_dir: Path = Path("runs")
    """Parent folder of the run directory `{env}_{algo}_s{seed}_{YYYYmmdd-HHMMSS}`."""
    run_name: str | None = None
    """Run directory name inside `log_dir`; None builds it from env, algo, seed and time."""
    progress_bar: bool = True
    """Show SB3's tqdm/rich progress bar."""
    tensorboard: bool = True
    """Write TensorBoard logs to `{run_dir}/tb`."""
    device: str = "cpu"
    """Torch device; small MLP policies train fastest on the CPU."""
    torch_threads: int = 1
    """Torch intra-op threads (process-wide); 0 keeps torch's default. One thread is fastest
    for small MLPs and makes runs bit-reproducible."""
    trained_agent: Path | None = None
    """Continue training this saved model (its VecNormalize statistics are loaded too)."""
    verbose: int = 0
    """SB3 verbosity: 0 quiet, 1 training logs, 2 debug."""


@dataclass
class Hyperparams:
    """A file entry resolved into what the run builds: model kwargs and env settings."""

    source: str
    """Where the entry came from, for error messages: `FILE [ENV_ID]`."""
    raw: dict[str, Any]
    """The entry as written (plus overrides), sorted: this is saved with the run."""
    n_timesteps: int
    n_envs: int
    normalize_kwargs: dict[str, Any] | None
    """Keyword arguments of `VecNormalize`, or None for no normalisation."""
    frame_stack: int | None
    env_wrapper: Callable[[gym.Env], gym.Env] | None
    vec_env_wrapper: Callable[[Any], Any] | None
    monitor_kwargs: dict[str, Any]
    model_kwargs: dict[str, Any]
    """Constructor arguments of the algorithm (schedules and policy_kwargs resolved)."""
    noise: tuple[str, float] | None
    """(noise_type, noise_std) of off-policy exploration noise; built with the action space."""

    def action_noise(self, action_space: gym.spaces.Space) -> ActionNoise | None:
        """The exploration noise object of `noise_type`/`noise_std`, or None."""
        if self.noise is None:
            return None
        if not isinstance(action_space, gym.spaces.Box):
            raise HyperparamsError(f"{self.source}: noise_type needs a Box action space")
        kind, std = self.noise
        mean = np.zeros(action_space.shape)
        sigma = std * np.ones(action_space.shape)
        if kind == "normal":
            return NormalActionNoise(mean=mean, sigma=sigma)
        return OrnsteinUhlenbeckActionNoise(mean=mean, sigma=sigma)


def default_hyperparams_file(algo: str) -> Path:
    """The bundled hyper-parameter file of `algo`: `training/hyperparams/{algo}.yml`."""
    return HYPERPARAMS_DIR / f"{algo}.yml"


def check_algo(algo: str) -> type[BaseAlgorithm]:
    """The SB3 class of `algo`, or a `ConfigError` that lists the choices."""
    try:
        return ALGOS[algo]
    except KeyError:
        raise ConfigError(f"unknown algorithm {algo!r}: choose one of {', '.join(ALGOS)}") from None


def read_hyperparams_file(path: Path, env_id: str) -> dict[str, Any]:
    """The entry of `env_id` in the rl-zoo3-format YAML file at `path` (a fresh dict)."""
    if not path.is_file():
        raise HyperparamsError(f"hyper-parameter file {path} not found")
    try:
        content = yaml.safe_load(path.read_text())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise HyperparamsError(f"{path}: YAML syntax error{where}: {exc.problem or exc}") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise HyperparamsError(f"{path}: not a readable YAML file: {exc}") from None
    if not isinstance(content, dict):
        raise HyperparamsError(
            f"{path}: expected a mapping from env ids to hyper-parameters "
            f"(rl-zoo3 format), got {type(content).__name__}"
        )
    if env_id not in content:
        listed = ", ".join(map(str, content)) or "none"
        raise HyperparamsError(f"{path}: no entry for env id {env_id!r} (entries: {listed})")
    entry = content[env_id]
    if not isinstance(entry, dict):
        raise HyperparamsError(
            f"{path} [{env_id}]: expected a mapping of hyper-parameters, got {type(entry).__name__}"
        )
    return dict(entry)


def resolve_hyperparams(
    entry: Mapping[str, Any], algo: str, source: str, *, n_envs: int | None = None
) -> Hyperparams:
    """Check the keys and values of a file entry and resolve them like rl-zoo3 does.

    `source` (``FILE [ENV_ID]``) starts every error message. `n_envs` overrides the entry's.
    """
    algo_cls = check_algo(algo)
    raw = {key: entry[key] for key in sorted(entry)}
    ctor_args = _constructor_args(algo_cls)
    for key in raw:
        _check_key(key, algo, ctor_args, source)
    for key, value in raw.items():
        if isinstance(value, str) and _FLOAT_TEXT.match(value.strip()):
            raise HyperparamsError(
                f"{source}: {key}: {value!r} is text, not a number (YAML reads exponents "
                f"without a dot as strings): write !!float {value} as rl-zoo3 does"
            )

    hp = dict(raw)
    n_timesteps = _positive_int(hp.pop("n_timesteps", None), "n_timesteps", source, True)
    file_n_envs = _positive_int(hp.pop("n_envs", 1), "n_envs", source, False)
    frame_stack = hp.pop("frame_stack", None)
    if frame_stack is not None:
        frame_stack = _positive_int(frame_stack, "frame_stack", source, False)
    normalize_kwargs = _normalize_kwargs(hp.pop("normalize", False), hp.get("gamma"), source)
    env_wrapper = _wrapper(hp.pop("env_wrapper", None), "env_wrapper", source)
    vec_env_wrapper = _wrapper(hp.pop("vec_env_wrapper", None), "vec_env_wrapper", source)
    noise = _noise(hp.pop("noise_type", None), hp.pop("noise_std", None), source)
    for key in _EXPRESSION_KEYS:
        if isinstance(hp.get(key), str):
            hp[key] = parse_expression(hp[key], f"{source}: {key}")
    monitor_kwargs = hp.pop("monitor_kwargs", None) or {}
    if not isinstance(monitor_kwargs, dict):
        raise HyperparamsError(f"{source}: monitor_kwargs must be a dict, got {monitor_kwargs!r}")
    if "policy_kwargs" in hp and not isinstance(hp["policy_kwargs"], dict):
        raise HyperparamsError(
            f"{source}: policy_kwargs must be a dict, got {hp['policy_kwargs']!r}"
        )
    for key in _SCHEDULE_KEYS:
        if key in hp:
            hp[key] = _schedule(hp[key], key, source)
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    hp.setdefault("policy", "MlpPolicy")
    if not isinstance(hp["policy"], str):
        raise HyperparamsError(f"{source}: policy must be a name such as 'MlpPolicy'")
    return Hyperparams(
        source=source,
        raw=raw,
        n_timesteps=n_timesteps,
        n_envs=file_n_envs if n_envs is None else n_envs,
        normalize_kwargs=normalize_kwargs,
        frame_stack=frame_stack,
        env_wrapper=env_wrapper,
        vec_env_wrapper=vec_env_wrapper,
        monitor_kwargs=monitor_kwargs,
        model_kwargs=hp,
        noise=noise,
    )


def load_hyperparams(args: TrainArgs) -> Hyperparams:
    """Read, merge with `args.hyperparams_override` and resolve the hyper-parameters of a run."""
    path = args.hyperparams_file or default_hyperparams_file(args.algo)
    entry = read_hyperparams_file(Path(path), args.env_id)
    entry.update(args.hyperparams_override)
    hp = resolve_hyperparams(entry, args.algo, f"{path} [{args.env_id}]", n_envs=args.n_envs)
    if args.total_timesteps is None and "n_timesteps" not in entry:
        raise HyperparamsError(f"{hp.source}: no n_timesteps; add it or pass --total-timesteps")
    return hp


def parse_key_values(items: list[str] | None, what: str = "--env-kwargs") -> dict[str, Any]:
    """Parse ``key=value`` (or rl-zoo3's ``key:value``) items; values via `ast.literal_eval`.

    A value that is not a Python literal but a bare word (``render_mode=rgb_array``) stays a
    string; anything else is an error.
    """
    result: dict[str, Any] = {}
    for item in items or []:
        sep = "=" if "=" in item else ":"
        key, found, text = item.partition(sep)
        key = key.strip()
        if not found or not key.isidentifier():
            raise ConfigError(f"{what}: expected key=value, got {item!r}")
        try:
            result[key] = ast.literal_eval(text.strip())
        except (ValueError, SyntaxError):
            if not re.fullmatch(r"[A-Za-z_][\w.\-/]*", text.strip()):
                raise ConfigError(
                    f"{what}: value of {key!r} is not a Python literal: {text!r}"
                ) from None
            result[key] = text.strip()
    return result


def parse_expression(text: str, where: str) -> Any:
    """Evaluate rl-zoo3's Python-expression strings without `eval`.

    Accepted: literals, lists, tuples, dicts, ``dict(k=v, ...)`` and attributes of
    ``nn``/``th``/``torch`` (``nn.ReLU``, ``th.optim.Adam``).
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise HyperparamsError(f"{where}: not a Python expression: {exc.msg} in {text!r}") from None
    return _evaluate(tree.body, where)


_TORCH_ROOTS: dict[str, Any] = {"nn": torch.nn, "th": torch, "torch": torch}


def _evaluate(node: ast.AST, where: str) -> Any:
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.List | ast.Tuple):
        values = [_evaluate(item, where) for item in node.elts]
        return values if isinstance(node, ast.List) else tuple(values)
    if isinstance(node, ast.Dict):
        if any(key is None for key in node.keys):
            raise HyperparamsError(f"{where}: ** unpacking is not supported")
        return {
            _evaluate(k, where): _evaluate(v, where)
            for k, v in zip(node.keys, node.values, strict=True)
        }
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        operand = _evaluate(node.operand, where)
        if isinstance(operand, int | float):
            return -operand if isinstance(node.op, ast.USub) else operand
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
        if node.args or any(kw.arg is None for kw in node.keywords):
            raise HyperparamsError(f"{where}: write dict(key=value, ...) with keywords only")
        return {kw.arg: _evaluate(kw.value, where) for kw in node.keywords}
    if isinstance(node, ast.Attribute):
        parts: list[str] = []
        inner: ast.AST = node
        while isinstance(inner, ast.Attribute):
            parts.insert(0, inner.attr)
            inner = inner.value
        if isinstance(inner, ast.Name) and inner.id in _TORCH_ROOTS:
            obj = _TORCH_ROOTS[inner.id]
            for part in parts:
                if part.startswith("_") or not hasattr(obj, part):
                    raise HyperparamsError(f"{where}: {inner.id}.{'.'.join(parts)} does not exist")
                obj = getattr(obj, part)
            return obj
    raise HyperparamsError(
        f"{where}: unsupported expression {ast.unparse(node)!r} (use literals, dict(...) "
        "and nn./th. attributes)"
    )


def _constructor_args(algo_cls: type[BaseAlgorithm]) -> set[str]:
    return set(inspect.signature(algo_cls.__init__).parameters) - _RESERVED_CTOR_ARGS


def _check_key(key: Any, algo: str, ctor_args: set[str], source: str) -> None:
    if not isinstance(key, str):
        raise HyperparamsError(f"{source}: key {key!r} is not a name")
    if key in _UNSUPPORTED_KEYS:
        raise HyperparamsError(
            f"{source}: rl-zoo3 key {key!r} is not supported by wedge-train: "
            f"{_UNSUPPORTED_KEYS[key]}"
        )
    if key in {"noise_type", "noise_std"} and algo == "ppo":
        raise HyperparamsError(f"{source}: {key} only applies to off-policy algorithms (sac, td3)")
    if key in _META_KEYS or key in ctor_args:
        return
    if key in _RESERVED_CTOR_ARGS:
        raise HyperparamsError(f"{source}: {key!r} is set by the run, not by the file")
    close = difflib.get_close_matches(key, sorted(ctor_args | _META_KEYS), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise HyperparamsError(f"{source}: unknown hyper-parameter {key!r} for {algo}{hint}")


def _positive_int(value: Any, key: str, source: str, required: bool) -> int:
    if value is None and not required:
        return 1
    if value is None:
        return 0  # The caller checks that --total-timesteps replaces it.
    if isinstance(value, bool) or not isinstance(value, int | float) or value < 1:
        raise HyperparamsError(f"{source}: {key} must be a positive number, got {value!r}")
    if float(value) != int(value):
        raise HyperparamsError(f"{source}: {key} must be a whole number, got {value!r}")
    return int(value)


def _normalize_kwargs(value: Any, gamma: Any, source: str) -> dict[str, Any] | None:
    if isinstance(value, str):
        value = parse_expression(value, f"{source}: normalize")
    if value is False or value is None:
        return None
    if value is True:
        kwargs: dict[str, Any] = {}
    elif isinstance(value, dict):
        allowed = {"norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon", "gamma"}
        unknown = sorted(set(value) - allowed)
        if unknown:
            raise HyperparamsError(
                f"{source}: normalize: unknown VecNormalize option(s) {unknown}; "
                f"allowed: {sorted(allowed)}"
            )
        kwargs = dict(value)
    else:
        raise HyperparamsError(
            f"{source}: normalize must be true/false or a dict such as "
            f"\"{{'norm_obs': True, 'norm_reward': False}}\", got {value!r}"
        )
    # rl-zoo3 discounts the normalised reward with the algorithm's gamma.
    if gamma is not None:
        kwargs["gamma"] = gamma
    return kwargs


def _schedule(value: Any, key: str, source: str) -> Any:
    if isinstance(value, str):
        kind, _, start = value.partition("_")
        try:
            initial = float(start)
        except ValueError:
            initial = None
        if kind != "lin" or initial is None:
            raise HyperparamsError(
                f"{source}: {key}: {value!r} is neither a number nor a schedule like 'lin_3e-4'"
            )
        # rl-zoo3's linear_schedule: progress_remaining * initial, i.e. initial -> 0.
        return LinearSchedule(start=initial, end=0.0, end_fraction=1.0)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise HyperparamsError(f"{source}: {key} must be a number or 'lin_X', got {value!r}")
    return float(value)


def _wrapper(spec: Any, key: str, source: str) -> Callable[[Any], Any] | None:
    """rl-zoo3's get_wrapper_class: a dotted class name, or a list of names / {name: kwargs}."""
    if spec is None:
        return None
    classes: list[tuple[type, dict[str, Any]]] = []
    for item in spec if isinstance(spec, list) else [spec]:
        name, kwargs = item, {}
        if isinstance(item, dict):
            if len(item) != 1:
                raise HyperparamsError(f"{source}: {key}: each item needs one class name")
            name, kwargs = next(iter(item.items()))
            kwargs = kwargs or {}
        if not isinstance(name, str) or "." not in name or not isinstance(kwargs, dict):
            raise HyperparamsError(
                f"{source}: {key}: expected 'package.module.Class' or {{Class: kwargs}}, "
                f"got {item!r}"
            )
        module_name, _, class_name = name.rpartition(".")
        try:
            wrapper_cls = getattr(importlib.import_module(module_name), class_name)
        except (ImportError, AttributeError) as exc:
            raise HyperparamsError(f"{source}: {key}: cannot import {name}: {exc}") from None
        classes.append((wrapper_cls, kwargs))
    return _Wrap(tuple(classes))


@dataclass(frozen=True)
class _Wrap:
    """Applies wrapper classes in order; a picklable object so SubprocVecEnv can ship it."""

    classes: tuple[tuple[type, dict[str, Any]], ...]

    def __call__(self, env: Any) -> Any:
        for wrapper_cls, kwargs in self.classes:
            env = wrapper_cls(env, **kwargs)
        return env


def _noise(kind: Any, std: Any, source: str) -> tuple[str, float] | None:
    if kind is None:
        if std is not None:
            raise HyperparamsError(f"{source}: noise_std needs noise_type")
        return None
    kind = str(kind).strip()
    if kind not in {"normal", "ornstein-uhlenbeck"}:
        raise HyperparamsError(
            f"{source}: noise_type must be 'normal' or 'ornstein-uhlenbeck', got {kind!r}"
        )
    if isinstance(std, bool) or not isinstance(std, int | float) or std < 0:
        raise HyperparamsError(f"{source}: noise_std must be a number >= 0, got {std!r}")
    return kind, float(std)
