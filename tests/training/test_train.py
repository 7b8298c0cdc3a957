"""Tests of ``wedge_env.training.train`` (the CLI), ``wedge_env.training.hyperparams``
(hyper-parameter files),
``wedge_env.training.callbacks`` and ``wedge_env.agents.run`` (a saved run as a policy).

Every training here is tiny (2 envs, a few hundred steps, 16-unit nets, 40-step episodes).
The subprocess tests (signals, kill -9, rl-zoo3, --help) start fresh interpreters.
"""

from __future__ import annotations

import csv
import importlib.util
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
import yaml

import wedge_env

pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from wedge_env.agents.run import (
    ALGOS,
    algorithm,
    buffer_from_npz,
    checksums_text,
    load_model,
    load_run,
    read_checksums,
    stats_from_npz,
    verify_checksums,
)
from wedge_env.task import TaskParams
from wedge_env.training import callbacks
from wedge_env.training.cli import UserError
from wedge_env.training.hyperparams import (
    HYPERPARAMS_DIR,
    hyperparams_name,
    model_kwargs,
    read_hyperparams,
)
from wedge_env.training.train import TrainArgs, cli, main

ENV_ID = wedge_env.ENV_ID
TINY = {
    "ppo": {
        "n_timesteps": 256,
        "policy": "MlpPolicy",
        "n_envs": 2,
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 1,
        "learning_rate": "lin_3e-4",
        "normalize": {"norm_obs": True, "norm_reward": True},
        "policy_kwargs": {"net_arch": [16, 16], "activation_fn": "tanh"},
        "env_kwargs": {"max_episode_steps": 40},
    },
    "sac": {
        "n_timesteps": 192,
        "policy": "MlpPolicy",
        "n_envs": 2,
        "learning_starts": 64,
        "batch_size": 32,
        "buffer_size": 1000,
        "train_freq": 4,
        "normalize": {"norm_obs": True, "norm_reward": False},
        "policy_kwargs": {"net_arch": [16, 16]},
        "env_kwargs": {"max_episode_steps": 40},
    },
}


def tiny_file(folder: Path, algo: str = "ppo", **changes: object) -> Path:
    """A hyper-parameter file with the tiny entry (plus ``changes``) for the wedge ids and
    Pendulum-v1."""
    entry = {**TINY[algo], **changes}
    pendulum = {k: v for k, v in entry.items() if k != "env_kwargs"}
    content = {ENV_ID: entry, "WedgeTurn-v0": entry, "WedgeTurnRandomized-v2": entry,
               "Pendulum-v1": pendulum}  # fmt: skip
    path = folder / f"{algo}_tiny.yml"
    path.write_text(yaml.safe_dump(content))
    return path


def tiny_args(folder: Path, algo: str = "ppo", **changes: object) -> TrainArgs:
    values: dict = {
        "algo": algo,
        "hyperparams": tiny_file(folder, algo),
        "out": folder / "runs",
        "name": "run",
        "eval_freq": 0,
        "tensorboard": False,
        "progress_bar": False,
    }
    return TrainArgs(**{**values, **changes})


def cli_error(capsys: pytest.CaptureFixture[str], argv: list[str], code: int = 2) -> str:
    """Run the CLI in-process, expect exit ``code`` and one line on stderr; return it."""
    with pytest.raises(SystemExit) as exit_info:
        cli([str(a) for a in argv])
    err = capsys.readouterr().err
    assert exit_info.value.code == code, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


def config_of(run: Path) -> dict:
    return yaml.safe_load((run / "config.yaml").read_text())


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny PPO run with evaluations, checkpoints and TensorBoard, shared by several tests."""
    tmp = tmp_path_factory.mktemp("ppo")
    args = tiny_args(tmp, eval_freq=128, eval_episodes=2, save_freq=128, tensorboard=True)
    assert main(args) == 0
    return args.out / "run"


@pytest.fixture(scope="module")
def sac_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("sac")
    args = tiny_args(tmp, "sac", eval_freq=64, eval_episodes=1, save_freq=64)
    assert main(args) == 0
    return args.out / "run"


# --------------------------------------------------------------------------- the run folder


def test_ppo_run_folder_has_the_fixed_layout(ppo_run: Path) -> None:
    files = {p.relative_to(ppo_run).as_posix() for p in ppo_run.rglob("*") if p.is_file()}
    expected = {"config.yaml", "model.zip", "vecnormalize.npz", "evaluations.npz", "monitor.csv"}
    expected |= {f"best/{n}" for n in ("config.yaml", "model.zip", "vecnormalize.npz")}
    for steps in (128, 256):
        expected |= {f"checkpoints/{steps}/{n}" for n in ("config.yaml", "model.zip")}
        expected.add(f"checkpoints/{steps}/vecnormalize.npz")
    sums = {
        f"{folder}SHA256SUMS" for folder in ("", "best/", "checkpoints/128/", "checkpoints/256/")
    }
    assert expected | sums <= files
    assert not any(name.endswith(".pkl") or name.startswith(".") for name in files)
    for folder in ("", "best/", "checkpoints/128/"):  # every file train wrote there is listed
        listed = read_checksums(ppo_run / folder)
        assert {
            n.removeprefix(folder)
            for n in expected
            if n.startswith(folder) and "/" not in n.removeprefix(folder)
        } <= set(listed)
        verify_checksums(ppo_run / folder)
    assert [p.parent.name for p in ppo_run.glob("tb/*/events.out.tfevents.*")] == ["PPO_1"]
    assert not any(name.endswith(".tmp") or "FAILED" in name for name in files)
    evaluations = np.load(ppo_run / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [128, 256]
    assert evaluations["results"].shape == (2, 2)
    header, columns, *rows = (ppo_run / "monitor.csv").read_text().splitlines()
    assert f'"env_id": "{ENV_ID}"' in header and columns == "r,l,t,turns_completed"
    assert rows


def test_config_names_a_packaged_hyperparameter_file_by_its_place_in_the_package(
    tmp_path: Path,
) -> None:
    """No machine path in config.yaml for the shipped files; the user's file as given."""
    assert hyperparams_name(HYPERPARAMS_DIR / "ppo.yml") == "wedge_env/training/hyperparams/ppo.yml"
    assert hyperparams_name(HYPERPARAMS_DIR / "search" / "sac.yml") == (
        "wedge_env/training/hyperparams/search/sac.yml"
    )
    assert hyperparams_name(Path("my.yml")) == "my.yml"
    for committed in Path(wedge_env.__file__).parents[1].glob("results/models/*/config.yaml"):
        assert yaml.safe_load(committed.read_text())["hyperparams_file"].startswith(
            "wedge_env/training/hyperparams/"
        ), committed


