"""Train rejax's PPO or SAC on the JAX env (the ``[jax]`` extra) into a run folder that
``evaluate``, ``watch`` and the comparison load like an SB3 run.

    python -m wedge_env.training.jax_train --algo ppo --seed 0
    python -m wedge_env.training.jax_train --algo sac --total-timesteps 400000
    python -m wedge_env.training.jax_train --algo ppo --hyperparams '{"num_envs": 256}'

The env is :class:`wedge_env.jax_env.WedgeTurnJax` with the run's env id and env kwargs
(``max_episode_steps`` becomes its ``max_steps_in_episode``).  Hyper-parameters are plain YAML
keyed by env id (``training/hyperparams/rejax_{algo}.yml``): rejax's own config keys
(``PPO.create``/``SAC.create``; PPO takes ``hidden_layer_sizes`` and ``activation`` inside
``agent_kwargs``, SAC ``hidden_layer_sizes`` at the top), plus ``total_timesteps`` and
``env_kwargs``; ``--hyperparams`` is a JSON object over the file's entry.  SAC is rejax's
with one change, its replay buffer's sampler (:func:`sac_class`: uniform with replacement,
O(batch) per minibatch, where rejax's is O(buffer)).

An entry may end with a ``finetune`` mapping (PPO only): a second stage that goes on from
the first one's actor and critic weights and observation and reward statistics, with a new
optimiser and new envs, its own ``total_timesteps`` and the entry's other keys it sets
(``env_kwargs`` merged over the first stage's; --env-kwargs over both; not the network, the
observation normalisation or the initial actor).  ``WedgeTurnRandomized-v2``'s entry decides
every 0.04 s for 24M decisions, then every 0.02 s, the registered task's step, for 12M.
``--hyperparams '{"finetune": null}'`` runs the first stage alone.  Each policy's config.yaml
names the env of its stage (checkpoints and best/ of the first stage act every 2 steps on the
default task, those of the second every step).

``action_repeat: k`` trains on the run's env with each action repeated for k of its steps
(the rewards summed): a policy that decides every k × 0.02 s on the registered task's own
dynamics, where ``dt = k × 0.02 s`` trains on coarser ones (:func:`action_repeat_class`).
config.yaml records it, and ``load_run``'s policy repeats its actions so too.

Training runs as ``--chunks`` calls of rejax's jitted ``train``, each continuing the last
one's train state.  Each stage is compiled once, ahead of time, and its compile time is
measured on its own (a finetune stage: chunks of about the same size, compiled when the stage
starts, after a signal check, and counted in the compile time).  After each chunk the policy
is exported (:mod:`wedge_env.agents.jax_policy`: NumPy weights with rejax's observation
statistics inside) and evaluated deterministically on
``--eval-episodes`` episodes of the native vector env, side by side (episode i reset with
seed + 500000 + i, as ``training.train`` does; a run with a longer control interval acts on
the default task every k steps; on the registered reward, a run's ``reward_weights``
dropped).  rejax's own in-training evaluation is switched off.  ``--eval-env-id`` evaluates
on another id of the same version (the same spaces) with the run's other env kwargs: train
on the task distribution and measure at the paper task,

    python -m wedge_env.training.jax_train --env-id WedgeTurnRandomized-v2 \
        --eval-env-id WedgeTurn-v2

The run folder OUT/NAME/ (every file written atomically; folders staged, then renamed):

    config.yaml       library: rejax, algo, env, seed, hyper-parameters, versions, and the
                      result: steps, stop reason, compile_s, train_s, train_cpu_s, eval_s
    policy.npz        the final policy (plain arrays; no pickle)
    evaluations.npz   timesteps (rejax's step count: decisions), env_steps (the same in
                      steps of the default task: decisions × the stage's interval),
                      results (EvalCallback's format: one row per evaluation, a
                      return per episode) and wall_s:
                      training seconds at each evaluation (compile and evaluations excluded),
                      cpu_s (the same in process CPU seconds) and compile_s
    SHA256SUMS        of the three files above (written last; every reader checks it)
    best/             the best evaluation's policy: a run folder
    checkpoints/STEPS/  the policy every --checkpoint-every chunks: a run folder

SIGINT or SIGTERM ends training after the chunk that runs (a jitted call cannot be cut
short): the policy is saved, and the exit status is 128 + the signal.  One during the
compile takes effect when the compile returns: the run ends with config.yaml and FAILED
(the reason), no policy.  An error in training saves the last policy too (exit 1).  Bad input
exits 2 with one line.

--device cpu|gpu: the JAX backend that trains (``jax.devices(DEVICE)[0]``).  A GPU needs
JAX's CUDA wheels (``pip install -U "jax[cuda12]"``, same version as jax); evaluation always
runs on the NumPy env.  Not done: resuming a run (the checkpoints hold the policy only, not
rejax's optimiser state or replay buffer).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import json
import math
import platform
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import gymnasium as gym
import numpy as np
import tyro
import yaml

import wedge_env
from wedge_env.training.cli import UserError, check_eval_env, env_kwargs_arg, one_line, run_cli
from wedge_env.training.hyperparams import HYPERPARAMS_DIR, hyperparams_name, read_hyperparams
from wedge_env.training.report import atomic_write_bytes, write_staged, write_text

PROG = "python -m wedge_env.training.jax_train"
JSON = Annotated[
    str, tyro.conf.arg(constructor=str, metavar="JSON", help_behavior_hint="(default: {})")
]
#: Entry keys that are not rejax config keys.  rejax fixes PPO's initial log-std at 0 and
#: initialises every layer alike (flax's default); ``log_std_init`` and ``action_mean_scale``
#: (a factor on the initial ``action_mean`` kernel, as SB3's orthogonal gain of 0.01 that
#: starts the policy near the zero action) set them in the initial train state.
#: ``learning_rate_schedule: linear`` decays the learning rate linearly from ``learning_rate``
#: to 0 over the run's updates (rejax takes a float; optax takes the schedule in its place).
#: ``finetune``: a second stage (PPO only) that goes on from the first one's networks and
#: observation and reward statistics with the entry's keys it sets (env_kwargs merged over the
#: first stage's, --env-kwargs over both): :func:`finetune_setup`.  ``action_repeat: k``
#: trains a policy that decides every k steps of the run's env (:func:`action_repeat_class`);
#: its config.yaml says so, and ``load_run`` returns it deciding every k steps.
RUN_KEYS = ("total_timesteps", "env_kwargs", "log_std_init", "action_mean_scale",
            "learning_rate_schedule", "finetune", "action_repeat")  # fmt: skip
#: Keys a ``finetune`` stage may not set: the initial actor's (the stage starts from a trained
#: one), the observation normalisation (its statistics are carried over, and the exported
#: policy carries them), the network, and ``finetune`` itself.  ``--hyperparams`` replaces a
#: ``finetune`` mapping as a whole, and its other keys reach the second stage only where the
#: mapping does not set them.
#: ``num_envs`` too: rejax's reward statistics keep one running return per env.
INITIAL_ACTOR_KEYS = ("log_std_init", "action_mean_scale")
FINETUNE_FIXED = (*INITIAL_ACTOR_KEYS, "normalize_observations", "agent_kwargs", "num_envs",
                  "finetune", "action_repeat")  # fmt: skip
SCHEDULES = ("constant", "linear")
#: The activation rejax uses when ``agent_kwargs`` names none.
DEFAULT_ACTIVATION = {"ppo": "swish", "sac": "relu"}


@dataclasses.dataclass
class JaxTrainArgs:
    """Train rejax PPO or SAC on WedgeTurnJax into a new run folder."""

    algo: Literal["ppo", "sac"] = "ppo"
    env_id: str = wedge_env.ENV_ID
    """A WedgeTurn id; its entry of the hyper-parameter file is used."""
    seed: int = 0
    """Seed of rejax's PRNG key (init, env draws, sampling); evaluation env i: seed + 500000 + i."""
    total_timesteps: int | None = None
    """Env steps to train, all envs together; None: the file's.  With a ``finetune`` stage:
    the first stage's (the second keeps its own)."""
    hyperparams: JSON = "{}"
    """JSON object of rejax config keys over the file's entry."""
    hyperparams_file: Path | None = None
    """Hyper-parameter YAML keyed by env id; None: the packaged hyperparams/rejax_{algo}.yml."""
    env_kwargs: JSON = "{}"
    """JSON object of env arguments over the file's env_kwargs; [low, high]: drawn per episode."""
    chunks: int = 25
    """Training runs as this many jitted calls (a ``finetune`` stage: more, of about the same
    size); after each: evaluation, checkpoint, signals."""
    eval_episodes: int = 10
    """Deterministic episodes per evaluation (0: none)."""
    checkpoint_every: int = 5
    """Write checkpoints/STEPS/ every this many chunks; 0: never."""
    eval_env_id: str | None = None
    """The WedgeTurn id the periodic evaluation runs on, with the run's env kwargs (its spaces
    must be --env-id's); None: --env-id."""
    stop_at: float | None = None
    """End training at the first evaluation whose mean return exceeds this."""
    out: Path = Path("runs")
    """Parent folder of the run folder."""
    name: str | None = None
    """Run folder name; None: {env_id}_rejax-{algo}_s{seed}_{YYYYmmdd-HHMMSS}."""
    device: Literal["cpu", "gpu"] = "cpu"
    """JAX backend to train on (gpu: JAX's CUDA wheels)."""


