"""Copy trained runs into results/models/ (the committed models), optionally training them first.

    python -m training.collect RUN_DIR...                      # collect finished runs
    python -m training.collect --train ppo sac --seeds 0 1 2 --evaluate   # the full workflow

Collecting a run directory of ``python -m training.train`` copies, into
``results/models/{algo}_s{seed}/``:

    model.zip          the best model of the periodic evaluations (best_model.zip), or the
                       final model.zip when the run never evaluated
    vecnormalize.pkl   its VecNormalize statistics (best_vecnormalize.pkl / vecnormalize.pkl)
    config.yaml        the run's config (arguments, resolved hyper-parameters, versions)
    evaluations.npz    the evaluation history, for the training-curve figure
    collected.json     which run and which model file it came from, and the command

``load_model("results/models/ppo_s0/model.zip")`` loads it back with its statistics, and
``python -m training.evaluate`` evaluates every such folder.  The folder is replaced
atomically: it is built beside the target and renamed into place.

``--train ALGO... --seeds S...`` first trains each (algorithm, seed) in turn, one after the
other, with the tuned defaults of ``training/hyperparams/{algo}.yml`` (``--vec auto``: the
native batched env), then collects each run; ``--evaluate`` finally runs
``python -m training.evaluate`` on the result.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from training.config import ALGOS, VEC_KINDS, ConfigError, TrainArgs, TrainingError
from training.evaluate import DEFAULT_MODELS_DIR

PROG = "python -m training.collect"


def _run_identity(run_dir: Path) -> tuple[str, int]:
    """(algo, seed) from the run's config.yaml; ConfigError naming the file otherwise."""
    from training.train import CONFIG_NAME, ModelLoadError, _run_config_of

    try:
        config = _run_config_of(run_dir / "model.zip")
    except ModelLoadError as exc:
        raise ConfigError(str(exc)) from None
    path = run_dir / CONFIG_NAME
    args = (config or {}).get("args") or {}
    if "algo" not in args or "seed" not in args:
        raise ConfigError(f"{path}: not a training run config (no args.algo / args.seed)")
    return str(args["algo"]), int(args["seed"])


def _copy_without_optimizer_moments(source: Path, dest: Path) -> None:
    """Copy an SB3 model zip with its optimizers' moment estimates dropped.

    The committed models are for evaluation; Adam's per-parameter state is twice the size
    of the weights (SAC: 1.7 of 3.1 MB).  Each ``*.optimizer.pth`` keeps its param_groups
    (learning rate etc.), so the zip still loads with SB3's exact parameter check; training
    it further starts the moments afresh.
    """
    import io
    import zipfile

    import torch

    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            payload = zin.read(item.filename)
            if item.filename.endswith("optimizer.pth"):
                state = torch.load(io.BytesIO(payload), map_location="cpu", weights_only=False)
                state["state"] = {}
                buffer = io.BytesIO()
                torch.save(state, buffer)
                payload = buffer.getvalue()
            zout.writestr(item.filename, payload)


