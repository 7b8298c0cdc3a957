"""``make demo``: train the tuned PPO, then compare it with the textbooks and baselines in
runs/demo/comparison/ (git-ignored; ``--out results/demo`` regenerates the committed demo, and
the committed multi-seed comparison in results/ stays as it is).

1. Train PPO with training/hyperparams/ppo.yml on ``--env-id`` (WedgeTurn-v1, the task its entry
   was tuned on) into RUNS/demo_ppo_sSEED_TIME/, evaluating every
   ``--eval-freq`` env steps (default: 20 evaluations, at least one rollout apart);
2. evaluate its best model as ``ppo_demo`` beside textbook, fitted, straight and random with
   :mod:`wedge_env.training.evaluate`, writing OUT/comparison.md, OUT/comparison.json and
   OUT/figures/, and printing the summary table (policy, mean return, IQM [95 % CI]);
3. with ``--generalist RUN`` (``make demo`` passes the committed ``results/models/gen_jppo_s1``,
   the rejax seed with the best return on its own training evaluations): evaluate that
   generalist, trained on ``WedgeTurnRandomized-v2``, on the fixed evaluation grid beside the
   fitted textbook and the straight wedge, on the registered task (``--default-task``;
   OUT/generalist/, its summary printed).  It trains
   no generalist: it evaluates a committed one (NumPy only, about a minute).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from wedge_env.training import evaluate
from wedge_env.training.cli import UserError, invoked, run_cli
from wedge_env.training.hyperparams import HYPERPARAMS_DIR, read_hyperparams
from wedge_env.training.report import writable_folder

PROG = "python -m wedge_env.training.demo"
N_EVALUATIONS = 20


@dataclasses.dataclass
class Args:
    """Train the tuned PPO, evaluate it against the textbook and baselines into OUT/."""

    seed: int = 0
    env_id: str = "WedgeTurn-v1"
    """the env to train and compare on: v1, the env of the committed comparison's PPO seeds
    (results/comparison.md)"""
    n_timesteps: int | None = 500_000
    """env steps to train (every tuned seed beat the paper textbook by 500k); None: the
    hyper-parameter file's 1M"""
    eval_freq: int | None = None
    """env steps between evaluations; default: n_timesteps / 20; at least one rollout"""
    episodes: int = 20
    """evaluation episodes per policy"""
    runs: Path = Path("runs/demo")
    """where the training run goes (relative to the working directory)"""
    out: Path = Path("runs/demo/comparison")
    """output folder of the comparison (relative to the working directory; the committed demo:
    results/demo)"""
    generalist: Path | None = None
    """a generalist's run folder to evaluate on the grid afterwards (``make demo``:
    results/models/gen_jppo_s1); None: none"""
    progress_bar: bool = True


def eval_freq(args: Args, hp: dict) -> int:
    """The evaluation interval [env steps]: never shorter than one rollout (n_envs × n_steps)."""
    rollout = int(hp.get("n_envs", 1)) * int(hp.get("n_steps", 2048))
    n_timesteps = args.n_timesteps or int(hp["n_timesteps"])
    return max(args.eval_freq or n_timesteps // N_EVALUATIONS, rollout)


def main(args: Args, command: str = PROG) -> dict:
    from wedge_env.training import train  # SB3 and torch: not for --help

    compare = evaluate.Args(episodes=args.episodes, out=args.out, progress=args.progress_bar,
                            env_id=args.env_id)  # fmt: skip
    evaluate.check(compare)  # before minutes of training
    grid = None
    if args.generalist is not None:
        from wedge_env.grid import DISTRIBUTION_ID

        grid = evaluate.Args(policies=("fitted", "straight"), grid=True, env_id=DISTRIBUTION_ID,
                             run=(f"generalist={args.generalist}",), reference="fitted",
                             out=args.out / "generalist", figures=False,
                             default_task=True, progress=args.progress_bar)  # fmt: skip
        evaluate.check(grid)
        if not (args.generalist / "config.yaml").is_file():
            raise UserError(f"--generalist {args.generalist}: not a run folder (no config.yaml)")
    if args.eval_freq is not None and args.eval_freq < 1:
        raise UserError(f"--eval-freq must be >= 1, got {args.eval_freq}")
    writable_folder(args.runs, "--runs")
    run = args.runs / f"demo_ppo_s{args.seed}_{time.strftime('%Y%m%d-%H%M%S')}"
    hp = read_hyperparams(HYPERPARAMS_DIR / "ppo.yml", args.env_id)
    ppo = train.TrainArgs(algo="ppo", env_id=args.env_id, seed=args.seed,
                          n_timesteps=args.n_timesteps, name=run.name, out=run.parent,
                          eval_freq=eval_freq(args, hp), tensorboard=False,
                          progress_bar=args.progress_bar)  # fmt: skip
    if status := train.main(ppo):  # a signal stopped training (the model is saved): pass it on
        raise SystemExit(status)
    which = "best" if (run / "best" / "model.zip").is_file() else "final"
    compare = dataclasses.replace(compare, run=(f"ppo_demo={run}",), which=which)
    doc = evaluate.main(compare, command=command)
    if grid is not None:
        print(f"\nThe committed generalist {args.generalist} on the evaluation grid:")
        evaluate.main(grid, command=command)
    return doc


def cli() -> None:
    run_cli(lambda a: main(a, command=invoked(PROG)), Args, PROG)


if __name__ == "__main__":
    cli()
