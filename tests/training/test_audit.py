"""The audit's search machinery and the rule families, without a search (fast)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wedge_env.agents.families import (
    FAMILIES,
    BangBangPolicy,
    best_known,
    family_policy,
    load_best_known,
    task_key,
)
from wedge_env.task import TaskParams, obs_names
from wedge_env.training import audit


def _observations(n: int, seed: int = 0) -> np.ndarray:
    """Plausible v1 observations: speeds around V*, β within ±45°, both turn directions."""
    rng = np.random.default_rng(seed)
    p = TaskParams()
    obs = np.zeros((n, len(obs_names(p))))
    names = obs_names(p)
    beta = rng.uniform(-0.8, 0.8, n)
    speed = rng.uniform(2.0, 4.0, n)
    values = {"speed": speed, "speed_error": speed - 3.0, "sin_beta": np.sin(beta),
              "cos_beta": np.cos(beta), "beta_dot": rng.uniform(-1.0, 1.0, n),
              "turn_direction": rng.choice([-1.0, 1.0], n), "target_amplitude": p.target_amplitude,
              "slope": p.slope, "target_turn_length": 4.5}  # fmt: skip
    for k, v in values.items():
        obs[:, names.index(k)] = v
    return obs


def _start(family: str) -> dict[str, float]:
    return {k: r.start for k, r in FAMILIES[family].items()}


@pytest.mark.parametrize("family", list(FAMILIES))
def test_a_batch_of_parameter_rows_acts_as_each_row_alone(family):
    obs = _observations(6)
    rng = np.random.default_rng(1)
    rows = {k: rng.uniform(r.low, r.high, 6) for k, r in FAMILIES[family].items()}
    batched = family_policy(family, TaskParams(), **rows).predict(obs)[0]
    for i in range(6):
        single = family_policy(family, TaskParams(), **{k: v[i] for k, v in rows.items()})
        np.testing.assert_array_equal(batched[i], single.predict(obs[i])[0])


def test_a_family_names_a_wrong_parameter_set():
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['edge'\].*missing"):
        BangBangPolicy(TaskParams(), edge=1.0)
    two = _start("bang_bang") | {"wedge_deg": [20, 30]}
    policy = family_policy("bang_bang", TaskParams(), **two)
    with pytest.raises(ValueError, match="wedge_deg has 2 values for a batch of 3 rows"):
        policy.predict(_observations(3))
    with pytest.raises(ValueError, match="unknown family"):
        family_policy("hook", TaskParams())


def test_the_bang_bang_switches_a_margin_before_the_target_amplitude():
    p = TaskParams()
    obs = _observations(2)
    names = obs_names(p)
    beta = p.target_amplitude - math.radians(1.0)  # 1° short of β* in a left turn
    obs[:, names.index("sin_beta")] = math.sin(beta)
    obs[:, names.index("cos_beta")] = math.cos(beta)
    obs[:, names.index("beta_dot")], obs[:, names.index("turn_direction")] = 0.0, 1.0
    margins = np.array([0.5, 2.0])  # still in the left turn / already in the next (right) one
    action = family_policy("bang_bang", p, **(_start("bang_bang") | {"margin_deg": margins}))
    load_left = 0.5 * (action.predict(obs)[0][:, 0] + 1.0)
    assert load_left[0] < 0.5 < load_left[1]  # the outside ski: right, then left


def test_decode_maps_the_cube_centre_to_the_start_and_clips_to_the_range():
    start = _start("bang_bang")
    u = np.array([[0.5] * 7, [1.0] * 7, [0.0] * 7])
    values = audit.decode("bang_bang", start, u)
    for k, r in FAMILIES["bang_bang"].items():
        assert values[k][0] == pytest.approx(start[k])
        assert r.low <= values[k][2] <= values[k][1] <= r.high


def test_the_cma_es_search_improves_on_its_start():
    args = audit.Args(popsize=6, seed=0)
    search = audit._Search("bang_bang", audit.TASKS["paper"], args)
    target = np.linspace(0.2, 0.8, 7)
    first = search.ask(1)
    np.testing.assert_array_equal(first, 0.5)  # the enqueued start point
    search.tell(-np.sum((first - target) ** 2, axis=1))
    for _ in range(8):
        u = search.ask(args.popsize)
        assert u.shape == (6, 7) and np.all((u >= 0) & (u <= 1))
        search.tell(-np.sum((u - target) ** 2, axis=1))
    best = search.best()
    assert best["search_return"] > -np.sum((0.5 - target) ** 2)
    assert best["trials"] == 1 + 8 * 6


def test_the_geometry_share_counts_crossed_ski_tips():
    p = TaskParams()
    deg = math.radians
    info = {"speed": np.array([3.0, 3.0]), "gamma_left": np.array([-deg(15), -deg(15)]),
            "gamma_right": np.array([deg(15), deg(15)]), "psi_left": np.array([deg(10), deg(20)]),
            "psi_right": np.array([deg(10), deg(20)]), "valid": np.array([True, False]),
            "turn_direction": np.array([1.0, -1.0]), "load_left": np.array([0.3, 0.3]),
            "load_right": np.array([0.7, 0.7]), "beta": np.array([0.0, 0.0])}  # fmt: skip
    m = audit._step_metrics(info, p)
    np.testing.assert_array_equal(m["geometry"], [1.0, 0.0])  # 20° < 30° crosses, 40° does not
    np.testing.assert_array_equal(m["outside_load"], [0.7, 0.3])
    np.testing.assert_array_equal(m["valid_v1"], [1.0, 0.0])
    assert np.isnan(m["valid_v2"]).all()  # v1 reports one measure


def test_best_known_names_the_searched_tasks():
    with pytest.raises(ValueError, match=r"no committed bang_bang parameters.*searched"):
        best_known("bang_bang", TaskParams(), task=task_key(33.0, 1.0, 2.0))
    committed = load_best_known()
    for version, families in committed.items():
        for family, tasks in families.items():
            assert set(tasks) == {t.key for t in audit.TASKS.values()}, (version, family)
            for entry in tasks.values():
                assert set(entry["params"]) == set(FAMILIES[family])


def test_v2_reports_the_projection_and_both_validity_measures():
    p = TaskParams(version="v2")
    info = {"speed": np.array([3.0, 3.0]), "gamma_left": np.array([-0.2, -0.2]),
            "gamma_right": np.array([0.2, 0.2]), "psi_left": np.array([0.3, 0.3]),
            "psi_right": np.array([0.3, 0.3]), "valid": np.array([False, True]),
            "geometry_projected": np.array([True, False]),
            "turn_radius": np.array([2.0, 1.0]), "reversed_slip_path": np.array([0.0, 0.0]),
            "turn_direction": np.array([1.0, -1.0]), "load_left": np.array([0.3, 0.3]),
            "load_right": np.array([0.7, 0.7]), "beta": np.array([0.0, 0.0])}  # fmt: skip
    m = audit._step_metrics(info, p)
    np.testing.assert_array_equal(m["geometry"], [1.0, 0.0])  # the env's projection flag
    np.testing.assert_array_equal(m["valid_v2"], [0.0, 1.0])  # own yaw: the env's valid
    np.testing.assert_array_equal(m["valid_v1"], [1.0, 0.0])  # path rate: R < L_s fails