def test_config_yaml_records_the_run(ppo_run: Path) -> None:
    config = config_of(ppo_run)
    assert config["algo"] == "ppo" and config["env_id"] == ENV_ID and config["seed"] == 0
    assert config["env_kwargs"] == {"max_episode_steps": 40}
    assert config["n_envs"] == 2 and config["vec"] == "native" and config["n_timesteps"] == 256
    assert config["normalize"] == {"norm_obs": True, "norm_reward": True}
    assert config["hyperparams"]["learning_rate"] == "lin_3e-4"  # as written: rl-zoo3 input
    assert config["wedge_env_version"] == wedge_env.__version__
    assert config["git_commit"] is None or len(config["git_commit"]) == 40
    assert {"python", "stable_baselines3", "torch", "gymnasium"} <= set(config["versions"])
    assert config["created"] and config["resumed_from"] is None
    assert config["result"]["num_timesteps"] == 256 and config["result"]["stopped_by"] is None
    checkpoint = config_of(ppo_run / "checkpoints" / "128")
    assert {k: v for k, v in config.items() if k != "result"} == checkpoint


def test_off_policy_runs_save_their_replay_buffer(sac_run: Path) -> None:
    steps = sorted(int(p.name) for p in (sac_run / "checkpoints").iterdir())
    assert steps and all(step % 64 == 0 for step in steps)
    for folder in (sac_run, *(sac_run / "checkpoints" / str(s) for s in steps)):
        assert {"model.zip", "vecnormalize.npz", "replay_buffer.npz"} <= set(read_checksums(folder))
    model = replay_buffer_model(sac_run)
    assert model.replay_buffer.size() * 2 == model.num_timesteps == 192


def replay_buffer_model(run: Path) -> SAC:
    """The SAC model of ``run`` with its replay buffer, loaded without pickles."""
    env = gym.make(ENV_ID)
    model = load_model(run / "model.zip", config_of(run), (env.observation_space, env.action_space))
    path = run / "replay_buffer.npz"
    buffer_from_npz(path.read_bytes(), model.replay_buffer, path)
    return model


def test_tensorboard_gets_the_env_metrics(ppo_run: Path) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (events,) = ppo_run.glob("tb/PPO_1/events.out.tfevents.*")
    accumulator = EventAccumulator(str(events))
    accumulator.Reload()
    tags = set(accumulator.Tags()["scalars"])
    env_tags = {"env/reward_speed", "env/reward_turn", "env/valid_share", "env/turns_per_episode"}
    assert env_tags | {"env/end_truncated", "env/end_stopped", "eval/mean_reward"} <= tags
    assert all(0 <= e.value <= 1 for e in accumulator.Scalars("env/end_truncated"))


def test_env_metrics_aggregate_steps_episodes_and_turns() -> None:
    from stable_baselines3.common.logger import Logger

    metrics = callbacks.EnvMetrics()
    metrics.model = SimpleNamespace(logger=Logger(None, []), num_timesteps=0)  # what it reads
    step = {"turns_completed": 0, "valid": True, "reward_speed": 0.5, "reward_turn": 0.0}
    steps = [
        [step, {}],  # a partial info (native adapter, full_info=False) is skipped
        [{**step, "valid": False, "turn_dx": 4.0, "turns_completed": 1}, step],
        [{**step, "turn_dx": 6.0, "turns_completed": 2, "termination_reason": "stopped"}, step],
        [step, {**step, "turn_dx": 5.5, "turns_completed": 1}],
    ]
    for infos in steps:
        metrics.locals = {"infos": infos, "dones": np.array([i is steps[2][0] for i in infos])}
        metrics.on_step()
    metrics.locals = {"infos": [step, step], "dones": np.array([False, True])}
    metrics.on_step()
    metrics.on_rollout_end()
    logged = metrics.logger.name_to_value
    assert logged["env/valid_share"] == pytest.approx(8 / 9)
    assert logged["env/reward_speed"] == 0.5 and logged["env/reward_turn"] == 0.0
    assert logged["env/turn_dx_median"] == 5.5
    assert logged["env/turns_per_episode"] == 1.0  # episodes of 2 and 0 turns
    assert logged["env/end_stopped"] == logged["env/end_truncated"] == 0.5