@dataclasses.dataclass
class Setup:
    """What :func:`prepare` resolves: the env, the hyper-parameter entry, rejax's config and
    the run's config.yaml content."""

    path: Path  # the hyper-parameter file
    env_kwargs: dict[str, Any]
    hp: dict[str, Any]  # its entry, with total_timesteps and env_kwargs as resolved
    rejax_config: dict[str, Any]  # the entry without them: rejax's create() arguments
    activation: str
    config: dict[str, Any] = dataclasses.field(default_factory=dict)
    finetune: Setup | None = None  # the entry's second stage, if it has one

    @property
    def total(self) -> int:
        return int(self.hp["total_timesteps"])

    @property
    def action_repeat(self) -> int:
        return int(self.hp.get("action_repeat", 1))

    @property
    def stages(self) -> list[Setup]:
        return [self] if self.finetune is None else [self, self.finetune]


def check_args(args: JaxTrainArgs) -> Setup:
    """Refuse bad arguments before JAX is imported: the merged hyper-parameters and env."""
    import importlib.util

    for module in ("jax", "rejax", "gymnax"):
        if importlib.util.find_spec(module) is None:
            raise UserError(f"{module} is not installed: pip install 'wedge-env[jax]'")
    if not 0 <= args.seed < 2**32:
        raise UserError(f"--seed must be in [0, 2**32), got {args.seed}")
    for flag, value, low in (
        ("chunks", args.chunks, 1),
        ("eval-episodes", args.eval_episodes, 0),
        ("checkpoint-every", args.checkpoint_every, 0),
        ("total-timesteps", args.total_timesteps or 1, 1),
    ):
        if value < low:
            raise UserError(f"--{flag} must be >= {low}, got {value}")
    if args.name is not None and (Path(args.name).name != args.name or args.name == ".."):
        raise UserError(f"--name must be a plain folder name, got {args.name!r}")
    try:
        spec = gym.spec(args.env_id)
    except gym.error.Error as exc:
        raise UserError(f"--env-id {args.env_id}: {one_line(exc)}") from None
    if not str(spec.entry_point).startswith("wedge_env."):
        raise UserError(f"--env-id {args.env_id}: not a WedgeTurn env (WedgeTurnJax runs those)")
    if args.eval_env_id is not None:
        spec = gym.spec(args.eval_env_id) if args.eval_env_id in gym.registry else None
        if spec is not None and not str(spec.entry_point).startswith("wedge_env."):
            raise UserError(f"--eval-env-id {args.eval_env_id}: not a WedgeTurn env")
        check_eval_env(args.env_id, args.eval_env_id)
    path = args.hyperparams_file or HYPERPARAMS_DIR / f"rejax_{args.algo}.yml"
    hp = {
        **read_hyperparams(path, args.env_id),
        **env_kwargs_arg(args.hyperparams, "--hyperparams", "rejax config keys"),
    }
    cli_env_kwargs = env_kwargs_arg(args.env_kwargs)
    env_kwargs = {**(hp.get("env_kwargs") or {}), **cli_env_kwargs}
    total = int(args.total_timesteps or hp.get("total_timesteps") or 0)
    if total < 1:
        raise UserError(f"{path} [{args.env_id}]: no total_timesteps; pass --total-timesteps")
    rejax_config = {k: v for k, v in hp.items() if k not in RUN_KEYS}
    agent_kwargs = rejax_config.get("agent_kwargs") or {}
    if not isinstance(agent_kwargs, dict):
        raise UserError(f"{path} [{args.env_id}]: agent_kwargs must be a mapping")
    activation = agent_kwargs.get("activation", DEFAULT_ACTIVATION[args.algo])
    from wedge_env.agents.jax_policy import ACTIVATIONS

    if activation not in ACTIVATIONS:
        raise UserError(f"agent_kwargs.activation must be one of {', '.join(ACTIVATIONS)}")
    check_schedule(path, args.env_id, hp)
    repeat = hp.get("action_repeat", 1)
    if type(repeat) is not int or repeat < 1:
        raise UserError(f"{path} [{args.env_id}]: action_repeat must be an int >= 1, got "
                        f"{repeat!r}")  # fmt: skip
    file_env_kwargs = hp.get("env_kwargs") or {}
    hp.update(total_timesteps=total, env_kwargs=env_kwargs)
    setup = Setup(path, env_kwargs, hp, rejax_config, activation)
    if hp.get("finetune") is not None:
        setup.finetune = finetune_setup(args, setup, file_env_kwargs, cli_env_kwargs)
    return setup


