"""Tests of the training CLI (`training.train`) and the hyper-parameter files (`training.config`).

Every training here is tiny (a few hundred steps, 16-unit nets, 200-step episodes) so the
file runs in well under a minute on one core.
"""

from __future__ import annotations

import dataclasses
import os
import re
import signal
import subprocess
import sys
import threading
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecNormalize

import wedge_env  # noqa: F401  (registers WedgeTurn-v0)
from training.config import (
    ALGOS,
    DEFAULT_ENV_ID,
    ConfigError,
    HyperparamsError,
    ModelLoadError,
    TrainArgs,
    default_hyperparams_file,
    parse_expression,
    parse_key_values,
    read_hyperparams_file,
    resolve_hyperparams,
)
from training.train import (
    atomic_write_bytes,
    build_parser,
    load_model,
    main,
    resolve_vec,
    train,
)

ENV_ID = DEFAULT_ENV_ID
# Short episodes keep evaluations cheap; max_episode_steps goes through gymnasium.make.
ENV_KWARGS = {"max_episode_steps": 200}
TINY = {
    "ppo": {
        "n_timesteps": 256,
        "policy": "MlpPolicy",
        "n_envs": 1,
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 2,
        "learning_rate": "lin_3e-4",
        "normalize": "{'norm_obs': True, 'norm_reward': False}",
        "policy_kwargs": "dict(net_arch=[16, 16], activation_fn=nn.Tanh)",
    },
    "sac": {
        "n_timesteps": 256,
        "policy": "MlpPolicy",
        "learning_starts": 64,
        "batch_size": 32,
        "buffer_size": 1000,
        "normalize": True,
        "policy_kwargs": "dict(net_arch=[16, 16])",
    },
    "td3": {
        "n_timesteps": 256,
        "policy": "MlpPolicy",
        "learning_starts": 64,
        "batch_size": 32,
        "buffer_size": 1000,
        "noise_type": "normal",
        "noise_std": 0.1,
        "policy_kwargs": "dict(net_arch=[16, 16])",
    },
}


def write_yaml(path: Path, content: object) -> Path:
    path.write_text(yaml.safe_dump(content))
    return path


@pytest.fixture
def tiny_file(tmp_path: Path):
    """Write a tiny rl-zoo3-format file for `algo` (with `changes` merged) and return its path."""

    def make(algo: str, env_id: str = ENV_ID, **changes: object) -> Path:
        entry = {**TINY[algo], **changes}
        return write_yaml(tmp_path / f"{algo}_{env_id}.yml", {env_id: entry})

    return make


def tiny_args(tmp_path: Path, file: Path, algo: str, **changes: object) -> TrainArgs:
    values: dict = {
        "algo": algo,
        "env_id": ENV_ID,
        "env_kwargs": dict(ENV_KWARGS),
        "hyperparams_file": file,
        "eval_freq": 0,
        "vec": "dummy",
        "log_dir": tmp_path / "runs",
        "progress_bar": False,
        "tensorboard": False,
    }
    values.update(changes)
    return TrainArgs(**values)


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory: pytest.TempPathFactory):
    """One tiny PPO run with evaluation, checkpoints and TensorBoard, shared by several tests."""
    tmp = tmp_path_factory.mktemp("ppo_run")
    file = write_yaml(tmp / "ppo.yml", {ENV_ID: TINY["ppo"]})
    args = tiny_args(
        tmp,
        file,
        "ppo",
        eval_freq=128,
        eval_episodes=2,
        checkpoint_freq=128,
        tensorboard=True,
        progress_bar=True,
    )
    return args, train(args)


# --------------------------------------------------------------------------- runs


