"""Tests of the comparison (`training.evaluate`), its figures, the collect helper and the demo.

Everything is small: 2-episode evaluations of 300 steps, PPO models of a few hundred steps
with 16-unit nets, so the file runs in well under a minute.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
import yaml
from test_train import TINY

from training import collect, demo
from training import evaluate as ev
from training.config import TrainArgs
from training.train import load_model, train
from wedge_env.task import REWARD_COMPONENTS

SHORT = ev.EvalConfig(episodes=2, max_steps=300)
TINY_PPO = TINY["ppo"]  # the tiny PPO entry of the training tests
ENTRY_KEYS = {
    "return_mean",
    "return_std",
    "return_ci95",
    "episodes",
    "components",
    "turns_mean",
    "beta_extreme_abs_mean_deg",
    "beta_extreme_error_deg",
    "asymmetry_deg",
    "speed_rmse",
    "terminations",
}


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("hp") / "ppo.yml"
    path.write_text(yaml.safe_dump({"WedgeTurn-v0": TINY_PPO}))
    return path


def _tiny_run(log_dir: Path, file: Path, **env_kwargs: object):
    args = TrainArgs(
        algo="ppo",
        hyperparams_file=file,
        env_kwargs={"max_episode_steps": 100, **env_kwargs},
        eval_freq=128,
        eval_episodes=1,
        log_dir=log_dir,
        progress_bar=False,
        tensorboard=False,
    )
    return train(args)


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory: pytest.TempPathFactory, tiny_file: Path):
    """A tiny physical-mode PPO run with VecNormalize, best model and evaluations.npz."""
    return _tiny_run(tmp_path_factory.mktemp("runs"), tiny_file)


@pytest.fixture(scope="module")
def builtin_comparison() -> ev.Comparison:
    specs = [ev.PolicySpec(name) for name in ev.BUILTIN_POLICIES]
    return ev.evaluate(specs, SHORT, command="test", log=None)


def test_json_shape(builtin_comparison: ev.Comparison) -> None:
    doc = builtin_comparison.document
    assert set(doc) >= {"policies", "seeds", "env_kwargs", "command"}
    assert doc["seeds"] == [ev.DEFAULT_SEED0, ev.DEFAULT_SEED0 + 1]
    assert list(doc["policies"]) == list(ev.BUILTIN_POLICIES)
    for name, entry in doc["policies"].items():
        assert ENTRY_KEYS <= set(entry), name
        assert entry["episodes"] == 2
        assert set(entry["components"]) == set(REWARD_COMPONENTS)
        lo, hi = entry["return_ci95"]
        assert lo <= entry["return_mean"] <= hi
        assert sum(entry["terminations"].values()) == 2
        # The env's reward is the sum of its components, episode by episode.
        total = sum(entry["components"][c]["mean"] for c in REWARD_COMPONENTS)
        assert total == pytest.approx(entry["return_mean"], rel=1e-4, abs=1e-4)
    json.dumps(doc, allow_nan=False)  # strict JSON: no NaN


def test_textbook_far_above_straight_wedge_and_random(builtin_comparison) -> None:
    pols = builtin_comparison.document["policies"]
    textbook = pols["textbook"]
    assert textbook["return_mean"] > 2.0 * pols["straight_wedge"]["return_mean"]
    assert textbook["return_mean"] > pols["random"]["return_mean"] + 20.0
    # The paper's control links symmetric turns at the target amplitude (40°).
    assert textbook["turns_mean"] >= 3
    assert abs(textbook["beta_extreme_error_deg"]) < 0.5
    assert abs(textbook["asymmetry_deg"]) < 0.5
    assert textbook["terminations"] == {"truncated": 2}
    assert pols["straight_wedge"]["turns_mean"] == 0
    assert pols["straight_wedge"]["beta_extreme_abs_mean_deg"] is None
    # Random actions survive 300 steps (the balance limit releases the edges) but their
    # jerkiness costs more than the little speed reward they collect.
    assert pols["random"]["terminations"] == {"truncated": 2}
    assert pols["random"]["return_mean"] < 0.0
    # Textbook at the fall line: A0 = 0.8 of the load on the outside ski (Eq. 32).
    assert textbook["fall_line"]["outside_load"] == pytest.approx(0.8, abs=0.03)


def test_same_seeds_same_numbers(builtin_comparison) -> None:
    again = ev.evaluate([ev.PolicySpec("textbook")], SHORT, command="test", log=None)
    assert (
        again.document["policies"]["textbook"]
        == builtin_comparison.document["policies"]["textbook"]
    )
    other = ev.EvalConfig(episodes=2, max_steps=300, seed0=7)
    moved = ev.evaluate([ev.PolicySpec("textbook")], other, command="test", log=None)
    assert moved.document["policies"]["textbook"]["return_mean"] != pytest.approx(
        again.document["policies"]["textbook"]["return_mean"], abs=1e-9
    )


def test_statistics() -> None:
    mean, std, (lo, hi) = ev.mean_std_ci([1.0, 2.0, 3.0])
    assert (mean, std) == (2.0, 1.0)
    half = 4.302652729911275 / math.sqrt(3)  # t_{0.975, 2}
    assert (lo, hi) == pytest.approx((2.0 - half, 2.0 + half))
    assert math.isnan(ev.mean_std_ci([5.0])[1])


def test_tiny_ppo_loads_with_vecnormalize_and_evaluates(ppo_run, tmp_path) -> None:
    spec = ev.PolicySpec("ppo_tiny", ppo_run.best_model_path)
    policy = ev.load_policy(spec, SHORT)
    assert policy.meta["vecnormalize"].endswith("best_vecnormalize.pkl")
    model, vec_normalize = load_model(ppo_run.best_model_path)
    assert vec_normalize is not None and not vec_normalize.training
    obs = np.random.default_rng(0).normal(size=(4, 9)).astype(np.float32)
    expected = model.predict(vec_normalize.normalize_obs(obs), deterministic=True)[0]
    np.testing.assert_array_equal(policy.act(obs), expected)
    result = ev.evaluate([ev.PolicySpec("textbook"), spec], SHORT, command="t", log=None)
    entry = result.document["policies"]["ppo_tiny"]
    assert entry["kind"] == "sb3" and entry["algo"] == "ppo" and entry["episodes"] == 2


def test_figures_are_written(ppo_run, builtin_comparison, tmp_path) -> None:
    specs = [ev.PolicySpec("textbook"), ev.PolicySpec("ppo_s0", ppo_run.best_model_path)]
    comparison = ev.evaluate(specs, SHORT, command="t", log=None)
    comparison.training_curves = ev.curves_for(specs, [ppo_run.run_dir])
    assert list(comparison.training_curves) == ["ppo"]
    written = ev.write_comparison(comparison, tmp_path, log=None)
    names = {p.name for p in written}
    assert {"comparison.json", "comparison.md", "control_functions.png", "trajectories.png",
            "kinematics.png", "training_curves.png"} <= names  # fmt: skip
    for path in written:
        if path.suffix == ".png":
            assert path.stat().st_size > 20_000, path
            image = mpimg.imread(path)
            assert image.shape[0] > 300 and image.shape[1] > 600
            assert image[..., :3].std() > 0.05, f"{path} looks blank"
    text = (tmp_path / "comparison.md").read_text()
    assert "ppo_s0** (vs textbook)" in text and "figures/control_functions.png" in text
    assert not list(tmp_path.glob(".*.tmp")) and not list(tmp_path.glob("figures/.*"))


def test_collect_and_seed_aggregate(ppo_run, tmp_path) -> None:
    models = tmp_path / "models"
    first = collect.collect_run(ppo_run.run_dir, models)
    assert first.name == "ppo_s0"
    assert {p.name for p in first.iterdir()} == {
        "model.zip",
        "vecnormalize.pkl",
        "config.yaml",
        "evaluations.npz",
        "collected.json",
    }
    assert json.loads((first / "collected.json").read_text())["model"] == "best_model.zip"
    collect.collect_run(ppo_run.run_dir, models)  # replaced in place
    collect.collect_run(ppo_run.run_dir, models, name="ppo_s1")
    assert sorted(p.name for p in models.iterdir()) == ["ppo_s0", "ppo_s1"]
    specs = ev.discover_models(models)
    result = ev.evaluate(specs, SHORT, command="t", log=None)
    pols = result.document["policies"]
    assert list(pols) == ["ppo_s0", "ppo_s1", "ppo (2 seeds)"]
    agg = pols["ppo (2 seeds)"]
    assert agg["members"] == ["ppo_s0", "ppo_s1"] and agg["episodes"] == 4
    assert agg["return_mean"] == pytest.approx(pols["ppo_s0"]["return_mean"])
    assert ev.training_curve_sources(specs) == {
        "ppo": [models / "ppo_s0" / "evaluations.npz", models / "ppo_s1" / "evaluations.npz"]
    }


def _cli_error(capsys, tmp_path: Path, *argv: str) -> str:
    out = tmp_path / "out"
    rc = ev.main(["--results-dir", str(out), "--episodes", "1", "--max-steps", "20", *argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("wedge-evaluate: error: ")
    assert not out.exists()  # nothing written on bad input
    return err


def test_cli_unknown_policy(capsys, tmp_path) -> None:
    err = _cli_error(capsys, tmp_path, "--policies", "textbook", "nonsense")
    assert "unknown policy 'nonsense'" in err and "textbook" in err


def test_cli_missing_model(capsys, tmp_path) -> None:
    missing = tmp_path / "nope.zip"
    err = _cli_error(capsys, tmp_path, "--model", f"x={missing}")
    assert str(missing) in err and "not found" in err


def test_cli_corrupt_model(capsys, tmp_path) -> None:
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip at all")
    err = _cli_error(capsys, tmp_path, "--model", f"x={bad}")
    assert str(bad) in err and "corrupt" in err


def test_cli_corrupt_vecnormalize(capsys, tmp_path, ppo_run) -> None:
    run = tmp_path / "run"
    shutil.copytree(ppo_run.run_dir, run)
    (run / "best_vecnormalize.pkl").write_bytes(b"garbage")
    err = _cli_error(capsys, tmp_path, "--model", f"x={run / 'best_model.zip'}")
    assert "best_vecnormalize.pkl" in err and "corrupt" in err


def test_cli_model_for_another_action_space(capsys, tmp_path, tiny_file) -> None:
    run = _tiny_run(tmp_path / "runs", tiny_file, action_mode="paper")
    err = _cli_error(capsys, tmp_path, "--model", f"paper={run.model_path}")
    # Paper mode changes the action space (3 vs 5) and the β-rate bound of the observation.
    assert str(run.model_path) in err and "the model was trained for another" in err


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [("slope_deg=80", "slope"), ("no_such_kwarg=1", "no_such_kwarg"), ("dt=[", "literal")],
)
def test_cli_bad_env_kwargs(capsys, tmp_path, kwargs, needle) -> None:
    err = _cli_error(capsys, tmp_path, "--env-kwargs", kwargs)
    assert "--env-kwargs" in err and needle in err


def test_cli_writes_table(capsys, tmp_path) -> None:
    rc = ev.main(
        ["--policies", "textbook", "neutral", "--episodes", "2", "--max-steps", "50",
         "--results-dir", str(tmp_path), "--no-figures", "--no-models-dir"]
    )  # fmt: skip
    assert rc == 0
    out = capsys.readouterr().out
    assert "| textbook | 2 |" in out
    doc = json.loads((tmp_path / "comparison.json").read_text())
    assert doc["command"].startswith("python -m training.evaluate --policies textbook neutral")
    assert "Generated by `python -m training.evaluate" in (tmp_path / "comparison.md").read_text()


def test_demo_end_to_end(capsys, tmp_path, tiny_file) -> None:
    results = tmp_path / "results"
    rc = demo.main(
        ["-n", "256", "--hyperparams", str(tiny_file), "--eval-freq", "128",
         "--eval-episodes", "1", "--episodes", "2", "--max-steps", "100",
         "--results-dir", str(results), "--log-dir", str(tmp_path / "runs"),
         "--no-models-dir", "--no-progress-bar"]
    )  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0, out
    doc = json.loads((results / "comparison.json").read_text())
    assert {"textbook", "straight_wedge", "neutral", "random", "ppo_demo"} == set(doc["policies"])
    # The demo evaluates the best model of its periodic evaluations (at 128 or 256 steps).
    assert doc["policies"]["ppo_demo"]["path"].endswith("best_model.zip")
    assert doc["policies"]["ppo_demo"]["num_timesteps"] in (128, 256)
    for name in ("control_functions", "trajectories", "kinematics", "training_curves"):
        assert (results / "figures" / f"{name}.png").stat().st_size > 20_000
    assert "ppo_demo" in out and "the textbook: mean return" in out and "elapsed" in out
