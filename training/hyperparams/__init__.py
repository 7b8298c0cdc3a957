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

import copy
import re
from pathlib import Path
from typing import Any

import numpy as np

from wedge_env.agents.run import read_yaml
from wedge_env.training.cli import UserError

HYPERPARAMS_DIR = Path(__file__).resolve().parent
CODE_KEYS = ("env_wrapper", "vec_env_wrapper", "callback", "frame_stack", "replay_buffer_class")
# rl-zoo3 evals these when they are strings; here they must be YAML mappings.
MAPPING_KEYS = ("normalize", "policy_kwargs", "replay_buffer_kwargs", "env_kwargs")
RUN_KEYS = ("n_timesteps", "n_envs", "normalize", "env_kwargs", "noise_type", "noise_std")
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon")
ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU"}
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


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
    """The algorithm's constructor arguments of an entry, resolved as rl-zoo3 does."""
    import torch
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
    from stable_baselines3.common.utils import LinearSchedule

    # A copy: SB3 adds keys to policy_kwargs, and the entry is saved as written.
    kwargs = copy.deepcopy({key: value for key, value in hp.items() if key not in RUN_KEYS})
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        value = kwargs.get(key)
        if isinstance(value, str):
            start = value.removeprefix("lin_")
            if start == value or not _NUMBER.fullmatch(start):
                raise UserError(f"{where}: {key}: {value!r} is neither a number nor lin_X")
            kwargs[key] = LinearSchedule(float(start), 0.0, 1.0)  # rl-zoo3's lin_: X → 0
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    policy_kwargs = kwargs.get("policy_kwargs") or {}
    if "activation_fn" in policy_kwargs:
        name = policy_kwargs["activation_fn"]
        if name not in ACTIVATIONS:
            raise UserError(f"{where}: activation_fn must be one of {', '.join(ACTIVATIONS)}")
        policy_kwargs["activation_fn"] = getattr(torch.nn, ACTIVATIONS[name])
    noises = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
    if "noise_type" in hp:
        if hp["noise_type"] not in noises or not isinstance(hp.get("noise_std"), int | float):
            raise UserError(f"{where}: noise_type must be {' or '.join(noises)}, with noise_std")
        sigma = float(hp["noise_std"]) * np.ones(n_actions)
        kwargs["action_noise"] = noises[hp["noise_type"]](mean=np.zeros(n_actions), sigma=sigma)
    return kwargs
