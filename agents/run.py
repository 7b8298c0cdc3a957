"""A saved training run as a policy: :func:`load_run`.

**Trust.** Loading a run unpickles nothing.  SB3's ``model.zip`` keeps some of its entries
(spaces, schedules, the policy class, ...) as cloudpickles in its ``data`` JSON: each of them
is rebuilt from the run's config.yaml and its env and handed to SB3 as ``custom_objects``,
so that SB3 never unpickles one, and the weights are read with torch's ``weights_only``.  The
VecNormalize statistics and the replay buffer are plain arrays (``vecnormalize.npz``,
``replay_buffer.npz``, read with ``allow_pickle=False``).  config.yaml is safe YAML; its
``algo`` is one of :data:`ALGOS` and its ``env_id`` a Gymnasium id (never ``module:Name``,
which would import a module).  Every file read is first checked against the folder's
``SHA256SUMS`` (``sha256sum`` format); a missing SUMS, a file it does not list and a
mismatch are errors naming the file.  The sums prove a folder complete and unchanged since
it was written, not who wrote it.  ``trust_pickle=True`` is for runs made elsewhere in the
old format: it loads model.zip with SB3's own unpickling, reads ``vecnormalize.pkl`` and
``replay_buffer.pkl``, and lets a folder without SHA256SUMS load (a present one is still
checked); it runs whatever those pickles hold.

Run layout (written by ``python -m wedge_env.training.train``)::

    RUN/config.yaml           algo, env_id, env_kwargs, normalize, ... (plain YAML)
    RUN/model.zip             the final model
    RUN/vecnormalize.npz      its VecNormalize statistics (runs that normalise)
    RUN/SHA256SUMS            the SHA-256 of every file above (and of the others train wrote)
    RUN/best/                 the best model of the periodic evaluations: a run folder
    RUN/checkpoints/STEPS/    a checkpoint: a run folder

SB3 is imported only when a run is loaded.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import re
import warnings
import zipfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

try:
    import yaml
except ModuleNotFoundError as exc:  # the core install: the traceback names the extra
    if hasattr(exc, "add_note"):  # Python 3.11+
        exc.add_note('load_run needs the [train] extra: pip install "wedge-env[train]"')
    raise

import wedge_env  # noqa: F401  (registers the WedgeTurn ids that config.yaml names)

CONFIG = "config.yaml"
MODEL = "model.zip"
STATS = "vecnormalize.npz"
REPLAY_BUFFER = "replay_buffer.npz"
PICKLED_STATS = "vecnormalize.pkl"  # the old formats: read only with trust_pickle
PICKLED_REPLAY_BUFFER = "replay_buffer.pkl"
CHECKSUMS = "SHA256SUMS"
ALGOS = ("ppo", "sac", "td3")
#: A Gymnasium env id, [namespace/]name[-vN]; no ":" (gym.make would import "module:").
ENV_ID = re.compile(r"(?:[A-Za-z0-9_-]+/)?[A-Za-z0-9][A-Za-z0-9_.-]*")
#: ``policy_kwargs.activation_fn`` names and their torch.nn classes.
ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU"}
NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
#: rl-zoo3's entry keys that are not the algorithm's constructor arguments.
RUN_KEYS = ("n_timesteps", "n_envs", "normalize", "env_kwargs", "noise_type", "noise_std")
TRAIN_NOTE = 'needs the [train] extra: pip install "wedge-env[train]"'
TRUST_HINT = "pass --trust-pickle (trust_pickle=True) only for a run you trust"


def algorithm(name: str) -> Any:
    """The Stable-Baselines3 class of an algorithm name in :data:`ALGOS`."""
    try:
        from stable_baselines3 import PPO, SAC, TD3
    except ModuleNotFoundError as exc:  # the traceback names the extra
        if hasattr(exc, "add_note"):  # Python 3.11+
            exc.add_note(f"loading an SB3 run {TRAIN_NOTE}")
        raise

    classes = {"ppo": PPO, "sac": SAC, "td3": TD3}
    if name not in classes:
        raise ValueError(f"unknown algorithm {name!r}: expected one of {', '.join(ALGOS)}")
    return classes[name]


def check_env_id(env_id: Any) -> str:
    """``env_id`` if it is a Gymnasium id that is safe in a path and imports nothing."""
    if not isinstance(env_id, str) or not ENV_ID.fullmatch(env_id) or ".." in env_id:
        raise ValueError(f"env_id must be a Gymnasium id such as WedgeTurn-v1, got {env_id!r}")
    return env_id


#: The largest YAML file read (a run's config.yaml is a few kB).
MAX_YAML_BYTES = 1_000_000
MAX_YAML_NODES = 100_000


class NoAliasLoader(yaml.SafeLoader):
    """yaml's SafeLoader that counts every node as often as aliases (``*name``) repeat it:
    an alias bomb of a few hundred bytes expands to gigabytes when the config is written."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self.weights: dict[int, int] = {}

    def compose_node(self, parent: Any, index: Any) -> Any:
        node = super().compose_node(parent, index)
        if id(node) not in self.weights:
            children = node.value if isinstance(node, yaml.SequenceNode) else []
            if isinstance(node, yaml.MappingNode):
                children = [n for pair in node.value for n in pair]
            self.weights[id(node)] = 1 + sum(self.weights.get(id(c), 1) for c in children)
        if self.weights[id(node)] > MAX_YAML_NODES:
            raise yaml.composer.ComposerError(
                None, None, f"over {MAX_YAML_NODES} values once aliases (*name) expand",
                node.start_mark,
            )  # fmt: skip
        return node


