"""A saved training run as a policy: :func:`load_run`.

**Trust.** Loading a run executes code from its files: an SB3 ``model.zip`` holds
cloudpickled objects and ``vecnormalize.pkl`` is a pickle, and unpickling either can run
anything.  Load only runs that you, or someone you trust, made.  Nothing here scans a
folder: :func:`load_run` reads the run folder it is given and only the files named below.
If that folder holds a ``SHA256SUMS`` file (``sha256sum`` format, paths relative to the
folder, e.g. ``sha256sum config.yaml model.zip vecnormalize.pkl > SHA256SUMS``), every
file it lists is checked before anything is unpickled.  The checksums protect against
corruption and swapped files, not against whoever wrote the checksum file.

Run layout (written by ``python -m wedge_env.training.train``)::

    RUN/config.yaml           algo, env_id, env_kwargs, normalize, ... (plain YAML)
    RUN/model.zip             the final model
    RUN/vecnormalize.pkl      its VecNormalize statistics (runs that normalise)
    RUN/best/model.zip        the best model of the periodic evaluations (+ vecnormalize.pkl)
    RUN/checkpoints/STEPS/    a checkpoint; it holds its own config.yaml, so it is a run folder

SB3 is imported only when a run is loaded.
"""

from __future__ import annotations

import functools
import hashlib
import pickle
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import wedge_env  # noqa: F401  (registers the WedgeTurn ids that config.yaml names)

CONFIG = "config.yaml"
MODEL = "model.zip"
STATS = "vecnormalize.pkl"
REPLAY_BUFFER = "replay_buffer.pkl"
CHECKSUMS = "SHA256SUMS"
ALGOS = ("ppo", "sac", "td3")


def algorithm(name: str) -> Any:
    """The Stable-Baselines3 class of an algorithm name in :data:`ALGOS`."""
    from stable_baselines3 import PPO, SAC, TD3

    classes = {"ppo": PPO, "sac": SAC, "td3": TD3}
    if name not in classes:
        raise ValueError(f"unknown algorithm {name!r}: expected one of {', '.join(ALGOS)}")
    return classes[name]


def read_yaml(path: str | Path, what: str) -> Any:
    """The content of the YAML file ``path`` (safe: it runs no code); ValueError naming
    ``what`` the file is when it cannot be read or parsed.  The one YAML reader of the
    project: run configs here, hyper-parameter and search-space files in ``training``."""
    path = Path(path)
    try:
        return yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what} ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({' '.join(str(exc).split())})") from None


def read_config(folder: str | Path) -> dict[str, Any]:
    """The ``config.yaml`` of a run folder (safe YAML: it runs no code)."""
    path = Path(folder) / CONFIG
    config = read_yaml(path, "run's config")
    if not isinstance(config, dict) or not {"algo", "env_id"} <= set(config):
        raise ValueError(f"{path}: not a run config (needs at least 'algo' and 'env_id')")
    return config


