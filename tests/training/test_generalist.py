"""The generalist report (training/generalist.py): per-cell means, the probability of beating
the fitted textbook, the summary, the figures, and the control summary, on a grid comparison
of short episodes."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from wedge_env import grid
from wedge_env.training import evaluate, generalist

SHORT = {"max_episode_steps": 60}


@pytest.fixture(scope="module")
def doc(tmp_path_factory):
    out = tmp_path_factory.mktemp("grid")
    args = evaluate.Args(policies=("fitted", "straight", "textbook"), grid=True, reps=50,
                         env_id=grid.DISTRIBUTION_ID, env_kwargs=json.dumps(SHORT),
                         figures=False, progress=False, out=out)  # fmt: skip
    return evaluate.main(args)


def with_scores(doc, name, scores):
    doc = copy.deepcopy(doc)
    doc["policies"][name]["scores"] = list(map(float, scores))
    return doc


def test_cell_means_average_each_cell_over_seeds_and_the_third_quantity(doc):
    slopes = np.array([e["slope_deg"] for e in doc["grid"]])
    lengths = np.array([e["target_turn_length"] for e in doc["grid"]])
    d = with_scores(doc, "textbook", slopes * 10 + lengths)
    a, b, m = generalist.cell_means(d, "textbook", "slope_deg", "target_turn_length")
    assert a == list(grid.LEVELS["slope_deg"]) and b == list(grid.LEVELS["target_turn_length"])
    np.testing.assert_allclose(m, np.add.outer(np.array(a) * 10, b))
    a, b, m = generalist.cell_means(d, "textbook", "slope_deg", "speed_level")
    assert b == [0, 1, 2]  # lowest, middle, highest V* at each (slope, L*)
    np.testing.assert_allclose(m, np.repeat((np.array(a) * 10 + 4.5)[:, None], 3, axis=1))


def test_p_beat_fitted_counts_wins_and_half_ties():
    scores = np.array([[2.0, 1.0, 0.0, 0.5]])
    p, lo, hi = generalist.p_beat_fitted(scores)
    assert p == pytest.approx(0.375)
    assert 0 <= lo <= p <= hi <= 1 and lo < hi
    assert generalist.p_beat_fitted(np.ones((3, 5))) == [0.5, 0.5, 0.5]


def test_the_summary_names_the_worst_cell_and_counts_cells_at_the_goal(doc):
    n = len(doc["grid"])
    scores = np.full(n, 1.0)
    scores[[k for k, e in enumerate(doc["grid"]) if e["task"] == grid.PAPER_TASK.name]] = 0.3
    d = with_scores(doc, "textbook", scores)
    s = generalist.summary_rows(d)["textbook"]
    assert s["worst_cell"] == [grid.PAPER_TASK.name, pytest.approx(0.3)]
    assert (s["cells_at_goal"], s["cells"]) == (len(grid.GRID) - 1, len(grid.GRID))
    assert generalist.summary_rows(doc)["fitted"]["cells_at_goal"] == len(grid.GRID)
    assert "**" not in generalist.summary_table(generalist.summary_rows(doc))


def test_main_writes_the_report_and_figures(doc, tmp_path):
    (tmp_path / "comparison.json").write_text(json.dumps(doc))
    written = generalist.main(generalist.Args(results=tmp_path, controls=False))
    assert {p.name for p in written} == {"heatmaps.png", "aggregate.png", "report.json",
                                         "report.md"}  # fmt: skip
    text = (tmp_path / "report.md").read_text()
    assert "| fitted | 1 [1, 1] | 0.5 [0.5, 0.5]" in text
    assert "paper task" not in text  # no paper_v2/ or paper_v1/ comparison here


def test_main_refuses_a_comparison_without_the_grid(tmp_path):
    (tmp_path / "comparison.json").write_text(json.dumps({"policies": {}}))
    with pytest.raises(generalist.UserError, match="no grid comparison"):
        generalist.main(generalist.Args(results=tmp_path, controls=False))


def test_the_control_summary_reads_the_fitted_textbooks_load_and_wedge():
    policies = generalist.control_policies({"policies": {}, "which": "final"})
    assert list(policies) == ["fitted"]
    episodes = generalist.control_episodes(policies["fitted"][0], (1000,))
    tasks = generalist.control_tasks()
    assert [e["task"] for e in episodes] == list(tasks)
    assert {t.slope_deg for t in tasks} == set(generalist.CONTROL_SLOPES) and len(tasks) == 9
    s = generalist.control_summary(episodes)
    assert s["outside_load"] == pytest.approx(0.8, abs=0.01)  # A0 of Eqs. 33-34
    wedge = np.concatenate([e["gamma_right"] - e["gamma_left"] for e in episodes])
    assert s["wedge_deg"] == pytest.approx(np.degrees(np.nanmean(wedge)))
    assert s["kappa"] == pytest.approx(s["edge_sum_deg"] / s["wedge_deg"])
    # The fitted textbook is mirror-symmetric, and Eqs. 22-34 flatten the inside edge at the
    # fall line (Psi -> 0), so the outside ski makes the whole cut there.
    assert s["outside_load_left_turns"] == pytest.approx(s["outside_load_right_turns"], abs=0.02)
    assert s["outside_cut_share"] == pytest.approx(1.0, abs=0.02)


def _fall_line_episode(load_left, psi_left, psi_right, direction):
    n = len(load_left)
    return {"gamma_left": np.full(n, -0.3), "gamma_right": np.full(n, 0.3),
            "psi_left": np.asarray(psi_left), "psi_right": np.asarray(psi_right),
            "load_left": np.asarray(load_left), "beta_seen": np.zeros(n),
            "direction_seen": np.asarray(direction, float)}  # fmt: skip


def test_the_cut_share_sees_through_load_on_a_flat_ski():
    # Left turns (outside: right ski) with 0.8 of the load outside; right turns (outside: left
    # ski) with 0.7 of the load on the flat inside ski: the load split differs, the cut does not.
    psi20 = np.radians(20.0)
    left = _fall_line_episode([0.2, 0.2], [0.0, 0.0], [psi20, psi20], [1, 1])
    right = _fall_line_episode([0.3, 0.3], [psi20, psi20], [0.0, 0.0], [-1, -1])
    s = generalist.control_summary([left, right])
    assert s["outside_load_left_turns"] == pytest.approx(0.8)
    assert s["outside_load_right_turns"] == pytest.approx(0.3)
    assert s["outside_load"] == pytest.approx(0.55)
    assert s["outside_cut_share"] == pytest.approx(1.0)
    # An edged inside ski takes its part of the cut: equal edges, 0.75 of the load outside.
    both = _fall_line_episode([0.25], [psi20], [psi20], [1])
    assert generalist.control_summary([both])["outside_cut_share"] == pytest.approx(0.75)
    # No cut at all (both skis flat): no share, and no warning.
    flat = _fall_line_episode([0.5], [0.0], [0.0], [1])
    assert np.isnan(generalist.control_summary([flat])["outside_cut_share"])
