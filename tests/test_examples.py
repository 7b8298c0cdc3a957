"""Every script in examples/ runs, at a budget of seconds (its flags for fewer steps and
episodes), from a folder outside the checkout; a new example without a way to run fails.
The README's own controller, scored on full episodes, beats the paper's textbook."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("rliable")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TINY = ["--episodes", "2", "--max-episode-steps", "60"]
#: example -> the arguments that shrink it to seconds
HOW = {
    "own_controller.py": TINY,
    "sb3_ppo.py": ["--n-timesteps", "2048", *TINY],
    "cleanrl_ppo.py": ["--total-timesteps", "2048", "--num-envs", "4", "--num-steps", "64", *TINY],
}
HELPERS = {"score.py"}  # imported by the examples, not run
#: the examples that need the [jax] extra, and their arguments for seconds of running
JAX = {"jax_rollout.py": ["--num-envs", "4", "--steps", "50"]}


def test_every_example_has_a_way_to_run() -> None:
    assert {p.name for p in EXAMPLES.glob("*.py")} == set(HOW) | HELPERS | set(JAX)


@pytest.mark.parametrize("name", sorted(HOW))
def test_example_runs(name: str, tmp_path: Path) -> None:
    script = EXAMPLES / name
    header = script.read_text().split('"""')[1]
    assert "python examples/" + name in header and ("min" in header or " s " in header)
    res = subprocess.run([sys.executable, str(script), *HOW[name]], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    assert "2 episodes (seeds 1000..1001)" in res.stdout and "textbook  IQM" in res.stdout
    assert list(tmp_path.iterdir()) == []  # writes nothing where it runs


@pytest.mark.parametrize("name", sorted(JAX))
def test_jax_example_runs(name: str, tmp_path: Path) -> None:
    pytest.importorskip("jax", reason="the [jax] extra")
    pytest.importorskip("gymnax", reason="the [jax] extra")
    script = EXAMPLES / name
    assert "python examples/" + name in script.read_text().split('"""')[1]
    res = subprocess.run([sys.executable, str(script), *JAX[name]], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    assert "WedgeTurn-v1 (JAX" in res.stdout and "4 envs x 50 steps under jit + vmap" in res.stdout
    assert "env-steps/s" in res.stdout and list(tmp_path.iterdir()) == []


def test_the_readme_controller_beats_the_paper_textbook(monkeypatch) -> None:
    monkeypatch.syspath_prepend(str(EXAMPLES))  # as when the script runs: score.py beside it
    spec = importlib.util.spec_from_file_location("own_controller", EXAMPLES / "own_controller.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result = module.main(episodes=3)
    assert result["iqm"][0] > result["references"]["textbook"]["iqm"][0]
    # WedgeTurn-v2 counts each ski's own yaw: the rule's instant attack switches at each
    # turn end leave about 7 % of its steps outside validity (v1's path measure: ≥ 99 %).
    assert result["row"]["valid_share"] > 0.9 and result["row"]["turns_mean"] > 10
