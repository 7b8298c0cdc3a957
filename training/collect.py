"""``python -m wedge_env.training.collect RUN --name ppo_s0``: copy a run's model into
results/models/NAME/.

DEST/NAME/ gets the best (RUN/best/) or final model.zip and vecnormalize.pkl, config.yaml and
evaluations.npz in the layout that ``wedge_env.agents.run.load_run`` reads, and a SHA256SUMS
that it checks.
It is built in DEST/.NAME.* (a killed collect's are removed) and renamed into place.

``--zoo FOLDER`` instead exports RUN (a run folder or a collected model, e.g.
results/models/ppo_s0 with ``--which final``) into rl-zoo3's layout, for
``python -m rl_zoo3.enjoy --algo ALGO --env ENV_ID --gym-packages wedge_env -f FOLDER
--exp-id 1``: FOLDER/ALGO/ENV_ID_1/ENV_ID.zip, and ENV_ID/config.yml (normalize, env_kwargs)
with ENV_ID/vecnormalize.pkl beside it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import os
import shutil
import zipfile
from pathlib import Path
from typing import Literal

import tyro

from wedge_env.training.cli import UserError, run_cli
from wedge_env.training.report import atomic_write_bytes, write_text

PROG = "python -m wedge_env.training.collect"


@dataclasses.dataclass
class Args:
    """Copy a run's model into DEST/NAME/ with checksums; checking the copy runs the run's code."""

    run: tyro.conf.Positional[Path]
    """the run folder (python -m wedge_env.training.train's OUT/NAME)"""
    name: str | None = None
    """folder name under DEST; default: {algo}_s{seed} of the run's config.yaml"""
    which: Literal["final", "best"] = "best"
    """the final model or the best one of the periodic evaluations"""
    dest: Path = Path("results/models")
    """the models folder (relative to the working directory)"""
    zoo: Path | None = None
    """export RUN into rl-zoo3's folder layout under this folder instead (for rl_zoo3.enjoy)"""


def copy_model(source: Path, dest: Path) -> None:
    """Copy an SB3 model zip without the optimizers' moments (half its size); SB3 loads it as is."""
    import torch  # only here: --help imports no torch

    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            payload = zin.read(item.filename)
            if item.filename.endswith("optimizer.pth"):
                state = torch.load(io.BytesIO(payload), map_location="cpu", weights_only=True)
                torch.save({**state, "state": {}}, buffer := io.BytesIO())
                payload = buffer.getvalue()
            zout.writestr(item.filename, payload)


def export_zoo(args: Args, config: dict) -> Path:
    """Export ``args.run`` into rl-zoo3's layout under ``args.zoo``; returns the model zip."""
    import yaml

    from wedge_env.agents.run import MODEL, STATS

    source = args.run / "best" if args.which == "best" else args.run
    if not (source / MODEL).is_file():
        raise UserError(f"{source / MODEL} is missing (--which {args.which})")
    env_id, log = config["env_id"], args.zoo / config["algo"] / f"{config['env_id']}_1"
    saved = {"env_kwargs": config.get("env_kwargs") or {}, "normalize": False}
    try:
        atomic_write_bytes(log / f"{env_id}.zip", (source / MODEL).read_bytes())
        if (source / STATS).is_file():
            atomic_write_bytes(log / env_id / "vecnormalize.pkl", (source / STATS).read_bytes())
            saved["normalize"] = {**(config.get("normalize") or {}), "norm_reward": False}
            saved["normalize"].pop("gamma", None)
        write_text(log / env_id / "config.yml", yaml.safe_dump(saved))
    except OSError as exc:
        raise UserError(f"--zoo {args.zoo}: cannot write there ({exc.strerror or exc})") from None
    print(f"{args.run} ({args.which} model) -> {log / f'{env_id}.zip'} (rl-zoo3 layout)")
    return log / f"{env_id}.zip"


def main(args: Args) -> Path:
    """Collect ``args.run``; returns DEST/NAME.  Bad input raises UserError."""
    from wedge_env.agents.run import (  # not for --help
        CHECKSUMS,
        CONFIG,
        MODEL,
        STATS,
        load_run,
        read_config,
    )

    try:
        config = read_config(args.run)
    except ValueError as exc:  # it names the file
        raise UserError(str(exc)) from None
    if args.zoo is not None:
        return export_zoo(args, config)
    name = args.name or f"{config['algo']}_s{config.get('seed', 0)}"
    source = args.run / "best" if args.which == "best" else args.run
    if Path(name).name != name or name.startswith(".") or not (source / MODEL).is_file():
        raise UserError(f"need a plain folder --name (got {name!r}) and {source / MODEL} (--which)")
    dest = args.dest.resolve()  # no "..": moving the old copy aside must not move a path
    target, staging = dest / name, dest / f".{name}.{os.getpid()}"
    old, moved = staging.with_name(staging.name + ".old"), False
    if args.run.resolve().is_relative_to(target):
        raise UserError(f"{args.run} is {target} or inside it: collect into another --dest")
    try:
        dest.mkdir(parents=True, exist_ok=True)
        for stale in dest.glob(f".{name}.[0-9]*"):  # left by a killed collect
            shutil.rmtree(stale)
        staging.mkdir()  # the umask's mode
        copy_model(source / MODEL, staging / MODEL)
        for folder, file in ((source, STATS), (args.run, CONFIG), (args.run, "evaluations.npz")):
            if (folder / file).is_file():
                shutil.copyfile(folder / file, staging / file)
        sums = [f"{hashlib.sha256(p.read_bytes()).hexdigest()}  {p.name}\n"
                for p in sorted(staging.iterdir())]  # fmt: skip
        (staging / CHECKSUMS).write_text("".join(sums))
        load_run(staging)  # the copy loads, and its checksums hold
        if target.exists():
            os.replace(target, old)
            moved = True
        os.replace(staging, target)
        moved = False
    except Exception as exc:  # a corrupt run, an unwritable --dest: the user's to fix
        if moved:  # put the previous copy back
            os.replace(old, target)
        raise UserError(f"{args.run} not collected: {type(exc).__name__}: {exc}") from None
    finally:
        for leftover in (staging, old):
            shutil.rmtree(leftover, ignore_errors=True)
    print(f"{args.run} ({args.which} model) -> {target}")
    return target


def cli() -> None:
    run_cli(main, Args, PROG)


if __name__ == "__main__":
    cli()
