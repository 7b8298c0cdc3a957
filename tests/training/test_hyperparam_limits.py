"""Finding 5 of issue 21: every hyper-parameter that can exhaust memory or make no sense is
range-checked where the file is read (wedge_env.training.hyperparams.check_limits), with one
line naming the file, the env id and the key; the packaged files and search spaces pass."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from wedge_env.training.cli import UserError
from wedge_env.training.hyperparams import HYPERPARAMS_DIR, read_hyperparams

BASE = {"n_timesteps": 1000, "policy": "MlpPolicy", "n_envs": 2, "n_steps": 64}
BAD = [
    ("net_arch", {"policy_kwargs": {"net_arch": [100_000_000]}}),
    ("net_arch", {"policy_kwargs": {"net_arch": [0]}}),
    ("net_arch", {"policy_kwargs": {"net_arch": [8] * 17}}),
    ("net_arch", {"policy_kwargs": {"net_arch": {"pi": [64], "vf": [-1]}}}),
    ("net_arch", {"policy_kwargs": {"net_arch": "64"}}),
    ("log_std_init", {"policy_kwargs": {"log_std_init": float("nan")}}),
    ("n_envs", {"n_envs": 10**8}),
    ("n_envs", {"n_envs": 0}),
    ("n_envs", {"n_envs": True}),
    ("n_steps", {"n_steps": 0}),
    ("n_steps × n_envs", {"n_steps": 2**22, "n_envs": 4}),
    ("batch_size", {"batch_size": 0}),
    ("batch_size", {"batch_size": 2.5}),
    ("n_epochs", {"n_epochs": 0}),
    ("buffer_size", {"buffer_size": 10**12}),
    ("gamma", {"gamma": 2.0}),
    ("gamma", {"gamma": 0.0}),
    ("gamma", {"gamma": float("nan")}),
    ("gae_lambda", {"gae_lambda": -0.1}),
    ("tau", {"tau": 0}),
    ("clip_range", {"clip_range": "lin_-1"}),
    ("clip_range", {"clip_range": 0.0}),
    ("clip_range_vf", {"clip_range_vf": -0.2}),
    ("learning_rate", {"learning_rate": -1e-3}),
    ("learning_rate", {"learning_rate": float("inf")}),
    ("learning_rate", {"learning_rate": "lin_abc"}),
    ("n_timesteps", {"n_timesteps": -5}),
    ("n_timesteps", {"n_timesteps": float("inf")}),
    ("n_timesteps", {"n_timesteps": "abc"}),
    ("n_timesteps", {"n_timesteps": 0}),
    ("max_grad_norm", {"max_grad_norm": 0}),
    ("vf_coef", {"vf_coef": -1}),
    ("ent_coef", {"ent_coef": -0.1}),
    ("ent_coef", {"ent_coef": "auto_-1"}),
    ("train_freq", {"train_freq": 0}),
    ("train_freq", {"train_freq": [0, "step"]}),
    ("gradient_steps", {"gradient_steps": 0}),
    ("learning_starts", {"learning_starts": -1}),
    ("policy_delay", {"policy_delay": 0}),
    ("noise_std", {"noise_std": -0.1}),
    ("target_policy_noise", {"target_policy_noise": -1}),
    ("_init_setup_model", {"_init_setup_model": False}),
]  # fmt: skip
GOOD = [
    {"learning_rate": "lin_5e-4", "clip_range": "lin_0.2", "clip_range_vf": None},
    {"ent_coef": "auto"}, {"ent_coef": "auto_0.1"}, {"gradient_steps": -1},
    {"train_freq": [1, "episode"]}, {"gamma": 1.0}, {"n_timesteps": 1e6},
    {"policy_kwargs": {"net_arch": {"pi": [64, 64], "qf": [256]}}},
]  # fmt: skip


def entry_file(tmp_path: Path, extra: dict) -> Path:
    path = tmp_path / "hp.yml"
    path.write_text(yaml.safe_dump({"WedgeTurn-v1": {**BASE, **extra}}))
    return path


@pytest.mark.parametrize(("key", "extra"), BAD, ids=[f"{k}-{i}" for i, (k, _) in enumerate(BAD)])
def test_an_out_of_range_hyperparameter_is_one_line_naming_file_and_key(key, extra, tmp_path):
    path = entry_file(tmp_path, extra)
    with pytest.raises(UserError) as info:
        read_hyperparams(path, "WedgeTurn-v1")
    message = str(info.value)
    assert message.startswith(f"{path} [WedgeTurn-v1]: ") and key in message, message
    assert "\n" not in message


@pytest.mark.parametrize("extra", GOOD)
def test_valid_forms_pass(extra, tmp_path):
    assert read_hyperparams(entry_file(tmp_path, extra), "WedgeTurn-v1")["n_envs"] == 2


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_the_packaged_files_and_search_spaces_are_within_the_limits(algo):
    content = yaml.safe_load((HYPERPARAMS_DIR / f"{algo}.yml").read_text())
    for env_id in content:
        assert read_hyperparams(HYPERPARAMS_DIR / f"{algo}.yml", env_id)
    if (HYPERPARAMS_DIR / "search" / f"{algo}.yml").is_file():
        tune = pytest.importorskip("wedge_env.training.tune")
        assert tune.read_space(HYPERPARAMS_DIR / "search" / f"{algo}.yml", "WedgeTurn-v1")


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--n-envs", str(10**8)], "--n-envs must be <= 4096"),
        (["--n-timesteps", str(10**13)], "n_timesteps"),
        (["--n-envs", "4096"], "n_steps × n_envs"),  # within n_envs, over the rollout's size
    ],
)
def test_the_command_lines_values_are_checked_too(argv, says, tmp_path, capsys):
    from wedge_env.training import train

    extra = {"n_steps": 4096}
    args = ["--hyperparams", str(entry_file(tmp_path, extra)), "--out", str(tmp_path / "runs"),
            "--env-id", "WedgeTurn-v1"]  # the file's entry  # fmt: skip
    with pytest.raises(SystemExit) as info:
        train.cli([*args, *argv])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert says in err and len(err.splitlines()) == 1, err
    assert not any((tmp_path / "runs").glob("*/model.zip"))