def check_schedule(path: Path, env_id: str, hp: dict[str, Any]) -> None:
    if hp.get("learning_rate_schedule", "constant") not in SCHEDULES:
        raise UserError(f"{path} [{env_id}]: learning_rate_schedule must be one of "
                        f"{', '.join(SCHEDULES)}")  # fmt: skip


def finetune_setup(
    args: JaxTrainArgs,
    first: Setup,
    file_env_kwargs: dict[str, Any],
    cli_env_kwargs: dict[str, Any],
) -> Setup:
    """The entry's ``finetune`` stage: the first stage's entry with the keys it sets, its
    ``env_kwargs`` merged over the entry's and --env-kwargs over both.  PPO only: its train
    state is networks and running statistics that carry over to a new env (SAC's replay
    buffer holds the first env's transitions)."""
    where = f"{first.path} [{args.env_id}] finetune"
    spec = first.hp["finetune"]
    if not isinstance(spec, dict):
        raise UserError(f"{where}: must be a mapping of entry keys")
    if args.algo != "ppo":
        raise UserError(f"{where}: rejax PPO only (a SAC replay buffer holds the first env's "
                        "transitions)")  # fmt: skip
    fixed = sorted(set(spec) & set(FINETUNE_FIXED))
    if fixed:
        raise UserError(f"{where}: {', '.join(fixed)} cannot change in a second stage")
    total = spec.get("total_timesteps")
    if type(total) is not int or total < 1:
        raise UserError(f"{where}: needs total_timesteps, an int >= 1")
    if not isinstance(spec.get("env_kwargs") or {}, dict):
        raise UserError(f"{where}: env_kwargs must be a mapping")
    env_kwargs = {**file_env_kwargs, **(spec.get("env_kwargs") or {}), **cli_env_kwargs}
    own = (*INITIAL_ACTOR_KEYS, "finetune")  # the first stage's own
    inherited = {k: v for k, v in first.hp.items() if k not in own}
    hp = {**inherited, **spec, "env_kwargs": env_kwargs}
    check_schedule(first.path, args.env_id, hp)
    rejax_config = {k: v for k, v in hp.items() if k not in RUN_KEYS}
    return Setup(first.path, env_kwargs, hp, rejax_config, first.activation)


