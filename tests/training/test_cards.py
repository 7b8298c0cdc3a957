"""Model cards (training/cards.py): one per committed run, current with the committed
comparisons, and their two loading snippets run and reproduce the card's first episode."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from wedge_env.training import cards

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "results" / "models"


@pytest.fixture(scope="module")
def docs() -> dict:
    results = ROOT / "results"
    return {
        "default": cards.read_json(results / "comparison.json"),
        "randomised": cards.read_json(results / "randomised" / "comparison.json"),
        "generalist": cards.read_json(results / "generalist" / "comparison.json"),
    }


def test_every_committed_run_has_its_current_card(docs, monkeypatch):
    monkeypatch.chdir(ROOT)  # the cards name their folders relative to the checkout
    folders = sorted({p.parent for n in ("model.zip", "policy.npz") for p in MODELS.glob(f"*/{n}")})
    assert len(folders) == 30  # ppo/sac_s0..4 (v1), gen_ppo/gen_sac/gen_jppo/gen_jsac_s0..4
    for folder in folders:
        text = cards.card(folder.relative_to(ROOT), docs)
        assert (folder / cards.CARD).read_text(encoding="utf-8") == text, (
            f"{folder}/README.md is stale: run {cards.COMMAND}"
        )
        if folder.name.startswith("gen_"):  # a generalist: scored on the grid
            row = docs["generalist"]["policies"][folder.name]
            assert (
                f"| **{folder.name}** | {cards.ci(row['iqm'])} | {cards.ci(row['score_iqm'])}"
                in text
            )
            library = "rejax's" if (folder / "policy.npz").is_file() else "Stable-Baselines3"
            assert f"A generalist: one policy trained with {library}" in text
            assert ("PPO.load" in text or "SAC.load" in text) or library == "rejax's"
        else:
            row = docs["default"]["policies"][folder.name]
            assert f"| **{folder.name}** | {cards.fmt(row['return_mean'])} ± " in text


def test_a_run_missing_from_the_comparison_is_refused(docs, tmp_path):
    folder = tmp_path / "elsewhere"
    folder.mkdir()
    (folder / "config.yaml").write_text((MODELS / "ppo_s0" / "config.yaml").read_text())
    with pytest.raises(cards.UserError, match="not in the comparison"):
        cards.card(folder, docs)


def test_the_cards_loading_snippets_score_the_cards_first_episode(docs, monkeypatch):
    monkeypatch.chdir(ROOT)
    text = (MODELS / "ppo_s0" / cards.CARD).read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 2 and "load_run" in blocks[0] and "PPO.load" in blocks[1]
    first = docs["default"]["policies"]["ppo_s0"]["returns"][0]  # seed 1000, 3 decimals
    for code in blocks:
        scope: dict = {}
        exec(compile(code, "card", "exec"), scope)
        assert scope["episode_return"] == pytest.approx(first, abs=2e-3)
    assert first > 100  # the good path: a bare PPO.load without the statistics scores -7.3


def test_the_generalist_loads_with_plain_ppo_load_and_acts_as_load_run(monkeypatch):
    """gen_ppo_s0 takes its env's own observations (range_obs, no VecNormalize statistics):
    SB3's ``PPO.load`` alone, on the run's env, picks the same actions as ``load_run``
    (which would apply statistics, were there any)."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3 import PPO

    from wedge_env.agents import load_run

    monkeypatch.chdir(ROOT)
    run = MODELS / "gen_ppo_s0"
    policy = load_run(run)
    # vecnormalize.npz holds the reward statistics only: observations pass through unchanged
    assert not policy.obs_stats.norm_obs and policy.env_id == "WedgeTurnRandomized-v2"
    bare = PPO.load(run / "model.zip", device="cpu")
    assert policy.env_kwargs.get("range_obs") is True
    env = gym.make("WedgeTurnRandomized-v2", **policy.env_kwargs)
    obs, _ = env.reset(seed=1000)
    for _ in range(200):
        action = policy.predict(obs)[0]
        np.testing.assert_array_equal(action, bare.predict(obs, deterministic=True)[0])
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    text = (run / cards.CARD).read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 2 and "stats_from_npz(" not in blocks[1]
    returns = []
    for code in blocks:  # both snippets run the same episode
        scope: dict = {}
        exec(compile(code, "card", "exec"), scope)
        returns.append(scope["episode_return"])
    assert returns[0] == pytest.approx(returns[1], abs=2e-3)


def test_the_dummyvecenv_line_wraps_as_ruff_format_does():
    """One line, the list on its own line, or the call's arguments on their own line: each
    within 100 characters (the cards' snippets are checked by ruff format in CI)."""
    assert (
        cards.vec_line("WedgeTurn-v2", {})
        == 'venv = DummyVecEnv([lambda: gym.make("WedgeTurn-v2")])'
    )
    long = {"dt": 0.04, "n_substeps": 2, "max_episode_steps": 750, "range_obs": True}
    text = cards.vec_line("WedgeTurnRandomized-v2", long)
    assert text.splitlines()[2:4] == [
        "        lambda: gym.make(",
        " " * 12 + '"WedgeTurnRandomized-v2", '
        "dt=0.04, n_substeps=2, max_episode_steps=750, range_obs=True",
    ]
    assert all(len(line) <= 100 for line in text.splitlines())


def test_a_runs_best_folder_is_described_as_its_best_evaluation(tmp_path):
    """SB3 and jax_train write best/ beside the run's evaluations.npz, keeping a mean strictly
    above every earlier one (from -inf): the card names that evaluation's step and mean (the
    first of equal maxima; a NaN mean never), the rejax run folder's own card its final
    policy."""
    import numpy as np

    run = tmp_path / "run"
    (run / "best").mkdir(parents=True)
    results = np.array([[np.nan, 1.0], [5.0, 7.0], [6.0, 6.0], [2.0, 2.0]])
    np.savez(run / "evaluations.npz", timesteps=np.array([10, 20, 30, 40]), results=results)
    for library in ("rejax", "sb3"):
        config = {"library": library, "n_timesteps": 40}
        best = cards.kept(run / "best", config)
        assert best.startswith("the best of its run's 4 periodic evaluations (`best/`)")
        assert "at step 20, mean return 6 on 2 episodes" in best
    rejax = {"library": "rejax", "n_timesteps": 40}
    assert cards.kept(run, rejax).startswith("the final policy, at step 40: its last of 4")
    assert cards.best_evaluation([np.nan, np.nan]) is None
    assert cards.best_evaluation([np.nan, 3.0, 3.0, np.nan]) == 1
    # No evaluations beside it: as before.
    other = tmp_path / "other" / "best"
    other.mkdir(parents=True)
    assert "no periodic evaluation" in cards.kept(other, rejax)
