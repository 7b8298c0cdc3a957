"""Native NumPy-batched WedgeTurn (v1 and v0).

:class:`WedgeTurnVectorEnv` runs N skiers at once with the task functions of
:mod:`wedge_env.task` (which call :mod:`wedge_env.physics`) on ``(N,)`` arrays: the same
code as the scalar env, with no second copy of any formula.  The state is component-first
(a :class:`~wedge_env.task.TaskState` of ``(N,)`` arrays, ``prev_action`` of shape
``(k, N)``).  ``gym.make_vec("WedgeTurn-v1", num_envs=N)`` returns it (it is the
``vector_entry_point`` of the registration).

Its Stable-Baselines3 ``VecEnv`` adapter lives with its consumer, in :mod:`wedge_env.agents.sb3`
(``make_sb3_vec_env``), so that wedge_env imports neither SB3 nor torch.
"""

from __future__ import annotations

import inspect
from collections.abc import Container, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from wedge_env.physics import slope_trig
from wedge_env.task import (
    ACTION_NAMES,
    MAX_EPISODE_STEPS,
    REWARD_COMPONENTS,
    CompletedTurn,
    StepOutput,
    TaskState,
    Validity,
    env_signature,
    info,
    make_task_params,
    numeric_array,
    obs_mode,
    observation_bounds,
    observe,
    parse_reset_options,
    reset_info,
    reset_state,
    task_step,
    tree_map,
)


class _DrawBuffer:
    """Per-env buffers of raw uniform doubles, refilled ``BLOCK`` at a time from each
    env's own generator, so that drawing for hundreds of resetting envs is one gather
    instead of one generator call per env.

    ``Generator.uniform(low, high)`` computes ``low + (high - low) * next_double()`` and
    ``Generator.random(k)`` yields the same ``next_double()`` sequence, so values built
    from the buffer are bit-identical to a scalar env's draws.  A generator is therefore
    up to ``BLOCK`` draws ahead of what its env has used.
    """

    BLOCK = 64

    def __init__(self, n: int):
        self.values = np.empty((n, self.BLOCK))
        self.pos = np.full(n, self.BLOCK, dtype=np.int64)
        self.owner: list[np.random.Generator | None] = [None] * n

    def take(self, idx: np.ndarray, generators: Sequence[np.random.Generator]) -> np.ndarray:
        """One raw double for each env of ``idx`` (in env order) from its generator."""
        for j, i in enumerate(idx):
            if self.owner[i] is not generators[j]:  # a new (re-seeded) generator
                self.owner[i] = generators[j]
                self.pos[i] = self.BLOCK
        for i in idx[self.pos[idx] >= self.BLOCK]:
            self.values[i] = self.owner[i].random(self.BLOCK)
            self.pos[i] = 0
        out = self.values[idx, self.pos[idx]]
        self.pos[idx] += 1
        return out


class _EnvRngs:
    """Duck-typed ``np.random.Generator`` for :func:`draw_reset_values` with ``n`` envs.

    ``uniform(low, high, size=n)`` draws one value from *each env's own* generator, in env
    order, exactly as the scalar call a scalar env makes, so env i sees exactly the draws
    that a scalar env seeded like it would see.
    """

    def __init__(
        self, buffer: _DrawBuffer, idx: np.ndarray, generators: Sequence[np.random.Generator]
    ):
        self.buffer, self.idx, self.generators = buffer, idx, generators

    def uniform(self, low: float = 0.0, high: float = 1.0, size: int | None = None) -> np.ndarray:
        if size != len(self.idx):
            raise AssertionError(f"expected size={len(self.idx)}, got {size}")
        low, high = float(low), float(high)
        return low + (high - low) * self.buffer.take(self.idx, self.generators)


def _column(value: Any, n: int) -> np.ndarray:
    """``value`` as an array of shape (n,) (broadcasting constants to float64); integer
    and bool arrays keep their dtype, as the scalar env's ints and bools do in Gymnasium's
    batched info."""
    arr = np.asarray(value)
    if arr.ndim == 0:
        return np.full(n, arr.item() if arr.dtype == np.bool_ else float(arr))
    keep = arr.dtype in (np.int64, np.bool_) or arr.dtype == object
    return arr if keep else arr.astype(np.float64, copy=False)


