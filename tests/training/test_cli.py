"""Every CLI answers bad input with exit 2 and one line on stderr ("PROG: error: ..."; tyro's
boxed errors are folded by wedge_env.training.cli.parse_args), before any work; --help
prints the full help and imports none of the heavy libraries (its speed: the benchmark
command, not a test)."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from wedge_env import ENV_ID
from wedge_env.training.cli import progress

CLIS = ["train", "tune", "evaluate", "demo", "collect", "watch", "fit_map", "feasibility",
        "fidelity", "reproduce_paper", "benchmark"]  # fmt: skip
HEAVY = ("torch", "stable_baselines3", "matplotlib", "scipy.optimize", "rliable", "optuna")
MODEL = str(Path(__file__).parents[2] / "results" / "models" / "ppo_s0")


def run(name: str, *argv: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", f"wedge_env.training.{name}", *argv]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def one_error_line(res: subprocess.CompletedProcess) -> str:
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if "XDG_RUNTIME_DIR" not in ln]
    assert len(lines) == 1 and "error:" in lines[0], lines
    return lines[0]


@pytest.mark.parametrize("name", CLIS)
def test_a_bad_flag_is_one_line_and_exit_2(name):
    one_error_line(run(name, "--no-such-flag", "1"))


@pytest.mark.parametrize(
    ("name", "argv", "says"),
    [
        ("fit_map", ["--slopes", "80"], "45°"),
        ("fit_map", ["--lengths", "0"], "--lengths"),
        ("tune", ["--storage", "bogus://x", "--n-trials", "0", "--out", "{tmp}"], "--storage"),
        ("tune", ["--n-trials", "0", "--best", "{tmp}/b.yml", "--out", "{tmp}"], "no study"),
        ("watch", ["textbook", "--gif-every", "0"], "--gif-every"),
        ("watch", ["textbook", "--record", "{file}/x"], "--record"),
        ("collect", [MODEL, "--which", "final", "--zoo", "{file}/x"], "--zoo"),
        ("evaluate", ["--reference", "nosuch", "--out", "{tmp}", "--episodes", "1"], "--reference"),
        ("evaluate", ["--policies", "textbook", "textbook", "--out", "{tmp}"], "distinct"),
        ("demo", ["--episodes", "0", "--runs", "{tmp}/runs", "--out", "{tmp}"], "--episodes"),
        ("reproduce_paper", ["--out", "{file}/x"], "--out"),
        ("fidelity", ["--out", "{file}/x"], "--out"),
        ("feasibility", ["--out", "{file}/x"], "--out"),
        ("benchmark", ["--out", "{file}/x"], "--out"),
        ("evaluate", ["--out", "{file}/x"], "--out"),
        ("evaluate", ["--sweep-slopes", "99", "--out", "{tmp}"], "slope_deg"),
        (
            "collect",
            ["{run}", "--which", "final", "--dest", "{run}/../..", "--name", "models"],
            "inside",
        ),
        ("tune", ["--study-name", "..", "--out", "{tmp}"], "--study-name"),
        ("tune", ["--n-trials", "1", "--report", "{file}/r.md", "--out", "{tmp}"], "--report"),
        ("train", ["--seed", "-1", "--out", "{tmp}/runs"], "--seed"),
        ("watch", ["textbook", "--seed", "-1"], "--seed"),
        ("watch", [MODEL, "--which", "best"], "no such model"),
        ("fidelity", ["--env-ids", "Pendulum-v1", "--out", "{tmp}"], "not a WedgeTurn env"),
        ("train", ["--gym-packages", "no_such_pkg_x", "--out", "{tmp}/runs"], "--gym-packages"),
        ("evaluate", ["--gym-packages", "no_such_pkg_x", "--out", "{tmp}"], "--gym-packages"),
        ("watch", ["textbook", "--gym-packages", "no_such_pkg_x"], "--gym-packages"),
        ("watch", ["{tmp}/nothing"], "not a run directory"),
        ("watch", ["ppo_s0"], "a run directory is given as a path (./ppo_s0)"),
    ],
)
def test_bad_input_is_one_line_and_exit_2_before_any_work(name, argv, says, tmp_path):
    (tmp_path / "a_file").write_text("")  # FILE/x cannot be a folder, whoever runs the test
    run_copy = tmp_path / "models" / "ppo_s0"  # {run}: a copy, never the committed model
    shutil.copytree(MODEL, run_copy)
    sub = {"{tmp}": str(tmp_path), "{file}": str(tmp_path / "a_file"), "{run}": str(run_copy)}
    for key, value in sub.items():
        argv = [a.replace(key, value) for a in argv]
    assert says in one_error_line(run(name, *argv))
    assert not (tmp_path / "runs").exists()  # demo and train refused before a run folder
    assert sorted(p.name for p in run_copy.parent.iterdir()) == ["ppo_s0"]  # collect kept it
    assert (run_copy / "model.zip").is_file()


@pytest.mark.parametrize("name", CLIS)
def test_help_prints_and_imports_no_heavy_library(name):
    code = (f"import sys, wedge_env.training.{name} as m; sys.argv = ['x', '--help']\n"
            "try: m.cli()\nexcept SystemExit: pass\n"
            f"print('HEAVY', [n for n in {HEAVY!r} if n in sys.modules])")  # fmt: skip
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert "usage" in res.stdout and "HEAVY []" in res.stdout, res.stdout[-300:]


#: A user's package that registers a WedgeTurn variant (50 steps) under its own id.
MY_ENVS = """
import gymnasium as gym

