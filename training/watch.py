"""Watch or record any policy: a built-in one, a training run or a committed model.

    python -m wedge_env.training.watch textbook                       # a pygame window
    python -m wedge_env.training.watch fitted --record videos   # headless: mp4 + GIF per episode
    python -m wedge_env.training.watch results/models/ppo_s1 --record videos --episodes 2

POLICY is a built-in name (``textbook``, ``fitted``, ``straight``, ``neutral``, ``random``,
``exploit:NAME``) or a run directory (``config.yaml`` + ``model.zip``) given as a path, with a
slash (``./textbook``, ``runs/ppo``): a bare word is never a folder, so ``textbook`` is the
built-in even where a folder of that name exists.  Watching a run needs the [train] extra.
A run loads without unpickling anything, its files checked against its SHA256SUMS
(``wedge_env.agents.run``); ``--trust-pickle`` loads a run made elsewhere in the old pickle
format, running its code.  ``--record`` needs ``pip install "wedge-env[record]"`` (moviepy
for the mp4, Pillow for the GIF).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from pathlib import Path
from typing import Annotated, Literal

import gymnasium as gym
import numpy as np
import tyro

import wedge_env
from wedge_env.training.cli import (
    UserError,
    env_kwargs_arg,
    import_gym_packages,
    missing_extra,
    progress,
    run_cli,
)
from wedge_env.training.report import atomic_write_bytes, writable_folder


@dataclasses.dataclass
class Args:
    """Play POLICY in WedgeTurn, in a window or recorded to mp4 and GIF."""

    policy: Annotated[str, tyro.conf.Positional]
    """a built-in policy name or a run directory (./NAME for a folder named like a built-in)"""
    episodes: int = 1
    seed: int = 0
    """episode i is reset with seed + i"""
    record: Path | None = None
    """folder for the mp4 and GIF of each episode (headless); None: show a window"""
    which: Literal["final", "best"] = "final"
    """a run's final model or the best one of its periodic evaluations"""
    env_kwargs: str = "{}"
    """JSON object of gymnasium.make keyword arguments, e.g. '{"slope_deg": 9}'"""
    max_steps: int | None = None
    """stop an episode after this many steps (None: the registered time limit)"""
    gif_every: int = 3
    """keep every n-th frame in the GIF (the mp4 keeps all)"""
    gym_packages: tuple[str, ...] = ()
    """modules to import before making the env (rl-zoo3's convention), e.g. the one that
    registers a run's env id"""
    progress: bool = True
    """a progress bar over each episode's steps on a terminal (never when stderr is not one)"""
    trust_pickle: bool = False
    """load a run in the old pickle format or without SHA256SUMS (its pickles can run any
    code: runs you trust only)"""


def run_folder(policy: str) -> Path | None:
    """The run folder that POLICY names, or None for a built-in name: only a path with a slash
    (``./textbook``, ``runs/ppo``) is a folder, so a built-in name never resolves to one."""
    if "/" not in policy and os.sep not in policy:
        return None
    if not Path(policy, "config.yaml").is_file():
        raise UserError(f"{policy}: not a run directory (no config.yaml)")
    return Path(policy)


def resolve(args: Args, render_mode: str) -> tuple[gym.Env, object]:
    """The env (the run's own, for a run) and the policy acting in it; UserError, before any
    episode, for a bad argument."""
    if min(args.episodes, args.gif_every, args.max_steps or 1) < 1 or args.seed < 0:
        raise UserError("--episodes, --gif-every and --max-steps must be >= 1, --seed >= 0")
    if args.record is not None:
        existed = args.record.exists()
        writable_folder(args.record, "--record")
        if not existed:  # RecordVideo warns about a folder that exists
            args.record.rmdir()
    kwargs = env_kwargs_arg(args.env_kwargs)
    import_gym_packages(args.gym_packages)
    env_id, folder = wedge_env.ENV_ID, run_folder(args.policy)
    quiet = contextlib.nullcontext()
    if folder is not None:
        from wedge_env.agents.run import load_run, superseded_ids_allowed  # SB3, torch: [train]

        quiet = superseded_ids_allowed()  # the run's own env id, superseded or not
        try:
            policy = load_run(folder, which=args.which, trust_pickle=args.trust_pickle)
        except Exception as exc:  # a run the user named: any failure to load it is theirs
            message = missing_extra(exc, "train", "watching a run")
            raise UserError(message or f"{args.policy}: {type(exc).__name__}: {exc}") from None
        env_id, kwargs = policy.env_id, {**policy.env_kwargs, **kwargs}
    if args.max_steps is not None:
        kwargs["max_episode_steps"] = args.max_steps
    try:
        with quiet:
            env = gym.make(env_id, render_mode=render_mode, **kwargs)
    except (gym.error.Error, TypeError, ValueError) as exc:
        raise UserError(f"cannot make {env_id} with {kwargs}: {exc}") from None
    if folder is None:
        from wedge_env.agents import builtin_policy

        try:
            policy = builtin_policy(args.policy, env.unwrapped.params, args.seed)
        except ValueError as exc:
            raise UserError(
                f"{exc}; a run directory is given as a path (./{args.policy})"
            ) from None
    return env, policy


def save_gif(frames: list[np.ndarray], path: Path, fps: float) -> None:
    import io

    from PIL import Image

    images, buffer = [Image.fromarray(f) for f in frames], io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:], loop=0,
                   duration=round(1000 / fps))  # fmt: skip
    atomic_write_bytes(path, buffer.getvalue())


def main(args: Args) -> list[dict]:
    """Run the episodes; returns their return, length and recorded files."""
    env, policy = resolve(args, "rgb_array" if args.record else "human")
    name = Path(args.policy).name.replace(":", "_")
    if args.record is not None:
        env = gym.wrappers.RecordVideo(env, str(args.record), name_prefix=name,
                                       episode_trigger=lambda _: True)  # fmt: skip
    fps = env.metadata["render_fps"]
    out = []
    for i in range(args.episodes):
        obs, _ = env.reset(seed=args.seed + i)
        frames, ret, steps, start = [], 0.0, 0, True
        limit = env.spec.max_episode_steps if env.spec else None
        bar = progress(total=limit, enabled=args.progress, desc=f"episode {i}", leave=False)
        while True:
            action, _ = policy.predict(obs, episode_start=np.array([start]))
            start = False
            obs, reward, terminated, truncated, _ = env.step(action)
            ret, steps = ret + float(reward), steps + 1
            bar.update()
            if args.record is not None and (steps - 1) % args.gif_every == 0:
                frames.append(env.unwrapped.render())
            if terminated or truncated:
                break
        bar.close()
        record = {"episode": i, "return": ret, "steps": steps}
        if args.record is not None:
            gif = args.record / f"{name}-episode-{i}.gif"
            save_gif(frames, gif, fps / args.gif_every)
            record["gif"] = str(gif)
        out.append(record)
        print(f"episode {i}: return {ret:.1f} in {steps} steps")
    env.close()
    return out


def cli() -> None:
    run_cli(main, Args, "python -m wedge_env.training.watch")


if __name__ == "__main__":
    cli()
