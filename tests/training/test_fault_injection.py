"""Issue 21's fault injection: train, tune and collect are killed (SIGKILL or SIGTERM) at
moments drawn from seeded generators, each just before or after one of their os.replace
calls (every file and folder they write is moved into place by one), 24 kills in all.  After
each kill every model folder is loadable as a consistent pair (model.zip and
vecnormalize.npz verified by its SHA256SUMS) or absent (no SHA256SUMS: refused by every
reader), and the previous good copy survives: a run's best model once an evaluation was
recorded, and collect's previous copy."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from wedge_env import ENV_ID
from wedge_env.agents.run import CHECKSUMS, MODEL, load_run, verify_checksums

HERE = Path(__file__).resolve().parent
COMMITTED = HERE.parents[1] / "results" / "models" / "ppo_s0"
HP = {ENV_ID: {  # the default env id, which train and tune use
    "n_timesteps": 1024, "policy": "MlpPolicy", "n_envs": 2, "n_steps": 64, "batch_size": 64,
    "n_epochs": 1, "normalize": {"norm_obs": True, "norm_reward": True},
    "policy_kwargs": {"net_arch": [8]}, "env_kwargs": {"max_episode_steps": 60},
}}  # fmt: skip
TRAIN = ["--eval-freq", "256", "--eval-episodes", "1", "--save-freq", "384",
         "--no-tensorboard", "--no-progress-bar"]  # fmt: skip
SIGNALS = (signal.SIGKILL, signal.SIGTERM)


class Worker:
    """tests/training/_fault_worker.py: one import, a fork per job."""

    def __init__(self) -> None:
        cmd = [sys.executable, str(HERE / "_fault_worker.py")]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert json.loads(self.proc.stdout.readline())["ready"]

    def run(self, tmp: Path, command: str, argv: list[str], kill_at: int = 0,
            signum: int = 9, after: bool = False) -> tuple[int, int]:  # fmt: skip
        """The job's wait status and (unkilled) its os.replace calls."""
        count = tmp / "count"
        count.unlink(missing_ok=True)
        job = {"command": command, "argv": argv, "kill_at": kill_at, "signal": int(signum),
               "after": after, "count_file": str(count), "cwd": str(tmp)}  # fmt: skip
        self.proc.stdin.write(json.dumps(job) + "\n")
        self.proc.stdin.flush()
        status = json.loads(self.proc.stdout.readline())["status"]
        return status, int(count.read_text()) if count.exists() else -1

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


@pytest.fixture(scope="module")
def worker():
    w = Worker()
    yield w
    w.close()


def check_model_folder(folder: Path, which: str = "final") -> bool:
    """A folder with SHA256SUMS verifies and loads (model and statistics together); one
    without is incomplete and refused.  Whether it holds a model."""
    target = folder if which == "final" else folder / "best"
    if which == "final" and not (folder / CHECKSUMS).is_file():
        with pytest.raises((ValueError, FileNotFoundError)):
            load_run(folder)
        return False
    if which == "best" and not (target / MODEL).is_file() and not list(folder.glob(".best.*.old")):
        return False
    policy = load_run(folder, which=which)  # verifies config, model and statistics
    if which == "final":
        verify_checksums(folder)  # and every other listed file
    assert policy.obs_stats is not None  # the pair: this run normalises
    policy.predict(np.zeros((1, 16), dtype=np.float32))
    return True


def check_run(run: Path) -> None:
    if not run.exists():
        return
    check_model_folder(run)
    has_best = check_model_folder(run, "best")
    if (run / "evaluations.npz").is_file():  # written after the first best was saved
        assert has_best, f"{run}: an evaluation was recorded but no best model survives"
    for checkpoint in (run / "checkpoints").glob("[0-9]*"):
        check_model_folder(checkpoint)