base = gym.spec("WedgeTurn-v1")
gym.register("MyWedge-v0", entry_point=base.entry_point, kwargs=base.kwargs,
             vector_entry_point=base.vector_entry_point, max_episode_steps=50)
"""
TINY_PPO = """
MyWedge-v0:
  policy: MlpPolicy
  n_envs: 2
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  policy_kwargs: {net_arch: [8]}
"""


def test_gym_packages_register_the_env_of_train_evaluate_and_watch(tmp_path):
    """rl-zoo3's --gym-packages: a module imported before any env is made, so that an id it
    registers trains, evaluates and plays; without it the id is unknown (one line)."""
    (tmp_path / "my_envs.py").write_text(MY_ENVS)
    (tmp_path / "ppo.yml").write_text(TINY_PPO)
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "SDL_VIDEODRIVER": "dummy"}

    def cli(name, *argv):
        cmd = [sys.executable, "-m", f"wedge_env.training.{name}", *argv]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env,
                              cwd=tmp_path)  # fmt: skip

    train = ["--env-id", "MyWedge-v0", "--hyperparams", "ppo.yml", "--n-timesteps", "128",
             "--eval-freq", "0", "--no-tensorboard", "--no-progress-bar", "--out", "runs",
             "--name", "mine"]  # fmt: skip
    assert "MyWedge-v0" in one_error_line(cli("train", *train))
    res = cli("train", *train, "--gym-packages", "my_envs")
    assert res.returncode == 0, res.stderr
    evaluate = ["--policies", "textbook", "--episodes", "1", "--reps", "5", "--no-figures"]
    res = cli("evaluate", *evaluate, "--run", "runs/mine", "--gym-packages", "my_envs")
    assert res.returncode == 0, res.stderr
    rows = json.loads((tmp_path / "runs/evaluation/comparison.json").read_text())["policies"]
    assert (
        rows["mine"]["env_id"] == "MyWedge-v0" and rows["textbook"]["env_id"] == ENV_ID
    )  # evaluate's default
    res = cli("evaluate", *evaluate, "--env-id", "MyWedge-v0", "--gym-packages", "my_envs")
    assert res.returncode == 0, res.stderr
    rows = json.loads((tmp_path / "runs/evaluation/comparison.json").read_text())["policies"]
    assert rows["textbook"]["env_id"] == "MyWedge-v0"
    # the run's model is rebuilt on its env (no unpickling), so the unregistered id fails there
    assert "Environment `MyWedge` doesn't exist" in one_error_line(
        cli("watch", "runs/mine", "--record", "v")
    )
    res = cli("watch", "runs/mine", "--record", "v", "--gym-packages", "my_envs")
    assert res.returncode == 0 and "in 50 steps" in res.stdout, res.stderr


def test_a_builtin_name_never_resolves_to_a_folder(tmp_path):
    """``watch textbook`` beside a folder textbook/ that holds a (broken) run is the built-in;
    ``./textbook`` is the folder."""
    (tmp_path / "textbook").mkdir()
    (tmp_path / "textbook" / "config.yaml").write_text("not: a run\n")
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy"}
    cmd = [sys.executable, "-m", "wedge_env.training.watch", "--record", "v", "--max-steps", "5"]
    res = subprocess.run([*cmd, "textbook"], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path, env=env)  # fmt: skip
    assert res.returncode == 0 and "in 5 steps" in res.stdout, res.stderr
    assert (tmp_path / "v" / "textbook-episode-0.gif").is_file()
    res = subprocess.run([*cmd, "./textbook"], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path, env=env)  # fmt: skip
    assert "./textbook: " in one_error_line(res)


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize(("tty", "enabled", "shows"), [(True, True, True), (False, True, False),
                                                        (True, False, False)])  # fmt: skip
def test_progress_bars_show_only_on_a_terminal_and_when_asked(tty, enabled, shows, monkeypatch):
    err = Terminal() if tty else io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    assert list(progress(range(3), enabled=enabled, desc="work")) == [0, 1, 2]
    with progress(total=2, enabled=enabled, desc="steps") as bar:
        bar.update()
        bar.update()
    assert ("work" in err.getvalue() and "2/2" in err.getvalue()) is shows
    assert bool(err.getvalue()) is shows