def make_env(env_id: str, env_kwargs: dict[str, Any], action_repeat: int = 1) -> tuple[Any, Any]:
    """The WedgeTurnJax of ``env_id`` with ``env_kwargs`` and its EnvParams (the time limit
    from ``max_episode_steps`` or the id's registration, in the env's own steps), repeating
    each action ``action_repeat`` times (:func:`action_repeat_class`) where that is > 1."""
    from wedge_env.jax_env import WedgeTurnJax

    spec = gym.spec(env_id)
    kwargs = {**spec.kwargs, **env_kwargs}
    limit = int(kwargs.pop("max_episode_steps", spec.max_episode_steps))
    try:
        env = WedgeTurnJax(**kwargs)
    except (TypeError, ValueError) as exc:
        raise UserError(f"--env-kwargs: {env_id} refused them: {one_line(exc)}") from None
    params = env.default_params.replace(max_steps_in_episode=limit)
    return (action_repeat_class()(env, action_repeat) if action_repeat > 1 else env), params


@functools.cache
def action_repeat_class() -> type:
    """A gymnax env that repeats each action for ``k`` steps of the env it wraps: a policy
    that decides every k steps of the registered task (its physics, rate limits, validity
    and reward every 0.02 s), where a run at ``dt = k × 0.02 s`` trains on coarser dynamics
    (a held control reaches its rate-limited value at once and holds it for the whole
    interval, and the validity sees each ski's yaw averaged over it).

    The k steps run in a ``lax.scan``; once one ends the episode, the rest leave the state
    as it ended.  The reward, and each ``reward_<name>`` of the info, is the sum over the
    steps taken; the other info entries are the last step's.  gymnax's ``step`` resets
    after the repeated step, as after any step."""
    import jax
    import jax.numpy as jnp
    from gymnax.environments import environment

    class ActionRepeat(environment.Environment):
        def __init__(self, env: Any, k: int) -> None:
            super().__init__()
            self.env, self.k = env, k

        @property
        def default_params(self) -> Any:
            return self.env.default_params

        @property
        def name(self) -> str:
            return f"{self.env.name}-repeat{self.k}"

        @property
        def num_actions(self) -> int:
            return self.env.num_actions

        def action_space(self, params: Any = None) -> Any:
            return self.env.action_space(params)

        def observation_space(self, params: Any = None) -> Any:
            return self.env.observation_space(params)

        def reset_env(self, key: Any, params: Any) -> Any:
            return self.env.reset_env(key, params)

        def get_obs(self, state: Any, params: Any = None, key: Any = None) -> Any:
            return self.env.get_obs(state, params, key)

        def is_terminal(self, state: Any, params: Any) -> Any:
            return self.env.is_terminal(state, params)

        def step_env(self, key: Any, state: Any, action: Any, params: Any) -> Any:
            keys = jax.random.split(key, self.k)  # a key per step (WedgeTurnJax draws none)
            first = self.env.step_env(keys[0], state, action, params)

            def body(carry: Any, step_key: Any) -> Any:
                obs, st, total, done, info = carry
                o, s, r, d, i = self.env.step_env(step_key, st, action, params)
                keep = lambda old, new: jax.lax.select(done, old, new)  # noqa: E731
                summed = {name: keep(v, v + i[name]) if name.startswith("reward_")
                          else keep(v, i[name]) for name, v in info.items()}  # fmt: skip
                out = (keep(obs, o), jax.tree.map(keep, st, s), keep(total, total + r),
                       done | d, summed)  # fmt: skip
                return out, None

            out, _ = jax.lax.scan(body, first, keys[1:])
            obs, st, total, done, info = out
            return obs, st, jnp.asarray(total, jnp.float32), done, info

    return ActionRepeat


