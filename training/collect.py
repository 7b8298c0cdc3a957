"""``python -m wedge_env.training.collect RUN --name ppo_s0``: copy a run's model into
results/models/NAME/.

DEST/NAME/ gets the best (RUN/best/) or final model.zip and vecnormalize.npz, RUN's
config.yaml and evaluations.npz in the layout that ``wedge_env.agents.run.load_run`` reads,
and a SHA256SUMS that it checks.  Every source file is first checked against its folder's
SHA256SUMS (RUN/ and RUN/best/); the copy is built in DEST/.NAME.PID.new, loaded (without
unpickling anything), and swapped into place under a lock on DEST: the previous copy is
kept until the new one is in place, and restored after any failure (also by the next
collect, after a kill -9 between the two renames).  A collect removes only its own staging
folder.

``--trust-pickle`` collects a run made elsewhere in the old format (vecnormalize.pkl, or no
SHA256SUMS): its pickles are read, which can run any code, and the copy is in the new
format.  Collecting a committed model into its own folder converts it in place::

    python -m wedge_env.training.collect results/models/ppo_s0 --which final --trust-pickle

``--zoo FOLDER`` instead exports RUN (a run folder or a collected model, e.g.
results/models/ppo_s0 with ``--which final``) into rl-zoo3's layout, for
``python -m rl_zoo3.enjoy --algo ALGO --env ENV_ID --gym-packages wedge_env -f FOLDER
--exp-id 1``: FOLDER/ALGO/ENV_ID_1/ENV_ID.zip, and ENV_ID/config.yml (normalize, env_kwargs)
with ENV_ID/vecnormalize.pkl beside it.  rl-zoo3 reads only a pickle there, so the export
writes one from the npz (rl_zoo3.enjoy unpickles it, and the model zip's entries).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import io
import os
import pickle
import secrets
import shutil
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Literal

import tyro

from wedge_env.training.cli import UserError, run_cli
from wedge_env.training.report import atomic_write_bytes, write_text

PROG = "python -m wedge_env.training.collect"
CURVE = "evaluations.npz"


@dataclasses.dataclass
class Args:
    """Copy a run's model into DEST/NAME/ with checksums, its files checked first."""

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
    trust_pickle: bool = False
    """accept a run in the old pickle format or without SHA256SUMS (its pickles can run any
    code: runs you trust only); the copy is in the new format"""


