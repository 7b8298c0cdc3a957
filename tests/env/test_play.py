"""Keyboard play: the key map is gentle enough to link turns, and gymnasium's play loop
runs headless (SDL dummy driver) with scripted key events."""

from __future__ import annotations

import math
import os

import gymnasium as gym
import numpy as np
import pytest

import wedge_env


def test_holding_the_turn_keys_links_turns():
    env = gym.make("WedgeTurn-v1")
    keys = env.unwrapped.get_keys_to_action()
    assert all(env.action_space.contains(a) for a in keys.values())
    obs, _ = env.reset(seed=0)
    side = "a"
    for _ in range(1500):  # a player who switches at ±30° and brakes when too fast
        beta = math.atan2(obs[2], obs[3])
        if side == "a" and beta > math.radians(30):
            side = "d"
        elif side == "d" and beta < -math.radians(30):
            side = "a"
        obs, _, terminated, truncated, info = env.step(
            keys[(side, "s") if obs[1] > 0.4 else (side,)]
        )
        assert not terminated, info
        if truncated:
            break
    assert info["turns_completed"] >= 10


def test_holding_one_key_does_not_end_the_episode_at_once():
    # v0's hand-made mapping ended in turned_uphill after 1.5 s of holding one key; a held
    # key must leave a player at least 2 s to react, from any start.
    env = gym.make("WedgeTurn-v1")
    env.reset(seed=0, options={"initial_beta_deg": -39.0})
    action = env.unwrapped.get_keys_to_action()[("a",)]
    for step in range(100):
        *_, terminated, _, info = env.step(action)
        assert not terminated, (step, info)


def test_play_loop_runs_headless_with_scripted_keys(monkeypatch):
    pygame = pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    from wedge_env.play import gym_play, make_env

    env = make_env()
    actions, frames = [], [0]
    keys = env.unwrapped.get_keys_to_action()

    def callback(prev_obs, obs, action, rew, terminated, truncated, info):
        assert pygame.display.get_caption()[0] == f"{wedge_env.ENV_ID}: python -m wedge_env.play"
        actions.append(np.asarray(action))
        frames[0] += 1
        if frames[0] == 3:
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=ord("a")))
        if frames[0] == 8:
            pygame.event.post(pygame.event.Event(pygame.QUIT))

    gym_play()(env, noop=env.unwrapped.noop, callback=callback, fps=1000, seed=0)
    assert len(actions) >= 8
    np.testing.assert_array_equal(actions[0], env.unwrapped.noop)
    assert any(np.array_equal(a, keys[("a",)]) for a in actions)
    assert os.environ["SDL_VIDEODRIVER"] == "dummy"


def test_the_key_map_names_every_key_of_the_env_and_the_readme_shows_it():
    from pathlib import Path

    from wedge_env.play import KEYS

    env_keys = {
        k for combo in gym.make("WedgeTurn-v1").unwrapped.get_keys_to_action() for k in combo
    }
    named = {k for keys, _ in KEYS for k in keys.replace(",", " ").replace("+", " ").split()}
    assert env_keys <= named and {k for k in named if len(k) == 1} == env_keys
    readme = (Path(__file__).parents[2] / "README.md").read_text(encoding="utf-8")
    for keys, what in KEYS:
        assert f"| {keys} | {what} |" in readme


def test_help_names_the_command_and_lists_the_keys(capsys):
    from wedge_env.play import KEYS, main

    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    out = capsys.readouterr().out
    assert exit_.value.code == 0 and out.startswith("usage: python -m wedge_env.play")
    assert all(what in out for _, what in KEYS)


@pytest.mark.parametrize(
    ("text", "says"),
    [("{bad json", "not JSON"), ("[1, 2]", "JSON object"), ('{"slope_deg": 99}', "slope_deg")],
)
def test_a_bad_env_kwargs_is_one_line_not_a_traceback(capsys, text, says):
    from wedge_env.play import main

    with pytest.raises(SystemExit) as exit_:
        main(["--env-kwargs", text])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and len(err) == 2 and says in err[1], err  # usage + error
    assert "Traceback" not in "".join(err)


def test_play_imports_gymnasiums_loop_without_a_matplotlib_warning(monkeypatch):
    pytest.importorskip("pygame")
    import sys
    import warnings

    from wedge_env.play import gym_play

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as with only [render] installed
    monkeypatch.delitem(sys.modules, "gymnasium.utils.play", raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_play()
    assert not [w for w in caught if "matplotlib" in str(w.message)]