def no_evaluation(algo: Any, ts: Any, rng: Any) -> tuple[()]:
    """rejax's ``eval_callback`` switched off: the evaluation runs on the NumPy env instead."""
    return ()


@functools.cache
def sac_class() -> type:
    """rejax's SAC with a replay buffer that samples its minibatches uniformly with
    replacement, as SB3's ``ReplayBuffer.sample`` does (``randint`` over the stored entries).

    rejax 0.1.3's ``ReplayBuffer.sample`` draws without replacement through
    ``jax.random.choice(..., replace=False, p=...)`` over the whole buffer: every minibatch
    then costs O(buffer_size), not O(batch_size).  With the distribution entry's 300k
    transitions and 2 minibatches per 16 decisions that was about half of its training time
    (``results/generalist/tuning.md``).  Drawn with replacement, a minibatch of 256 holds
    256·255/2/N repeated pairs on average among N stored transitions: 3.3 at the entry's
    ``fill_buffer`` of 10k (about 1 % of the batch), 0.11 once it holds 300k."""
    import jax
    import rejax
    from rejax.algos.algorithm import register_init
    from rejax.buffers import ReplayBuffer

    class UniformReplayBuffer(ReplayBuffer):
        def sample(self, num: int, rng: Any) -> Any:
            index = jax.random.randint(rng, (num,), 0, self.num_entries)
            return jax.tree.map(lambda arr: arr[index], self.data)

    class SAC(rejax.SAC):
        @register_init
        def initialize_replay_buffer(self, rng: Any) -> dict[str, Any]:
            buffer = UniformReplayBuffer.empty(self.buffer_size, self.obs_space, self.action_space)
            return {"replay_buffer": buffer}

    return SAC


def make_algo(
    args: JaxTrainArgs, setup: Setup, env: Any, params: Any, chunks: int | None = None
) -> tuple[Any, int]:
    """rejax's algorithm for one chunk (its total_timesteps), and the steps of a chunk: the
    stage's total in ``chunks`` (default --chunks) parts."""
    import rejax

    cls = {"ppo": rejax.PPO, "sac": sac_class()}[args.algo]
    cfg = json.loads(json.dumps(setup.rejax_config))  # a copy; lists stay lists
    if "agent_kwargs" in cfg and "hidden_layer_sizes" in cfg["agent_kwargs"]:
        cfg["agent_kwargs"]["hidden_layer_sizes"] = tuple(cfg["agent_kwargs"]["hidden_layer_sizes"])
    n_envs = int(cfg.get("num_envs", 64 if args.algo == "ppo" else 1))
    per_iteration = n_envs * int(cfg.get("num_steps", 64)) if args.algo == "ppo" else n_envs
    parts = chunks or args.chunks
    chunk = per_iteration * max(1, math.ceil(setup.total / parts / per_iteration))
    if setup.hp.get("learning_rate_schedule", "constant") == "linear":
        import optax

        per_update = (int(cfg.get("num_epochs", 8)) * int(cfg.get("num_minibatches", 16))
                      if args.algo == "ppo" else int(cfg.get("num_epochs", 1)))  # fmt: skip
        updates = math.ceil(setup.total / per_iteration) * per_update
        cfg["learning_rate"] = optax.linear_schedule(cfg.get("learning_rate", 3e-4), 0.0, updates)
    try:
        algo = cls.create(env=env, env_params=params, **cfg)
        algo = algo.replace(
            total_timesteps=chunk,
            eval_freq=chunk,
            skip_initial_evaluation=True,
            eval_callback=no_evaluation,
        )
        if args.algo == "ppo":
            _ = algo.minibatch_size  # rejax asserts the batch splits evenly
    except (TypeError, ValueError, AssertionError, AttributeError) as exc:
        raise UserError(f"{setup.path}: rejax {args.algo} refused it: {one_line(exc)}") from None
    return algo, chunk


def device_of(name: str) -> Any:
    import jax

    try:
        return jax.devices(name)[0]
    except RuntimeError as exc:
        raise UserError(f"--device {name}: no such JAX backend here ({one_line(exc)})") from None


@dataclasses.dataclass
class Clock:
    """Seconds of each kind, wall and process CPU (all of JAX's threads)."""

    compile_s: float = 0.0
    compile_cpu_s: float = 0.0
    train_s: float = 0.0
    train_cpu_s: float = 0.0
    eval_s: float = 0.0

    @contextlib.contextmanager
    def timing(self, kind: str) -> Any:
        wall, cpu = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            setattr(self, f"{kind}_s", getattr(self, f"{kind}_s") + time.perf_counter() - wall)
            if kind != "eval":
                cpu_key = f"{kind}_cpu_s"
                setattr(self, cpu_key, getattr(self, cpu_key) + time.process_time() - cpu)


