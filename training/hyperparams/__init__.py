"""Hyper-parameter files: plain YAML keyed by env id, in rl-zoo3's format.

The packaged files (``training/hyperparams/{algo}.yml``) are read unchanged by
``python -m rl_zoo3.train --algo ALGO --env ENV_ID --gym-packages wedge_env -conf FILE``.
An entry holds the algorithm's constructor arguments plus rl-zoo3's ``n_timesteps``,
``n_envs``, ``normalize`` (true, false or a mapping of VecNormalize arguments),
``env_kwargs`` (a mapping), ``noise_type`` and ``noise_std``.  ``lin_X`` is a linear
schedule from X to 0 (``learning_rate``, ``clip_range``, ``clip_range_vf``).

A hyper-parameter file cannot run code.  Keys that make rl-zoo3 import code (``env_wrapper``,
``vec_env_wrapper``, ``callback``, ``frame_stack``, ``replay_buffer_class``, a dotted
``policy``) and Python strings where rl-zoo3 would ``eval`` them are refused; YAML is read
with ``yaml.safe_load``.  ``policy_kwargs.activation_fn`` may name one of
:data:`ACTIVATIONS` (an extension: rl-zoo3 needs a class there, so such a file is ours only).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from wedge_env.agents.run import ACTIVATIONS as ACTIVATIONS  # re-exported: documented here
from wedge_env.agents.run import NUMBER as _NUMBER
from wedge_env.agents.run import constructor_kwargs, read_yaml
from wedge_env.training.cli import UserError

HYPERPARAMS_DIR = Path(__file__).resolve().parent
CODE_KEYS = ("env_wrapper", "vec_env_wrapper", "callback", "frame_stack", "replay_buffer_class")
# rl-zoo3 evals these when they are strings; here they must be YAML mappings.
MAPPING_KEYS = ("normalize", "policy_kwargs", "replay_buffer_kwargs", "env_kwargs")
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon")


def hyperparams_name(path: Path) -> str:
    """How config.yaml names the hyper-parameter file: a file shipped with the package by
    its place in the package (``wedge_env/training/hyperparams/ppo.yml``), not by the
    machine path of the install; the user's own file as the user gave it."""
    try:
        inside = Path(path).resolve().relative_to(HYPERPARAMS_DIR.resolve())
    except ValueError:
        return str(path)
    return f"wedge_env/training/hyperparams/{inside.as_posix()}"


def read_file(path: Path, what: str) -> Any:
    """The content of the YAML file ``path`` (:func:`wedge_env.agents.run.read_yaml`), its
    errors as UserError."""
    try:
        return read_yaml(path, what)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def read_hyperparams(path: Path, env_id: str) -> dict[str, Any]:
    """The entry of ``env_id`` in the hyper-parameter file ``path``, checked to run no code."""
    content = read_file(path, "hyper-parameter file")
    entry = content.get(env_id) if isinstance(content, dict) else None
    if not isinstance(entry, dict):
        listed = ", ".join(map(str, content)) if isinstance(content, dict) else "none"
        raise UserError(f"{path}: no mapping for env id {env_id!r} (entries: {listed})")
    where = f"{path} [{env_id}]"
    for key, value in entry.items():
        if key in CODE_KEYS:
            raise UserError(
                f"{where}: key {key!r} is refused: it would import code, and a "
                "hyper-parameter file cannot run code"
            )
        if key == "policy" and (not isinstance(value, str) or "." in value):
            raise UserError(f"{where}: policy must be a name such as MlpPolicy, not {value!r}")
        if key in MAPPING_KEYS and isinstance(value, str):
            raise UserError(f"{where}: {key} is a Python string; write a YAML mapping")
        if isinstance(value, str) and _NUMBER.fullmatch(value):
            raise UserError(f"{where}: {key}: YAML reads {value} as text; write !!float {value}")
    check_limits(entry, where)
    return dict(entry)


