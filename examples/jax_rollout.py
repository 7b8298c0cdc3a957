"""Step WedgeTurnJax, the JAX-native env (gymnax API), for many skiers at once: ``jax.vmap``
over the envs and ``jax.lax.scan`` over the steps, the whole rollout one ``jax.jit`` call.

    python examples/jax_rollout.py              # about a minute on a 2-core machine, compiling
    python examples/jax_rollout.py --num-envs 4 --steps 50      # a smoke test

Needs the ``[jax]`` extra (``pip install -e ".[jax]"``).  The actions are uniform random, so
the skiers soon stop, leave the corridor or fall out of balance; gymnax's ``step`` resets each
finished env within the step, and the episodes' returns are summed on the device.  The
printed steps/s are measured on this run, after compilation.
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp

from wedge_env.jax_env import TERMINATION_REASONS, WedgeTurnJax


def rollout(env: WedgeTurnJax, num_envs: int, steps: int):
    """A jitted function ``key -> (returns of the finished episodes summed, their count,
    how many ended for each termination reason)``, stepping ``num_envs`` envs ``steps`` times."""
    params = env.default_params
    low, high = env.action_space(params).low, env.action_space(params).high
    reset = jax.vmap(env.reset, in_axes=(0, None))
    step = jax.vmap(env.step, in_axes=(0, 0, 0, None))

    def one_step(carry, key):
        obs, state, running, ended = carry
        act_key, step_key = jax.random.split(key)
        action = jax.random.uniform(act_key, (num_envs, env.num_actions), minval=low, maxval=high)
        obs, state, reward, done, info = step(jax.random.split(step_key, num_envs), state,
                                              action, params)  # fmt: skip
        running = running + reward
        finished = jnp.sum(jnp.where(done, running, 0.0))
        reasons = jnp.zeros(len(TERMINATION_REASONS), jnp.int32).at[info["reason"]].add(done)
        ended = (ended[0] + finished, ended[1] + done.sum(), ended[2] + reasons)
        return (obs, state, jnp.where(done, 0.0, running), ended), None

    @jax.jit
    def run(key):
        reset_key, scan_key = jax.random.split(key)
        obs, state = reset(jax.random.split(reset_key, num_envs), params)
        ended = (jnp.float32(0), jnp.int32(0), jnp.zeros(len(TERMINATION_REASONS), jnp.int32))
        carry = (obs, state, jnp.zeros(num_envs, jnp.float32), ended)
        carry, _ = jax.lax.scan(one_step, carry, jax.random.split(scan_key, steps))
        return carry[3]

    return run


def main(num_envs: int = 256, steps: int = 1500, seed: int = 0) -> dict:
    env = WedgeTurnJax()
    run = rollout(env, num_envs, steps)
    start = time.perf_counter()
    jax.block_until_ready(run(jax.random.PRNGKey(seed)))  # compiles, then runs
    compiled = time.perf_counter() - start
    start = time.perf_counter()
    total, count, reasons = jax.block_until_ready(run(jax.random.PRNGKey(seed + 1)))
    seconds = time.perf_counter() - start
    result = {"episodes": int(count), "mean_return": float(total) / max(int(count), 1),
              "reasons": dict(zip(TERMINATION_REASONS, map(int, reasons), strict=True)),
              "steps_per_s": num_envs * steps / seconds, "compile_s": compiled}  # fmt: skip
    print(f"{env.name} (JAX, {jax.default_backend()}): {num_envs} envs x {steps} steps under "
          f"jit + vmap + scan, {result['steps_per_s']:,.0f} env-steps/s after "
          f"{compiled:.1f} s of compilation")  # fmt: skip
    ends = ", ".join(f"{k or 'time limit'} {v}" for k, v in result["reasons"].items() if v)
    print(f"{result['episodes']} episodes ended (random actions), mean return "
          f"{result['mean_return']:.1f}; ended by: {ends or 'none'}")  # fmt: skip
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=0)
    a = parser.parse_args()
    main(a.num_envs, a.steps, a.seed)
