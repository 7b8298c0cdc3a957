"""Every CLI answers bad input with exit 2 and one line on stderr ("PROG: error: ..."; tyro's
boxed errors are folded by wedge_env.training.cli.parse_args), before any work; --help
prints the full help and imports none of the heavy libraries (its speed: the benchmark
command, not a test)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CLIS = ["train", "tune", "evaluate", "demo", "collect", "watch", "fit_map", "fidelity",
        "reproduce_paper", "benchmark"]  # fmt: skip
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