def read_yaml(path: str | Path, what: str) -> Any:
    """The content of the YAML file ``path`` (safe: it runs no code; at most
    :data:`MAX_YAML_BYTES`, no aliases); ValueError naming ``what`` the file is when it
    cannot be read or parsed.  The one YAML reader of the project: run configs here,
    hyper-parameter and search-space files in ``training``."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            data = handle.read(MAX_YAML_BYTES + 1)
        if len(data) > MAX_YAML_BYTES:
            raise ValueError(f"{path}: the {what} is over {MAX_YAML_BYTES} bytes")
        return yaml.load(data.decode("utf-8"), Loader=NoAliasLoader)  # a SafeLoader
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what} ({exc.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid YAML ({' '.join(str(exc).split())})") from None


def read_config(folder: str | Path) -> dict[str, Any]:
    """The ``config.yaml`` of a run folder (safe YAML: it runs no code), with its ``algo`` one
    of :data:`ALGOS` and its ``env_id`` a Gymnasium id (:func:`check_env_id`)."""
    path = Path(folder) / CONFIG
    config = read_yaml(path, "run's config")
    if not isinstance(config, dict) or not {"algo", "env_id"} <= set(config):
        raise ValueError(f"{path}: not a run config (needs at least 'algo' and 'env_id')")
    if config["algo"] not in ALGOS:
        raise ValueError(f"{path}: algo must be one of {', '.join(ALGOS)}, got {config['algo']!r}")
    try:
        check_env_id(config["env_id"])
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if not isinstance(config.get("env_kwargs") or {}, dict):
        raise ValueError(f"{path}: env_kwargs must be a mapping, got {config['env_kwargs']!r}")
    if not isinstance(config.get("normalize") or {}, dict | bool):
        raise ValueError(f"{path}: normalize must be a mapping, got {config['normalize']!r}")
    return config


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def checksums_text(folder: Path, names: Iterable[str]) -> str:
    """The SHA256SUMS text (``sha256sum`` format) of the files ``names`` in ``folder``."""
    return "".join(f"{sha256(folder / name)}  {name}\n" for name in sorted(set(names)))


def read_checksums(folder: Path) -> dict[str, str] | None:
    """``FOLDER/SHA256SUMS`` as {relative path: digest}; None if the folder has none."""
    sums = folder / CHECKSUMS
    if not sums.is_file():
        return None
    listed = {}
    for n, line in enumerate(sums.read_bytes().decode("utf-8", "replace").splitlines(), 1):
        if not line.strip():
            continue
        digest, _, name = line.strip().partition(" ")
        name = name.strip().removeprefix("*")  # sha256sum's binary-mode marker
        bad = not re.fullmatch(r"[0-9a-fA-F]{64}", digest) or not name
        if bad or Path(name).is_absolute() or ".." in Path(name).parts:
            raise ValueError(f"{sums}:{n}: expected '<sha256>  <relative path>', got {line!r}")
        listed[name] = digest.lower()
    return listed


def verify_files(folder: str | Path, names: Iterable[str], trust_pickle: bool = False) -> None:
    """Check each file ``names`` of ``folder`` against ``FOLDER/SHA256SUMS`` before it is read:
    a missing SUMS (allowed with ``trust_pickle``), a file it does not list, a listed file
    that is missing and a mismatch are ValueErrors naming the file."""
    folder = Path(folder)
    listed = read_checksums(folder)
    names = list(names)
    if listed is None:
        if trust_pickle:
            return
        raise ValueError(
            f"{folder / CHECKSUMS} is missing, so {', '.join(names)} cannot be verified "
            f"(a run folder made by hand: {TRUST_HINT})"
        )
    for name in names:
        path = folder / name
        if name not in listed:
            raise ValueError(f"{path}: not listed in {folder / CHECKSUMS}; refusing to read it")
        if not path.is_file():
            raise ValueError(f"{path}: listed in {CHECKSUMS} but missing")
        if sha256(path) != listed[name]:
            raise ValueError(
                f"{path}: SHA-256 differs from {folder / CHECKSUMS}; refusing to read it"
            )


def verify_checksums(folder: str | Path) -> None:
    """Check every file that ``FOLDER/SHA256SUMS`` lists (ValueError; the SUMS must exist)."""
    verify_files(folder, read_checksums(Path(folder)) or [CHECKSUMS])


# ----------------------------------------------------------------- SB3 objects without pickles


def constructor_kwargs(hp: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """The algorithm's constructor arguments of an rl-zoo3 entry, resolved as rl-zoo3 does
    (``lin_X`` schedules, an activation name, the action noise); ValueError for a bad one."""
    import copy

    import torch
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
    from stable_baselines3.common.utils import LinearSchedule

    # A copy: SB3 adds keys to policy_kwargs, and the entry is saved as written.
    kwargs = copy.deepcopy({key: value for key, value in hp.items() if key not in RUN_KEYS})
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        value = kwargs.get(key)
        if isinstance(value, str):
            start = value.removeprefix("lin_")
            if start == value or not NUMBER.fullmatch(start):
                raise ValueError(f"{key}: {value!r} is neither a number nor lin_X")
            kwargs[key] = LinearSchedule(float(start), 0.0, 1.0)  # rl-zoo3's lin_: X → 0
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    policy_kwargs = kwargs.get("policy_kwargs") or {}
    if "activation_fn" in policy_kwargs:
        name = policy_kwargs["activation_fn"]
        if name not in ACTIVATIONS:
            raise ValueError(f"activation_fn must be one of {', '.join(ACTIVATIONS)}")
        policy_kwargs["activation_fn"] = getattr(torch.nn, ACTIVATIONS[name])
    noises = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
    if "noise_type" in hp:
        if hp["noise_type"] not in noises or not isinstance(hp.get("noise_std"), int | float):
            raise ValueError(f"noise_type must be {' or '.join(noises)}, with noise_std")
        sigma = float(hp["noise_std"]) * np.ones(n_actions)
        kwargs["action_noise"] = noises[hp["noise_type"]](mean=np.zeros(n_actions), sigma=sigma)
    return kwargs


#: Entries that SB3's load or learn sets again: rebuilt as None.
RESET_ON_LOAD = ("lr_schedule", "_last_obs", "_last_episode_starts", "_last_original_obs",
                 "ep_info_buffer", "ep_success_buffer")  # fmt: skip


def serialized_entries(path: Path) -> tuple[dict[str, Any], list[str]]:
    """The plain JSON of ``path``'s ``data`` and the names of its cloudpickled entries."""
    with zipfile.ZipFile(path) as archive:
        data = json.loads(archive.read("data"))
    if not isinstance(data, dict):
        raise ValueError(f"{path}: its data is not a JSON object")
    return data, [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]