def _masked(
    value: np.ndarray, mask: np.ndarray | None, fewer: tuple[bool, np.ndarray] | None = None
) -> np.ndarray:
    """A copy of ``value`` with the entries outside ``mask`` zeroed (Gymnasium's fill).

    ``fewer`` optionally passes :func:`_fewer` of ``mask``: zeros with a few entries set, or
    a copy with a few entries zeroed, cost less than ``np.where``."""
    if mask is None:
        return value.copy()
    side, rows = _fewer(mask) if fewer is None else fewer
    if side:
        out = np.zeros(value.shape, dtype=value.dtype)
        out[rows] = value[rows]
    else:
        out = value.copy()
        out[rows] = 0
    return out


def _fewer(mask: np.ndarray) -> tuple[bool, np.ndarray]:
    """(side, rows): the indices ``rows`` of the entries of ``mask`` equal to ``side``,
    the side with fewer of them."""
    if 2 * np.count_nonzero(mask) <= mask.size:
        return True, np.flatnonzero(mask)
    return False, np.flatnonzero(~mask)


def add_columns(
    info: dict[str, Any],
    columns: dict[str, np.ndarray],
    mask: np.ndarray | None,
    n: int,
    fresh: Container[str] = (),
) -> None:
    """Merge ``columns`` (valid where ``mask``; None: everywhere) into a batched info dict.

    The result is what ``VectorEnv._add_info`` builds from the per-env dicts: each key
    maps to an (n,) array, zero (or None for objects) where the env lacks the key, and
    ``_key`` to the boolean mask of the envs that have it.  A key already in ``info`` keeps
    its values outside ``mask``.  The arrays are copied, except those of the keys in
    ``fresh`` (new arrays of the caller's that nothing writes to later) where every env
    reports them.
    """
    if mask is not None and not mask.any():
        return
    full = np.ones(n, dtype=np.bool_) if mask is None else mask
    fewer = None if mask is None else _fewer(mask)
    for key, value in columns.items():
        if key in info:
            where = full if mask is not None else slice(None)
            info[key][where] = value[where]
            info["_" + key] = info["_" + key] | full
        else:
            if value.dtype == object:
                arr = np.full(n, None, dtype=object)
                arr[full] = value[full]
                info[key] = arr
            elif mask is None and key in fresh:
                info[key] = value
            else:
                info[key] = _masked(value, mask, fewer)
            info["_" + key] = full.copy()


#: Up to this many envs a step runs each env's :func:`~wedge_env.task.task_step` on Python
#: floats (the scalar env's own path) and batches the results: NumPy's cost per call, not
#: per element, dominates a step of a few envs.
LEAN_MAX_ENVS = 4

#: The values of :attr:`WedgeTurnVectorEnv.step_info`.
STEP_INFO = ("all", "ended")


def lean_task_step(
    state: TaskState, actions: np.ndarray, params: Any, pending: np.ndarray | None
) -> StepOutput:
    """:func:`~wedge_env.task.task_step` of a batch, env by env on Python floats (what the
    scalar env computes), as the batched :class:`~wedge_env.task.StepOutput`.  The envs in
    ``pending`` (they reset this step; their results are discarded) are not stepped: they
    keep their state, with zero rewards."""
    n = actions.shape[1]
    groups = [(type(g), [f.tolist() for f in g]) for g in state[:4]]
    prev = state.prev_action.T.tolist()
    u = actions.T.tolist()
    outs = []
    for i in range(n):
        s = TaskState(*(kind(*(c[i] for c in cols)) for kind, cols in groups), tuple(prev[i]))
        stepped = pending is None or not pending[i]
        outs.append(task_step(s, u[i], params) if stepped else _not_stepped(s, params))
    return _stacked(outs)


def _not_stepped(s: TaskState, params: Any) -> StepOutput:
    """The placeholder output of an env that resets this step instead of stepping."""
    return StepOutput(
        state=s,
        reward=0.0,
        components=dict.fromkeys(REWARD_COMPONENTS[params.version], 0.0),
        reason=0,
        controls=s.controls,
        mu_eff=0.0,
        lean=0.0,
        balance_scale=1.0,
        validity=Validity(0.0, 0.0, True, 0.0, True, True, True),
        turn_done=False,
        completed=None,
        geometry_projected=False,
        lean_fore_aft=0.0,
        beta_trig=(0.0, 1.0),
    )


