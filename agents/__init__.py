"""Policies for WedgeTurn: the paper's textbook control functions (as published and with
(γ_w, κ) fitted to a target turn), scripted baselines and exploit rules, and a saved
training run (:func:`agents.run.load_run`).

All share Stable-Baselines3's ``predict(obs, state=None, episode_start=None,
deterministic=True) -> (action, state)``.  The fitted textbook (scipy) and the run loader
(SB3, torch) are imported on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

from agents.scripted import NeutralPolicy, RandomPolicy, RulePolicy, StraightWedgePolicy, exploit
from agents.textbook import TextbookPolicy

_LAZY = {
    "FittedTextbookPolicy": "agents.fitted",
    "TextbookFit": "agents.fitted",
    "fit_textbook": "agents.fitted",
    "load_run": "agents.run",
    "RunPolicy": "agents.run",
}

__all__ = [
    "FittedTextbookPolicy",
    "NeutralPolicy",
    "RandomPolicy",
    "RulePolicy",
    "RunPolicy",
    "StraightWedgePolicy",
    "TextbookFit",
    "TextbookPolicy",
    "exploit",
    "fit_textbook",
    "load_run",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'agents' has no attribute {name!r}")
