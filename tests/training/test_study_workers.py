"""Finding 8 of issue 21: a study shared by several ``tune`` workers.  A worker killed with
SIGKILL mid-trial leaves its trial RUNNING in the storage; with heartbeats the next worker
fails it and runs it again (Optuna's RetryHeartbeatStaleTrialCallback), no finished trial is
lost, and --report and --best agree with the storage.  SQLite here; PostgreSQL where a server
can be started (``initdb``/``pg_ctl`` on PATH)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

optuna = pytest.importorskip("optuna")

from wedge_env import ENV_ID  # noqa: E402
from wedge_env.training.hyperparams import read_hyperparams  # noqa: E402

SPACE = {
    ENV_ID: {  # the default env id, which the workers search
        "fixed": {
            "n_timesteps": 1024, "policy": "MlpPolicy", "n_envs": 4, "n_steps": 64,
            "n_epochs": 1, "batch_size": 64, "normalize": {"norm_obs": True},
            "policy_kwargs": {"net_arch": [8]}, "env_kwargs": {"max_episode_steps": 100},
        },
        "search": {"learning_rate": {"low": 1e-4, "high": 1e-3, "log": True}},
        "trial": {"eval_freq": 256, "eval_episodes": 1, "objective_evals": 2, "startup_trials": 99},
    }
}  # fmt: skip
HEARTBEAT = 1  # s; a trial is stale after 3 × this


def worker(tmp: Path, storage: str, *argv: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "wedge_env.training.tune", "--space", str(tmp / "space.yml"),
           "--out", str(tmp / "out"), "--storage", storage, "--study-name", "s",
           "--heartbeat", str(HEARTBEAT), *argv]  # fmt: skip
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def trials(storage: str) -> list:
    try:
        return optuna.load_study(study_name="s", storage=storage).get_trials(deepcopy=False)
    except KeyError:  # not created yet
        return []


def kill_mid_trial(victim: subprocess.Popen, storage: str, limit: float = 180) -> int:
    """SIGKILL ``victim`` once one of its trials is RUNNING; that trial's number."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        if victim.poll() is not None:  # it ended (a bad space, say) before any trial
            pytest.fail(f"the worker exited {victim.returncode}: {victim.stderr.read()}")
        for t in trials(storage):
            mine = t.user_attrs.get("worker", "").endswith(f":{victim.pid}")
            if mine and t.state.name == "RUNNING" and t.intermediate_values:  # mid-training
                victim.kill()
                victim.wait()
                return t.number
        time.sleep(0.2)
    victim.kill()
    pytest.fail("the worker never ran a trial")


def check_study(tmp: Path, storage: str) -> None:
    """Two workers on one study; kill -9 one of them mid-trial."""
    (tmp / "space.yml").write_text(yaml.safe_dump(SPACE))
    killed_worker = worker(tmp, storage, "--n-trials", "5", "--seed", "1")
    survivor = worker(tmp, storage, "--n-trials", "2")
    killed = kill_mid_trial(killed_worker, storage)
    assert {t.number: t.state.name for t in trials(storage)}[killed] == "RUNNING"
    _, err = survivor.communicate(timeout=300)
    assert survivor.returncode == 0, err
    time.sleep(3 * HEARTBEAT + 1)  # the killed trial is stale by now
    report, best = tmp / "report.md", tmp / "best.yml"
    # fails the killed trial (if no one did) and runs its retry (queued first)
    late = worker(tmp, storage, "--n-trials", "1", "--report", str(report), "--best", str(best))
    assert late.wait(timeout=300) == 0, late.stderr.read()
    study = optuna.load_study(study_name="s", storage=storage)
    states = {t.number: t.state.name for t in study.trials}
    assert states[killed] == "FAIL" and "RUNNING" not in states.values(), states
    retried = [t for t in study.trials if t.system_attrs.get("failed_trial") == killed]
    assert [t.state.name for t in retried] == ["COMPLETE"]
    assert retried[0].params == study.trials[killed].params
    finished = [t for t in study.trials if t.state.name == "COMPLETE"]
    assert len(finished) >= 3  # the survivor's 2, the retry (and the killed worker's earlier)
    assert not list((tmp / "out" / "s").glob("trial_*/checkpoints"))  # no periodic saves
    listed = json.loads(report.with_suffix(".json").read_text())["trials"]
    assert {t["trial"]: t["state"].upper() for t in listed} == states
    assert read_hyperparams(best, ENV_ID) == study.best_trial.user_attrs["hyperparams"]


def test_a_killed_workers_trial_is_failed_and_retried_in_sqlite(tmp_path):
    check_study(tmp_path, f"sqlite:///{tmp_path / 'study.db'}")


def pg_bin(name: str) -> str | None:
    """A PostgreSQL program: on PATH, or where Debian's package puts it."""
    found = sorted(Path("/usr/lib/postgresql").glob(f"*/bin/{name}"))
    return shutil.which(name) or (str(found[-1]) if found else None)


@pytest.fixture
def postgres():
    """The URL of a PostgreSQL server started here on a Unix socket (no TCP), as the postgres
    user when run as root (initdb refuses root); skipped without PostgreSQL or psycopg2."""
    import importlib.util
    import pwd
    import tempfile

    progs = [pg_bin(name) for name in ("initdb", "pg_ctl", "createdb")]
    if None in progs or importlib.util.find_spec("psycopg2") is None:
        pytest.skip("no PostgreSQL here (initdb, pg_ctl: Debian's postgresql) or no psycopg2")
    initdb, pg_ctl, createdb = progs
    base = Path(tempfile.mkdtemp(prefix="wedge-pg-"))
    user: list[str] = []
    if os.geteuid() == 0:
        owner = pwd.getpwnam("postgres")
        os.chown(base, owner.pw_uid, owner.pw_gid)
        user = ["runuser", "-u", "postgres", "--"]
    data, log = base / "data", base / "log"
    options = f"-k {base} -c listen_addresses='' -c fsync=off"

    def pg(*cmd: str) -> None:
        subprocess.run([*user, *cmd], check=True, capture_output=True, timeout=120)

    pg(initdb, "-D", str(data), "-A", "trust", "-U", "tune")
    pg(pg_ctl, "-D", str(data), "-o", options, "-w", "-l", str(log), "start")
    try:
        pg(createdb, "-h", str(base), "-U", "tune", "study")
        yield f"postgresql+psycopg2://tune@/study?host={base}"
    finally:
        pg(pg_ctl, "-D", str(data), "-m", "immediate", "stop")
        shutil.rmtree(base, ignore_errors=True)


def test_a_killed_workers_trial_is_failed_and_retried_in_postgresql(tmp_path, postgres):
    check_study(tmp_path, postgres)