def normalize_kwargs(hp: dict[str, Any], where: str) -> dict[str, Any] | None:
    """VecNormalize's arguments of an entry (None: no normalisation), with the algorithm's
    gamma as rl-zoo3 adds it."""
    value = hp.get("normalize", False)
    if value is False:
        return None
    kwargs = {} if value is True else value
    if not isinstance(kwargs, dict) or not set(kwargs) <= set(NORMALIZE_KEYS):
        raise UserError(f"{where}: normalize must be true, false or a mapping of {NORMALIZE_KEYS}")
    return {**kwargs, "gamma": hp["gamma"]} if "gamma" in hp else dict(kwargs)


def model_kwargs(hp: dict[str, Any], where: str, n_actions: int) -> dict[str, Any]:
    """The algorithm's constructor arguments of an entry, resolved as rl-zoo3 does
    (:func:`wedge_env.agents.run.constructor_kwargs`, which also rebuilds a saved model)."""
    try:
        return constructor_kwargs(hp, n_actions)
    except ValueError as exc:
        raise UserError(f"{where}: {exc}") from None


# ----------------------------------------------------------------------------------- limits

#: The most a hyper-parameter file may ask for: past these a small file exhausts memory
#: (``net_arch: [100000000]``, ``n_envs: 10**8``) or runs for ever.
MAX_ENVS = 4096
MAX_WIDTH, MAX_DEPTH = 4096, 16
MAX_TRANSITIONS = 2**23  # n_steps × n_envs (PPO's rollout), batch_size, buffer_size
MAX_EPOCHS, MAX_GRADIENT_STEPS = 1000, 10_000
MAX_TIMESTEPS = 10**12

#: key: the largest value of a positive integer
POSITIVE_INTS = {
    "n_envs": MAX_ENVS,
    "n_steps": MAX_TRANSITIONS,
    "batch_size": MAX_TRANSITIONS,
    "n_epochs": MAX_EPOCHS,
    "buffer_size": MAX_TRANSITIONS,
    "policy_delay": MAX_GRADIENT_STEPS,
}
#: key: (low, high, whether low itself is allowed); every value finite
INTERVALS = {
    "gamma": (0.0, 1.0, False),
    "gae_lambda": (0.0, 1.0, True),
    "tau": (0.0, 1.0, False),
    "vf_coef": (0.0, math.inf, True),
    "max_grad_norm": (0.0, math.inf, False),
    "target_policy_noise": (0.0, math.inf, True),
    "target_noise_clip": (0.0, math.inf, True),
    "noise_std": (0.0, math.inf, True),
}
#: schedules (a number or lin_X): their start must be in (0, 1000]
SCHEDULES = ("learning_rate", "clip_range", "clip_range_vf")


