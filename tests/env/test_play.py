"""Keyboard play: the key map is gentle enough to link turns, and gymnasium's play loop
runs headless (SDL dummy driver) with scripted key events."""

from __future__ import annotations

import math
import os

import gymnasium as gym
import numpy as np
import pytest

import wedge_env  # noqa: F401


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
    from gymnasium.utils import play as gym_play

    from wedge_env.play import make_env

    env = make_env()
    actions, frames = [], [0]
    keys = env.unwrapped.get_keys_to_action()

    def callback(prev_obs, obs, action, rew, terminated, truncated, info):
        actions.append(np.asarray(action))
        frames[0] += 1
        if frames[0] == 3:
            pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=ord("a")))
        if frames[0] == 8:
            pygame.event.post(pygame.event.Event(pygame.QUIT))

    gym_play.play(env, noop=env.unwrapped.noop, callback=callback, fps=1000, seed=0)
    assert len(actions) >= 8
    np.testing.assert_array_equal(actions[0], env.unwrapped.noop)
    assert any(np.array_equal(a, keys[("a",)]) for a in actions)
    assert os.environ["SDL_VIDEODRIVER"] == "dummy"
