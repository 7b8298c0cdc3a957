"""wedge-env: a Gymnasium environment of alpine-skiing wedge turns.

Importing the package registers ``WedgeTurn-v2`` (the default task: :data:`ENV_ID`) and the
earlier ``WedgeTurn-v1`` and ``WedgeTurn-v0`` (kept bit for bit);
``gym.make("wedge_env:WedgeTurn-v2")`` imports it on demand.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from wedge_env.env import WedgeTurnEnv
from wedge_env.grid import DISTRIBUTION_ID, GRID_VERSION, REWARD_THRESHOLDS, distribution_kwargs
from wedge_env.params import ControlParams, InitialState, PaperSetup, Slope
from wedge_env.task.config import MAX_EPISODE_STEPS, TASK_VERSIONS

__version__ = "0.7.0"
#: The default task.
ENV_ID = "WedgeTurn-v2"

for _version in ("v2", "v1", "v0"):
    if f"WedgeTurn-{_version}" not in registry:
        register(
            id=f"WedgeTurn-{_version}",
            entry_point="wedge_env.env:WedgeTurnEnv",
            vector_entry_point="wedge_env.vector:WedgeTurnVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"task_version": _version},
            reward_threshold=REWARD_THRESHOLDS.get(f"WedgeTurn-{_version}"),
        )
# The task distribution (wedge_env.grid): WedgeTurn-v2 drawing slope, V* and L* per episode.
if GRID_VERSION in TASK_VERSIONS and DISTRIBUTION_ID not in registry:
    register(
        id=DISTRIBUTION_ID,
        entry_point="wedge_env.env:WedgeTurnEnv",
        vector_entry_point="wedge_env.vector:WedgeTurnVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
        kwargs=distribution_kwargs(),
        reward_threshold=REWARD_THRESHOLDS.get(DISTRIBUTION_ID),
    )

__all__ = [
    "DISTRIBUTION_ID",
    "ENV_ID",
    "MAX_EPISODE_STEPS",
    "ControlParams",
    "InitialState",
    "PaperSetup",
    "Slope",
    "WedgeTurnEnv",
]
