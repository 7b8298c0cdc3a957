"""training.tune: an Optuna study in SQLite with pruning, its best trial as a hyper-parameter
file that training.train reads, a report of every trial, and a study that reproduces."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

pytest.importorskip("optuna")

from wedge_env import ENV_ID
from wedge_env.training import tune
from wedge_env.training.cli import UserError
from wedge_env.training.hyperparams import HYPERPARAMS_DIR, read_hyperparams

SPACE = {
    ENV_ID: {  # the default env id, which tune searches without --env-id
        "fixed": {
            "n_timesteps": 512, "policy": "MlpPolicy", "n_envs": 4, "n_steps": 64,
            "n_epochs": 1, "normalize": {"norm_obs": True}, "policy_kwargs": {"net_arch": [8]},
            "env_kwargs": {"max_episode_steps": 100},
        },
        "search": {
            "learning_rate": {"low": 1e-4, "high": 1e-3, "log": True},
            "n_minibatches": {"choices": [1, 2]},
            "policy_kwargs.net_arch": {"choices": [[8], [4, 4]]},
        },
        "trial": {"eval_freq": 128, "eval_episodes": 1, "objective_evals": 2, "startup_trials": 1},
    }
}  # fmt: skip


def run_study(tmp_path: Path, name: str) -> tuple[object, Path]:
    space = tmp_path / "space.yml"
    space.write_text(yaml.safe_dump(SPACE))
    best = tmp_path / f"{name}_best.yml"
    args = tune.TuneArgs(space=space, n_trials=3, out=tmp_path / name, best=best,
                         report=tmp_path / f"{name}.md")  # fmt: skip
    return tune.main(args), best


def test_a_study_stores_trials_writes_the_best_and_reproduces(tmp_path):
    study, best = run_study(tmp_path, "a")
    assert (tmp_path / "a" / f"{ENV_ID}_ppo.db").is_file()
    assert len(study.trials) == 3
    hp = read_hyperparams(best, ENV_ID)  # what training.train --hyperparams reads
    params = study.best_trial.params
    assert hp["learning_rate"] == params["learning_rate"]
    assert hp["batch_size"] == 4 * 64 // params["n_minibatches"]
    assert hp["policy_kwargs"]["net_arch"] == json.loads(params["policy_kwargs.net_arch"])
    assert "n_minibatches" not in hp and hp["env_kwargs"] == {"max_episode_steps": 100}
    report = json.loads((tmp_path / "a.json").read_text())
    assert [t["trial"] for t in report["trials"]] == [0, 1, 2]
    assert report["best"] == study.best_trial.number
    assert all(len(t["evaluations"]) >= 1 and t["wall_s"] > 0 for t in report["trials"])
    assert "| **" in (tmp_path / "a.md").read_text()
    again, _ = run_study(tmp_path, "b")  # one process, same seed: the same trials
    assert [t.params for t in again.trials] == [t.params for t in study.trials]
    assert [t.value for t in again.trials] == pytest.approx([t.value for t in study.trials])


def test_a_trial_that_trails_the_median_is_pruned():
    class Trial:
        def __init__(self):
            self.reported = []

        def report(self, value, step):
            self.reported.append((step, value))

        def should_prune(self):
            return len(self.reported) == 2

    from types import SimpleNamespace

    from wedge_env.training.callbacks import Pruning

    pruning = Pruning(Trial())
    pruning.parent = SimpleNamespace(last_mean_reward=3.0)
    pruning.model = SimpleNamespace(num_timesteps=0)
    assert pruning.on_step() is True and pruning.on_step() is False and pruning.pruned
    assert pruning.trial.reported == [(0, 3.0), (1, 3.0)]


def test_a_bad_space_is_named(tmp_path):
    bad = tmp_path / "space.yml"
    bad.write_text("WedgeTurn-v1: {fixed: {}}\n")
    with pytest.raises(UserError, match="'fixed' and 'search'"):
        tune.read_space(bad, "WedgeTurn-v1")


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_committed_hyperparameters_are_the_studys_best_trial(algo):
    """training/hyperparams/{algo}.yml holds results/tuning/{algo}_best.yml for v1 (except
    n_timesteps: the committed runs train longer than a trial)."""
    best_file = Path(__file__).resolve().parents[2] / "results" / "tuning" / f"{algo}_best.yml"
    best = read_hyperparams(best_file, "WedgeTurn-v1")
    committed = read_hyperparams(HYPERPARAMS_DIR / f"{algo}.yml", "WedgeTurn-v1")
    best.pop("n_timesteps"), committed.pop("n_timesteps")
    assert committed == best
    space = tune.read_space(HYPERPARAMS_DIR / "search" / f"{algo}.yml", "WedgeTurn-v1")
    assert set(best) >= set(space["fixed"]) - {"n_timesteps"}