def test_env_metrics_read_the_native_batch_like_the_per_env_infos() -> None:
    """The batched path (native adapter) logs what the per-env dict path logs."""
    from stable_baselines3.common.logger import Logger

    from wedge_env.agents.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("WedgeTurn-v1", 6, 3, {"max_episode_steps": 40}, full_info=True)
    venv.reset()
    rng = np.random.default_rng(0)
    batched, per_env = callbacks.EnvMetrics(), callbacks.EnvMetrics()
    for metrics, env in ((batched, venv), (per_env, SimpleNamespace())):
        get_env = lambda env=env: env  # noqa: E731
        metrics.model = SimpleNamespace(logger=Logger(None, []), num_timesteps=0, get_env=get_env)
    for _ in range(100):
        _, _, dones, infos = venv.step(rng.uniform(-1, 1, (6, 5)).astype(np.float32))
        for metrics in (batched, per_env):
            metrics.locals = {"infos": infos, "dones": dones}
            metrics.on_step()
    for metrics in (batched, per_env):
        metrics.on_rollout_end()
    got, want = batched.logger.name_to_value, per_env.logger.name_to_value
    assert "env/reward_turn" in want and "env/end_truncated" in want and set(got) == set(want)
    assert got == pytest.approx(want)
    venv.close()


