"""Policies for WedgeTurn-v0: the paper's textbook control functions and scripted baselines.

All share Stable-Baselines3's ``predict(obs, state=None, episode_start=None,
deterministic=True) -> (action, state)``.
"""

from agents.scripted import NeutralPolicy, RandomPolicy, StraightWedgePolicy
from agents.textbook import TextbookPolicy

__all__ = ["NeutralPolicy", "RandomPolicy", "StraightWedgePolicy", "TextbookPolicy"]