def _integer(value: Any, low: int, high: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _within(value: Any, low: float, high: float, closed: bool = True) -> bool:
    return _finite(value) and (low <= value if closed else low < value) and value <= high


def _schedule_start(value: Any) -> Any:
    """A schedule's start: the number, X of ``lin_X``, or None for anything else."""
    if isinstance(value, str):
        start = value.removeprefix("lin_")
        return float(start) if start != value and _NUMBER.fullmatch(start) else None
    return value


def _net_arch_ok(arch: Any) -> bool:
    layers = list(arch.values()) if isinstance(arch, dict) else [arch]
    return all(
        isinstance(widths, list)
        and len(widths) <= MAX_DEPTH
        and all(_integer(w, 1, MAX_WIDTH) for w in widths)
        for widths in layers
    )


def _ent_coef_ok(value: Any) -> bool:
    if isinstance(value, str) and (value == "auto" or value.startswith("auto_")):
        start = value.removeprefix("auto_")
        return value == "auto" or (_NUMBER.fullmatch(start) is not None and float(start) > 0)
    return _within(value, 0.0, math.inf)


def _range_errors(hp: dict[str, Any]) -> Iterator[str]:
    """The numeric keys of ``hp`` out of range, as 'KEY must be ..., got VALUE'."""
    for key, high in POSITIVE_INTS.items():
        if key in hp and not _integer(hp[key], 1, high):
            yield f"{key} must be an integer in [1, {high}], got {hp[key]!r}"
    for key, (low, high, closed) in INTERVALS.items():
        if key in hp and not _within(hp[key], low, high, closed):
            side = "[" if closed else "("
            yield f"{key} must be a finite number in {side}{low}, {high}], got {hp[key]!r}"
    for key in SCHEDULES:
        if key in hp and not (key == "clip_range_vf" and hp[key] is None):
            if not _within(_schedule_start(hp[key]), 0.0, 1000.0, closed=False):
                yield f"{key} must be a number or lin_X in (0, 1000], got {hp[key]!r}"
    steps = hp.get("n_timesteps", 1)
    if not _within(steps, 0, MAX_TIMESTEPS, closed=False):
        yield f"n_timesteps must be a finite number in (0, {MAX_TIMESTEPS:.0e}], got {steps!r}"
    n_steps, n_envs = hp.get("n_steps", 1), hp.get("n_envs", 1)
    if _integer(n_steps, 1, MAX_TRANSITIONS) and _integer(n_envs, 1, MAX_ENVS):
        if n_steps * n_envs > MAX_TRANSITIONS:
            yield f"n_steps × n_envs must be at most {MAX_TRANSITIONS}, got {n_steps} × {n_envs}"


def _form_errors(hp: dict[str, Any]) -> Iterator[str]:
    """The keys of ``hp`` with several forms (net_arch, train_freq, gradient_steps,
    learning_starts, ent_coef, log_std_init) that are out of range, and private keys."""
    policy_kwargs = hp.get("policy_kwargs") or {}
    policy_kwargs = policy_kwargs if isinstance(policy_kwargs, dict) else {}
    if "net_arch" in policy_kwargs and not _net_arch_ok(policy_kwargs["net_arch"]):
        yield (
            f"policy_kwargs.net_arch must be a list (or a mapping of lists) of at most "
            f"{MAX_DEPTH} widths in [1, {MAX_WIDTH}], got {policy_kwargs['net_arch']!r}"
        )
    if "log_std_init" in policy_kwargs and not _finite(policy_kwargs["log_std_init"]):
        yield f"policy_kwargs.log_std_init must be finite, got {policy_kwargs['log_std_init']!r}"
    freq = hp.get("train_freq", 1)
    if not _integer(freq[0] if isinstance(freq, list) and len(freq) == 2 else freq, 1, 2**31):
        yield f"train_freq must be an integer >= 1 or [N, step|episode], got {freq!r}"
    steps = hp.get("gradient_steps", 1)
    if not (_integer(steps, 1, MAX_GRADIENT_STEPS) or steps == -1):
        yield f"gradient_steps must be -1 or in [1, {MAX_GRADIENT_STEPS}], got {steps!r}"
    if not _integer(hp.get("learning_starts", 0), 0, MAX_TIMESTEPS):
        yield f"learning_starts must be an integer >= 0, got {hp['learning_starts']!r}"
    if "ent_coef" in hp and not _ent_coef_ok(hp["ent_coef"]):
        yield f"ent_coef must be a finite number >= 0, auto or auto_X > 0, got {hp['ent_coef']!r}"
    for key in hp:
        if str(key).startswith("_"):
            yield f"{key} is a private constructor argument: a hyper-parameter file cannot set it"


def check_limits(hp: dict[str, Any], where: str) -> None:
    """UserError "WHERE: KEY must be ..." for the first hyper-parameter of ``hp`` out of its
    range: the sizes that can exhaust memory (n_envs, n_steps, batch_size, buffer_size,
    net_arch: :data:`POSITIVE_INTS`, :data:`MAX_WIDTH`, :data:`MAX_DEPTH`), counts >= 1
    (n_epochs, ...), gamma in (0, 1], schedules (learning rates, clip ranges) > 0,
    n_timesteps > 0 and finite (:data:`INTERVALS`)."""
    for problem in (*_range_errors(hp), *_form_errors(hp)):
        raise UserError(f"{where}: {problem}")