def test_files_get_the_umask_mode(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        args = tiny_args(tmp_path, eval_freq=256, eval_episodes=1, save_freq=256, tensorboard=True)
        assert main(args) == 0
    finally:
        os.umask(old)
    paths = list((args.out / "run").rglob("*"))
    assert {oct(p.stat().st_mode & 0o777) for p in paths if p.is_file()} == {oct(0o644)}
    assert {oct(p.stat().st_mode & 0o777) for p in paths if p.is_dir()} == {oct(0o755)}


def test_any_gymnasium_env_trains(tmp_path: Path) -> None:
    args = tiny_args(tmp_path, env_id="Pendulum-v1", n_timesteps=128)
    assert main(args) == 0
    config = config_of(args.out / "run")
    assert config["vec"] == "dummy" and config["result"]["num_timesteps"] == 128
    header, columns, *_ = (args.out / "run" / "monitor.csv").read_text().splitlines()
    assert '"env_id": "Pendulum-v1"' in header and columns == "r,l,t"


# --------------------------------------------------------------------------- a run as a policy


def test_load_run_predicts_like_the_model_with_frozen_statistics(ppo_run: Path) -> None:
    policy = load_run(ppo_run)
    model = PPO.load(ppo_run / "model.zip")
    env = policy.make_env()
    stats = stats_from_npz((ppo_run / "vecnormalize.npz").read_bytes(),
                           DummyVecEnv([policy.make_env]), ppo_run)  # fmt: skip
    obs = np.stack([env.reset(seed=seed)[0] for seed in range(6)])
    mean = policy.obs_stats.obs_rms.mean.copy()
    for _ in range(3):
        actions, _ = policy.predict(obs)
    expected, _ = model.predict(stats.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(actions, expected)
    np.testing.assert_array_equal(policy.obs_stats.obs_rms.mean, mean)
    assert not policy.obs_stats.training
    assert policy.predict(obs[0])[0].shape == env.action_space.shape
    assert (policy.algo, policy.env_id, policy.env_kwargs) == (
        "ppo",
        ENV_ID,
        {"max_episode_steps": 40},
    )
    assert isinstance(policy.params, TaskParams)
    assert policy.params == gym.make(ENV_ID).unwrapped.params  # the run's env id's task
    best = load_run(ppo_run, which="best")
    assert best.obs_stats.obs_rms.count < policy.obs_stats.obs_rms.count


def test_load_run_verifies_sha256sums(ppo_run: Path, tmp_path: Path) -> None:
    """A missing, partial or mismatched SHA256SUMS, in RUN/ or best/, is an error naming the
    file (issue 21, finding 2)."""
    run = tmp_path / "run"
    shutil.copytree(ppo_run, run, ignore=shutil.ignore_patterns("tb", "checkpoints"))
    load_run(run)
    load_run(run, which="best")
    for folder in (run, run / "best"):
        good = (folder / "SHA256SUMS").read_text()
        with (folder / "vecnormalize.npz").open("ab") as handle:
            handle.write(b"\0")
        which = "final" if folder == run else "best"
        with pytest.raises(ValueError, match=r"vecnormalize\.npz: SHA-256 differs"):
            load_run(run, which=which)
        partial = "".join(line for line in good.splitlines(True) if "config.yaml" in line)
        (folder / "SHA256SUMS").write_text(partial)
        with pytest.raises(ValueError, match=r"model\.zip: not listed in"):
            load_run(run, which=which)
        (folder / "SHA256SUMS").unlink()
        with pytest.raises(ValueError, match=r"SHA256SUMS is missing.*--trust-pickle"):
            load_run(run, which=which)


def test_load_run_refuses_a_run_without_its_statistics(ppo_run: Path, tmp_path: Path) -> None:
    for name in ("config.yaml", "model.zip"):
        (tmp_path / name).write_bytes((ppo_run / name).read_bytes())
    (tmp_path / "SHA256SUMS").write_text(checksums_text(tmp_path, ["config.yaml", "model.zip"]))
    with pytest.raises(ValueError, match=r"vecnormalize\.npz is missing"):
        load_run(tmp_path)
    with pytest.raises(FileNotFoundError, match="best"):
        load_run(tmp_path, which="best")


# --------------------------------------------------------------------------- resume


def test_resume_from_a_checkpoint_continues_num_timesteps(ppo_run: Path, tmp_path: Path) -> None:
    args = tiny_args(tmp_path, resume=ppo_run / "checkpoints" / "128", n_timesteps=128)
    assert main(args) == 0
    config = config_of(args.out / "run")
    assert config["resumed_from"] == str(ppo_run / "checkpoints" / "128")
    assert config["result"]["num_timesteps"] == load_run(args.out / "run").model.num_timesteps
    assert config["result"]["num_timesteps"] == 256


def test_resume_keeps_the_saved_env_kwargs_unless_given(ppo_run: Path, tmp_path: Path) -> None:
    """Issue 21, finding 4: the file's other env_kwargs do not replace the saved ones."""
    hyperparams = tiny_file(tmp_path, env_kwargs={"max_episode_steps": 30, "slope_deg": 12})
    checkpoint = ppo_run / "checkpoints" / "128"
    args = tiny_args(tmp_path, resume=checkpoint, n_timesteps=64, hyperparams=hyperparams)
    assert main(args) == 0
    assert config_of(args.out / "run")["env_kwargs"] == {"max_episode_steps": 40}
    given = tiny_args(tmp_path, resume=checkpoint, n_timesteps=64, name="given",
                      env_kwargs='{"slope_deg": 7}')  # fmt: skip
    assert main(given) == 0
    assert config_of(given.out / "given")["env_kwargs"] == {"max_episode_steps": 40, "slope_deg": 7}
    assert TrainArgs().save_freq > 0  # a periodic checkpoint by default


def test_resume_restores_the_sac_replay_buffer(sac_run: Path, tmp_path: Path) -> None:
    args = tiny_args(tmp_path, "sac", resume=sac_run, n_timesteps=64)
    assert main(args) == 0
    model = replay_buffer_model(args.out / "run")
    assert model.num_timesteps == 192 + 64
    assert model.replay_buffer.size() == (192 + 64) // 2  # the old transitions and the new


@pytest.mark.filterwarnings("ignore:.*WedgeTurn-v0 is out of date")
def test_resume_with_another_observation_space_is_refused_before_wrapping(
    ppo_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch
) -> None:
    def never(*args: object) -> None:
        raise AssertionError("VecNormalize.load ran before the space check")

    monkeypatch.setattr(VecNormalize, "load", never)
    argv = ["--resume", ppo_run, "--env-id", "WedgeTurn-v0", "--hyperparams", tiny_file(tmp_path)]
    err = cli_error(capsys, [*argv, "--out", tmp_path / "runs", "--no-progress-bar"])
    assert "another observation space than WedgeTurn-v0" in err


@pytest.mark.parametrize(
    ("algo", "drop", "extra", "message"),
    [
        ("ppo", "vecnormalize.npz", [], "vecnormalize.npz missing"),
        ("sac", "replay_buffer.npz", [], "replay_buffer.npz missing"),
        ("sac", "SHA256SUMS", [], "SHA256SUMS is missing"),
        ("ppo", None, ["--n-envs", "4"], "the run used n_envs 2"),
        ("sac", None, ["--algo", "td3"], "a sac run; pass --algo sac"),
    ],
)
def test_resume_refuses_an_incomplete_or_mismatched_run(
    request, tmp_path, capsys, algo: str, drop: str | None, extra: list[str], message: str
) -> None:
    run = tmp_path / "old"
    shutil.copytree(request.getfixturevalue(f"{algo}_run"), run)
    if drop:
        (run / drop).unlink()
    argv = ["--algo", algo, "--resume", run, "--hyperparams", tiny_file(tmp_path, algo), *extra]
    assert message in cli_error(capsys, [*argv, "--out", tmp_path / "runs"])
    runs = tmp_path / "runs"
    assert not runs.exists() or not any(runs.iterdir())  # refused before any env was built


# --------------------------------------------------------------------------- errors, signals


def test_an_error_inside_learn_still_saves_model_and_statistics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch
) -> None:
    def fail_later(self) -> bool:
        if self.n_calls > 100:
            raise RuntimeError("injected failure")
        return True

    monkeypatch.setattr(callbacks.EnvMetrics, "_on_step", fail_later)
    argv = ["--hyperparams", tiny_file(tmp_path), "--out", tmp_path, "--name", "run"]
    err = cli_error(capsys, [*argv, "--n-timesteps", 100_000, "--no-progress-bar"], code=1)
    assert "RuntimeError: injected failure" in err
    run = tmp_path / "run"
    policy = load_run(run)
    assert policy.model.num_timesteps == 2 * 101 and policy.obs_stats.obs_rms.count > 1
    assert config_of(run)["result"]["stopped_by"] == "injected failure"


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("env_wrapper", [{"pydoc.pipepager": {"cmd": "touch PWNED"}}]),
        ("vec_env_wrapper", "stable_baselines3.common.vec_env.VecFrameStack"),
        ("callback", "rl_zoo3.callbacks.ParallelTrainCallback"),
        ("frame_stack", 4),
        ("replay_buffer_class", "HerReplayBuffer"),
        ("policy", "os.system"),
        ("policy_kwargs", "dict(net_arch=[8, 8])"),
        ("normalize", "{'norm_obs': True}"),
    ],
)
def test_a_hyperparameter_file_cannot_run_code(tmp_path, capsys, key: str, value) -> None:
    file = tiny_file(tmp_path, **{key: value})
    err = cli_error(capsys, ["--hyperparams", file, "--out", tmp_path / "runs"])
    assert f"{key}" in err
    assert not list(tmp_path.rglob("PWNED")) and not any((tmp_path / "runs").iterdir())


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--hyperparams", "missing.yml"], "cannot read the hyper-parameter file"),
        (["--hyperparams", "BAD_YAML"], "not valid YAML"),
        (["--env-id", "CartPole-v1"], "no mapping for env id 'CartPole-v1'"),
        (["--env-id", "Nope-v3"], "--env-id Nope-v3"),
        (["--env-kwargs", '{"slope_deg": 99}'], "slope_deg must be in"),
        (["--env-kwargs", '{"dt": 1.0}'], "dt must be in"),
        (["--env-kwargs", "slope_deg=9"], "not JSON"),
        (["--env-kwargs", '{"render_mode": "human"}'], "no render_mode"),
        (["--out", "A_FILE"], "--out"),
        (["--out", "A_FILE/below"], "--out"),
        (["--name", "taken"], "taken exists"),
        (["--name", "a/b"], "plain folder name"),
        (["--n-timesteps", "0"], "--n-timesteps must be >= 1"),
        (["--device", "tpu9"], "--device tpu9"),
        (["--env-id", "Pendulum-v1", "--vec", "native"], "--vec native"),
        (["--hyperparams", "LR_TYPO"], "learning_rate must be a number or lin_X in (0, 1000]"),
        (["--hyperparams", "TEXT_NUMBER"], "write !!float 1e-3"),
        (["--hyperparams", "UNKNOWN_KEY"], "ppo refused it"),
    ],
)
def test_cli_errors_exit_2_with_one_line_and_leave_no_orphans(
    tmp_path, capsys, argv: list[str], message: str
) -> None:
    files = {
        "BAD_YAML": "a: [",
        "A_FILE": "",
        "LR_TYPO": yaml.safe_dump({ENV_ID: {**TINY["ppo"], "learning_rate": "lin_3e-4x"}}),
        "TEXT_NUMBER": yaml.safe_dump({ENV_ID: {**TINY["ppo"], "learning_rate": "1e-3"}}),
        "UNKNOWN_KEY": yaml.safe_dump({ENV_ID: {**TINY["ppo"], "n_stepz": 64}}),
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "runs" / "taken").mkdir(parents=True)
    argv = [str(tmp_path / a) if a.split("/")[0] in files else a for a in argv]
    defaults = ["--hyperparams", tiny_file(tmp_path), "--out", tmp_path / "runs"]
    assert message in cli_error(capsys, [*defaults, *argv])
    for run in (tmp_path / "runs").iterdir():  # a run that failed before training
        assert run.name == "taken" or (run / "FAILED").read_text().strip()


