"""wedge-env: a Gymnasium environment of alpine-skiing wedge turns.

Importing the package registers ``WedgeTurn-v0``; ``gym.make("wedge_env:WedgeTurn-v0")``
imports it on demand in a fresh process.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from wedge_env.env import WedgeTurnEnv
from wedge_env.params import ControlParams, InitialState, PaperSetup, Slope

__version__ = "0.1.0"

#: Episode length: 30 s of skiing at the default dt = 0.02 s, about 18 paper turns.
MAX_EPISODE_STEPS = 1500

if "WedgeTurn-v0" not in registry:
    register(
        id="WedgeTurn-v0",
        entry_point="wedge_env.env:WedgeTurnEnv",
        vector_entry_point="wedge_env.vector:WedgeTurnVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )

__all__ = [
    "MAX_EPISODE_STEPS",
    "ControlParams",
    "InitialState",
    "PaperSetup",
    "Slope",
    "WedgeTurnEnv",
]
