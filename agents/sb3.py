"""Stable-Baselines3 glue: the native vector env as an SB3 ``VecEnv``, and monitored VecEnvs
of any env id (:func:`make_monitored_vec_env`).

Importing this module imports SB3 (and torch); :mod:`agents` imports it only on demand.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from wedge_env.task import reset_info
from wedge_env.vector import WedgeTurnVectorEnv, add_columns


def _info_dicts(info: dict[str, Any], n: int, envs: Sequence[int] | None = None) -> list[dict]:
    """Per-env info dicts (Python scalars) from a batched info dict, for ``envs`` (all)."""
    keys = [k for k in info if not k.startswith("_") and k not in ("final_obs", "final_info")]
    values = {k: info[k].tolist() for k in keys}
    masks = {k: info["_" + k].tolist() for k in keys}
    envs = range(n) if envs is None else envs
    return [{k: values[k][i] for k in keys if masks[k][i]} for i in envs]


def _same_options(a: dict[str, Any], b: dict[str, Any]) -> bool:
    try:
        return bool(a == b)
    except ValueError:  # NumPy arrays inside: compare by identity
        return a is b


def _check_step_info(full_info: bool, step_info: str) -> None:
    """Refuse a vector env that leaves out step info under an adapter that gives every env
    its step info."""
    if full_info and step_info != "all":
        raise ValueError(
            f"full_info=True gives every env its step info: it needs step_info='all', "
            f"got step_info={step_info!r}"
        )


class SB3VecEnvAdapter(VecEnv):
    """An SB3 ``VecEnv`` over :class:`WedgeTurnVectorEnv` (in SAME_STEP autoreset mode).

    ``step_wait`` returns SB3's auto-reset semantics: a finished env's observation is
    already the next episode's first one, ``info["terminal_observation"]`` holds the
    last one, ``info["TimeLimit.truncated"]`` is ``truncated and not terminated``, and
    ``reset_infos[i]`` the reset info.  Rewards are float32, as in ``DummyVecEnv``.

    ``full_info=False`` (default) fills the info dicts of finished envs only (their
    last step's info, which is what ``VecMonitor`` and SB3's algorithms read); the other
    envs get ``{"TimeLimit.truncated": False}``, which saves building N dicts of ~30
    keys per step.  ``full_info=True`` gives every env its full info, exactly like a
    ``DummyVecEnv`` of scalar envs.  ``batch_info`` is the vector env's batched info of the
    last step (arrays and ``_key`` masks, ``final_info`` for finished envs): callbacks read
    it instead of per-env dicts.  ``step_info="ended"`` (the vector env's
    :attr:`~wedge_env.vector.WedgeTurnVectorEnv.step_info`) builds no info for the envs
    that run on: ``batch_info`` then holds only the finished envs' ``final_info`` and the
    reset info, which is all that ``VecMonitor``, SB3's algorithms and ``evaluate_policy``
    read (the periodic evaluation of ``training.train`` uses it).

    There is one vector env, not N env objects: ``get_attr`` returns the vector env's
    attribute for each index (``np_random`` gives each env's generator, ``state`` its
    :class:`TaskState`), ``set_attr`` sets it for all envs (a subset raises
    ``ValueError``), and ``env_method`` calls the vector env's method once and returns
    its result for each index.  ``env_is_wrapped`` is False for every wrapper.
    """

    def __init__(
        self, venv: WedgeTurnVectorEnv, full_info: bool = False, step_info: str | None = None
    ):
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError("SB3VecEnvAdapter needs a vector env with SAME_STEP autoreset")
        if step_info is not None:  # None: the vector env's own
            venv.step_info = step_info
        _check_step_info(full_info, venv.step_info)
        self.venv = venv
        self.full_info = full_info
        self._actions: np.ndarray | None = None
        self.batch_info: dict[str, Any] = {}
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    def reset(self) -> np.ndarray:
        n = self.num_envs
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        groups: list[tuple[dict[str, Any], list[int]]] = []
        for i, opts in enumerate(self._options):
            for group_opts, members in groups:
                if _same_options(group_opts, opts):
                    members.append(i)
                    break
            else:
                groups.append((opts, [i]))
        if len(groups) == 1:
            obs, info = self.venv.reset(seed=seeds, options=groups[0][0] or None)
        else:
            # Different options per env: reset each group by reset_mask, re-seeding it
            # so that its draws are those of a fresh reset with its seed.
            if self.venv.state is None:
                self.venv.reset(seed=seeds)
            for opts, members in groups:
                mask = np.zeros(n, dtype=np.bool_)
                mask[members] = True
                obs, _ = self.venv.reset(seed=seeds, options={**opts, "reset_mask": mask})
            info = {}
            add_columns(info, reset_info(self.venv.state), None, n)
        self.reset_infos = _info_dicts(info, n)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        self.batch_info = info
        n = self.num_envs
        dones = terminated | truncated
        timeouts = (truncated & ~terminated).tolist()
        if self.full_info:
            infos = _info_dicts(info, n)
        else:
            infos = [{} for _ in range(n)]
        if dones.any():
            idx = np.flatnonzero(dones).tolist()
            finals = _info_dicts(info["final_info"], n, idx)
            resets = _info_dicts(info, n, idx)
            for i, final, first in zip(idx, finals, resets, strict=True):
                final["terminal_observation"] = info["final_obs"][i]
                infos[i] = final
                self.reset_infos[i] = first
        for i, info_i in enumerate(infos):
            info_i["TimeLimit.truncated"] = timeouts[i]
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [self.venv.render()]

    def render(self, mode: str | None = None) -> np.ndarray | None:
        if mode is not None and mode != self.venv.render_mode:
            gym.logger.warn(f"render mode {mode!r} differs from {self.venv.render_mode!r}")
            return None
        return self.venv.render()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        ids = list(self._get_indices(indices))
        if attr_name == "np_random":
            return [self.venv.env_generators[i] for i in ids]
        if attr_name == "state":
            return [self.venv.env_state(i) for i in ids]
        value = getattr(self.venv, attr_name)
        return [value for _ in ids]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        ids = list(self._get_indices(indices))
        if sorted(ids) != list(range(self.num_envs)):
            raise ValueError(
                "the native vector env shares its attributes across envs: set_attr "
                f"{attr_name!r} on all envs (indices=None), not on {ids}"
            )
        if attr_name == "step_info":
            _check_step_info(self.full_info, value)
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        ids = list(self._get_indices(indices))
        if method_name == "get_wrapper_attr":  # SB3's VecEnv.get_attr asks every env for this
            return self.get_attr(*method_args, indices=indices)
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in ids]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def make_sb3_vec_env(
    env_id: str,
    n_envs: int = 1,
    seed: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    monitor: bool = True,
    *,
    full_info: bool = False,
    step_info: str = "all",
    monitor_kwargs: dict[str, Any] | None = None,
) -> Any:
    """An SB3 ``VecEnv`` of ``n_envs`` native batched envs of ``env_id`` (``gym.make_vec``),
    called like SB3's ``make_vec_env(env_id, n_envs, seed, env_kwargs=...)``.

    ``seed`` is applied like ``VecEnv.seed(seed)`` (env i gets ``seed + i`` at the first
    ``reset()``).  ``env_kwargs`` are the env's keyword arguments (the registration's
    ``max_episode_steps`` applies unless it is given there).  With ``monitor`` the result
    is wrapped in ``VecMonitor(**monitor_kwargs)`` for episode statistics; pass
    ``monitor=False`` to wrap it yourself.  ``full_info`` and ``step_info``: see
    :class:`SB3VecEnvAdapter`.
    """
    if not isinstance(env_id, str):  # the 0.4 order was (n_envs, seed, ..., env_id=...)
        raise TypeError(
            f"make_sb3_vec_env takes the env id first, like SB3's make_vec_env: "
            f"make_sb3_vec_env('WedgeTurn-v1', n_envs), got env_id={env_id!r}"
        )
    if gym.spec(env_id).vector_entry_point is None:
        raise ValueError(f"{env_id} has no native WedgeTurnVectorEnv vector entry point")
    kwargs = dict(env_kwargs or {})
    kwargs["autoreset_mode"] = AutoresetMode.SAME_STEP
    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **kwargs)
    if not isinstance(venv.unwrapped, WedgeTurnVectorEnv):
        raise ValueError(f"{env_id} has no native WedgeTurnVectorEnv vector entry point")
    adapter = SB3VecEnvAdapter(venv.unwrapped, full_info=full_info, step_info=step_info)
    if seed is not None:
        adapter.seed(seed)
    if monitor:
        return VecMonitor(adapter, **(monitor_kwargs or {}))
    return adapter


VEC_KINDS = ("native", "dummy", "subproc")


def make_monitored_vec_env(
    env_id: str,
    n_envs: int,
    seed: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    vec: str = "native",
    filename: str | None = None,
    full_info: bool = False,
    step_info: str = "all",
) -> VecMonitor:
    """A ``VecMonitor`` (CSV ``filename``) over ``n_envs`` envs of ``env_id``: ``vec`` is
    ``native`` (:func:`make_sb3_vec_env`; ``full_info`` and ``step_info`` go to its
    adapter), ``dummy`` or ``subproc`` (SB3's DummyVecEnv or SubprocVecEnv of ``gym.make``).
    WedgeTurn episodes add ``turns_completed`` to the CSV."""
    spec = gym.spec(env_id)
    kwargs = dict(env_kwargs or {})
    if vec == "native":
        venv = make_sb3_vec_env(
            env_id, n_envs, seed, kwargs, False, full_info=full_info, step_info=step_info
        )
    elif vec in VEC_KINDS:
        make = partial(gym.make, spec, **kwargs)  # a spec reaches workers that lack wedge_env
        venv = (SubprocVecEnv if vec == "subproc" else DummyVecEnv)([make] * n_envs)
        venv.seed(seed)
    else:
        raise ValueError(f"vec must be one of {', '.join(VEC_KINDS)}, got {vec!r}")
    venv.spec = spec  # VecMonitor writes spec.id into the CSV header
    wedge = str(spec.entry_point).startswith("wedge_env.")
    return VecMonitor(venv, filename, info_keywords=("turns_completed",) if wedge else ())


__all__ = ["VEC_KINDS", "SB3VecEnvAdapter", "make_monitored_vec_env", "make_sb3_vec_env"]
