"""Write your own controller: the README's "Write your own controller" advice as a rule,
rolled out with plain Gymnasium, then scored against the paper's textbook on the project's
evaluation protocol (the official seeds, IQM and CI: ``examples/score.py``).

    python examples/own_controller.py                # under a minute on a 2-core machine
    python examples/own_controller.py --episodes 3 --max-episode-steps 100   # a smoke test

It shows that a rule written from the README's physics (the outside ski turns you, attack
brakes, the inside ski stays light and flat) skis linked turns: the score it prints is
measured, not quoted.  Needs ``pip install -e ".[train]"`` for the scoring (rliable).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import wedge_env
from wedge_env.task import OBS_SCALE

SPEED_ERROR, TURN_DIRECTION = 1, 6  # observation columns (help(wedge_env.WedgeTurnEnv))


class OutsideSkiController:
    """Load, edge and side-slip the outside ski of the turn the env asks for (the right ski
    for a left turn, +1 in observation 6); keep the inside ski light, flat and straight; add
    attack on the outside ski when faster than the target speed (attack brakes, Eq. 37).
    Actions are in [-1, 1]: -1 is no load / no attack / no edge, +1 the limit."""

    def __init__(self, load: float = 0.4, attack: float = 0.0, edge: float = 0.3,
                 speed_gain: float = 0.5) -> None:  # fmt: skip
        self.load, self.attack, self.edge, self.speed_gain = load, attack, edge, speed_gain

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        """SB3's signature, for one observation or a batch."""
        batch = np.atleast_2d(obs)
        left_turn = batch[:, TURN_DIRECTION] > 0
        # WedgeTurn-v2 observes V − V* divided by its scale (4 m/s; the docstring's table)
        speed_error = batch[:, SPEED_ERROR] * OBS_SCALE[SPEED_ERROR]
        attack = np.clip(self.attack + self.speed_gain * speed_error, -1, 1)
        action = np.empty((len(batch), 5), dtype=np.float32)
        action[:, 0] = np.where(left_turn, -self.load, self.load)  # load share of the left ski
        action[:, 1] = np.where(left_turn, -1.0, attack)  # attack, left ski
        action[:, 2] = np.where(left_turn, attack, -1.0)  # attack, right ski
        action[:, 3] = np.where(left_turn, -1.0, self.edge)  # edge, left ski
        action[:, 4] = np.where(left_turn, self.edge, -1.0)  # edge, right ski
        return (action if np.ndim(obs) > 1 else action[0]), state


def main(episodes: int = 20, max_episode_steps: int | None = None) -> dict:
    kwargs = {} if max_episode_steps is None else {"max_episode_steps": max_episode_steps}
    controller = OutsideSkiController()

    env = gym.make(wedge_env.ENV_ID, **kwargs)  # plain Gymnasium: one episode, by hand
    obs, info = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        action, _ = controller.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        total, done = total + float(reward), terminated or truncated
    print(f"one episode (seed 0): return {total:.1f}, {info['turns_completed']} turns")

    from score import score  # examples/score.py: wedge_env.training.evaluate's protocol

    return score("mine", controller, episodes=episodes, env_kwargs=kwargs)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=20, help="official episodes to score")
    parser.add_argument("--max-episode-steps", type=int, default=None, help="shorter episodes")
    main(**vars(parser.parse_args()))