def collect_run(
    run_dir: Path,
    dest_root: Path = DEFAULT_MODELS_DIR,
    *,
    name: str | None = None,
    command: str | None = None,
) -> Path:
    """Copy one run's best model, statistics, config and evaluations into dest_root/NAME."""
    from training.train import CONFIG_NAME, _check_model_file

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"run directory {run_dir} not found")
    algo, seed = _run_identity(run_dir)
    name = name or f"{algo}_s{seed}"
    best = run_dir / "best_model.zip"
    model, stats = (
        (best, run_dir / "best_vecnormalize.pkl")
        if best.is_file()
        else (run_dir / "model.zip", run_dir / "vecnormalize.pkl")
    )
    _check_model_file(model, algo)  # a clear error for a missing or corrupt model
    files = {"model.zip": model, CONFIG_NAME: run_dir / CONFIG_NAME}
    if stats.is_file():
        files["vecnormalize.pkl"] = stats
    evaluations = run_dir / "eval" / "evaluations.npz"
    if evaluations.is_file():
        files["evaluations.npz"] = evaluations

    dest_root = Path(dest_root)
    dest_root.mkdir(parents=True, exist_ok=True)
    target = dest_root / name
    staging = Path(tempfile.mkdtemp(dir=dest_root, prefix=f".{name}."))
    try:
        for dest_name, source in files.items():
            if dest_name == "model.zip":
                _copy_without_optimizer_moments(source, staging / dest_name)
            else:
                shutil.copyfile(source, staging / dest_name)
        record = {
            "run_dir": str(run_dir),
            "model": model.name,
            "vecnormalize": stats.name if stats.is_file() else None,
            "command": command,
        }
        (staging / "collected.json").write_text(json.dumps(record, indent=2) + "\n")
        old = None
        if target.exists():
            old = Path(tempfile.mkdtemp(dir=dest_root, prefix=f".{name}.old."))
            os.replace(target, old / name)
        os.replace(staging, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return target


def train_and_collect(
    algos: Sequence[str],
    seeds: Sequence[int],
    *,
    dest_root: Path = DEFAULT_MODELS_DIR,
    total_timesteps: int | None = None,
    vec: str = "auto",
    log_dir: Path = Path("runs"),
    command: str | None = None,
) -> list[Path]:
    """Train every (algo, seed) one after the other with the tuned defaults, then collect it."""
    from training.train import train

    for algo in algos:
        if algo not in ALGOS:
            raise ConfigError(f"unknown algorithm {algo!r}; known: {', '.join(sorted(ALGOS))}")
    collected = []
    for algo in algos:
        for seed in seeds:
            start = time.perf_counter()
            print(f"training {algo} seed {seed} ...")
            args = TrainArgs(
                algo=algo,
                seed=seed,
                total_timesteps=total_timesteps,
                vec=vec,
                log_dir=log_dir,
                tensorboard=True,
            )
            result = train(args, command=command)
            if result.interrupted:
                raise KeyboardInterrupt
            target = collect_run(result.run_dir, dest_root, command=command)
            print(f"  {result.run_dir} -> {target} ({time.perf_counter() - start:.0f} s)")
            collected.append(target)
    return collected


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Copy training runs (best model, VecNormalize statistics, config.yaml, "
            "evaluations.npz) into results/models/{algo}_s{seed}/, optionally training them "
            "first and evaluating the result."
        ),
        epilog=(
            "The committed models: python -m training.collect --train ppo sac --seeds 0 1 2 "
            "--evaluate"
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    add = parser.add_argument
    add("run_dirs", nargs="*", type=Path, metavar="RUN_DIR", help="run directories to collect")
    add("--train", nargs="+", default=[], metavar="ALGO", help="train these algorithms first")
    add("--seeds", nargs="+", type=int, default=[0, 1, 2], help="seeds to train (with --train)")
    add(
        "-n",
        "--total-timesteps",
        type=int,
        default=None,
        help="env steps per training; default: n_timesteps of the hyper-parameter file",
    )
    add("--vec", choices=VEC_KINDS, default="auto", help="vector env of the trainings")
    add("--log-dir", type=Path, default=Path("runs"), help="parent folder of the run directories")
    add("--dest", type=Path, default=DEFAULT_MODELS_DIR, help="models folder")
    add("--name", default=None, help="folder name for a single RUN_DIR; default {algo}_s{seed}")
    add(
        "--evaluate",
        action="store_true",
        help="then run python -m training.evaluate --models-dir DEST (writes results/)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ns = build_parser().parse_args(argv)
    command = f"{PROG} {shlex.join(argv)}".strip()
    try:
        if not ns.run_dirs and not ns.train:
            raise ConfigError("give RUN_DIR... to collect, or --train ALGO... to train first")
        if ns.name is not None and (len(ns.run_dirs) != 1 or ns.train):
            raise ConfigError("--name needs exactly one RUN_DIR and no --train")
        for run_dir in ns.run_dirs:
            target = collect_run(run_dir, ns.dest, name=ns.name, command=command)
            print(f"{run_dir} -> {target}")
        if ns.train:
            train_and_collect(
                ns.train,
                ns.seeds,
                dest_root=ns.dest,
                total_timesteps=ns.total_timesteps,
                vec=ns.vec,
                log_dir=ns.log_dir,
                command=command,
            )
    except TrainingError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    if ns.evaluate:
        from training import evaluate

        return evaluate.main(["--models-dir", str(ns.dest)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