def verify_checksums(folder: str | Path) -> None:
    """Check every file that ``FOLDER/SHA256SUMS`` lists, if that file exists (ValueError)."""
    folder = Path(folder)
    sums = folder / CHECKSUMS
    if not sums.is_file():
        return
    for n, line in enumerate(sums.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        digest, _, name = line.strip().partition(" ")
        name = name.strip().removeprefix("*")  # sha256sum's binary-mode marker
        if len(digest) != 64 or not name or Path(name).is_absolute() or ".." in Path(name).parts:
            raise ValueError(f"{sums}:{n}: expected '<sha256>  <relative path>', got {line!r}")
        path = folder / name
        if not path.is_file():
            raise ValueError(f"{path}: listed in {CHECKSUMS} but missing")
        if hashlib.sha256(path.read_bytes()).hexdigest() != digest.lower():
            raise ValueError(f"{path}: SHA-256 differs from {sums}; refusing to load it")


class RunPolicy:
    """A trained SB3 model and its frozen observation statistics, as a policy.

    ``predict`` has SB3's signature and normalises the observation with the statistics saved
    with the model (never updated).  ``env_id``, ``env_kwargs`` and ``make_env`` rebuild the
    run's env from its config.yaml; ``params`` is that env's ``TaskParams`` (None for an env
    that has none).
    """

    def __init__(self, model: Any, obs_stats: Any | None, config: dict[str, Any]) -> None:
        self.model = model
        self.obs_stats = obs_stats
        self.config = config

    @property
    def algo(self) -> str:
        return self.config["algo"]

    @property
    def env_id(self) -> str:
        return self.config["env_id"]

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return dict(self.config.get("env_kwargs") or {})

    def make_env(self, **overrides: Any) -> gym.Env:
        """``gym.make`` of the run's env id and kwargs (``overrides`` replace kwargs)."""
        return gym.make(self.env_id, **{**self.env_kwargs, **overrides})

    @functools.cached_property
    def params(self) -> Any:
        env = self.make_env()
        try:
            return getattr(env.unwrapped, "params", None)
        finally:
            env.close()

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        if self.obs_stats is not None:
            observation = self.obs_stats.normalize_obs(np.asarray(observation))
        return self.model.predict(observation, state, episode_start, deterministic)


#: The env arguments that set a run's control interval (dropped on the default task).
INTERVAL_KWARGS = ("dt", "n_substeps", "max_episode_steps")


class DecisionInterval:
    """``policy`` deciding every ``k``-th step and repeating its last action in between, per
    row of a batch (``episode_start`` restarts a row's count): a policy trained with
    ``dt = k × 0.02 s, n_substeps = k`` acting on the default task, where the physics,
    the rate limits and the reward run every 0.02 s.  :meth:`for_default_task` builds it."""

    def __init__(self, policy: Any, k: int) -> None:
        if k < 1:
            raise ValueError(f"the decision interval must be >= 1 step, got {k}")
        self.policy, self.k = policy, k
        self._count: np.ndarray | None = None
        self._last: np.ndarray | None = None

    @classmethod
    def for_default_task(cls, run: RunPolicy) -> tuple[Any, dict[str, Any]]:
        """The run as a policy for its env id's default control rate, and its env arguments
        without the interval ones (:func:`interval_of`)."""
        k, kwargs = interval_of(run.env_id, run.env_kwargs)
        return (run if k == 1 else cls(run, k)), kwargs

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        obs = np.asarray(observation)
        single = obs.ndim == 1
        n = 1 if single else len(obs)
        if self._count is None or len(self._count) != n:
            self._count, self._last = np.zeros(n, dtype=np.int64), None
        if episode_start is not None:
            self._count[np.asarray(episode_start, dtype=bool).reshape(n)] = 0
        due = self._count % self.k == 0
        if self._last is None or due.any():
            action = np.asarray(self.policy.predict(obs, None, episode_start, deterministic)[0])
            fresh = action.reshape(n, -1)
            self._last = fresh if self._last is None else np.where(due[:, None], fresh, self._last)
        self._count += 1
        return (self._last[0] if single else self._last.copy()), None


def interval_of(env_id: str, env_kwargs: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    """(k, the env arguments without the interval ones) for a run made with ``dt = k × the
    default dt`` and ``n_substeps = k``; ValueError for any other dt.  The default dt is
    that of the registered env's arguments, read without building an env."""
    from wedge_env.task import make_task_params

    default_dt = make_task_params(**gym.spec(env_id).kwargs).dt
    dt, n_sub = env_kwargs.get("dt", default_dt), env_kwargs.get("n_substeps", 1)
    k = round(dt / default_dt)
    if k < 1 or abs(k * default_dt - dt) > 1e-9 or (k > 1 and n_sub != k):
        raise ValueError(f"dt {dt} with n_substeps {n_sub} is no whole multiple of {default_dt}")
    return k, {key: v for key, v in env_kwargs.items() if k == 1 or key not in INTERVAL_KWARGS}


def load_run(path: str | Path, which: str = "final", device: str = "cpu") -> RunPolicy:
    """Load the ``final`` (RUN/model.zip) or ``best`` (RUN/best/model.zip) model of a run.

    The algorithm comes from RUN/config.yaml.  This unpickles model.zip and vecnormalize.pkl:
    it runs code from those files (see the module docstring).  Raises ValueError (or
    FileNotFoundError) naming the file for a missing, inconsistent or tampered run.
    """
    folder = Path(path)
    if which not in ("final", "best"):
        raise ValueError(f"which must be 'final' or 'best', got {which!r}")
    config = read_config(folder)
    verify_checksums(folder)
    files = folder if which == "final" else folder / "best"
    if not (files / MODEL).is_file():
        raise FileNotFoundError(f"{files / MODEL}: no such model")
    normalized = bool(config.get("normalize"))
    if normalized and not (files / STATS).is_file():
        raise ValueError(f"{files}: the run normalises observations but {STATS} is missing")
    model = algorithm(config["algo"]).load(files / MODEL, device=device)
    stats = None
    if normalized:
        stats = pickle.loads((files / STATS).read_bytes())
        if not hasattr(stats, "normalize_obs"):
            raise ValueError(f"{files / STATS}: not VecNormalize statistics")
        stats.training = False
        stats.norm_reward = False
    return RunPolicy(model, stats, config)


__all__ = [
    "ALGOS",
    "DecisionInterval",
    "RunPolicy",
    "algorithm",
    "interval_of",
    "load_run",
    "read_config",
    "read_yaml",
    "verify_checksums",
]