def test_kills_of_train_leave_loadable_folders_or_none(worker, tmp_path):
    (tmp_path / "hp.yml").write_text(yaml.safe_dump(HP))
    argv = ["--hyperparams", "hp.yml", "--out", "runs", *TRAIN]
    status, replaces = worker.run(tmp_path, "train", [*argv, "--name", "reference"])
    assert status == 0 and replaces > 10
    check_run(tmp_path / "runs" / "reference")
    rng = np.random.default_rng(2021)
    for i in range(12):
        kill_at, signum = int(rng.integers(1, replaces + 1)), SIGNALS[i % 2]
        status, _ = worker.run(tmp_path, "train", [*argv, "--name", f"k{i}"], kill_at, signum,
                               after=bool(rng.random() < 0.5))  # fmt: skip
        if signum == signal.SIGKILL:
            assert status == signal.SIGKILL, status  # killed by it (os.waitpid's status)
        check_run(tmp_path / "runs" / f"k{i}")


def test_kills_of_collect_keep_the_previous_copy(worker, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(COMMITTED, run)
    argv = [str(run), "--which", "final", "--dest", "models", "--name", "m"]
    status, replaces = worker.run(tmp_path, "collect", argv)
    assert status == 0 and replaces >= 3
    rng = np.random.default_rng(7)
    for i in range(8):
        kill_at, signum = int(rng.integers(1, replaces + 1)), SIGNALS[i % 2]
        worker.run(tmp_path, "collect", argv, kill_at, signum, after=bool(rng.random() < 0.5))
        models = tmp_path / "models"
        survivors = [p for p in [models / "m", *models.glob(".m.*.old")] if (p / MODEL).is_file()]
        assert survivors, f"kill {i}: no copy survives"
        load_run(survivors[0] if (models / "m").exists() else survivors[-1])
    assert worker.run(tmp_path, "collect", argv)[0] == 0  # the next collect puts it back
    load_run(tmp_path / "models" / "m")


def test_kills_of_tune_leave_a_loadable_study_and_trial_folders(worker, tmp_path):
    optuna = pytest.importorskip("optuna")
    fixed = {**HP[ENV_ID], "n_timesteps": 256}
    space = {ENV_ID: {"fixed": fixed, "search": {"learning_rate": {"low": 1e-4,
             "high": 1e-3}}, "trial": {"eval_freq": 128, "eval_episodes": 1,
             "startup_trials": 99}}}  # fmt: skip
    (tmp_path / "space.yml").write_text(yaml.safe_dump(space))
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    argv = ["--space", "space.yml", "--out", "t", "--storage", storage, "--study-name", "s",
            "--n-trials", "1", "--heartbeat", "1"]  # fmt: skip
    status, replaces = worker.run(tmp_path, "tune", argv)
    assert status == 0 and replaces > 3
    rng = np.random.default_rng(99)
    for i in range(4):
        kill_at, signum = int(rng.integers(1, replaces + 1)), SIGNALS[i % 2]
        worker.run(tmp_path, "tune", argv, kill_at, signum, after=bool(rng.random() < 0.5))
        study = optuna.load_study(study_name="s", storage=storage)
        assert study.trials[0].state.name == "COMPLETE"  # the finished trial is kept
        for folder in (tmp_path / "t" / "s").glob("trial_*"):
            if folder.is_dir():
                check_run(folder)


def test_a_best_left_between_the_two_renames_is_found_and_put_back(tmp_path):
    """A kill after save_staged moved best/ aside and before it renamed the new one in: the
    readers find RUN/.best.PID.old, and the next save puts it back before replacing it."""
    from wedge_env.agents.run import best_folder
    from wedge_env.training.callbacks import save_staged

    run = tmp_path / "run"
    shutil.copytree(COMMITTED, run)
    shutil.copytree(COMMITTED, run / ".best.4242.old")
    assert best_folder(run) == run / ".best.4242.old"
    load_run(run, which="best")
    policy = load_run(run)

    class Model:  # what save_staged asks of a model, from the loaded run
        def __getattr__(self, name):
            return getattr(policy.model, name)

        def get_vec_normalize_env(self):
            return policy.obs_stats

    moved = []
    real = os.replace

    def replace(src, dst):
        moved.append((Path(src).name, Path(dst).name))
        real(src, dst)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(os, "replace", replace)
        save_staged(Model(), run / "best", (run / "config.yaml").read_text())
    assert moved[0] == (".best.4242.old", "best")  # the stranded copy was put back first
    assert not list(run.glob(".best.*")) and best_folder(run) == run / "best"
    load_run(run, which="best")