def load_model(
    path: str | Path,
    config: dict[str, Any],
    spaces: tuple[Any, Any],
    env: Any = None,
    device: str = "cpu",
    trust_pickle: bool = False,
) -> Any:
    """The SB3 model of ``path`` with every cloudpickled entry of its ``data`` rebuilt from
    ``config`` (its ``algo`` and ``hyperparams``) and ``spaces`` (the env's observation and
    action space), so that nothing is unpickled; ``trust_pickle``: SB3's own load."""
    path = Path(path)
    cls = algorithm(config["algo"])
    if trust_pickle:
        return cls.load(path, env=env, device=device)
    try:
        _, serialized = serialized_entries(path)
    except (OSError, KeyError, zipfile.BadZipFile, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"{path}: not an SB3 model zip ({exc})") from None
    hp = dict(config.get("hyperparams") or {})
    policy = hp.pop("policy", "MlpPolicy")
    if not isinstance(policy, str) or policy not in cls.policy_aliases:
        raise ValueError(f"{path}: policy must be one of {', '.join(cls.policy_aliases)}")
    obs_space, action_space = spaces
    kwargs = constructor_kwargs(hp, int(np.prod(action_space.shape)))
    try:  # no env: nothing is built, only the constructor's attributes set
        fresh = cls(policy, None, device=device, _init_setup_model=False, **kwargs)
    except (TypeError, ValueError, AssertionError) as exc:
        why = f"its config's hyperparams do not build {config['algo']}: {exc}"
        raise ValueError(f"{path}: {why}") from None
    rebuilt = {"observation_space": obs_space, "action_space": action_space}
    for key in ("policy_class", *serialized):
        if key in RESET_ON_LOAD:
            rebuilt[key] = None
        elif key not in rebuilt:
            if not hasattr(fresh, key):
                raise ValueError(
                    f"{path}: entry {key!r} is a pickle that config.yaml cannot rebuild; "
                    f"{TRUST_HINT}"
                )
            rebuilt[key] = getattr(fresh, key)
    return cls.load(path, env=env, device=device, custom_objects=rebuilt)