def test_run_directory_holds_every_output(ppo_run) -> None:
    args, result = ppo_run
    assert re.fullmatch(rf"{ENV_ID}_ppo_s0_\d{{8}}-\d{{6}}", result.run_dir.name)
    assert result.run_dir.parent == args.log_dir
    assert not result.interrupted and result.num_timesteps == 256
    names = {p.name for p in result.run_dir.iterdir()}
    expected = {"config.yaml", "model.zip", "vecnormalize.pkl", "best_model.zip"}
    assert expected | {"best_vecnormalize.pkl", "checkpoints", "eval", "monitor", "tb"} <= names
    assert result.vecnormalize_path == result.run_dir / "vecnormalize.pkl"
    assert result.best_model_path == result.run_dir / "best_model.zip"
    checkpoints = sorted(p.name for p in (result.run_dir / "checkpoints").iterdir())
    assert checkpoints == [
        "rl_model_128_steps.zip",
        "rl_model_256_steps.zip",
        "rl_model_vecnormalize_128_steps.pkl",
        "rl_model_vecnormalize_256_steps.pkl",
    ]
    evaluations = np.load(result.run_dir / "eval" / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [128, 256]
    assert evaluations["results"].shape == (2, 2)
    monitor = (result.run_dir / "monitor" / "0.monitor.csv").read_text().splitlines()
    assert monitor[0].startswith("#") and monitor[1] == "r,l,t"
    assert list((result.run_dir / "tb").glob("PPO_1/events.out.tfevents.*"))
    # Nothing half-written: no temporary files of the atomic writes are left.
    assert not list(result.run_dir.rglob("*.tmp"))


def test_config_yaml_records_the_resolved_run(ppo_run) -> None:
    _, result = ppo_run
    config = yaml.safe_load((result.run_dir / "config.yaml").read_text())
    assert config["args"]["algo"] == "ppo" and config["args"]["env_id"] == ENV_ID
    assert config["args"]["env_kwargs"] == ENV_KWARGS
    assert config["hyperparams"] == TINY["ppo"]
    assert config["resolved"]["total_timesteps"] == 256
    assert config["resolved"]["normalize"] == {"norm_obs": True, "norm_reward": False}
    assert config["resolved"]["model_kwargs"]["policy_kwargs"]["net_arch"] == [16, 16]
    assert config["result"] == {
        "num_timesteps": 256,
        "interrupted": False,
        "wall_time_s": config["result"]["wall_time_s"],
    }
    assert config["versions"]["torch"] == torch.__version__
    # The saved entry is itself valid rl-zoo3 input: it resolves again to the same run.
    again = resolve_hyperparams(config["hyperparams"], "ppo", "config.yaml")
    assert again.n_timesteps == 256 and again.model_kwargs["n_steps"] == 64


@pytest.mark.parametrize(
    "name", ["model.zip", "best_model.zip", "checkpoints/rl_model_128_steps.zip"]
)
def test_saved_models_load_with_their_statistics_and_evaluate(ppo_run, name: str) -> None:
    _, result = ppo_run
    model, vec_normalize = load_model(result.run_dir / name)
    assert isinstance(model, PPO)
    assert isinstance(vec_normalize, VecNormalize)
    assert not vec_normalize.training and not vec_normalize.norm_reward
    # Statistics were really learned (fresh ones have count 1e-4 and mean 0).
    assert vec_normalize.obs_rms.count > 100
    assert np.abs(vec_normalize.obs_rms.mean).max() > 0
    mean_before = vec_normalize.obs_rms.mean.copy()
    returns, lengths = evaluate_policy(
        model, vec_normalize, n_eval_episodes=2, return_episode_rewards=True
    )
    assert len(returns) == 2 and np.all(np.isfinite(returns))
    assert all(1 <= n <= ENV_KWARGS["max_episode_steps"] for n in lengths)
    np.testing.assert_array_equal(vec_normalize.obs_rms.mean, mean_before)  # frozen


def test_checkpoint_statistics_differ_from_final(ppo_run) -> None:
    """Each model is paired with the statistics of its own moment, not the final ones."""
    _, result = ppo_run
    _, early = load_model(result.run_dir / "checkpoints" / "rl_model_128_steps.zip")
    _, final = load_model(result.run_dir / "model.zip")
    assert early is not None and final is not None
    assert early.obs_rms.count < final.obs_rms.count


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_tiny_off_policy_run_saves_loads_and_evaluates(tmp_path, tiny_file, algo: str) -> None:
    args = tiny_args(tmp_path, tiny_file(algo), algo, eval_freq=128, eval_episodes=1)
    result = train(args)
    assert result.num_timesteps == 256
    model, vec_normalize = load_model(result.model_path)
    assert isinstance(model, ALGOS[algo])
    assert (vec_normalize is not None) == (algo == "sac")  # only the SAC file normalises
    env = vec_normalize or Monitor(gym.make(ENV_ID, **ENV_KWARGS))
    mean, _ = evaluate_policy(model, env, n_eval_episodes=2)
    assert np.isfinite(mean)
    if algo == "td3":
        assert model.action_noise is not None and model.action_noise._sigma[0] == 0.1


def test_continue_training_from_a_saved_model(tmp_path, ppo_run, tiny_file) -> None:
    _, first = ppo_run
    args = tiny_args(tmp_path, tiny_file("ppo"), "ppo", total_timesteps=128)
    args.trained_agent = first.model_path
    result = train(args)
    assert result.num_timesteps == 256 + 128
    _, before = load_model(first.model_path)
    _, after = load_model(result.model_path)
    assert before is not None and after is not None
    # The statistics carried over and kept learning: 128 steps and the first reset.
    assert after.obs_rms.count == pytest.approx(before.obs_rms.count + 128 + 1)


def test_subproc_vec_env_trains(tmp_path, tiny_file) -> None:
    args = tiny_args(tmp_path, tiny_file("ppo"), "ppo", n_envs=2, vec="subproc")
    result = train(args)
    assert result.num_timesteps == 256
    monitors = sorted(p.name for p in (result.run_dir / "monitor").iterdir())
    assert monitors == ["0.monitor.csv", "1.monitor.csv"]


def test_auto_vec_is_native_for_wedge_env() -> None:
    assert resolve_vec(TrainArgs(env_id="WedgeTurn-v0")) == "native"
    assert resolve_vec(TrainArgs(env_id="Pendulum-v1")) == "dummy"
    assert resolve_vec(TrainArgs(env_id="WedgeTurn-v0", vec="subproc")) == "subproc"


def test_native_vec_env_hook(tmp_path, tiny_file) -> None:
    """`--vec native` trains through wedge_env.vector's SB3 adapter, or says it is missing."""
    args = tiny_args(tmp_path, tiny_file("ppo"), "ppo", n_envs=2, vec="native", eval_freq=128)
    try:
        from wedge_env.vector import make_sb3_vec_env  # noqa: F401
    except ImportError:
        with pytest.raises(ConfigError, match=r"--vec native needs wedge_env\.vector"):
            train(args)
        assert not args.log_dir.exists()
    else:
        result = train(args)
        assert result.num_timesteps == 256 and result.best_model_path is not None
        assert (result.run_dir / "monitor" / "vec.monitor.csv").is_file()
        _, vec_normalize = load_model(result.model_path)
        assert vec_normalize is not None and vec_normalize.obs_rms.count > 200


# --------------------------------------------------------------------------- determinism


def _parameters(path: Path) -> dict[str, np.ndarray]:
    model, _ = load_model(path)
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_fixed_seed_gives_identical_runs(tmp_path, tiny_file, algo: str) -> None:
    file = tiny_file(algo, n_timesteps=192)
    runs = [train(tiny_args(tmp_path, file, algo, seed=seed)) for seed in (3, 3, 4)]
    same_a, same_b, other = (_parameters(r.model_path) for r in runs)
    assert same_a.keys() == same_b.keys()
    for key in same_a:
        np.testing.assert_array_equal(same_a[key], same_b[key], err_msg=key)
    assert any(not np.array_equal(same_a[k], other[k]) for k in same_a)
    # Identical actions on the same observations, too.
    obs = gym.make(ENV_ID).observation_space.sample()[None].repeat(8, 0)
    models = [load_model(r.model_path)[0] for r in runs[:2]]
    actions = [m.predict(obs, deterministic=True)[0] for m in models]
    np.testing.assert_array_equal(actions[0], actions[1])


# --------------------------------------------------------------------------- Ctrl-C


class _Interrupt(BaseCallback):
    """Stops training after `n_steps` env steps, by a real SIGINT or by raising."""

    def __init__(self, n_steps: int, how: str) -> None:
        super().__init__()
        self.n_steps, self.how = n_steps, how

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.n_steps:
            if self.how == "sigint":
                os.kill(os.getpid(), signal.SIGINT)  # Python raises KeyboardInterrupt here
            else:
                raise KeyboardInterrupt
        return True


@pytest.mark.parametrize(("algo", "how"), [("ppo", "sigint"), ("sac", "raise")])
def test_ctrl_c_still_saves_a_loadable_model(tmp_path, tiny_file, algo: str, how: str) -> None:
    if how == "sigint" and threading.current_thread() is not threading.main_thread():
        pytest.skip("Python delivers SIGINT to the main thread only")
    args = tiny_args(tmp_path, tiny_file(algo, n_timesteps=10_000), algo, progress_bar=True)
    result = train(args, callbacks=[_Interrupt(100, how)])
    assert result.interrupted
    assert 100 <= result.num_timesteps < 10_000
    model, vec_normalize = load_model(result.model_path)
    assert model.num_timesteps == result.num_timesteps
    assert vec_normalize is not None and vec_normalize.obs_rms.count > 50
    config = yaml.safe_load((result.run_dir / "config.yaml").read_text())
    assert config["result"]["interrupted"] is True
    mean, _ = evaluate_policy(model, vec_normalize, n_eval_episodes=1)
    assert np.isfinite(mean)


# --------------------------------------------------------------------------- bad input


def _cli_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("wedge-train: error: ")
    return err


def test_cli_unknown_algorithm(capsys, tmp_path) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--algo", "dqn", "--log-dir", str(tmp_path)])
    assert exc.value.code == 2
    assert "invalid choice: 'dqn'" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="unknown algorithm 'dqn': choose one of ppo, sac, td3"):
        train(TrainArgs(algo="dqn", log_dir=tmp_path))
    assert not list(tmp_path.iterdir())  # nothing was created