def test_an_early_failure_removes_the_run_folder_and_a_later_one_marks_it(tmp_path) -> None:
    with pytest.raises(UserError):
        main(tiny_args(tmp_path, env_id="CartPole-v1"))  # no entry: nothing written yet
    assert not (tmp_path / "runs" / "run").exists()
    (tmp_path / "bad.yml").write_text(yaml.safe_dump({ENV_ID: {**TINY["ppo"], "n_stepz": 1}}))
    with pytest.raises(UserError, match="n_stepz"):
        main(tiny_args(tmp_path, hyperparams=tmp_path / "bad.yml"))
    assert "n_stepz" in (tmp_path / "runs" / "run" / "FAILED").read_text()


def start_training(folder: Path, *extra: str, **popen: object) -> subprocess.Popen:
    """A tiny PPO run of 10⁶ steps (it runs until stopped) in a subprocess, in ``folder``."""
    file = tiny_file(folder, n_timesteps=1_000_000)
    argv = ["--hyperparams", str(file), "--out", str(folder), "--name", "run", *extra]
    command = [sys.executable, "-m", "wedge_env.training.train", *argv, "--no-progress-bar"]
    return subprocess.Popen(command, cwd=folder, stdout=subprocess.DEVNULL, **popen)


def wait_for_training(process: subprocess.Popen, run: Path, timeout: float = 60) -> None:
    """Until config.yaml, the last file of the setup, exists."""
    deadline = time.monotonic() + timeout
    while not (run / "config.yaml").exists():
        assert process.poll() is None, "training ended before it started"
        assert time.monotonic() < deadline, "training did not start"
        time.sleep(0.05)


@pytest.mark.parametrize(
    ("vec", "signum", "group"),
    [("native", signal.SIGTERM, False), ("subproc", signal.SIGINT, True)],
)
def test_a_signal_mid_run_saves_a_loadable_model(
    tmp_path: Path, vec: str, signum: int, group: bool
) -> None:
    """SIGTERM to the trainer (kill, timeout), or SIGINT to the whole process group (Ctrl-C,
    which subprocess workers also get: they block it, and the trainer stops them)."""
    process = start_training(tmp_path, "--vec", vec, stderr=subprocess.PIPE, start_new_session=True)
    wait_for_training(process, tmp_path / "run")
    time.sleep(1.0)
    (os.killpg if group else os.kill)(process.pid, signum)
    _, err = process.communicate(timeout=60)
    assert process.returncode in (0, 128 + signum), err.decode()
    run = tmp_path / "run"
    policy = load_run(run)
    assert policy.model.num_timesteps > 0 and policy.obs_stats.obs_rms.count > 1
    assert config_of(run)["result"]["stopped_by"] == signal.Signals(signum).name