def _stacked(outs: list[StepOutput]) -> StepOutput:
    """Single-env step outputs (floats) as one batched output ((N,) arrays)."""

    def stack(parts: Sequence[tuple]) -> Any:  # tuples of floats: one of arrays
        kind, values = type(parts[0]), [np.array(v) for v in zip(*parts, strict=True)]
        return kind(*values) if hasattr(kind, "_fields") else tuple(values)

    nothing = CompletedTurn(*(0.0 for _ in CompletedTurn._fields))  # masked out by turn_done
    states = [o.state for o in outs]
    columns = stack([(o.reward, o.mu_eff, o.lean, o.balance_scale, o.lean_fore_aft) for o in outs])
    first = outs[0]
    return StepOutput(
        state=TaskState(
            *(stack(parts) for parts in zip(*(s[:4] for s in states), strict=True)),
            prev_action=np.array([s.prev_action for s in states]).T.copy(),
        ),
        reward=columns[0],
        components={k: np.array([o.components[k] for o in outs]) for k in first.components},
        reason=np.array([o.reason for o in outs], dtype=np.int64),
        controls=stack([o.controls for o in outs]),
        mu_eff=columns[1],
        lean=columns[2],
        balance_scale=columns[3],
        validity=stack([o.validity for o in outs]),
        turn_done=np.array([o.turn_done for o in outs], dtype=np.bool_),
        completed=stack([o.completed or nothing for o in outs]),
        geometry_projected=np.array([o.geometry_projected for o in outs], dtype=np.bool_),
        lean_fore_aft=columns[4],
        beta_trig=stack([o.beta_trig for o in outs]),
    )


def _autoreset_mode(value: AutoresetMode | str) -> AutoresetMode:
    """An AutoresetMode from itself, its value ("NextStep") or its name ("next_step")."""
    if isinstance(value, AutoresetMode):
        return value
    by_name = {m.name.lower(): m for m in AutoresetMode}
    if isinstance(value, str) and value.lower() in by_name:
        return by_name[value.lower()]
    try:
        return AutoresetMode(value)
    except ValueError:
        raise ValueError(
            f"autoreset_mode must be an AutoresetMode or one of "
            f"{[m.value for m in AutoresetMode]}, got {value!r}"
        ) from None


