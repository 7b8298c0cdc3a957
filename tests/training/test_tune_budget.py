"""training.tune --budget: a trial trains until its wall or CPU budget is spent, and its value
is the return of the model it ends with."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

pytest.importorskip("optuna")

from wedge_env import ENV_ID
from wedge_env.training import tune

SPACE = {
    ENV_ID: {  # the default env id
        "fixed": {
            "n_timesteps": 10_000_000, "policy": "MlpPolicy", "n_envs": 4, "n_steps": 64,
            "n_epochs": 1, "normalize": {"norm_obs": True}, "policy_kwargs": {"net_arch": [8]},
            "env_kwargs": {"max_episode_steps": 100},
        },
        "search": {"learning_rate": {"low": 1e-4, "high": 1e-3, "log": True}},
        "trial": {"eval_freq": 1024, "eval_episodes": 1, "objective_evals": 2, "startup_trials": 1},
    }
}  # fmt: skip


@pytest.mark.parametrize("clock", ["wall", "cpu"])
def test_a_budget_ends_each_trial_and_scores_its_last_model(tmp_path: Path, clock: str) -> None:
    space = tmp_path / "space.yml"
    space.write_text(yaml.safe_dump(SPACE))
    args = tune.TuneArgs(space=space, n_trials=1, out=tmp_path / "out", budget=(clock, 1.0))
    trial = tune.main(args).trials[0]
    assert trial.state.name == "COMPLETE"
    steps = trial.user_attrs["num_timesteps"]
    assert 0 < steps < SPACE[ENV_ID]["fixed"]["n_timesteps"]
    assert trial.value == trial.user_attrs["budget_return"]
    # the value is the final model's, on 2 x 1 episodes of the evaluation seeds
    from wedge_env.agents.run import load_run
    from wedge_env.training.train import evaluation_returns

    run = load_run(tmp_path / "out" / f"{ENV_ID}_ppo" / "trial_000")
    assert trial.value == pytest.approx(evaluation_returns(run, 0, 2).mean())


def test_an_eval_env_id_scores_every_trial_on_that_task(tmp_path: Path) -> None:
    """--eval-env-id: a study on the task distribution whose trials are evaluated, pruned and
    scored at the paper task (train's --eval-env-id); another version's id is refused."""
    from wedge_env.agents.run import load_run, read_config
    from wedge_env.training.cli import UserError
    from wedge_env.training.train import evaluation_returns

    space = tmp_path / "space.yml"
    space.write_text(yaml.safe_dump({"WedgeTurnRandomized-v2": SPACE[ENV_ID]}))
    args = tune.TuneArgs(
        env_id="WedgeTurnRandomized-v2", eval_env_id="WedgeTurn-v2", space=space, n_trials=1,
        out=tmp_path / "out", budget=("wall", 1.0),
    )  # fmt: skip
    trial = tune.main(args).trials[0]
    folder = tmp_path / "out" / "WedgeTurnRandomized-v2_ppo" / "trial_000"
    assert read_config(folder)["eval_env_id"] == "WedgeTurn-v2"
    run = load_run(folder)
    at_paper = evaluation_returns(run, 0, 2, "WedgeTurn-v2").mean()
    assert trial.value == pytest.approx(at_paper)
    assert at_paper != pytest.approx(evaluation_returns(run, 0, 2).mean())  # not its own env
    with pytest.raises(UserError, match="eval"):
        tune.check(tune.TuneArgs(env_id="WedgeTurnRandomized-v2", eval_env_id="NoSuchTask-v2",
                                 out=tmp_path / "bad"))  # fmt: skip
    # the same study, scored another way: refused before any trial runs
    for other in ({"eval_env_id": None}, {"budget": ("wall", 2.0)}):
        with pytest.raises(UserError, match="scores its trials with --eval-env-id WedgeTurn-v2"):
            tune.main(dataclasses.replace(args, **other))
    assert len(tune.main(dataclasses.replace(args, n_trials=0)).trials) == 1