def test_cli_bad_yaml_names_file_and_line(capsys, tmp_path) -> None:
    bad = tmp_path / "bad.yml"
    bad.write_text(f"{ENV_ID}:\n  n_timesteps: 100\n  policy: [MlpPolicy\n")
    err = _cli_error(capsys, ["--hyperparams", str(bad), "--log-dir", str(tmp_path / "runs")])
    assert f"{bad}: YAML syntax error at line" in err
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (
            {"Other-v0": {"n_timesteps": 10}},
            rf"no entry for env id '{ENV_ID}' \(entries: Other-v0\)",
        ),
        (
            {ENV_ID: {"n_step": 64}},
            r"unknown hyper-parameter 'n_step' for ppo \(did you mean 'n_steps'\?\)",
        ),
        ({ENV_ID: {"n_timesteps": -5}}, r"n_timesteps must be a positive number, got -5"),
        ({ENV_ID: {"learning_rate": "1e-3"}}, r"learning_rate: '1e-3' is text, not a number"),
        ({ENV_ID: {"learning_rate": "cos_1"}}, r"neither a number nor a schedule like 'lin_3e-4'"),
        (
            {ENV_ID: {"policy_kwargs": "dict(net_arch=[64"}},
            r"policy_kwargs: not a Python expression",
        ),
        ({ENV_ID: {"policy_kwargs": "__import__('os').getcwd()"}}, r"unsupported expression"),
        ({ENV_ID: {"policy_kwargs": "dict(activation_fn=nn.Nope)"}}, r"nn\.Nope does not exist"),
        (
            {ENV_ID: {"normalize": "{'norm_ob': True}"}},
            r"unknown VecNormalize option\(s\) \['norm_ob'\]",
        ),
        ({ENV_ID: {"noise_type": "normal"}}, r"noise_type only applies to off-policy"),
        (
            {ENV_ID: {"env_wrapper": "nowhere.Wrapper"}},
            r"env_wrapper: cannot import nowhere\.Wrapper",
        ),
        ({ENV_ID: {"callback": "x.Y"}}, r"rl-zoo3 key 'callback' is not supported"),
        ({ENV_ID: {"seed": 3}}, r"'seed' is set by the run, not by the file"),
        ({ENV_ID: {"n_steps": "many"}}, r"ppo rejected the hyper-parameters"),
        ([1, 2], r"expected a mapping from env ids to hyper-parameters"),
    ],
)
def test_bad_hyperparameter_files(tmp_path, content: object, message: str) -> None:
    file = write_yaml(tmp_path / "hp.yml", content)
    args = tiny_args(tmp_path, file, "ppo", total_timesteps=64)
    with pytest.raises(HyperparamsError, match=message) as exc:
        train(args)
    assert str(file) in str(exc.value)
    assert not list(args.log_dir.glob("*"))  # no run directory left behind