def initial_actor(ts: Any, hp: dict[str, Any]) -> Any:
    """``ts`` with the entry's ``log_std_init`` (PPO's ``action_log_std``) and
    ``action_mean_scale`` (times the ``action_mean`` kernel) applied; unchanged without them."""
    import jax.numpy as jnp

    params = ts.actor_ts.params
    inner = {**params["params"]}
    if hp.get("log_std_init") is not None:
        inner["action_log_std"] = jnp.full_like(inner["action_log_std"], hp["log_std_init"])
    if hp.get("action_mean_scale") is not None:
        head = inner["action_mean"]
        inner["action_mean"] = {**head, "kernel": head["kernel"] * hp["action_mean_scale"]}
    return ts.replace(actor_ts=ts.actor_ts.replace(params={**params, "params": inner}))


def compile_training(
    algo: Any, seed: int, clock: Clock, hp: dict[str, Any]
) -> tuple[Any, Callable[[Any], Any]]:
    """The initial train state and the compiled chunk (``ts -> ts``), both timed as compile
    (the init state's own compile and run are a small part)."""
    import jax

    with clock.timing("compile"):
        ts = initial_actor(jax.jit(algo.init_state)(jax.random.PRNGKey(seed)), hp)
        if hasattr(ts, "rew_rms_state"):  # rejax starts its mean and var as Python ints
            ts = ts.replace(rew_rms_state=jax.tree.map(lambda x: x.astype("float32"),
                                                       ts.rew_rms_state))  # fmt: skip
        return compile_chunk(algo, ts)


def compile_chunk(algo: Any, ts: Any) -> tuple[Any, Callable[[Any], Any]]:
    """(``ts``, cast where the chunk's output type differs, and the compiled chunk)."""
    import jax

    def train(ts: Any) -> Any:
        return algo.train(train_state=ts)[0]

    traced = jax.jit(train, donate_argnums=0).trace(ts)
    # A chunk's output is its next input: where a type still differs, cast and trace again.
    if any(jax.tree.leaves(jax.tree.map(lambda x, s: x.dtype != s.dtype, ts, traced.out_info))):
        ts = jax.tree.map(lambda x, s: x.astype(s.dtype), ts, traced.out_info)
        traced = jax.jit(train, donate_argnums=0).trace(ts)
    compiled = traced.lower().compile()
    return jax.block_until_ready(ts), compiled


#: The train state's entries a ``finetune`` stage carries over besides the networks' weights.
CARRIED = ("obs_rms_state", "rew_rms_state", "global_step")


def carried_over(algo: Any, ts: Any) -> Any:
    """A new train state of ``algo`` (the second stage) with ``ts``'s actor and critic
    weights, its observation and reward statistics and its step count: its envs are reset
    and its optimiser starts again (Adam's moments at 0, its schedule at its first update);
    ``ts``'s PRNG key is split for the reset and the stage."""
    import jax

    key, init = jax.random.split(ts.rng)
    new = jax.jit(algo.init_state)(init)
    kept = {name: getattr(ts, name) for name in CARRIED if hasattr(new, name)}
    return new.replace(
        actor_ts=new.actor_ts.replace(params=ts.actor_ts.params),
        critic_ts=new.critic_ts.replace(params=ts.critic_ts.params),
        rng=key,
        **kept,
    )


def exported(algo_name: str, activation: str, algo: Any, ts: Any) -> bytes:
    """The policy of train state ``ts`` as ``policy.npz`` bytes."""
    import jax

    from wedge_env.agents.jax_policy import export_policy

    rms = jax.device_get(ts.obs_rms_state) if algo.normalize_observations else None
    space = algo.env.action_space(algo.env_params)
    return export_policy(
        algo_name,
        jax.device_get(ts.actor_ts.params),
        rms,
        activation,
        np.asarray(space.low),
        np.asarray(space.high),
    )


def evaluate_policy(
    policy: bytes, config: dict[str, Any], seed: int, episodes: int, env_id: str | None = None
) -> Any:
    """Deterministic returns of ``policy`` (policy.npz bytes) on the periodic evaluation's
    episodes (:func:`wedge_env.training.train.evaluation_returns`), on ``env_id`` (default:
    the run's own id)."""
    from wedge_env.agents.jax_policy import policy_from_npz
    from wedge_env.agents.run import RunPolicy
    from wedge_env.training.train import evaluation_returns

    model, stats = policy_from_npz(policy, Path("policy.npz"))
    return evaluation_returns(RunPolicy(model, stats, config), seed, episodes, env_id)


def save_policy(
    folder: Path, config: dict[str, Any], policy: bytes, extra: Sequence[str] = ()
) -> None:
    """config.yaml, policy.npz, then the SHA256SUMS of them and of ``extra`` files present."""
    from wedge_env.agents.jax_policy import POLICY
    from wedge_env.agents.run import CHECKSUMS, CONFIG, checksums_text

    write_text(folder / CONFIG, yaml.safe_dump(config, sort_keys=False))
    atomic_write_bytes(folder / POLICY, policy)
    names = [CONFIG, POLICY, *(name for name in extra if (folder / name).is_file())]
    write_text(folder / CHECKSUMS, checksums_text(folder, names))


