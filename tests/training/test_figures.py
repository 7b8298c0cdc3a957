"""The result figures: one series per group with unique colours, the reference lines on the
return axes, and the figures command over committed result files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from wedge_env.training import figures
from wedge_env.training.cli import UserError

RESULTS = Path(__file__).parents[2] / "results"
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def doc() -> dict:
    return json.loads((RESULTS / "comparison.json").read_text(encoding="utf-8"))


def test_no_two_series_share_a_colour_and_the_textbook_is_black():
    names = ["textbook", *(f"p{i}" for i in range(40))]
    palette = figures.colors(names)
    assert palette["textbook"] == "k" and "tab:gray" not in [str(c) for c in palette.values()]
    keys = [
        tuple(np.round(__import__("matplotlib").colors.to_rgba(c), 4)) for c in palette.values()
    ]
    assert len(set(keys)) == len(names)


def test_groups_collapse_to_one_series_that_names_its_seeds(doc):
    shown = figures.series(doc["policies"])
    names = [s.name for s in shown]
    assert names == [
        "textbook",
        "fitted",
        "straight",
        "random",
        "best:bang_bang",
        "best:free_textbook",
        "ppo (5 seeds)",
        "sac (5 seeds)",
    ]
    assert shown[-1].members == tuple(f"sac_s{i}" for i in range(5))
    assert len({str(s.color) for s in shown}) == len(shown)


def test_a_return_axis_carries_the_textbooks_mean_returns(doc):
    import matplotlib.pyplot as plt

    fig, axes = figures.new_figure()
    figures.returns_panel(axes[0, 0], doc)
    plt.close(fig)
    flat = {line.get_label(): line.get_ydata() for line in axes[0, 0].lines}
    for ref in ("textbook", "fitted"):
        mean = doc["policies"][ref]["return_mean"]
        assert list(flat[f"{ref} (mean {mean:.1f})"]) == [mean, mean]
    assert [t.get_text() for t in axes[0, 0].get_xticklabels()][-1] == "sac (5 seeds)"


def test_the_profile_starts_at_zero_unless_every_return_is_below_it():
    assert figures.profile_range(np.array([-90.0, 5.0, 110.0]))[[0, -1]].tolist() == [0.0, 110.0]
    assert figures.profile_range(np.array([-90.0, -5.0]))[0] == -90.0


def test_a_group_curve_is_the_mean_over_the_range_every_seed_covers():
    curves = [{"steps": [0, 10, 20], "returns": [0.0, 10.0, 20.0]},
              {"steps": [5, 15], "returns": [0.0, 10.0]}]  # fmt: skip
    grid, mean = figures.mean_curve(curves, "steps")
    assert grid[0] == 5 and grid[-1] == 15
    np.testing.assert_allclose(mean, ((grid) + (grid - 5)) / 2)


def test_a_group_is_shown_by_its_median_seed_and_sums_move_over_a_window():
    s = figures.Series("g (3 seeds)", ("a", "b", "c"), "k")
    eps = {m: [{"return": r}] for m, r in (("a", 5.0), ("b", 1.0), ("c", 3.0))}
    assert figures.representative(s, eps)[0] == "c"
    np.testing.assert_allclose(figures.moving_sum(np.arange(5.0), 2), [0, 1, 3, 5, 7])


def test_the_command_redraws_every_figure_from_the_committed_files(tmp_path, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    results = tmp_path / "results"
    (results / "randomised").mkdir(parents=True)
    shutil.copy(RESULTS / "comparison.json", results)
    shutil.copy(RESULTS / "randomised" / "comparison.json", results / "randomised")
    shutil.copytree(RESULTS / "tuning", results / "tuning", ignore=shutil.ignore_patterns("*.png"))
    written = figures.main(figures.Args(results=results, policies=("fitted", "exploit:carving")))
    names = {p.relative_to(results).as_posix() for p in written}
    expected = {f"figures/{n}.png" for n in ("returns", "aggregate", "training_curves",
                "generalisation", "randomised", "reward_components", "validity")}  # fmt: skip
    assert expected | {"tuning/history.png"} <= names
    assert all(p.read_bytes()[:8] == PNG for p in written)


def test_the_command_without_a_comparison_says_so_in_one_line(tmp_path):
    with pytest.raises(UserError, match=r"comparison\.json: no such file"):
        figures.main(figures.Args(results=tmp_path))