def stats_to_npz(stats: Any) -> bytes:
    """VecNormalize's statistics and settings as an npz (plain arrays)."""
    fields: dict[str, Any] = {"format": np.array("vecnormalize-1")}
    for key in ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon"):
        fields[key] = np.array(getattr(stats, key))
    rms = getattr(stats, "obs_rms", None)
    keys = list(rms) if isinstance(rms, dict) else []
    if keys:
        fields["norm_obs_keys"] = np.array(keys)
    parts = [(f"obs.{k}", rms[k]) for k in keys] or ([("obs", rms)] if rms is not None else [])
    for prefix, r in [*parts, ("ret", stats.ret_rms)]:
        fields |= {f"{prefix}.mean": r.mean, f"{prefix}.var": r.var, f"{prefix}.count": r.count}
    buffer = io.BytesIO()
    np.savez(buffer, **fields)
    return buffer.getvalue()


def stats_from_npz(data: bytes, venv: Any, where: Path) -> Any:
    """A VecNormalize of ``venv`` with the statistics of :func:`stats_to_npz`'s ``data``
    (``training`` off; ValueError naming ``where`` for a file that does not fit)."""
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            f = {key: npz[key] for key in npz.files}
        keys = [str(k) for k in f["norm_obs_keys"]] if "norm_obs_keys" in f else None
        stats = VecNormalize(
            venv, training=False, norm_obs=bool(f["norm_obs"]),
            norm_reward=bool(f["norm_reward"]), clip_obs=float(f["clip_obs"]),
            clip_reward=float(f["clip_reward"]), gamma=float(f["gamma"]),
            epsilon=float(f["epsilon"]), norm_obs_keys=keys,
        )  # fmt: skip
        rms = getattr(stats, "obs_rms", None)
        parts = [(f"obs.{k}", rms[k]) for k in keys or []] or ([("obs", rms)] if rms else [])
        for prefix, r in [*parts, ("ret", stats.ret_rms)]:
            mean, var = f[f"{prefix}.mean"], f[f"{prefix}.var"]
            if mean.shape != r.mean.shape or var.shape != r.var.shape:
                raise ValueError(f"{prefix} statistics of shape {mean.shape}, not {r.mean.shape}")
            r.mean, r.var = mean.astype(np.float64), var.astype(np.float64)
            r.count = float(f[f"{prefix}.count"])
    except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile, AssertionError) as exc:
        raise ValueError(f"{where}: not VecNormalize statistics for this env ({exc})") from None
    return stats


BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def _buffer_arrays(buffer: Any) -> dict[str, np.ndarray]:
    arrays = {}
    for field in BUFFER_FIELDS:
        value = getattr(buffer, field, None)
        items = value.items() if isinstance(value, dict) else [("", value)]
        arrays |= {f"{field}.{k}".rstrip("."): v for k, v in items if isinstance(v, np.ndarray)}
    return arrays


def buffer_to_npz(buffer: Any) -> bytes:
    """An SB3 replay buffer's filled rows, ``pos`` and ``full`` as an npz (plain arrays)."""
    n = buffer.buffer_size if buffer.full else buffer.pos
    fields = {key: value[:n] for key, value in _buffer_arrays(buffer).items()}
    out = io.BytesIO()
    np.savez(out, pos=np.array(buffer.pos), full=np.array(buffer.full), **fields)
    return out.getvalue()


def buffer_from_npz(data: bytes, buffer: Any, where: Path) -> None:
    """Fill ``buffer`` (built for the same spaces, size and n_envs) from :func:`buffer_to_npz`."""
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            f = {key: npz[key] for key in npz.files}
        pos, full = int(f.pop("pos")), bool(f.pop("full"))
        targets = _buffer_arrays(buffer)
        if set(f) != set(targets) or not 0 <= pos < buffer.buffer_size:
            raise ValueError(f"fields {sorted(f)}, pos {pos}: not this buffer's")
        for key, value in f.items():
            target = targets[key]
            n = buffer.buffer_size if full else pos
            if value.shape != (n, *target.shape[1:]) or value.dtype != target.dtype:
                raise ValueError(f"{key} of shape {value.shape}, not {(n, *target.shape[1:])}")
            target[:n] = value
        buffer.pos, buffer.full = pos, full
    except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{where}: not a replay buffer for this model ({exc})") from None


