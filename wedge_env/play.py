"""Ski WedgeTurn yourself: ``python -m wedge_env.play`` (needs ``wedge-env[render]``).

Keys (hold them): ``a`` turn left, ``d`` turn right, ``s`` brake, ``w`` glide, ``a``/``d``
with ``s`` to turn and brake; no key holds a speed-keeping wedge.  Esc or closing the
window quits; an episode that ends starts the next.  Link turns by switching between
``a`` and ``d`` near ±30° of traverse (the HUD shows β) and brake when the speed bar runs
past its mark.  Built on :func:`gymnasium.utils.play.play` with the env's
:meth:`~wedge_env.env.WedgeTurnEnv.get_keys_to_action`.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import gymnasium as gym

import wedge_env


def make_env(env_kwargs: dict[str, Any] | None = None) -> gym.Env:
    return gym.make(wedge_env.ENV_ID, render_mode="rgb_array", **(env_kwargs or {}))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=None, help="seed of the first episode")
    parser.add_argument(
        "--env-kwargs", type=json.loads, default={}, help="JSON, e.g. '{\"slope_deg\": 9}'"
    )
    args = parser.parse_args(argv)
    from gymnasium.utils.play import play

    env = make_env(args.env_kwargs)
    play(env, noop=env.unwrapped.noop, seed=args.seed, transpose=True)


if __name__ == "__main__":
    main()
