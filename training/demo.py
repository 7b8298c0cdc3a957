"""The main job (``make demo``): train one PPO agent, compare it with the textbook, write results/.

    python -m training.demo                    # tuned defaults of training/hyperparams/ppo.yml
    python -m training.demo --total-timesteps 200000 --seed 1
    python -m training.demo --skip-train runs/demo/WedgeTurn-v0_ppo_s0_.../best_model.zip

1. Trains PPO with the tuned defaults (``n_timesteps`` of ``training/hyperparams/ppo.yml``
   unless ``--total-timesteps``), on the native batched env (``--vec auto``), with a
   progress bar, into ``runs/demo/`` (not committed).  About 20 periodic evaluations pick
   the best model.
2. Evaluates that model as ``ppo_demo`` beside the textbook policy, the scripted baselines
   and the committed models of ``results/models/`` (if any) on the fixed evaluation seeds
   of :mod:`training.evaluate`.
3. Writes ``results/comparison.md``, ``results/comparison.json`` and
   ``results/figures/*.png`` (``--results-dir``), and prints the table, the verdict
   against the textbook and the elapsed time.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from training import evaluate as ev
from training.config import VEC_KINDS, ConfigError, TrainArgs, TrainingError

PROG = "python -m training.demo"
#: Periodic evaluations during the demo's training (each costs 5 episodes of one env).
N_EVALUATIONS = 20


#: PPO on WedgeTurn-v0 is seed-sensitive: with the tuned ppo.yml, seed 1 learns linked
#: turns (eval return ~255 against the textbook's ~110), as does seed 2, while seed 0 stays in the
#: straight-wedge local optimum (~30); results/tuning.md and comparison.md have the runs.
DEMO_SEED = 1


def _budget(args: TrainArgs) -> int:
    """The env steps the run will train for: --total-timesteps or the file's n_timesteps."""
    from training.config import load_hyperparams

    return args.total_timesteps or load_hyperparams(args).n_timesteps


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Train one PPO agent with the tuned defaults, evaluate it against the textbook "
            "policy, the scripted baselines and the committed models, write the comparison "
            "and the figures, and print the table."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    add = parser.add_argument
    add(
        "-n",
        "--total-timesteps",
        type=int,
        default=None,
        help="training budget in env steps; default: n_timesteps of training/hyperparams/ppo.yml",
    )
    add(
        "--seed",
        type=int,
        default=DEMO_SEED,
        help="training seed (PPO here is seed-sensitive: see results/tuning.md)",
    )
    add(
        "--skip-train",
        type=Path,
        default=None,
        metavar="MODEL",
        help="evaluate this saved model (zip or run directory) instead of training",
    )
    add("--episodes", type=int, default=ev.DEFAULT_EPISODES, help="evaluation episodes per policy")
    add(
        "--max-steps",
        type=int,
        default=None,
        help="time limit of the comparison episodes; default: the registration's (1500)",
    )
    add("--results-dir", "--out", type=Path, default=ev.DEFAULT_RESULTS_DIR, help="output folder")
    add("--log-dir", type=Path, default=Path("runs/demo"), help="where the training run goes")
    add(
        "--models-dir",
        type=Path,
        default=ev.DEFAULT_MODELS_DIR,
        help="committed models to compare with too (skipped when missing)",
    )
    add("--no-models-dir", action="store_true", help="do not evaluate the committed models")
    add(
        "--hyperparams",
        type=Path,
        default=None,
        metavar="FILE",
        help="rl-zoo3-format hyper-parameter file; default: training/hyperparams/ppo.yml",
    )
    add("--vec", choices=VEC_KINDS, default="auto", help="vector env of the training")
    add("--eval-freq", type=int, default=None, help=f"default: budget / {N_EVALUATIONS}")
    add("--eval-episodes", type=int, default=5, help="episodes per periodic evaluation")
    add("--no-progress-bar", action="store_true", help="no progress bar (logs, tests)")
    add("--no-figures", action="store_true", help="write the tables only")
    return parser


def train_demo(ns: argparse.Namespace, command: str) -> tuple[Path, Path]:
    """Train the demo agent; returns (model to evaluate, run directory)."""
    from training.train import train

    args = TrainArgs(
        algo="ppo",
        seed=ns.seed,
        total_timesteps=ns.total_timesteps,
        hyperparams_file=ns.hyperparams,
        vec=ns.vec,
        log_dir=ns.log_dir,
        eval_episodes=ns.eval_episodes,
        progress_bar=not ns.no_progress_bar,
        tensorboard=False,
    )
    budget = _budget(args)
    args.total_timesteps = budget
    args.eval_freq = ns.eval_freq if ns.eval_freq is not None else max(budget // N_EVALUATIONS, 1)
    print(f"training PPO for {budget} env steps (seed {ns.seed}, --vec {ns.vec}) ...")
    result = train(args, command=command)
    state = "interrupted after" if result.interrupted else "trained for"
    print(f"{state} {result.num_timesteps} steps in {result.wall_time_s:.0f} s: {result.run_dir}")
    model = result.best_model_path or result.model_path
    return model, result.run_dir


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ns = build_parser().parse_args(argv)
    start = time.perf_counter()
    command = f"{PROG} {shlex.join(argv)}".strip()
    try:
        cfg = ev.EvalConfig(episodes=ns.episodes, max_steps=ns.max_steps)
        ev.check_config(cfg)
        models = []
        if not ns.no_models_dir and ns.models_dir.is_dir():
            models = ev.discover_models(ns.models_dir)
        run_dirs: list[Path] = []
        if ns.skip_train is not None:
            from training.train import _check_model_file

            model_path, algo = _check_model_file(ns.skip_train, None)
            run_dir = model_path.parent
        else:
            if ns.total_timesteps is not None and ns.total_timesteps < 1:
                raise ConfigError(f"--total-timesteps must be >= 1, got {ns.total_timesteps}")
            model_path, run_dir = train_demo(ns, command)
            algo = "ppo"
        if (run_dir / "eval" / "evaluations.npz").is_file():
            run_dirs.append(run_dir)
        name = f"{algo}_demo"
        specs = [ev.PolicySpec(p) for p in ev.BUILTIN_POLICIES]
        specs += [ev.PolicySpec(name, model_path), *models]
        print(f"evaluating {len(specs)} policies on {cfg.episodes} episodes ...")
        comparison = ev.evaluate(specs, cfg, command=command)
        curves = ev.training_curve_sources(models)
        if run_dirs:
            curves[name] = [run_dir / "eval" / "evaluations.npz"]
        comparison.training_curves = curves
        ev.write_comparison(comparison, ns.results_dir, figures=not ns.no_figures)
    except TrainingError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    pols = comparison.document["policies"]
    print()
    print(ev.comparison_table(comparison.document))
    mine, ref = pols[name]["return_mean"], pols["textbook"]["return_mean"]
    verdict = "beats" if mine > ref else "does not beat"
    print(f"\n{name} {verdict} the textbook: mean return {mine:.1f} vs {ref:.1f}")
    print(f"elapsed {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