@contextmanager
def superseded_ids_allowed() -> Iterator[None]:
    """Silence Gymnasium's "WedgeTurn-vN is out of date" for the block: a run's env id is the
    one it was trained on, not a choice its user could upgrade."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
        yield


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
        with superseded_ids_allowed():
            return gym.make(self.env_id, **{**self.env_kwargs, **overrides})

    @functools.cached_property
    def params(self) -> Any:
        env = self.make_env()
        try:
            return getattr(env.unwrapped, "params", None)
        finally:
            env.close()

    @property
    def action_repeat(self) -> int:
        """Env steps per decision on the run's own env (config.yaml's ``action_repeat``,
        jax_train's): ``predict`` repeats each action that many steps."""
        return int(self.config.get("action_repeat", 1))

    @functools.cached_property
    def _decisions(self) -> _Decisions:
        return _Decisions(self)

    @functools.cached_property
    def _repeated(self) -> DecisionInterval:
        return DecisionInterval(self._decisions, self.action_repeat)

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3's ``predict``; a run with ``action_repeat`` k > 1 decides on every k-th call
        per row and repeats its action in between (:class:`DecisionInterval`: pass
        ``episode_start`` so that a new episode starts with a decision)."""
        decider = self._repeated if self.action_repeat > 1 else self._decisions
        return decider.predict(observation, state, episode_start, deterministic)


class _Decisions:
    """A run's network on the observation normalised with its frozen statistics: each call
    a decision."""

    def __init__(self, run: RunPolicy) -> None:
        self.run = run

    def predict(self, observation: Any, *args: Any) -> Any:
        run = self.run
        if run.obs_stats is not None:
            observation = run.obs_stats.normalize_obs(np.asarray(observation))
        return run.model.predict(observation, *args)


#: The env arguments that set a run's control interval (dropped on the default task).
INTERVAL_KWARGS = ("dt", "n_substeps", "max_episode_steps")
#: The env arguments that only shape a run's training reward (dropped on the default task,
#: whose registered reward is the one every comparison scores).
SHAPING_KWARGS = ("reward_weights",)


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
    def for_default_task(
        cls, run: RunPolicy, env_id: str | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """The run as a policy for the default control rate of its env id (or ``env_id``),
        and its env arguments without the interval and reward-shaping ones
        (:func:`interval_of`)."""
        k, kwargs = interval_of(env_id or run.env_id, run.env_kwargs, run.env_id)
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


def interval_of(
    env_id: str, env_kwargs: dict[str, Any], run_env_id: str | None = None
) -> tuple[int, dict[str, Any]]:
    """(k, the env arguments for the default task) for a run made with ``dt = k × the
    default dt`` of ``env_id`` and ``n_substeps = k``; ValueError for any other dt.  The
    default task's arguments leave out the interval ones (where k > 1) and the reward-shaping
    ones (:data:`SHAPING_KWARGS`: the default task scores the registered reward).  The run
    was made on ``run_env_id`` (default ``env_id``) with ``env_kwargs``: where these leave
    ``dt`` or ``n_substeps`` out, that id's defaults are the run's (ValueError where it is not
    registered).  The defaults are read from the registered envs' arguments, without building
    an env.  ``env_id``'s own steps are assumed to be of one RK4 sub-step, as every
    registered id's are."""
    from wedge_env.task import make_task_params

    with superseded_ids_allowed():
        default = make_task_params(**gym.spec(env_id).kwargs)
        own = default
        if run_env_id not in (None, env_id) and not {"dt", "n_substeps"} <= env_kwargs.keys():
            try:
                own = make_task_params(**gym.spec(run_env_id).kwargs)
            except gym.error.Error as exc:
                raise ValueError(f"the run's env id {run_env_id!r}: {exc}") from None
    dt = env_kwargs.get("dt", own.dt)
    n_sub = env_kwargs.get("n_substeps", own.n_substeps)
    default_dt = default.dt
    k = round(dt / default_dt)
    if k < 1 or abs(k * default_dt - dt) > 1e-9 or (k > 1 and n_sub != k):
        raise ValueError(f"dt {dt} with n_substeps {n_sub} is no whole multiple of {default_dt}")
    kwargs = unshaped(env_kwargs)
    return k, {key: v for key, v in kwargs.items() if k == 1 or key not in INTERVAL_KWARGS}