def copy_model(source: Path, dest: Path) -> None:
    """Copy an SB3 model zip without the optimizers' moments (half its size); SB3 loads it as is."""
    import torch  # only here: --help imports no torch

    try:
        zin = zipfile.ZipFile(source)
    except (zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{source}: not a model zip ({exc})") from None
    with zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            try:
                payload = zin.read(item.filename)
            except (zipfile.BadZipFile, EOFError, OSError) as exc:
                raise ValueError(f"{source}: {item.filename} is corrupt ({exc})") from None
            if item.filename.endswith("optimizer.pth"):
                state = torch.load(io.BytesIO(payload), map_location="cpu", weights_only=True)
                torch.save({**state, "state": {}}, buffer := io.BytesIO())
                payload = buffer.getvalue()
            zout.writestr(item.filename, payload)


def checked_sources(args: Args) -> tuple[dict[str, Any], dict[str, Path]]:
    """RUN's config and the files to copy (config, model, stats, curve), each checked against
    its folder's SHA256SUMS; UserError naming the file otherwise."""
    from wedge_env.agents.run import (
        CONFIG,
        MODEL,
        PICKLED_STATS,
        STATS,
        best_folder,
        read_config,
        verify_files,
    )

    source = best_folder(args.run) if args.which == "best" else args.run
    trust = args.trust_pickle
    try:
        if not (source / MODEL).is_file():
            raise ValueError(f"{source / MODEL} is missing (--which {args.which})")
        curve = [CURVE] if (args.run / CURVE).is_file() else []
        verify_files(args.run, [CONFIG, *curve], trust)
        config = read_config(args.run)
        stats = STATS if (source / STATS).is_file() or not trust else PICKLED_STATS
        stats = [stats] * bool(config.get("normalize"))
        verify_files(source, [MODEL, *stats], trust)
    except ValueError as exc:  # it names the file
        raise UserError(f"{args.run} not collected: {exc}") from None
    files = {"config": args.run / CONFIG, "model": source / MODEL}
    files |= {"stats": source / stats[0]} if stats else {}
    files |= {"curve": args.run / CURVE} if curve else {}
    return config, files


def stats_of(path: Path, config: dict[str, Any]) -> Any:
    """The VecNormalize statistics in ``path`` (npz; a pickle only with --trust-pickle, whose
    caller checked that), on a one-env DummyVecEnv of the run's env."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from wedge_env.agents.run import stats_from_npz

    venv = DummyVecEnv([lambda: gym.make(config["env_id"], **(config.get("env_kwargs") or {}))])
    if path.suffix == ".npz":
        return stats_from_npz(path.read_bytes(), venv, path)
    stats = pickle.loads(path.read_bytes())  # --trust-pickle: the user trusts this run
    if not hasattr(stats, "obs_rms"):
        raise ValueError(f"{path}: not VecNormalize statistics")
    stats.set_venv(venv)
    return stats


def export_zoo(args: Args, config: dict[str, Any], files: dict[str, Path]) -> Path:
    """Export ``args.run`` into rl-zoo3's layout under ``args.zoo``; returns the model zip.
    Every path is resolved and kept inside ``args.zoo``."""
    import yaml

    env_id, zoo = config["env_id"], args.zoo.resolve()
    log = (zoo / config["algo"] / f"{env_id}_1").resolve()
    if not log.is_relative_to(zoo) or log.parent.parent != zoo:
        raise UserError(f"--zoo {args.zoo}: env_id {env_id!r} would leave the folder")
    saved = {"env_kwargs": config.get("env_kwargs") or {}, "normalize": False}
    try:
        atomic_write_bytes(log / f"{env_id}.zip", files["model"].read_bytes())
        if "stats" in files:  # rl-zoo3 reads only VecNormalize's pickle
            stats = stats_of(files["stats"], config)
            atomic_write_bytes(log / env_id / "vecnormalize.pkl", pickle.dumps(stats))
            saved["normalize"] = {**(config.get("normalize") or {}), "norm_reward": False}
            saved["normalize"].pop("gamma", None)
        write_text(log / env_id / "config.yml", yaml.safe_dump(saved))
    except OSError as exc:
        raise UserError(f"--zoo {args.zoo}: cannot write there ({exc.strerror or exc})") from None
    print(f"{args.run} ({args.which} model) -> {log / f'{env_id}.zip'} (rl-zoo3 layout)")
    return log / f"{env_id}.zip"


@contextlib.contextmanager
def locked(folder: Path) -> Iterator[None]:
    """An exclusive lock on ``folder`` (flock: released when the process dies)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def install(staging: Path, target: Path) -> None:
    """Swap the complete folder ``staging`` into ``target`` under a lock on its parent.  The
    previous ``target`` is moved to ``.NAME.*.old`` and removed only once the new one is in
    place; one left by a killed collect is put back first (it is the last good copy)."""
    old = staging.with_suffix(".old")
    with locked(target.parent):
        stranded = sorted(target.parent.glob(f".{target.name}.*.old"), key=os.path.getmtime)
        if stranded and not target.exists():  # a collect killed between its renames
            os.replace(stranded.pop(), target)
        for path in stranded:  # older copies: no live collect holds one outside the lock
            shutil.rmtree(path)
        if target.exists():
            os.replace(target, old)
        try:
            os.replace(staging, target)
        except BaseException:
            if old.exists():
                os.replace(old, target)
            raise
        shutil.rmtree(old, ignore_errors=True)


def main(args: Args) -> Path:
    """Collect ``args.run``; returns DEST/NAME.  Bad input raises UserError."""
    from wedge_env.agents.run import (  # not for --help
        CHECKSUMS,
        CONFIG,
        MODEL,
        STATS,
        checksums_text,
        load_run,
        stats_to_npz,
    )

    config, files = checked_sources(args)
    if args.zoo is not None:
        return export_zoo(args, config, files)
    name = f"{config['algo']}_s{config.get('seed', 0)}" if args.name is None else args.name
    if Path(name).name != name or name.startswith(".") or name in ("", ".."):
        raise UserError(f"--name: need a plain folder name, got {name!r}")
    dest = args.dest.resolve()  # no "..": moving the old copy aside must not move a path
    target = dest / name
    staging = dest / f".{name}.{os.getpid()}.{secrets.token_hex(4)}.new"
    run = args.run.resolve()
    if run != target and run.is_relative_to(target):
        raise UserError(f"{args.run} is inside {target}: collect into another --dest")
    try:
        staging.mkdir(parents=True)  # the umask's mode
        copy_model(files["model"], staging / MODEL)
        if "stats" in files:
            atomic_write_bytes(staging / STATS, stats_to_npz(stats_of(files["stats"], config)))
        shutil.copyfile(files["config"], staging / CONFIG)
        if "curve" in files:
            shutil.copyfile(files["curve"], staging / CURVE)
        names = [p.name for p in staging.iterdir()]
        write_text(staging / CHECKSUMS, checksums_text(staging, names))
        load_run(staging)  # the copy loads without pickles, and its checksums hold
        install(staging, target)
    except Exception as exc:  # a corrupt run, an unwritable --dest: the user's to fix
        raise UserError(f"{args.run} not collected: {type(exc).__name__}: {exc}") from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)  # only this collect's own
    print(f"{args.run} ({args.which} model) -> {target}")
    return target


def cli() -> None:
    run_cli(main, Args, PROG)


if __name__ == "__main__":
    cli()
