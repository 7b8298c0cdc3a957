"""One source per parameter: the TaskParams field metadata drives the env's kwargs, their
validation, the reset options, make-time randomisation, the signature and the manual."""

from __future__ import annotations

import inspect
import math
import re

import gymnasium as gym
import numpy as np
import pytest

import wedge_env
from wedge_env.env import WedgeTurnEnv
from wedge_env.params import ControlParams, PaperSetup
from wedge_env.task import KWARGS, RESET_OPTIONS, TaskParams, kwarg_defaults, make_task_params
from wedge_env.vector import WedgeTurnVectorEnv


def _doc_table() -> dict[str, str]:
    """Argument -> default, from the env docstring's Arguments table."""
    section = WedgeTurnEnv.__doc__.split("## Arguments")[1].split("##")[0]
    rows = re.findall(r"^\s*\| (\w+) \| ([^|]+) \|", section, flags=re.M)
    return {name: default.strip() for name, default in rows if name != "Argument"}


def test_docstring_table_lists_every_kwarg_with_its_default():
    table = _doc_table()
    for kwarg, default in kwarg_defaults().items():
        assert kwarg in table, kwarg
        shown = table[kwarg].strip('"')
        if isinstance(default, float):
            assert float(shown) == pytest.approx(default), kwarg
        else:
            assert shown == str(default), kwarg
    assert set(table) == {*kwarg_defaults(), "render_mode", "reward_weights"}


def test_signature_shows_the_arguments():
    sig = inspect.signature(WedgeTurnEnv)
    assert list(sig.parameters)[:2] == ["render_mode", "task_version"]
    assert sig.parameters["slope_deg"].default == 7.0
    assert sig.parameters["target_turn_length"].default == 4.5
    assert "num_envs" in inspect.signature(WedgeTurnVectorEnv).parameters


def test_unknown_kwarg_lists_the_valid_names():
    with pytest.raises(ValueError, match=r"unknown keyword argument\(s\) \['slope'\].*slope_deg"):
        WedgeTurnEnv(slope=7.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"target_turn_length": 0.5}, r"target_turn_length must be in \(1 m, 30 m\]"),
        ({"max_lean_deg": 90.0}, r"max_lean_deg must be in \(1°, 80°\]"),
        ({"max_load_rate": -1.0}, "max_load_rate"),
        ({"min_attack_deg": 20.0}, "min_attack_deg"),
        ({"dt": 0.5}, r"dt must be in \[0.001 s, 0.1 s\]"),
        ({"n_substeps": 10**6}, "n_substeps"),
        ({"max_speed": 10**400}, "max_speed must be a finite number"),
        ({"slope_deg": "7"}, "slope_deg must be a number"),
        ({"slope_deg": True}, "slope_deg must be a number"),
        ({"slope_deg": 1j}, "slope_deg must be a number"),
        ({"ski_length": math.nan}, "ski_length must be a finite number"),
        ({"slope_deg": (9.0, 5.0)}, "low <= high"),
        ({"slope_deg": (5.0, 50.0)}, "slope_deg must be in"),
        ({"task_version": "v3"}, "task_version must be one of"),
    ],
)
def test_bad_kwarg_names_itself_and_its_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        WedgeTurnEnv(**kwargs)


def test_every_episode_field_is_a_reset_option():
    assert set(RESET_OPTIONS) == {
        "slope_deg",
        "target_speed",
        "initial_speed",
        "target_amplitude_deg",
        "target_turn_length",
        "initial_beta_deg",
    }
    assert all(k in KWARGS for k in RESET_OPTIONS)


def test_bad_reset_option_leaves_state_and_rng_unchanged():
    env = WedgeTurnEnv()
    env.reset(seed=3)
    state, rng = env.state, env.np_random.bit_generator.state
    for bad in (
        {"target_turn_length": 100.0},
        {"slope_deg": "x"},
        {"slope_deg": True},
        {"slope_deg": 1j},
    ):
        with pytest.raises(ValueError):
            env.reset(options={"initial_speed": (2.0, 4.0), **bad})
        assert env.state is state and env.np_random.bit_generator.state == rng


def _draws(env, n: int) -> list[tuple[float, float]]:
    out = []
    for _ in range(n):
        _, info = env.reset()
        out.append((info["slope"], info["target_turn_length"]))
    return out


def test_make_time_randomisation_lasts_through_every_reset():
    env = gym.make("WedgeTurn-v1", slope_deg=(5.0, 9.0), target_turn_length=(3.0, 6.0))
    env.reset(seed=0)
    draws = _draws(env, 30)
    slopes, lengths = np.array(draws).T
    assert np.all((math.radians(5) <= slopes) & (slopes <= math.radians(9)))
    assert np.all((3.0 <= lengths) & (lengths <= 6.0)) and len(set(lengths)) == 30
    # a reset option overrides the make-time range for one episode
    _, info = env.reset(options={"slope_deg": 7.0})
    assert info["slope"] == pytest.approx(math.radians(7.0))
    assert math.radians(5) <= env.reset()[1]["slope"] <= math.radians(9)


def test_make_time_randomisation_in_the_vector_env_and_its_autoresets():
    kw = {"slope_deg": (5.0, 9.0), "max_episode_steps": 5}
    vec = gym.make_vec("WedgeTurn-v1", num_envs=3, **kw)
    scalar = [gym.make("WedgeTurn-v1", slope_deg=(5.0, 9.0), max_episode_steps=5) for _ in range(3)]
    obs, _ = vec.reset(seed=10)
    for i, env in enumerate(scalar):
        np.testing.assert_array_equal(obs[i], env.reset(seed=10 + i)[0])
    slope = obs[:, wedge_env.task.OBS_NAMES.index("slope")]
    seen = {tuple(slope)}
    for _ in range(12):  # two autoresets per env
        obs, *_ = vec.step(np.zeros((3, 5), np.float32))
        seen.add(tuple(obs[:, 8]))
    assert len(seen) >= 3
    assert np.all((math.radians(5) - 1e-6 <= obs[:, 8]) & (obs[:, 8] <= math.radians(9) + 1e-6))


def test_make_time_randomisation_in_the_sb3_adapter():
    pytest.importorskip("stable_baselines3")
    from wedge_env.agents.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("WedgeTurn-v1", 2, 0, {"slope_deg": (5.0, 9.0), "max_episode_steps": 3})
    slopes = set()
    venv.reset()
    for _ in range(9):
        obs, *_ = venv.step(np.zeros((2, 5), np.float32))
        slopes.update(obs[:, 8].tolist())
    assert len(slopes) >= 4


def test_paper_setup_refuses_psi_m_above_80_degrees():
    with pytest.raises(ValueError, match="psi_m"):
        ControlParams.from_deg(gamma_w_deg=50.0, kappa=1.67)
    with pytest.raises(ValueError, match="psi_m"):
        PaperSetup.paper(gamma_w_deg=60.0, kappa=1.5)


def test_task_params_defaults_are_written_once():
    p = make_task_params()
    assert p == TaskParams()
    assert p.target_turn_length == 4.5 and p.slope == pytest.approx(math.radians(7.0))
