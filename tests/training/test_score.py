"""Score any controller: ``wedge-evaluate --policy MODULE:ATTR`` and ``evaluate.score``, with a
user-defined class and a plain function, on short episodes (100 steps, few resamples)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from wedge_env.training import evaluate
from wedge_env.training.cli import UserError

SHORT = {"max_episode_steps": 100}
#: A user's module: a class built from the env (the textbook inside), a class of no arguments
#: acting on one observation at a time, and a plain function obs -> action.
MODULE = """
import numpy as np
from wedge_env.agents import TextbookPolicy

class Mine:
    def __init__(self, env):
        self.inner = TextbookPolicy(env.unwrapped.params, beta_m_deg=None)  # the built-in

    def predict(self, obs):  # the action only, no state
        return self.inner.predict(obs)[0]

class OneAtATime:
    calls = 0

    def predict(self, obs, state=None):
        assert np.ndim(obs) == 1, "one observation at a time"
        OneAtATime.calls += 1
        return np.full(5, 0.5, dtype=np.float32), state

def brake(obs):
    assert np.ndim(obs) == 1
    return np.array([0.0, 1.0, 1.0, 1.0, 1.0], dtype=np.float32)

wrong_shape = lambda obs: np.zeros(3)
"""


@pytest.fixture
def user_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    (tmp_path / "my_controllers.py").write_text(textwrap.dedent(MODULE))
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("my_controllers", None)
    return str(tmp_path)


def test_the_cli_scores_a_class_and_a_function_beside_the_textbook(user_module, tmp_path):
    out = tmp_path / "eval"
    argv = [str(Path(sys.executable).with_name("wedge-evaluate")), "--policies", "textbook",
            "--policy", "my_controllers:Mine", "--policy", "stop=my_controllers:brake",
            "--episodes", "2", "--reps", "20", "--no-figures", "--out", str(out),
            "--env-kwargs", json.dumps(SHORT)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": user_module}
    res = subprocess.run(argv, capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr
    rows = json.loads((out / "comparison.json").read_text())["policies"]
    assert list(rows) == ["textbook", "Mine", "stop"]
    assert rows["Mine"]["returns"] == rows["textbook"]["returns"]  # the textbook inside
    assert rows["stop"]["returns"] != rows["textbook"]["returns"]
    assert rows["stop"]["kind"] == "custom" and rows["stop"]["path"] == "my_controllers:brake"
    assert "my_controllers:Mine" in (out / "comparison.md").read_text()
    summary = res.stdout[res.stdout.index("| policy | mean return | IQM [95 % CI] |") :]
    assert [line.split("|")[1].strip() for line in summary.strip().splitlines()[2:]] == list(rows)


def test_score_a_class_and_a_function_from_python(user_module):
    import my_controllers

    mine = evaluate.score(my_controllers.Mine, episodes=2, env_kwargs=SHORT, reps=20)
    stop = evaluate.score(my_controllers.brake, episodes=2, env_kwargs=SHORT, reps=20)
    text = evaluate.score("my_controllers:OneAtATime", episodes=2, env_kwargs=SHORT, reps=20)
    assert mine["seeds"] == stop["seeds"] == [1000, 1001]  # the committed comparison's seeds
    textbook = mine["references"]["textbook"]
    assert mine["returns"] == mine["row"]["returns"] and len(mine["returns"]) == 2
    assert mine["iqm"] == textbook["iqm"]  # the textbook inside
    assert mine["score_iqm"] == textbook["score_iqm"]
    assert stop["name"] == "brake" and text["name"] == "OneAtATime"
    assert stop["references"] == mine["references"]  # the same episodes for every policy
    assert stop["iqm"][1] <= stop["iqm"][0] <= stop["iqm"][2]
    # The default task is v2: normalized is the IQM of the per-episode score (0 straight
    # wedge, 1 fitted textbook); tests/training/test_grid_score.py covers v1's definition.
    assert mine["references"]["fitted"]["score_iqm"][0] == pytest.approx(1.0)
    assert stop["normalized"] == stop["score_iqm"][0] and len(stop["scores"]) == 2
    assert 0.0 <= stop["p_improvement"][0] <= 1.0
    assert my_controllers.OneAtATime.calls > 2  # one row at a time (it asserts so)


def test_a_batched_predict_gets_the_whole_batch_once_per_step():
    seen = []

    class Batched:
        def predict(self, obs, episode_start=None, deterministic=False):
            seen.append((np.shape(obs), deterministic))
            return np.zeros((len(obs), 5), dtype=np.float32), None

    evaluate.score(Batched(), episodes=3, env_kwargs=SHORT, reps=20)
    width = seen[0][0][1]
    assert seen[0] == ((1, width), True)  # the dry step, before any rollout
    assert seen[1:] == [((3, width), True)] * 100  # deterministic, one call per step


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("my_controllers", "give MODULE:ATTR or NAME=MODULE:ATTR"),
        ("my_controllers:nothing", "AttributeError"),
        ("no_such_module_here:x", "ModuleNotFoundError"),
        ("my_controllers:wrong_shape", "cannot act"),
    ],
)
def test_a_bad_policy_is_one_line_with_exit_2(user_module, text, message, tmp_path, capsys):
    argv = ["--policies", "textbook", "--policy", text, "--episodes", "1", "--out",
            str(tmp_path / "e"), "--no-figures"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": user_module}
    res = subprocess.run([sys.executable, "-m", "wedge_env.training.evaluate", *argv],
                         capture_output=True, text=True, timeout=300, env=env)  # fmt: skip
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert res.stderr.startswith("python -m wedge_env.training.evaluate: error: ")
    assert message in res.stderr
    with pytest.raises(UserError, match=message):
        evaluate.score(text, episodes=1, env_kwargs=SHORT, reps=20)


def test_a_range_obs_row_is_scored_against_the_built_in_rows_references(monkeypatch):
    """range_obs changes only what a policy observes: its row's 0 and 1 are the built-in
    straight and fitted rows' own episodes (v2's exact observation), not a new rollout."""
    monkeypatch.setattr(evaluate, "rollout", lambda *a, **k: pytest.fail("rolled out"))
    mine = evaluate.Policy("mine", "custom", None, "WedgeTurn-v2", {"range_obs": True})
    refs = [evaluate.Policy(n, "builtin", None, "WedgeTurn-v2", {}) for n in ("straight", "fitted")]
    episodes = {"straight": [{"return": 30.0}], "fitted": [{"return": 110.0}]}
    out = evaluate.reference_returns(mine, [mine, *refs], episodes, ([0], None))
    assert out["straight"].tolist() == [30.0] and out["fitted"].tolist() == [110.0]
    assert evaluate.reference_kwargs({"range_obs": True, "dt": 0.04}) == {"dt": 0.04}
