"""Policies for WedgeTurn: the paper's textbook control functions (as published and with
(γ_w, κ) fitted to a target turn) and scripted baselines.

All share Stable-Baselines3's ``predict(obs, state=None, episode_start=None,
deterministic=True) -> (action, state)``.
"""

from agents.fitted import FittedTextbookPolicy, TextbookFit, fit_textbook
from agents.scripted import NeutralPolicy, RandomPolicy, StraightWedgePolicy
from agents.textbook import TextbookPolicy

__all__ = [
    "FittedTextbookPolicy",
    "NeutralPolicy",
    "RandomPolicy",
    "StraightWedgePolicy",
    "TextbookFit",
    "TextbookPolicy",
    "fit_textbook",
]