def write_evaluations(path: Path, history: dict[str, list[Any]], clock: Clock) -> None:
    out = io.BytesIO()
    arrays = {k: np.asarray(v) for k, v in history.items()}
    np.savez(out, **arrays, compile_s=np.array(clock.compile_s))
    atomic_write_bytes(path, out.getvalue())


def run_config(args: JaxTrainArgs, setup: Setup) -> dict[str, Any]:
    """config.yaml's content (plain data): what ``load_run`` and a rerun need."""
    import jax
    import rejax

    from wedge_env.training.train import git_commit

    hp = setup.hp
    versions = {
        "python": platform.python_version(),
        "jax": jax.__version__,
        "rejax": getattr(rejax, "__version__", "?"),
        "gymnasium": gym.__version__,
    }
    config = {
        "library": "rejax",
        "algo": args.algo,
        "env_id": args.env_id,
        "env_kwargs": setup.env_kwargs,
        **({"action_repeat": setup.action_repeat} if setup.action_repeat > 1 else {}),
        "eval_env_id": args.eval_env_id or args.env_id,
        "seed": args.seed,
        "n_timesteps": sum(stage.total for stage in setup.stages),
        "n_envs": int(hp.get("num_envs", 64 if args.algo == "ppo" else 1)),
        "normalize": bool(hp.get("normalize_observations", False)),
        "device": args.device,
        "chunks": args.chunks,
        "hyperparams_file": hyperparams_name(setup.path),
        "hyperparams": hp,
        "wedge_env_version": wedge_env.__version__,
        "git_commit": git_commit(),
        "versions": versions,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    return json.loads(json.dumps(config))


def stage_config(config: dict[str, Any], stage: Setup, index: int) -> dict[str, Any]:
    """The run's config.yaml for a policy of stage ``index`` (0: the first): its env
    kwargs and envs, which ``load_run`` and the evaluation ski it with."""
    if index == 0:
        return config
    return {**config, "env_kwargs": stage.env_kwargs, "stage": "finetune"}


def make_run_folder(args: JaxTrainArgs) -> Path:
    from wedge_env.training.train import TrainArgs
    from wedge_env.training.train import make_run_folder as make

    name = args.name or f"{args.env_id}_rejax-{args.algo}_s{args.seed}_" + time.strftime(
        "%Y%m%d-%H%M%S"
    )
    return make(TrainArgs(out=args.out, name=name))


@dataclasses.dataclass
class Progress:
    """The loop's state: the train state, the last policy, the evaluation history."""

    ts: Any
    config: dict[str, Any] = dataclasses.field(default_factory=dict)  # the policy's stage's
    policy: bytes = b""
    steps: int = 0
    best: float = -math.inf
    history: dict[str, list[Any]] = dataclasses.field(
        default_factory=lambda: {
            k: [] for k in ("timesteps", "env_steps", "results", "wall_s", "cpu_s")
        }
    )
    # The stage's decision interval on the default task (None: not a whole number of its
    # steps), and the default task's steps so far (NaN once a stage's interval is unknown).
    interval: int | None = 1
    task_steps: float = 0.0


def task_interval(env_id: str, env_kwargs: dict[str, Any], action_repeat: int = 1) -> int | None:
    """The stage's decision interval in steps of the default task, or None."""
    from wedge_env.agents.run import interval_of

    try:
        return interval_of(env_id, env_kwargs)[0] * action_repeat
    except ValueError:
        return None


def after_chunk(
    args: JaxTrainArgs,
    algo: Any,
    run: Path,
    setup: Setup,
    p: Progress,
    clock: Clock,
    n: int,
    config: dict[str, Any],
) -> bool:
    """Export, evaluate, keep the best, checkpoint; False when --stop-at is reached.
    ``config``: the config.yaml of the stage's policies."""
    import jax

    p.config = config  # before the export: the saved policy is always this stage's
    p.policy = exported(args.algo, setup.activation, algo, p.ts)
    steps, p.steps = p.steps, int(jax.device_get(p.ts.global_step))
    p.task_steps += (p.steps - steps) * (math.nan if p.interval is None else p.interval)
    if args.checkpoint_every and n % args.checkpoint_every == 0:
        target = run / "checkpoints" / str(p.steps)
        write_staged(target, lambda folder: save_policy(folder, config, p.policy))
    if not args.eval_episodes:
        return True
    with clock.timing("eval"):
        returns = evaluate_policy(p.policy, config, args.seed, args.eval_episodes, args.eval_env_id)
    h = p.history
    h["timesteps"].append(p.steps)
    h["env_steps"].append(p.task_steps)
    h["results"].append(returns)
    h["wall_s"].append(clock.train_s)
    h["cpu_s"].append(clock.train_cpu_s)
    write_evaluations(run / "evaluations.npz", h, clock)
    mean = float(returns.mean())
    print(f"{p.steps:>10} steps  train {clock.train_s:7.1f} s  return {mean:7.2f}", flush=True)
    if mean > p.best:
        p.best = mean
        write_staged(run / "best", lambda folder: save_policy(folder, config, p.policy))
    return args.stop_at is None or mean <= args.stop_at


def train_loop(
    args: JaxTrainArgs,
    algos: Sequence[tuple[Any, int]],
    run: Path,
    setup: Setup,
    stop: Any,
    clock: Clock,
    p: Progress,
    after: Any = None,
) -> None:
    """Compile, then the chunks until done, a signal, or --stop-at (``p`` holds the state
    however it ends); then the same for a ``finetune`` stage (``algos``: each stage's
    algorithm and chunks), compiled when it starts.  Chunks are numbered across stages."""
    import jax

    p.ts, step = compile_training(algos[0][0], args.seed, clock, setup.hp)
    print(f"compiled in {clock.compile_s:.1f} s", flush=True)
    p.config = setup.config
    p.interval = task_interval(args.env_id, setup.env_kwargs, setup.action_repeat)
    p.policy = exported(args.algo, setup.activation, algos[0][0], p.ts)
    stop.training = True
    n = 0
    for index, ((algo, chunks), stage) in enumerate(zip(algos, setup.stages, strict=True)):
        config = stage_config(setup.config, stage, index)
        if index:
            if stop.signum:  # a signal in the last chunk of the first stage: no second one
                return
            with clock.timing("compile"):
                p.ts, step = compile_chunk(algo, carried_over(algo, p.ts))
            p.interval = task_interval(args.env_id, stage.env_kwargs, stage.action_repeat)
            print(f"finetune stage compiled; {clock.compile_s:.1f} s of compiles", flush=True)
        for _ in range(chunks):
            if stop.signum:
                return
            with clock.timing("train"):
                p.ts = jax.block_until_ready(step(p.ts))
            n += 1
            going = after_chunk(args, algo, run, setup, p, clock, n, config)
            if after is not None:
                after(n, p)
            if not going:
                return


def main(args: JaxTrainArgs, after: Any = None) -> int:
    """Train as ``args`` says; returns the exit status (0, or 128 + the signal).  ``after(n,
    progress)`` runs after chunk n (tests).  Bad input raises UserError (a signal during the
    compile: ``Interrupted``); an error in training is re-raised once the last policy is
    saved."""
    setup = check_args(args)  # first: without the [jax] extra, one line names it
    import jax

    device = device_of(args.device)
    algos = []
    for stage in setup.stages:  # every stage's env and algorithm checked before training
        env, params = make_env(args.env_id, stage.env_kwargs, stage.action_repeat)
        chunks = args.chunks if not algos else math.ceil(stage.total * args.chunks / setup.total)
        with jax.default_device(device):
            algos.append((make_algo(args, stage, env, params, chunks)[0], chunks))
    for space in ("observation_space", "action_space"):  # the networks' input and output
        shapes = [getattr(a.env, space)(a.env_params).shape for a, _ in algos]
        if len(set(shapes)) > 1:
            raise UserError(f"finetune: its env's {space} is {shapes[1]}, the first's {shapes[0]}")
    run = make_run_folder(args)
    print(f"run folder: {run}", flush=True)
    from wedge_env.training.callbacks import StopOnSignal

    setup.config = run_config(args, setup)
    write_text(run / "config.yaml", yaml.safe_dump(setup.config, sort_keys=False))
    stop, clock, progress, error = StopOnSignal(), Clock(), Progress(None), None
    with stop.installed(), jax.default_device(device):
        try:
            train_loop(args, algos, run, setup, stop, clock, progress, after)
        except Exception as exc:  # saved, then re-raised (Interrupted: before training)
            error = exc
        finish(run, setup, progress, clock, stop, error)
    if error is not None:
        raise error
    return 128 + stop.signum if stop.signum else 0


def finish(
    run: Path, setup: Setup, p: Progress, clock: Clock, stop: Any, error: Exception | None
) -> None:
    """The final policy, config.yaml with the result and timings, and SHA256SUMS."""
    stopped = one_line(error) if error else stop.signum and signal.Signals(stop.signum).name
    result = {"num_timesteps": p.steps, "stopped_by": stopped}
    result |= {k: round(v, 3) for k, v in dataclasses.asdict(clock).items()}
    if p.history["timesteps"]:
        result["last_eval_return"] = round(float(np.mean(p.history["results"][-1])), 3)
    config = {**(p.config or setup.config), "result": result}  # the final policy's stage
    if p.policy:
        save_policy(run, config, p.policy, extra=("evaluations.npz",))
        print(f"saved {run / 'policy.npz'} after {p.steps} steps", flush=True)
    else:  # stopped before the first policy: the reason, no policy to load
        write_text(run / "config.yaml", yaml.safe_dump(config, sort_keys=False))
        write_text(run / "FAILED", f"{stopped}\n")


def cli(argv: Sequence[str] | None = None) -> None:
    try:
        sys.exit(run_cli(main, JaxTrainArgs, PROG, args=argv, description=__doc__))
    except Exception as exc:
        print(f"{PROG}: error: {type(exc).__name__}: {one_line(exc)}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    cli()
