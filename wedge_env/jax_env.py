"""WedgeTurn as a JAX-native env with the gymnax ``Environment`` API (the optional ``[jax]`` extra).

:class:`WedgeTurnJax` runs the task functions of :mod:`wedge_env.task` (and through them
:mod:`wedge_env.physics`) with ``xp = jax.numpy``: :func:`~wedge_env.task.reset_state`,
:func:`~wedge_env.task.task_step` (controls, balance, RK4, validity, turn tracking, reward,
termination) and :func:`~wedge_env.task.observe`.  It spells no formula of its own; this
module only maps gymnax's calls onto those functions, draws with JAX keys and fixes dtypes.

gymnax's convention is one env per call: ``reset_env``/``step_env`` take one skier (every
state leaf 0-d, the action ``(k,)``) and libraries ``jax.vmap`` them.  gymnax 0.0.9's
``step`` resets a finished env within the same step (``lax.select``) and leaves the time limit
to ``step_env``, which folds ``time >= max_steps_in_episode`` into ``done``.

The module is named ``jax_env`` (not ``jax``) so that no import of ``jax`` can resolve to it.
Importing it imports JAX, flax and gymnax; ``import wedge_env`` imports none of them.

Example (rejax 0.1.3, which needs gymnax 0.0.9)::

    from rejax import PPO
    env = WedgeTurnJax()
    algo = PPO.create(env=env, env_params=env.default_params, total_timesteps=100_000)
    train_state, evaluation = jax.jit(algo.train)(jax.random.PRNGKey(0))
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct
from gymnax.environments import environment, spaces

from wedge_env.region import CANDIDATES, central_task, first_inside
from wedge_env.task import (
    KWARGS,
    MAX_EPISODE_STEPS,
    REGION_FIELDS,
    RESET_OPTIONS,
    TERMINATION_REASONS,
    TaskState,
    make_task_params,
    obs_mode,
    observation_bounds,
    observe,
    reset_state,
    task_step,
)

#: The episode quantities of :class:`EnvParams`: field names of
#: :class:`~wedge_env.task.TaskParams` (SI units), in the order of the reset options.
EPISODE_FIELDS = tuple(KWARGS[k] for k in RESET_OPTIONS)


@struct.dataclass
class EnvParams:
    """The ranges each episode's task is drawn from (SI units: rad, m/s, m), as (low, high)
    pairs (low == high: fixed), and the time limit.  A field left None takes the task's value;
    ``initial_beta`` None with none in the task draws β0 as the NumPy env does (uniform
    within ±0.9999 of the drawn target amplitude)."""

    slope: tuple[Any, Any]
    target_speed: tuple[Any, Any]
    initial_speed: tuple[Any, Any]
    target_amplitude: tuple[Any, Any]
    target_turn_length: tuple[Any, Any]
    initial_beta: tuple[Any, Any] | None = None
    max_steps_in_episode: int = MAX_EPISODE_STEPS


@struct.dataclass
class EnvState:
    """One skier's (or a batch's) :class:`~wedge_env.task.TaskState` and its step count."""

    task: TaskState
    time: Any


#: Candidates per block of the JAX env's ``feasible_tasks`` draw (a divisor of CANDIDATES).
CANDIDATE_BLOCK = 8


class _KeyDraws:
    """The ``rng.uniform(low, high, size)`` that :func:`~wedge_env.task.draw_reset_values`
    calls, from one block of uniform draws per reset.

    gymnax's ``step`` draws a reset state on every step, so a reset must be cheap: one
    ``jax.random.uniform`` of ``count`` rows (a reset draws each episode quantity at most
    once) instead of a key split and a draw per quantity."""

    def __init__(self, key: jax.Array, dtype: Any, shape: Any, count: int):
        self.rows = jax.random.uniform(key, (count, *shape), dtype)
        self.dtype, self.used = dtype, 0

    def uniform(self, low: Any = 0.0, high: Any = 1.0, size: Any = ()) -> jax.Array:
        if self.used >= self.rows.shape[0]:  # JAX would clamp the index: a repeated draw
            raise AssertionError(f"a reset drew more than its {self.rows.shape[0]} rows")
        u = self.rows[self.used]
        self.used += 1
        low, high = jnp.asarray(low, self.dtype), jnp.asarray(high, self.dtype)
        return low + (high - low) * u


class WedgeTurnJax(environment.Environment):
    """WedgeTurn-v1 (or v0) for gymnax-API libraries (rejax, PureJaxRL, ...).

    Keyword arguments are the scalar env's (:class:`wedge_env.env.WedgeTurnEnv`), e.g.
    ``slope_deg=(8, 20)``; they give :attr:`default_params` (an episode quantity passed as a
    ``(low, high)`` pair becomes a drawn range) and the static task (dt, limits, version).
    ``dtype`` is the float type of the state and the RK4 (float32 by default, what rejax
    needs; float64 needs ``jax_enable_x64``); observations and rewards are float32.

    Spaces: ``observation_space(params)`` is the NumPy env's observation Box (float32),
    ``action_space(params)`` the float32 Box [−1, 1]^k; actions are clipped into it.
    ``step``'s info holds ``discount`` (0 where terminated), ``terminated``, ``truncated``,
    ``reason`` (an index into :data:`~wedge_env.task.TERMINATION_REASONS`), ``turn_done``
    and the reward components (``reward_<name>``).
    """

    def __init__(self, dtype: Any = jnp.float32, **kwargs: Any) -> None:
        super().__init__()
        self.task_params = make_task_params(**kwargs)
        self.dtype = jnp.dtype(dtype)
        self._obs_low, self._obs_high = observation_bounds(self.task_params)
        self._obs_mode = obs_mode(self.task_params)

    @property
    def default_params(self) -> EnvParams:
        p = self.task_params
        ranges = {name: (lo, hi) for name, lo, hi in p.randomize}
        for name in EPISODE_FIELDS:
            value = getattr(p, name)
            if name not in ranges and value is not None:
                ranges[name] = (value, value)
        return EnvParams(**ranges)

    @property
    def name(self) -> str:
        return f"WedgeTurn-{self.task_params.version}"

    @property
    def num_actions(self) -> int:
        return self.task_params.action_dim

    def action_space(self, params: EnvParams | None = None) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, (self.task_params.action_dim,), jnp.float32)

    def observation_space(self, params: EnvParams | None = None) -> spaces.Box:
        low, high = self._obs_low, self._obs_high
        return spaces.Box(jnp.asarray(low), jnp.asarray(high), low.shape, jnp.float32)

    def initial_task_state(self, key: jax.Array, params: EnvParams, n: Any = ()) -> TaskState:
        """A reset :class:`~wedge_env.task.TaskState` (batch shape ``n``) drawn with ``key``
        from ``params``: :func:`~wedge_env.task.reset_state` with JAX draws."""
        parsed = {}
        for name in EPISODE_FIELDS:
            value = getattr(params, name)
            if value is None:  # not in params: the task's fixed value (None: drawn, β0)
                fixed = getattr(self.task_params, name)
                if fixed is None:
                    continue
                value = (fixed, fixed)
            parsed[name] = ("range", value)  # a JAX draw, also where low == high
        if self.task_params.feasible_tasks:
            key, sub = jax.random.split(key)
            task = self._feasible_task(sub, params, n)
            parsed |= {name: ("value", v) for name, v in zip(REGION_FIELDS, task, strict=True)}
        draws = _KeyDraws(key, self.dtype, n, len(EPISODE_FIELDS))
        state = reset_state(self.task_params, None, draws, n, parsed)
        return self._cast(state)

    def _feasible_task(self, key: jax.Array, params: EnvParams, n: Any) -> tuple[Any, ...]:
        """``feasible_tasks``' draw of (α, V*, L*) (:func:`wedge_env.task.draw_reset_values`:
        the first of up to :data:`~wedge_env.region.CANDIDATES` uniform candidates from
        ``params``' ranges inside the feasible band, else the task's central feasible task).
        The candidates come in blocks of :data:`CANDIDATE_BLOCK` (block j drawn with
        ``fold_in(key, j)``) in a ``while_loop`` that stops once every env has its task
        (under ``vmap``: the whole batch): gymnax's ``step`` draws a reset on every step,
        and one block almost always serves (all 8 miss with odds (1 − acceptance)⁸, 2e-4
        at the band's 65.4 % of the box, results/feasibility), where drawing all 32 costs
        four times as much."""
        box = [getattr(params, name) for name in REGION_FIELDS]
        fallback = central_task(self.task_params.region_box())
        shape = tuple(n) if isinstance(n, tuple) else (n,)

        def body(carry: tuple) -> tuple:
            j, found, task = carry
            u = jax.random.uniform(jax.random.fold_in(key, j), (3, CANDIDATE_BLOCK, *shape),
                                   self.dtype)  # fmt: skip
            drawn = [lo + (hi - lo) * u[i] for i, (lo, hi) in enumerate(box)]
            hit, picked = first_inside(*drawn, jnp)
            new = hit & ~found
            task = tuple(jnp.where(new, p, t) for p, t in zip(picked, task, strict=True))
            return j + 1, found | new, task

        def more(carry: tuple) -> jax.Array:
            return (carry[0] < CANDIDATES // CANDIDATE_BLOCK) & ~jnp.all(carry[1])

        start = tuple(jnp.full(shape, f, self.dtype) for f in fallback)
        _, _, task = jax.lax.while_loop(more, body, (0, jnp.zeros(shape, bool), start))
        return task

    def reset_env(self, key: jax.Array, params: EnvParams) -> tuple[jax.Array, EnvState]:
        task = self.initial_task_state(key, params)
        return self._observe(task), EnvState(task=task, time=jnp.zeros((), jnp.int32))

    def step_env(
        self, key: jax.Array, state: EnvState, action: Any, params: EnvParams
    ) -> tuple[jax.Array, EnvState, jax.Array, jax.Array, dict[str, Any]]:
        action = jnp.clip(jnp.asarray(action, self.dtype), -1.0, 1.0)
        out = task_step(state.task, action, self.task_params)
        time = state.time + 1
        terminated = out.reason > 0
        truncated = time >= params.max_steps_in_episode
        new = EnvState(task=self._cast(out.state), time=time)
        info = {
            "discount": jnp.where(terminated, 0.0, 1.0).astype(jnp.float32),
            "terminated": terminated,
            "truncated": truncated,
            "reason": out.reason,
            "turn_done": out.turn_done,
            **{f"reward_{k}": jnp.asarray(v, jnp.float32) for k, v in out.components.items()},
        }
        reward = jnp.asarray(out.reward, jnp.float32)
        return self._observe(new.task), new, reward, terminated | truncated, info

    def get_obs(self, state: EnvState, params: EnvParams | None = None, key: Any = None) -> Any:
        return self._observe(state.task)

    def is_terminal(self, state: EnvState, params: EnvParams) -> jax.Array:
        """Whether the time limit is reached (terminations are decided inside a step)."""
        return state.time >= params.max_steps_in_episode

    def _observe(self, task: TaskState) -> jax.Array:
        return observe(task, self._obs_low, self._obs_high, self._obs_mode)

    def _cast(self, task: TaskState) -> TaskState:
        """Every leaf in :attr:`dtype`: ``lax.select`` in the autoreset needs the reset and the
        stepped state to agree leaf by leaf."""
        return jax.tree.map(lambda leaf: jnp.asarray(leaf, self.dtype), task)


__all__ = ["EPISODE_FIELDS", "TERMINATION_REASONS", "EnvParams", "EnvState", "WedgeTurnJax"]