def unshaped(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``env_kwargs`` without the reward-shaping ones (:data:`SHAPING_KWARGS`): a WedgeTurn
    run's env with the registered reward."""
    return {key: v for key, v in env_kwargs.items() if key not in SHAPING_KWARGS}


def best_folder(run: str | Path) -> Path:
    """RUN/best, or where a training killed between the two renames of its staged save
    (``wedge_env.training.callbacks.save_staged``) left the previous best: the newest
    complete ``RUN/.best.PID.old`` (one with a SHA256SUMS) when RUN/best is missing."""
    best = Path(run) / "best"
    if best.exists():
        return best
    stranded = [p for p in Path(run).glob(".best.*.old") if (p / CHECKSUMS).is_file()]
    return max(stranded, key=lambda p: p.stat().st_mtime) if stranded else best


def load_rejax_run(folder: Path, trust_pickle: bool = False) -> RunPolicy:
    """The rejax run in ``folder`` (``training.jax_train``: config.yaml's ``library: rejax``):
    its config.yaml and ``policy.npz`` checked against SHA256SUMS, then read without pickles
    (:mod:`wedge_env.agents.jax_policy`, NumPy only), its network checked against the env."""
    from wedge_env.agents.jax_policy import POLICY, policy_from_npz

    verify_files(folder, [CONFIG], trust_pickle)
    config = read_config(folder)
    path = folder / POLICY
    if config.get("library") != "rejax":
        raise ValueError(f"{folder / CONFIG}: a {POLICY} without library: rejax")
    verify_files(folder, [POLICY], trust_pickle)
    model, stats = policy_from_npz(path.read_bytes(), path)
    run = RunPolicy(model, stats, config)
    env = run.make_env()
    env.close()
    n_obs, n_act = model.sizes
    if (n_obs, n_act) != (env.observation_space.shape[0], env.action_space.shape[0]):
        raise ValueError(f"{path}: its network ({n_obs} → {n_act}) does not fit {run.env_id}")
    return run


def load_run(path: str | Path, which: str = "final", device: str = "cpu",
             trust_pickle: bool = False) -> RunPolicy:  # fmt: skip
    """Load the ``final`` (RUN/) or ``best`` (RUN/best/) model of a run folder (an SB3 run of
    ``training.train``, or a rejax run of ``training.jax_train``: config.yaml's ``library:
    rejax``, read by :func:`load_rejax_run`).

    Its config.yaml, model.zip and (runs that normalise) vecnormalize.npz are checked against
    the folder's SHA256SUMS, then read without unpickling anything (see the module
    docstring; ``trust_pickle`` for runs made elsewhere in the old format).  Raises
    ValueError (or FileNotFoundError) naming the file for a missing, inconsistent or
    tampered run."""
    if which not in ("final", "best"):
        raise ValueError(f"which must be 'final' or 'best', got {which!r}")
    folder = Path(path) if which == "final" else best_folder(path)
    if (folder / "policy.npz").is_file() and not (folder / MODEL).is_file():
        return load_rejax_run(folder, trust_pickle)
    if not (folder / MODEL).is_file():
        raise FileNotFoundError(f"{folder / MODEL}: no such model")
    verify_files(folder, [CONFIG], trust_pickle)
    config = read_config(folder)
    normalized = bool(config.get("normalize"))
    stats_file = STATS
    if normalized and not (folder / STATS).is_file():
        if not (trust_pickle and (folder / PICKLED_STATS).is_file()):
            hint = f" ({PICKLED_STATS}, the old format: {TRUST_HINT})"
            old = hint if (folder / PICKLED_STATS).is_file() else ""
            raise ValueError(
                f"{folder}: the run normalises observations but {STATS} is missing{old}"
            )
        stats_file = PICKLED_STATS
    verify_files(folder, [MODEL, *[stats_file] * normalized], trust_pickle)
    run = RunPolicy(None, None, config)
    env = run.make_env()
    try:
        model = load_model(folder / MODEL, config, (env.observation_space, env.action_space),
                           device=device, trust_pickle=trust_pickle)  # fmt: skip
    except Exception:
        env.close()
        raise
    stats = None
    if normalized and stats_file == STATS:
        from stable_baselines3.common.vec_env import DummyVecEnv

        venv = DummyVecEnv([lambda: env])
        stats = stats_from_npz((folder / STATS).read_bytes(), venv, folder / STATS)
    elif normalized:
        import pickle

        stats = pickle.loads((folder / PICKLED_STATS).read_bytes())  # trusted by the caller
        if not hasattr(stats, "normalize_obs"):
            raise ValueError(f"{folder / PICKLED_STATS}: not VecNormalize statistics")
        env.close()
    else:
        env.close()
    if stats is not None:
        stats.training, stats.norm_reward = False, False
    run.model, run.obs_stats = model, stats
    return run


__all__ = [
    "ALGOS",
    "DecisionInterval",
    "RunPolicy",
    "algorithm",
    "best_folder",
    "check_env_id",
    "constructor_kwargs",
    "interval_of",
    "load_model",
    "load_run",
    "read_config",
    "read_yaml",
    "unshaped",
    "verify_files",
]
