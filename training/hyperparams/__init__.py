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
    """The algorithm's constructor arguments of an entry, resolved as rl-zoo3 does
    (:func:`wedge_env.agents.run.constructor_kwargs`, which also rebuilds a saved model)."""
    try:
        return constructor_kwargs(hp, n_actions)
    except ValueError as exc:
        raise UserError(f"{where}: {exc}") from None
