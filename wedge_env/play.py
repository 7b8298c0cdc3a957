"""Ski WedgeTurn yourself: ``python -m wedge_env.play`` (needs ``wedge-env[render]``).

Hold the keys of :data:`KEYS`; an episode that ends starts the next.  Link turns by
switching between ``a`` and ``d`` near ±30° of traverse (the HUD shows β) and brake when the
speed bar runs past its target mark.  Built on :func:`gymnasium.utils.play.play` with the
env's :meth:`~wedge_env.env.WedgeTurnEnv.get_keys_to_action`.
"""

from __future__ import annotations

import argparse
import json
import warnings
from typing import Any

import gymnasium as gym
import numpy as np

import wedge_env

PROG = "python -m wedge_env.play"
#: The key map, as the help, the window and the README show it (keys, what they do).  The
#: actions themselves are the env's ``get_keys_to_action()``; a test holds the two together.
KEYS = (
    ("a", "turn left"),
    ("d", "turn right"),
    ("s", "brake (a wider, more edged wedge)"),
    ("w", "glide (a narrow, flat wedge)"),
    ("a + s, d + s", "turn and brake"),
    ("no key", "a wedge that keeps the speed"),
    ("Esc", "quit (or close the window)"),
)


def key_help() -> list[str]:
    """The key map as lines of text."""
    width = max(len(k) for k, _ in KEYS)
    return [f"{k:<{width}}  {what}" for k, what in KEYS]


def make_env(env_kwargs: dict[str, Any] | None = None) -> gym.Env:
    return PlayWindow(gym.make(wedge_env.ENV_ID, render_mode="rgb_array", **(env_kwargs or {})))


class PlayWindow(gym.Wrapper):
    """The env's frames with the key map drawn on them, and the window named after the env
    (gymnasium's play loop opens an untitled window)."""

    def render(self) -> np.ndarray:
        from wedge_env.rendering import overlay_text, set_window_title

        set_window_title(f"{self.spec.id if self.spec else wedge_env.ENV_ID}: {PROG}")
        return overlay_text(self.env.render(), list(KEYS))


def parse_env_kwargs(text: str) -> dict[str, Any]:
    """``--env-kwargs``: a JSON object (argparse turns the ValueError into one line)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not JSON ({exc.msg}): {text!r}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"give a JSON object, got {text!r}")
    return value


def parser() -> argparse.ArgumentParser:
    epilog = "keys (hold them):\n" + "\n".join("  " + line for line in key_help())
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Ski WedgeTurn yourself with the keyboard (needs wedge-env[render]).",
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--seed", type=int, default=None, help="seed of the first episode")
    p.add_argument(
        "--env-kwargs",
        type=parse_env_kwargs,
        default={},
        help="JSON, e.g. '{\"slope_deg\": 9}'",
    )
    return p


def main(argv: list[str] | None = None) -> None:
    """Parse, build the env (a bad kwarg ends in one ``parser.error`` line: wedge_env cannot
    use training's CLI helpers), then play until quit."""
    cli = parser()
    args = cli.parse_args(argv)
    try:
        env = make_env(args.env_kwargs)
    except (ValueError, TypeError) as exc:
        cli.error(f"--env-kwargs: {exc}")
    gym_play()(env, noop=env.unwrapped.noop, seed=args.seed, transpose=True)


def gym_play() -> Any:
    """:func:`gymnasium.utils.play.play`, imported without its warning that matplotlib is
    missing (it wants matplotlib only for ``PlayPlot``, which keyboard play does not use)."""
    from wedge_env.rendering import import_pygame

    import_pygame()  # the wedge-env[render] hint, before gymnasium's own
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*matplotlib is not installed")
        from gymnasium.utils.play import play
    return play


if __name__ == "__main__":
    main()