def test_cli_missing_hyperparameter_file(capsys, tmp_path) -> None:
    missing = tmp_path / "nope.yml"
    err = _cli_error(capsys, ["--hyperparams", str(missing), "--log-dir", str(tmp_path)])
    assert f"hyper-parameter file {missing} not found" in err


def test_cli_missing_model(capsys, tmp_path, tiny_file) -> None:
    missing = tmp_path / "missing.zip"
    argv = ["--hyperparams", str(tiny_file("ppo")), "-i", str(missing), "-n", "64"]
    err = _cli_error(capsys, [*argv, "--log-dir", str(tmp_path / "runs"), "--no-progress-bar"])
    assert f"model file {missing} not found" in err
    assert not list((tmp_path / "runs").iterdir())
    with pytest.raises(ModelLoadError, match="not found"):
        load_model(missing)


@pytest.mark.parametrize("kind", ["garbage", "zip_without_data"])
def test_corrupt_model_file(capsys, tmp_path, tiny_file, kind: str) -> None:
    corrupt = tmp_path / "corrupt.zip"
    if kind == "garbage":
        corrupt.write_bytes(os.urandom(512))
    else:
        with zipfile.ZipFile(corrupt, "w") as archive:
            archive.writestr("readme.txt", "not a model")
    with pytest.raises(ModelLoadError, match=f"{corrupt}: not a Stable-Baselines3 model"):
        load_model(corrupt)
    argv = ["--hyperparams", str(tiny_file("ppo")), "-i", str(corrupt), "-n", "64"]
    err = _cli_error(capsys, [*argv, "--log-dir", str(tmp_path / "runs"), "--no-progress-bar"])
    assert "not a Stable-Baselines3 model" in err