def test_a_second_signal_during_the_save_waits_for_it(tmp_path: Path, monkeypatch) -> None:
    save_model = callbacks.save_model

    def save_with_a_signal(*args: object, **kwargs: object) -> None:
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C again, while the model is being saved
        save_model(*args, **kwargs)

    def terminate_at_step_50(self) -> bool:
        if self.n_calls == 50:
            os.kill(os.getpid(), signal.SIGTERM)
        return True

    monkeypatch.setattr(callbacks, "save_model", save_with_a_signal)
    monkeypatch.setattr(callbacks.EnvMetrics, "_on_step", terminate_at_step_50)
    assert main(tiny_args(tmp_path, n_timesteps=100_000)) == 128 + signal.SIGTERM
    assert PPO.load(tmp_path / "runs" / "run" / "model.zip").num_timesteps == 2 * 51
    assert config_of(tmp_path / "runs" / "run")["result"]["stopped_by"] == "SIGTERM"


def check_loadable(path: Path) -> None:
    """Load a file of a run folder the way its consumers do."""
    name = path.name
    if name.endswith(".zip"):
        PPO.load(path)
    elif name.endswith(".npz"):
        with np.load(path) as data:
            assert all(data[key].size for key in data.files)
    elif name == "SHA256SUMS":
        verify_checksums(path.parent)  # the folder's files belong together
    elif name.endswith(".yaml"):
        assert isinstance(yaml.safe_load(path.read_text()), dict)
    elif name.endswith(".csv"):
        rows = list(csv.reader(path.read_text().splitlines()[1:]))
        assert {len(row) for row in rows} == {len(rows[0])}
    else:
        assert ".tfevents." in name, f"unexpected file {path}"  # TensorBoard's own log


def test_kill_9_at_random_moments_leaves_every_file_loadable_or_absent(tmp_path: Path) -> None:
    delays = np.random.default_rng().uniform(0.2, 2.0, size=3)
    folders = [tmp_path / f"kill{i}" for i in range(3)]
    extra = ["--save-freq", "128", "--eval-freq", "128", "--eval-episodes", "1"]
    processes = []
    for folder in folders:
        folder.mkdir()
        processes.append(start_training(folder, *extra))
    for process, folder, delay in zip(processes, folders, delays, strict=True):
        wait_for_training(process, folder / "run")
        time.sleep(delay)
        process.kill()
        process.wait(timeout=30)
    checkpoints = 0
    for folder in folders:
        for path in (folder / "run").rglob("*"):
            # An atomic write's temporary file: a reader never opens it.
            if path.is_file() and not (path.name.startswith(".") and path.suffix == ".tmp"):
                check_loadable(path)
        checkpoints += len(list((folder / "run").glob("checkpoints/*/model.zip")))
    assert checkpoints, f"no checkpoint was written before the kills at {delays} s"


# --------------------------------------------------------------------------- files, help, rl-zoo3


@pytest.mark.filterwarnings("ignore:.*WedgeTurn-v0 is out of date")
@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("env_id", ["WedgeTurn-v1", "WedgeTurn-v0"])
def test_packaged_entries_build_their_model(algo: str, env_id: str) -> None:
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    hp = read_hyperparams(path, env_id)
    venv = DummyVecEnv([lambda: gym.make(env_id, **hp.get("env_kwargs", {}))] * hp["n_envs"])
    small = {"buffer_size": 100} if "buffer_size" in hp else {}  # no 300k-step buffer here
    kwargs = model_kwargs({**hp, **small}, str(path), venv.action_space.shape[0])
    model = algorithm(algo)(env=venv, **kwargs)
    assert model.gamma == hp["gamma"]
    if "learning_rate" in hp and isinstance(hp["learning_rate"], str):  # lin_X: X → 0
        assert model.lr_schedule(1.0) == pytest.approx(float(hp["learning_rate"][4:]))
        assert model.lr_schedule(0.0) == 0.0


def test_activation_names_map_to_torch_modules() -> None:
    import torch

    kwargs = model_kwargs({"policy_kwargs": {"activation_fn": "relu"}}, "here", 5)
    assert kwargs["policy_kwargs"]["activation_fn"] is torch.nn.ReLU
    with pytest.raises(UserError, match="activation_fn must be one of"):
        model_kwargs({"policy_kwargs": {"activation_fn": "torch.nn.ReLU"}}, "here", 5)


def test_help_names_resume_and_trust_and_imports_no_torch() -> None:
    command = [sys.executable, "-m", "wedge_env.training.train", "--help"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=60, check=True)
    assert "--resume" in result.stdout and "Trust" in result.stdout and "can run" in result.stdout
    check = (
        "import wedge_env.training.train, sys; "
        "assert not {'torch', 'stable_baselines3'} & set(sys.modules)"
    )
    subprocess.run([sys.executable, "-c", check], check=True, timeout=60)


OFF_POLICY = ["-n", "160", "--hyperparams", "n_envs:2", "learning_starts:64", "batch_size:32"]


@pytest.mark.parametrize(
    ("algo", "overrides"),
    [
        ("ppo", ["-n", "2048", "--hyperparams", "n_envs:2", "n_steps:256", "batch_size:256"]),
        ("sac", [*OFF_POLICY, "buffer_size:1000"]),
        ("td3", [*OFF_POLICY, "buffer_size:1000"]),
    ],
)
def test_rl_zoo3_trains_from_the_packaged_file(tmp_path: Path, algo: str, overrides: list) -> None:
    if importlib.util.find_spec("rl_zoo3") is None:  # importing it patches TimeLimit for
        pytest.skip("rl_zoo3 is not installed")  # every later test of this worker
    file = HYPERPARAMS_DIR / f"{algo}.yml"
    command = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", ENV_ID]
    command += ["--gym-packages", "wedge_env", "-conf", str(file), "--n-eval-envs", "1"]
    command += ["--eval-freq", "-1", "--num-threads", "1", "-f", str(tmp_path), *overrides]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert (tmp_path / algo / f"{ENV_ID}_1" / f"{ENV_ID}.zip").is_file()


