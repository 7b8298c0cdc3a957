"""The normalised score (training/evaluate.py): per episode 0 for the straight wedge and 1 for
the fitted textbook on the same task and seed, aggregated with rliable, over the fixed
evaluation grid (wedge_env/grid.py) on short episodes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wedge_env import grid
from wedge_env.task import TASK_VERSIONS
from wedge_env.training import evaluate

VERSION = grid.GRID_VERSION if grid.GRID_VERSION in TASK_VERSIONS else TASK_VERSIONS[-1]
SHORT = {"max_episode_steps": 60, "task_version": VERSION}


@pytest.fixture(scope="module")
def doc(tmp_path_factory):
    out = tmp_path_factory.mktemp("grid")
    args = evaluate.Args(policies=("fitted", "straight", "textbook"), grid=True, reps=50,
                         env_id=f"WedgeTurn-{VERSION}", env_kwargs=json.dumps(SHORT),
                         figures=False, progress=False, out=out)  # fmt: skip
    return evaluate.main(args), out


def test_the_grid_runs_every_task_and_seed_once(doc):
    doc, _ = doc
    episodes = grid.grid_episodes()
    assert len(doc["grid"]) == len(episodes) == len(doc["seeds"])
    assert [(e["task"], e["seed"]) for e in doc["grid"]] == [(t.name, s) for t, s in episodes]


def test_the_references_score_zero_and_one_on_every_episode(doc):
    doc, out = doc
    rows = doc["policies"]
    np.testing.assert_allclose(rows["fitted"]["scores"], 1.0)
    np.testing.assert_allclose(rows["straight"]["scores"], 0.0, atol=1e-12)
    fitted, straight = np.array(rows["fitted"]["returns"]), np.array(rows["straight"]["returns"])
    textbook = np.array(rows["textbook"]["returns"])
    expected = (textbook - straight) / (fitted - straight)
    # The document's returns are rounded to 6 significant digits (report.rounded), its scores
    # come from the unrounded ones: where the references' returns are close, that rounding
    # moves the recomputed score by up to its propagated bound (1 short grid episode in 81: 2 %).
    ulp = [0.5 * 10.0 ** (np.floor(np.log10(np.abs(r) + 1e-300)) - 5) for r in
           (textbook, straight, fitted)]  # fmt: skip
    gap = np.abs(fitted - straight)
    bound = (ulp[0] + ulp[1] + np.abs(expected) * (ulp[2] + ulp[1])) / (gap - ulp[1] - ulp[2])
    actual = np.array(rows["textbook"]["scores"])
    assert (np.abs(actual - expected) <= 1e-3 * np.abs(expected) + 1e-4 + bound).all(), (
        np.abs(actual - expected) - bound
    )
    low, high = np.percentile(expected, [25, 75])
    point, ci_low, ci_high = rows["textbook"]["score_iqm"]
    assert low <= point <= high and ci_low <= point <= ci_high
    assert "score IQM [95 % CI]" in (out / "comparison.md").read_text()
    shown = f"The evaluation grid (wedge_env.grid): {len(grid.GRID)} tasks"
    assert shown in (out / "comparison.md").read_text()


@pytest.mark.parametrize("version", sorted({"v1", VERSION}))
def test_score_normalises_per_episode_from_v2_on(version):
    """``normalized``: on v2 the IQM of the per-episode scores, on v1 still (IQM − random)/
    (textbook − random) (the textbook itself scores 1 there)."""
    from wedge_env.agents import TextbookPolicy

    class Mine:
        def __init__(self, env):
            self.inner = TextbookPolicy(env.unwrapped.params, beta_m_deg=None)

        def predict(self, obs):
            return self.inner.predict(obs)[0]

    kwargs = {"max_episode_steps": 60, "task_version": version}
    result = evaluate.score(Mine, episodes=3, env_kwargs=kwargs, reps=20)
    assert len(result["scores"]) == 3 and result["score_iqm"][0] == result["row"]["score_iqm"][0]
    if version in evaluate.EPISODE_SCORE_VERSIONS:
        assert result["normalized"] == result["score_iqm"][0]
    else:
        assert result["normalized"] == 1.0
        assert result["score_iqm"][0] != pytest.approx(1.0)