def test_model_for_another_observation_space(capsys, tmp_path, tiny_file) -> None:
    pendulum = tmp_path / "pendulum.zip"
    PPO("MlpPolicy", "Pendulum-v1", n_steps=64, policy_kwargs={"net_arch": [8]}).save(pendulum)
    with pytest.raises(ModelLoadError, match=rf"{pendulum}: .*another observation space"):
        load_model(pendulum, ENV_ID)
    argv = ["--hyperparams", str(tiny_file("ppo")), "-i", str(pendulum), "-n", "64"]
    err = _cli_error(capsys, [*argv, "--log-dir", str(tmp_path / "runs"), "--no-progress-bar"])
    assert "trained for another observation space" in err and str(pendulum) in err


def test_model_for_another_action_space(ppo_run) -> None:
    _, result = ppo_run  # physical actions: Box(5)
    # Box(3) actions; with Psi_m = Psi_max = 45 deg the observation bounds are the same.
    paper = gym.make(ENV_ID, action_mode="paper", leg_angle_deg=45)
    assert paper.observation_space == gym.make(ENV_ID).observation_space
    with pytest.raises(
        ModelLoadError, match=r"another action space: model Box\(-1\.0, 1\.0, \(5,\)"
    ):
        load_model(result.model_path, paper)


def test_model_of_another_algorithm(ppo_run) -> None:
    _, result = ppo_run
    with pytest.raises(ModelLoadError, match="this is a ppo model, not sac"):
        load_model(result.model_path, algo="sac")