@pytest.mark.parametrize(
    ("interval", "k"),
    [({}, 1), ({"dt": 0.08, "n_substeps": 4}, 4), ({"dt": 0.03, "n_substeps": 1}, 1)],
)
def test_periodic_evaluation_scores_the_registered_reward(tmp_path, interval, k) -> None:
    """A run trained on shaped reward weights is evaluated (and so kept as best/ and
    stopped) on the registered reward: at the default interval, acting every k steps, and
    on its own env where its dt is no multiple of the default."""
    import dataclasses

    from wedge_env.agents.run import load_run
    from wedge_env.training import train

    shaped = {"reward_weights": {"validity": 10.0}, "max_episode_steps": 10, **interval}
    args = tiny_args(tmp_path, eval_episodes=2)
    exp = train.hyperparameters(args, shaped)
    venv, got = train.make_eval_env(args, exp)
    assert got == k
    assert venv.get_attr("params")[0].reward.validity == 2.0
    venv.close()
    assert exp.env_kwargs["reward_weights"] == {"validity": 10.0}  # training keeps them
    args = dataclasses.replace(args, eval_freq=64, n_timesteps=64)
    assert train.main(args) == 0
    returns = train.evaluation_returns(load_run(tmp_path / "runs" / "run"), 0, 1)
    assert np.isfinite(returns).all()