class WedgeTurnVectorEnv(VectorEnv):
    """
    ## Description

    N independent copies of :class:`wedge_env.env.WedgeTurnEnv` (see its docstring for
    the dynamics, spaces, rewards and episode ends) stepped together with NumPy.  Env i
    reset with seed ``s + i`` behaves exactly like a scalar ``gym.make("WedgeTurn-v1")``
    reset with seed ``s + i``: observations, rewards, terminations, truncations and infos
    agree to floating-point round-off (a test asserts 1e-12), across autoresets.

    ## Spaces

    ``single_observation_space`` and ``single_action_space`` are the scalar env's;
    ``observation_space`` is ``(N, 16)`` float32 (v0: ``(N, 9)``) and ``action_space``
    ``(N, k)`` float32.
    Finite actions are clipped to [−1, 1]; NaN/inf or a wrong shape raise ``ValueError``
    naming the env index and action component, and leave every env's state unchanged.

    ## Autoreset

    ``autoreset_mode`` (``metadata["autoreset_mode"]``) is ``AutoresetMode.NEXT_STEP``
    by default, Gymnasium's convention: the step after an env terminates or truncates
    resets it, ignores its action, returns reward 0, ``terminated = truncated = False``
    and its reset info.  ``AutoresetMode.SAME_STEP`` resets a finished env within the
    step: its returned observation is the new first one, and ``info["final_obs"]`` (object
    array) and ``info["final_info"]`` (a batched info dict) hold the finished episode's
    last observation and info, as in ``SyncVectorEnv``.  ``AutoresetMode.DISABLED`` never
    resets within ``step``: reset the envs that ended with
    ``reset(options={"reset_mask": terminated | truncated})`` before the next step (a step
    before that raises ``ResetNeeded`` naming them).  Autoresets use ``reset_options``
    (default None: the constructor's values, as a scalar env's ``reset()`` without
    options).

    ## With ``gym.make_vec``

    ``autoreset_mode`` is a keyword argument here: ``gym.make_vec("WedgeTurn-v1", 8,
    autoreset_mode="SameStep")``.  Gymnasium's ``make_vec`` (1.x) passes no
    ``vector_kwargs`` and no ``wrappers`` to a ``vector_entry_point`` and refuses both
    before this class is built.  Per-env wrappers therefore need the scalar envs:
    ``gym.make_vec(id, n, vectorization_mode="sync", wrappers=[...],
    vector_kwargs={"autoreset_mode": ...})``; the vector wrappers of
    ``gymnasium.wrappers.vector`` (``RecordEpisodeStatistics``, ``NormalizeObservation``,
    ``ClipAction``, ...) wrap this env directly.

    ## Speed at small num_envs

    A NumPy step costs about the same at 1 and at 100 envs (NumPy's cost is per call, not
    per element).  Up to :data:`LEAN_MAX_ENVS` envs a step therefore runs each env's task
    step on Python floats, the scalar env's own path, and batches the results
    (:func:`lean_task_step`); the info and the observation are still built with NumPy, so a
    step of 1 env still costs a few scalar steps.  Below about 8 envs,
    ``gym.make_vec(id, n, vectorization_mode="sync")`` is as fast or faster;
    ``python -m wedge_env.training.benchmark`` measures both (results/benchmarks.md).

    ## Time limit

    ``max_episode_steps`` (``gym.make_vec`` passes the registration's 1500; None: no
    limit) truncates an episode after that many steps, as ``TimeLimit`` does.

    ## Seeding and reset options

    ``reset(seed=s)`` seeds env i with ``s + i`` (a list gives one seed per env; None
    keeps each env's generator, seeding unseeded ones randomly).  Each env owns a
    ``np.random.Generator`` used only for its own reset draws.  ``options`` takes every
    reset option of the scalar env, each a number (all envs), a ``(low, high)`` pair
    drawn per env, or an array of N values (one per env; with N = 2 a pair is read as a
    range), plus ``reset_mask``, a boolean (N,) array of the envs to reset (the others
    keep running).

    ## Info

    Gymnasium's vector format: for every key of the scalar env's info, an (N,) array
    (float64, int64, or object for ``termination_reason``) and a boolean ``_key`` mask of
    the envs that report it this step, exactly what ``SyncVectorEnv`` builds from the
    scalar infos.

    ``step_info = "ended"`` (an attribute, default ``"all"``) leaves out the step info of
    the envs that run on: a step then reports only the envs that ended (their info, or in
    SAME_STEP mode ``final_info``) and the reset info of the envs that reset.  Trainers
    that read nothing else (SB3's ``VecMonitor`` and algorithms, ``evaluate_policy``) save
    building some 30 arrays per step: about a fifth of a 5-env step.

    ## Rendering

    ``render_mode="rgb_array"`` only.  ``render()`` returns a tuple of frames, one per
    env, as ``SyncVectorEnv`` does; ``render_envs = m`` renders envs 0..m−1 only (default:
    all).  :func:`wedge_env.rendering.tile` puts frames in a grid.

    ## Arguments

    ``num_envs``, ``max_episode_steps``, ``render_mode``, ``autoreset_mode``,
    ``reset_options``, ``render_envs``, and every keyword argument of the scalar env.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["rgb_array"],
        "render_fps": 50,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = MAX_EPISODE_STEPS,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        reset_options: dict[str, Any] | None = None,
        render_envs: int | None = None,
        **kwargs: Any,
    ) -> None:
        n, mode, render_envs = self._checked_args(
            num_envs, max_episode_steps, render_mode, autoreset_mode, render_envs
        )
        self.params = make_task_params(**kwargs)
        self.num_envs = n
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.render_mode = render_mode
        self.autoreset_mode = mode
        self.reset_options = None if reset_options is None else dict(reset_options)
        parse_reset_options(self.params, self.reset_options, n)  # refused here, not at autoreset
        self.render_envs = render_envs
        self.step_info = "all"
        self.metadata = {
            **type(self).metadata,
            "render_fps": round(1.0 / self.params.dt),
            "autoreset_mode": mode,
        }
        self.dt = self.params.dt
        self.action_names = ACTION_NAMES[self.params.action_mode]
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.params.action_dim,), np.float32)
        self.action_space = batch_space(self.single_action_space, n)
        low, high = observation_bounds(self.params)
        self._obs_mode = obs_mode(self.params)
        self._obs_low, self._obs_high = low, high
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._state: TaskState | None = None
        #: (sin α, cos α) of each env's slope, kept with the state (a step reuses them).
        self._alpha_trig: tuple[np.ndarray, np.ndarray] | None = None
        #: (β, sin β, cos β) of the current state (a step and the observation reuse them).
        self._trig: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._last: StepOutput | None = None
        self._generators: list[np.random.Generator | None] = [None] * n
        self._draws = _DrawBuffer(n)
        self._steps = np.zeros(n, dtype=np.int64)
        self._returns = np.zeros(n)
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._reset_keys: frozenset[str] = frozenset()
        self._renderers: list[Any] | None = None
        self._trails: list[list[tuple[float, float]]] = [[] for _ in range(render_envs)]

    @classmethod
    def _checked_args(
        cls,
        num_envs: Any,
        max_episode_steps: Any,
        render_mode: Any,
        autoreset_mode: Any,
        render_envs: Any,
    ) -> tuple[int, AutoresetMode, int]:
        """(num_envs, autoreset mode, render_envs) of valid constructor arguments."""
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs}")
        if max_episode_steps is not None and (
            not isinstance(max_episode_steps, int | np.integer) or max_episode_steps < 1
        ):
            raise ValueError(
                f"max_episode_steps must be an integer >= 1 or None, got {max_episode_steps!r}"
            )
        if render_mode is not None and render_mode not in cls.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {cls.metadata['render_modes']} or None, "
                f"got {render_mode!r} (the vector env renders RGB arrays only)"
            )
        mode = _autoreset_mode(autoreset_mode)
        render_envs = num_envs if render_envs is None else render_envs
        if (
            isinstance(render_envs, bool)
            or not isinstance(render_envs, int | np.integer)
            or not 1 <= render_envs <= num_envs
        ):
            raise ValueError(
                f"render_envs must be an integer in [1, num_envs], got {render_envs!r}"
            )
        return int(num_envs), mode, int(render_envs)

    # -- Gymnasium API -------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        options = dict(options) if options is not None else None
        reset_mask = None if options is None else options.pop("reset_mask", None)
        if reset_mask is not None:
            reset_mask = np.asarray(reset_mask)
            if reset_mask.dtype != np.bool_ or reset_mask.shape != (n,):
                raise ValueError(
                    f"options['reset_mask'] must be a bool array of shape ({n},), "
                    f"got dtype {reset_mask.dtype} and shape {reset_mask.shape}"
                )
            if not reset_mask.any():
                raise ValueError("options['reset_mask'] must select at least one env")
            if self._state is None:
                raise ResetNeeded("reset_mask needs a full reset() first")
            idx = np.flatnonzero(reset_mask)
        else:
            idx = np.arange(n)
        seeds = self._seed_list(seed)
        if isinstance(seed, int | np.integer):
            super().reset(seed=int(seed))
        # Validate and draw before any state changes, so a bad option leaves the env as it
        # was (the generators of the envs drawn so far have advanced, as in a scalar env).
        generators = list(self._generators)
        for i in idx:
            if seeds[i] is not None or generators[i] is None:
                generators[i] = seeding.np_random(seeds[i])[0]
        fresh = self._draw_initial(idx, options, generators)
        self._generators = generators
        if self._state is None:
            self._state = fresh
            self._alpha_trig = slope_trig(fresh.episode.slope, np)
            beta = fresh.phys.beta
            self._trig = (beta, np.sin(beta), np.cos(beta))
        else:
            self._write(idx, fresh)
        self._steps[idx] = 0
        self._returns[idx] = 0.0
        self._autoreset[idx] = False
        if reset_mask is None:
            self._last = None
        for j in range(self.render_envs):
            if reset_mask is None or reset_mask[j]:
                self._trails[j] = [(0.0, 0.0)]
        info: dict[str, Any] = {}
        columns = self._reset_columns(self._state)
        self._reset_keys = frozenset(columns)
        add_columns(info, columns, reset_mask, n)
        return self._observe(), info

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if self._state is None:
            raise ResetNeeded("Cannot call WedgeTurnVectorEnv.step() before reset().")
        n = self.num_envs
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        if self.autoreset_mode == AutoresetMode.DISABLED:
            self._check_none_finished()
        pending = self._autoreset if next_step else None
        u = self._validated_actions(actions, pending)
        if n <= LEAN_MAX_ENVS:
            out = lean_task_step(self._state, u, self.params, pending)
        else:
            # The envs that autoreset this step are stepped too (their results are
            # discarded); they may sit past a termination threshold, so silence NumPy there.
            with np.errstate(all="ignore"):
                out = task_step(self._state, u, self.params, self._alpha_trig, self._beta_trig())
        self._trig = (out.state.phys.beta, *out.beta_trig)
        steps = self._steps + 1
        terminated = out.reason > 0
        if self.max_episode_steps is None:
            truncated = np.zeros(n, dtype=np.bool_)
        else:
            truncated = steps >= self.max_episode_steps
        info: dict[str, Any] = {}
        if next_step:
            reward = self._autoreset_next_step(out, pending, terminated, truncated, steps, info)
        elif self.autoreset_mode == AutoresetMode.SAME_STEP:
            reward = self._autoreset_same_step(out, terminated, truncated, steps, info)
        else:
            reward = self._no_autoreset(out, terminated, truncated, info)
        obs = self._observe()
        self._steps = steps
        self._returns += reward
        self._returns[steps == 0] = 0.0
        self._last = out
        if self.render_mode is not None:
            self._record_trails()
        return obs, np.asarray(reward, dtype=np.float64), terminated, truncated, info

    def _autoreset_next_step(
        self,
        out: StepOutput,
        pending: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        steps: np.ndarray,
        info: dict[str, Any],
    ) -> np.ndarray:
        """NEXT_STEP: reset the ``pending`` envs (their step is discarded: reward 0, not
        terminated or truncated, their reset info); the arrays are updated in place.
        Returns the rewards."""
        n, reward = self.num_envs, out.reward
        stepped = ~pending if pending.any() else None
        self._state = out.state
        if stepped is not None:
            idx = np.flatnonzero(pending)
            self._write(idx, self._draw_initial(idx, self.reset_options, self._generators))
            reward = np.where(pending, 0.0, reward)
            terminated &= stepped
            truncated &= stepped
            steps[idx] = 0
        self._add_step_info(info, out, terminated, self._reported(stepped, terminated | truncated))
        if stepped is not None:
            add_columns(info, self._reset_columns(self._state), pending, n)
        self._autoreset = terminated | truncated
        return reward

    def _autoreset_same_step(
        self,
        out: StepOutput,
        terminated: np.ndarray,
        truncated: np.ndarray,
        steps: np.ndarray,
        info: dict[str, Any],
    ) -> np.ndarray:
        """SAME_STEP: reset the envs that ended within the step, their last observation and
        info in ``info["final_obs"]`` and ``info["final_info"]``.  Returns the rewards."""
        n = self.num_envs
        done = terminated | truncated
        self._state = out.state
        if not done.any():
            self._add_step_info(info, out, terminated, self._reported(None, done))
            return out.reward
        idx = np.flatnonzero(done)
        final_obs = self._observe()
        final = np.full(n, None, dtype=object)
        for i in idx:
            final[i] = final_obs[i].copy()
        final_info: dict[str, Any] = {}
        self._add_step_info(final_info, out, terminated, done)
        self._write(idx, self._draw_initial(idx, self.reset_options, self._generators))
        steps[idx] = 0
        self._add_step_info(info, out, terminated, self._reported(~done, done))
        add_columns(info, self._reset_columns(self._state), done, n)
        info["final_obs"], info["_final_obs"] = final, done.copy()
        info["final_info"], info["_final_info"] = final_info, done.copy()
        return out.reward

    def _check_none_finished(self) -> None:
        """DISABLED: refuse a step while an env that ended has not been reset (as
        ``SyncVectorEnv`` asserts), naming the envs and the reset that fixes it."""
        if self._autoreset.any():
            ended = np.flatnonzero(self._autoreset).tolist()
            raise ResetNeeded(
                f"env(s) {ended} ended and autoreset_mode is DISABLED: reset them before the "
                "next step, e.g. env.reset(options={'reset_mask': terminated | truncated})"
            )

    def _no_autoreset(
        self,
        out: StepOutput,
        terminated: np.ndarray,
        truncated: np.ndarray,
        info: dict[str, Any],
    ) -> np.ndarray:
        """DISABLED: no env resets within ``step``; the ones that ended wait for the user's
        ``reset(options={"reset_mask": ...})``.  Returns the rewards."""
        self._state = out.state
        self._add_step_info(info, out, terminated, self._reported(None, terminated | truncated))
        self._autoreset = terminated | truncated
        return out.reward

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Set render_mode at initialization, e.g. gym.make_vec("WedgeTurn-v1", '
                'num_envs=4, render_mode="rgb_array")'
            )
            return None
        if self._renderers is None:
            from wedge_env.rendering import Renderer

            fps = self.metadata["render_fps"]
            self._renderers = [
                Renderer(self.params, self.render_mode, fps) for _ in range(self.render_envs)
            ]
        return tuple(
            r.render(self.env_state(j), self._env_last(j), self._trails[j], self._returns[j])
            for j, r in enumerate(self._renderers)
        )

    def __getstate__(self) -> dict[str, Any]:
        """Pickle and deepcopy without the pygame renderers (made again on render())."""
        state = self.__dict__.copy()
        state["_renderers"] = None
        return state

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderers is not None:
            for r in self._renderers:
                r.close()
            self._renderers = None

    @property
    def step_info(self) -> str:
        """Which envs a step's info reports: ``"all"`` (Gymnasium's format) or ``"ended"``
        (only the envs that ended, and the reset info of those that reset)."""
        return self._step_info

    @step_info.setter
    def step_info(self, value: str) -> None:
        if value not in STEP_INFO:
            raise ValueError(f"step_info must be one of {', '.join(STEP_INFO)}, got {value!r}")
        self._step_info = value

    def _reported(self, mask: np.ndarray | None, ended: np.ndarray) -> np.ndarray | None:
        """The envs (of ``mask``; None: all) whose step info this step reports."""
        if self._step_info == "all":
            return mask
        return ended if mask is None else mask & ended

    # -- per-env views -----------------------------------------------------------------------
    @property
    def state(self) -> TaskState | None:
        """The batched :class:`TaskState` ((N,) arrays; read-only by convention)."""
        return self._state

    @property
    def env_generators(self) -> list[np.random.Generator | None]:
        """Each env's own generator (None before its first reset)."""
        return list(self._generators)

    def env_state(self, i: int) -> TaskState | None:
        """The :class:`TaskState` of env ``i`` as Python floats (as the scalar env holds it)."""
        if self._state is None:
            return None
        return tree_map(
            lambda f: float(f[i]) if f.ndim == 1 else tuple(float(a) for a in f[:, i]),
            self._state,
        )

    def _env_last(self, i: int) -> StepOutput | None:
        """Env ``i``'s last step output, what the renderer reads (controls, validity, end)."""
        if self._last is None or self._steps[i] == 0:
            return None
        n, last = self.num_envs, self._last
        c, v = last.controls, last.validity
        return last._replace(
            controls=type(c)(*(float(_column(f, n)[i]) for f in c)),
            validity=type(v)(*(_column(f, n)[i].item() for f in v)),
            reason=int(_column(last.reason, n)[i]),
            turn_done=bool(last.turn_done[i]),
            completed=None,
        )

    # -- helpers ----------------------------------------------------------------------------
    def _seed_list(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, int | np.integer):
            return [int(seed) + i for i in range(n)]
        seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(
                f"If seeds are passed as a list the length must match num_envs={n} "
                f"but got length={len(seeds)}."
            )
        return seeds

    def _draw_initial(
        self,
        idx: np.ndarray,
        options: dict[str, Any] | None,
        generators: Sequence[np.random.Generator | None],
    ) -> TaskState:
        """Initial states of the envs ``idx``, each drawn with its own generator."""
        n = self.num_envs
        options = dict(options or {})
        per_env = {}
        for name, raw in options.items():
            arr = np.asarray(raw) if isinstance(raw, np.ndarray | list | tuple) else None
            if arr is not None and arr.shape == (n,) and n != 2:
                per_env[name] = arr
        # With 2 envs left, a (2,)-array reads as a (low, high) pair: go one env at a time.
        chunks = [idx[j : j + 1] for j in range(len(idx))] if per_env and len(idx) == 2 else [idx]
        parts = []
        for chunk in chunks:
            opts = {**options, **{k: v[chunk] for k, v in per_env.items()}}
            rngs = _EnvRngs(self._draws, chunk, [generators[i] for i in chunk])
            parts.append(reset_state(self.params, opts, rngs, len(chunk)))
        if len(parts) == 1:
            return parts[0]
        return tree_map(lambda *fs: np.concatenate(fs, axis=-1), *parts)

    def _write(self, idx: np.ndarray, fresh: TaskState) -> None:
        """Overwrite the envs ``idx`` of the current state with ``fresh`` (in place)."""
        assert self._state is not None

        def write(field: np.ndarray, value: np.ndarray) -> None:
            field[..., idx] = value

        tree_map(write, self._state, fresh)
        for field, value in zip(self._alpha_trig, slope_trig(fresh.episode.slope, np), strict=True):
            write(field, value)
        trig, beta = self._beta_trig(), fresh.phys.beta
        if trig is not None:
            write(trig[0], np.sin(beta))
            write(trig[1], np.cos(beta))

    def _beta_trig(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(sin β, cos β) of the current state's β, where known (None: not)."""
        trig = self._trig
        if trig is None or self._state is None or trig[0] is not self._state.phys.beta:
            return None
        return trig[1], trig[2]

    def _observe(self) -> np.ndarray:
        assert self._state is not None
        return observe(
            self._state, self._obs_low, self._obs_high, self._obs_mode, self._beta_trig()
        )

    def _validated_actions(self, actions: Any, pending: np.ndarray | None) -> np.ndarray:
        """Clipped actions as a (k, N) float64 array; raises ValueError on a bad action.

        Envs in ``pending`` autoreset this step and ignore their action (as
        ``SyncVectorEnv`` does), so only the other envs' actions must be finite.
        """
        n, k = self.num_envs, self.params.action_dim
        a = numeric_array(actions)
        if a is None:  # no strings, bools, complex values or masked entries
            raise ValueError(
                f"actions must be a real numeric array of shape ({n}, {k}), got {actions!r}"
            )
        a = a.astype(np.float64, copy=False)
        if a.shape != (n, k):
            raise ValueError(f"actions must have shape ({n}, {k}), got shape {a.shape}")
        finite = np.isfinite(a)
        if not finite.all():
            bad = ~finite
            if pending is not None:
                bad &= ~pending[:, None]
            if bad.any():
                i, j = (int(v) for v in np.argwhere(bad)[0])
                raise ValueError(
                    f"actions[{i}, {j}] (env {i}, {self.action_names[j]}) is {a[i, j]}; "
                    "actions must be finite"
                )
            a = np.where(finite, a, 0.0)  # ignored: those envs reset this step
        u = np.empty((k, n))
        np.clip(a.T, -1.0, 1.0, out=u)
        return u

    @staticmethod
    def _reset_columns(s: TaskState) -> dict[str, np.ndarray]:
        """The scalar env's reset info, batched (same keys, same types)."""
        return reset_info(s)

    def _add_step_info(
        self,
        info_dict: dict[str, Any],
        out: StepOutput,
        terminated: np.ndarray,
        mask: np.ndarray | None,
    ) -> None:
        """Add the scalar env's step info (:func:`wedge_env.task.info`) for envs ``mask``."""
        if mask is not None and not mask.any():
            return
        n = self.num_envs
        # The state's arrays change in place at a reset, and the reset info's keys are
        # written over for the envs that reset: those are copied, the step's own new
        # arrays are not.
        state_leaves = {
            id(leaf) for leaf in out.state.phys + out.state.tracker + out.state.controls
        }
        for entries, where in info(out, self.params):
            if where is not None:
                where = where if mask is None else where & mask
                if not where.any():
                    continue
            else:
                where = mask
            columns = {key: _column(value, n) for key, value in entries.items()}
            fresh = {
                key
                for key, value in columns.items()
                if id(value) not in state_leaves and key not in self._reset_keys
            }
            add_columns(info_dict, columns, where, n, fresh)

    def _record_trails(self) -> None:
        assert self._state is not None
        for j in range(self.render_envs):
            if self._steps[j] == 0:
                self._trails[j] = [(0.0, 0.0)]
            else:
                self._trails[j].append((float(self._state.phys.x[j]), float(self._state.phys.y[j])))


_P = inspect.Parameter
WedgeTurnVectorEnv.__init__.__signature__ = env_signature(  # type: ignore[attr-defined]
    _P("self", _P.POSITIONAL_OR_KEYWORD),
    _P("num_envs", _P.POSITIONAL_OR_KEYWORD, default=1),
    _P("max_episode_steps", _P.POSITIONAL_OR_KEYWORD, default=MAX_EPISODE_STEPS),
    _P("render_mode", _P.POSITIONAL_OR_KEYWORD, default=None),
    _P("autoreset_mode", _P.POSITIONAL_OR_KEYWORD, default=AutoresetMode.NEXT_STEP),
    _P("reset_options", _P.POSITIONAL_OR_KEYWORD, default=None),
    _P("render_envs", _P.POSITIONAL_OR_KEYWORD, default=None),
)


__all__ = ["WedgeTurnVectorEnv", "add_columns"]