def test_unknown_env_id(tmp_path, tiny_file) -> None:
    args = tiny_args(tmp_path, tiny_file("ppo"), "ppo", env_id="NoSuchEnv-v0")
    with pytest.raises(ConfigError, match=r"unknown env id 'NoSuchEnv-v0'.*WedgeTurn-v0"):
        train(args)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"vec": "ray"}, "unknown vec-env kind 'ray'"),
        ({"n_envs": 0}, "n_envs must be >= 1"),
        ({"eval_episodes": 0}, "eval_episodes must be >= 1"),
        ({"run_name": "../escape"}, "run_name must be a plain folder name"),
        (
            {"env_kwargs": {"slope_deg": 100}},
            "--env-kwargs: WedgeTurn-v0 rejected {'slope_deg': 100}",
        ),
        ({"env_kwargs": {"no_such_option": 1}}, "--env-kwargs: WedgeTurn-v0 rejected"),
    ],
)
def test_bad_train_args(tmp_path, tiny_file, changes: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        train(tiny_args(tmp_path, tiny_file("ppo"), "ppo", **changes))


# --------------------------------------------------------------------------- parsing


def test_env_kwargs_are_python_literals() -> None:
    parsed = parse_key_values(
        ["slope_deg=10", "initial_beta_deg=-0.5", "reward_weights={'speed': 2.0}", "mode:paper"]
    )
    assert parsed == {
        "slope_deg": 10,
        "initial_beta_deg": -0.5,
        "reward_weights": {"speed": 2.0},
        "mode": "paper",
    }
    for bad in (["slope_deg"], ["=3"], ["x=1+"]):
        with pytest.raises(ConfigError, match="--env-kwargs"):
            parse_key_values(bad)


def test_cli_options_reach_train_args(tmp_path) -> None:
    from training.train import args_from_namespace

    ns = build_parser().parse_args(
        [
            *("--algo", "sac", "--seed", "7", "-n", "1000", "--n-envs", "4", "--vec", "subproc"),
            *("--env-kwargs", "slope_deg=9", "--hp", "batch_size=64", "--no-progress-bar"),
            *("--eval-freq", "0", "--checkpoint-freq", "500", "--log-dir", str(tmp_path)),
        ]
    )
    args = args_from_namespace(ns)
    expected = TrainArgs(
        algo="sac",
        seed=7,
        total_timesteps=1000,
        n_envs=4,
        vec="subproc",
        env_kwargs={"slope_deg": 9},
        hyperparams_override={"batch_size": 64},
        progress_bar=False,
        eval_freq=0,
        checkpoint_freq=500,
        log_dir=tmp_path,
    )
    assert dataclasses.asdict(args) == dataclasses.asdict(expected)


def test_expressions_match_rl_zoo3_eval() -> None:
    text = (
        "dict(log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU,"
        " net_arch=dict(pi=[64], vf=[64]))"
    )
    assert parse_expression(text, "t") == {
        "log_std_init": -2,
        "ortho_init": False,
        "activation_fn": torch.nn.ReLU,
        "net_arch": {"pi": [64], "vf": [64]},
    }
    assert parse_expression("{'norm_obs': True}", "t") == {"norm_obs": True}
    assert parse_expression("dict(optimizer_class=th.optim.Adam)", "t") == {
        "optimizer_class": torch.optim.Adam
    }


def test_linear_schedule_string() -> None:
    hp = resolve_hyperparams({"learning_rate": "lin_3e-4", "n_timesteps": 10}, "ppo", "t")
    schedule = hp.model_kwargs["learning_rate"]
    assert schedule(1.0) == pytest.approx(3e-4)
    assert schedule(0.5) == pytest.approx(1.5e-4)
    assert schedule(0.0) == pytest.approx(0.0)


@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_bundled_files_are_rl_zoo3_entries_that_build_a_model(algo: str) -> None:
    path = default_hyperparams_file(algo)
    entry = read_hyperparams_file(path, ENV_ID)
    # Each file says whether its values are tuned or starting points (results/tuning.md).
    assert "tuned" in path.read_text().lower() or "starting point" in path.read_text().lower()
    # rl-zoo3 calls int(hyperparams["n_timesteps"]) and needs a policy.
    assert isinstance(entry["n_timesteps"], int | float) and entry["n_timesteps"] >= 1e4
    assert entry["policy"] == "MlpPolicy"
    hp = resolve_hyperparams(entry, algo, str(path))
    env = gym.make(ENV_ID)
    kwargs = dict(hp.model_kwargs)
    if hp.action_noise(env.action_space) is not None:
        kwargs["action_noise"] = hp.action_noise(env.action_space)
    if "buffer_size" in kwargs:
        kwargs["buffer_size"] = 1000  # the real buffer is not needed to check the values
    model = ALGOS[algo](env=env, device="cpu", **kwargs)
    assert isinstance(model, ALGOS[algo])


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path, monkeypatch) -> None:
    target = tmp_path / "results" / "table.json"
    atomic_write_bytes(target, b"old")

    def fail(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"old"
    assert [p.name for p in target.parent.iterdir()] == ["table.json"]


def test_module_help_runs() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "training.train", "--help"],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    ).stdout
    for option in ("--algo", "--env-kwargs", "--hyperparams", "--vec", "--progress-bar"):
        assert option in out