@pytest.mark.parametrize(
    ("env_kwargs", "k"),
    [({"max_episode_steps": 40}, 1), ({"dt": 0.08, "n_substeps": 4, "max_episode_steps": 10}, 4)],
)
def test_periodic_evaluation_runs_its_episodes_side_by_side(tmp_path, env_kwargs, k) -> None:
    """One eval env per episode (episode i first reset with seed + 500000 + i), one batched
    predict per decision; a run with dt = k × 0.02 s acts every k steps of the default task."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure

    from wedge_env.training import train
    from wedge_env.training.callbacks import Evaluation

    args = tiny_args(tmp_path, seed=3, eval_episodes=3)
    exp = train.hyperparameters(args, env_kwargs)
    venv, interval = train.make_eval_env(args, exp)
    assert (venv.num_envs, interval) == (3, k)
    scalar = [gym.make(ENV_ID, **env_kwargs if k == 1 else {}) for _ in range(3)]
    expected = np.stack([env.reset(seed=500_003 + i)[0] for i, env in enumerate(scalar)])
    venv.seed(500_003)
    np.testing.assert_array_equal(venv.reset(), expected)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, seed=0)
    model.set_logger(configure(None, []))
    batches: list[tuple[int, ...]] = []
    predict = model.predict

    def counted(obs, *a, **kw):
        batches.append(np.shape(obs))
        return predict(obs, *a, **kw)

    model.predict = counted  # type: ignore[method-assign]
    npz = tmp_path / "evaluations.npz"
    evaluation = Evaluation(venv, npz, k, eval_freq=1, n_eval_episodes=3, verbose=0)
    evaluation.init_callback(model)
    evaluation.on_training_start({}, {})
    evaluation.on_step()
    lengths = np.load(npz)["ep_lengths"][0]
    times = np.load(npz)  # each evaluation's own seconds, within those since the start
    assert times["eval_s"].shape == (1,) and 0 < times["eval_s"][0] <= times["wall_s"][0]
    assert times["eval_cpu_s"].shape == (1,) and 0 < times["eval_cpu_s"][0] <= times["cpu_s"][0]
    assert len(lengths) == 3 and set(batches) == {(3, venv.observation_space.shape[0])}
    assert len(batches) == -(-max(lengths) // k)  # one predict per decision, all rows at once
    assert k == 1 or max(lengths) > 40  # the default task's 1500-step limit, not the run's 10


def test_the_default_evaluation_interval_is_a_tenth_of_the_run() -> None:
    """Ten periodic evaluations per run by default (at least 10000 env steps apart): on the
    default PPO run one every 10000 steps took most of the time (results/benchmarks.md)."""
    from wedge_env.training.train import eval_interval

    assert eval_interval(None, 1_000_000) == 100_000
    assert eval_interval(None, 50_000) == 10_000
    assert eval_interval(0, 1_000_000) == 0 and eval_interval(5_000, 1_000_000) == 5_000


def test_evaluation_mode_keeps_predict_bit_for_bit_and_restores_the_policy() -> None:
    """Inside ``evaluation_mode`` predict no longer switches modes per call; the actions are
    predict's own, and afterwards set_training_mode is the class's method again."""
    from stable_baselines3 import PPO, SAC

    from wedge_env.agents.sb3 import make_sb3_vec_env
    from wedge_env.training.callbacks import evaluation_mode

    venv = make_sb3_vec_env(ENV_ID, 4, seed=0)
    obs = np.random.default_rng(0).uniform(-1, 1, (50, 4, venv.observation_space.shape[0]))
    for cls in (PPO, SAC):
        model = cls("MlpPolicy", venv, seed=0, device="cpu")
        policy, switches = model.policy, []
        model.policy.train(True)  # as after an update
        model.set_random_seed(0)
        want = [model.predict(o.astype(np.float32), deterministic=d)[0]
                for o in obs for d in (True, False)]  # fmt: skip
        model.set_random_seed(0)
        original = type(policy).set_training_mode

        def counted(self, mode, switches=switches, original=original):
            switches.append(mode)
            original(self, mode)

        type(policy).set_training_mode = counted
        try:
            with evaluation_mode(policy):
                got = [model.predict(o.astype(np.float32), deterministic=d)[0]
                       for o in obs for d in (True, False)]  # fmt: skip
                assert not policy.training
        finally:
            type(policy).set_training_mode = original
        assert switches == [False]  # once, not once per predict
        for w, g in zip(want, got, strict=True):
            np.testing.assert_array_equal(g, w)
        assert "set_training_mode" not in vars(policy)
        policy.set_training_mode(True)
        assert policy.training
        with evaluation_mode(policy), evaluation_mode(policy):  # nested: the outer one's back
            assert not policy.training
        assert "set_training_mode" not in vars(policy)


def test_eval_env_id_evaluates_on_another_id_of_the_same_spaces(tmp_path: Path) -> None:
    """--eval-env-id: the periodic evaluation's env is that id with the run's env kwargs (here
    the paper task while training on the distribution), named in config.yaml; an id of
    another version or none Gymnasium knows is refused first."""
    import dataclasses

    from wedge_env.training import train

    args = tiny_args(tmp_path, env_id="WedgeTurnRandomized-v2", eval_env_id="WedgeTurn-v1")
    with pytest.raises(UserError, match="--eval-env-id WedgeTurn-v1: its observation_space"):
        train.check_args(args)
    with pytest.raises(UserError, match="--eval-env-id NoSuchEnv-v0: "):
        train.check_args(dataclasses.replace(args, eval_env_id="NoSuchEnv-v0"))
    args = dataclasses.replace(args, eval_env_id=ENV_ID, eval_episodes=2, eval_freq=128)
    exp = train.hyperparameters(args, train.check_args(args))
    venv, k = train.make_eval_env(args, exp)
    venv.seed(500_000)
    want = [gym.make(ENV_ID, max_episode_steps=40).reset(seed=500_000 + i)[0] for i in range(2)]
    assert k == 1
    np.testing.assert_array_equal(venv.reset(), np.stack(want))  # the paper task's resets
    assert train.main(args) == 0
    config = yaml.safe_load((tmp_path / "runs" / "run" / "config.yaml").read_text())
    assert (config["env_id"], config["eval_env_id"]) == ("WedgeTurnRandomized-v2", ENV_ID)
    # Resumed: the run's env and evaluation env come back, and a flag is checked against them.
    resume = dataclasses.replace(args, env_id=ENV_ID, eval_env_id=None, name="again",
                                 resume=tmp_path / "runs" / "run", n_timesteps=64)  # fmt: skip
    assert train.main(resume) == 0
    again = yaml.safe_load((tmp_path / "runs" / "again" / "config.yaml").read_text())
    assert (again["env_id"], again["eval_env_id"]) == ("WedgeTurnRandomized-v2", ENV_ID)
    bad = dataclasses.replace(resume, eval_env_id="WedgeTurn-v1", name="bad")
    with pytest.raises(UserError, match="--eval-env-id WedgeTurn-v1: its observation_space"):
        train.main(bad)
    assert not (tmp_path / "runs" / "bad").exists()
    eval_env, _ = train.make_eval_env(args, exp)  # the periodic evaluation builds no step info
    assert eval_env.unwrapped.venv.step_info == "ended"
    assert np.load(tmp_path / "runs" / "run" / "evaluations.npz")["results"].shape[1] == 2


def test_stop_at_ends_training_at_the_first_evaluation_above_it(tmp_path: Path) -> None:
    """--stop-at: training ends after the first periodic evaluation whose mean return exceeds
    it (that model is the best one, saved), recorded in config.yaml; a level no run reaches
    runs every step; without evaluations, or not finite, it is refused before any work,
    and where the evaluation interval is longer than the run, when its steps are known."""
    import dataclasses

    from wedge_env.training import train

    args = tiny_args(tmp_path, eval_freq=128, eval_episodes=1, n_timesteps=1024, stop_at=-1e9)
    assert train.main(args) == 0
    run = tmp_path / "runs" / "run"
    config = yaml.safe_load((run / "config.yaml").read_text())
    evaluations = np.load(run / "evaluations.npz")["timesteps"]
    assert config["stop_at"] == -1e9 and len(evaluations) == 1
    assert config["result"]["num_timesteps"] == evaluations[0] < 1024
    assert config["result"]["stopped_by"] == "stop_at" and (run / "best").is_dir()
    assert train.main(dataclasses.replace(args, stop_at=1e9, name="all")) == 0
    evaluations = np.load(tmp_path / "runs" / "all" / "evaluations.npz")["timesteps"]
    assert evaluations[-1] >= 1024 - 128 and len(evaluations) > 1
    config = yaml.safe_load((tmp_path / "runs" / "all" / "config.yaml").read_text())
    assert config["result"]["stopped_by"] is None
    for bad in (
        dataclasses.replace(args, eval_freq=0),
        dataclasses.replace(args, stop_at=math.nan),
    ):
        with pytest.raises(UserError, match="--stop-at needs periodic evaluations"):
            train.check_args(bad)
    rare = dataclasses.replace(args, eval_freq=2048, name="rare")  # past the run's 1024 steps
    with pytest.raises(UserError, match="--stop-at: no periodic evaluation runs in 1024 steps"):
        train.main(rare)
