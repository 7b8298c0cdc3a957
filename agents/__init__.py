"""Policies for WedgeTurn: the paper's textbook control functions (as published and with
(γ_w, κ) fitted to a target turn), scripted baselines and exploit rules, and a saved
training run (:func:`wedge_env.agents.run.load_run`).

All share Stable-Baselines3's ``predict(obs, state=None, episode_start=None,
deterministic=True) -> (action, state)``.  The fitted textbook (scipy) and the run loader
(SB3, torch) are imported on first use.  The parametric rule families of the audit's
black-box search (:mod:`wedge_env.agents.families`) are policies too; ``best:FAMILY`` is
the best one found.
"""

from __future__ import annotations

import importlib
from typing import Any

from wedge_env.agents.families import FAMILIES, best_known, default_task_key
from wedge_env.agents.scripted import (
    EXPLOITS,
    NeutralPolicy,
    RandomPolicy,
    RulePolicy,
    StraightWedgePolicy,
    exploit,
)
from wedge_env.agents.textbook import TextbookPolicy

_LAZY = {
    "FittedTextbookPolicy": "wedge_env.agents.fitted",
    "TextbookFit": "wedge_env.fit",
    "fit_textbook": "wedge_env.fit",
    "load_run": "wedge_env.agents.run",
    "RunPolicy": "wedge_env.agents.run",
}

__all__ = [
    "BUILTIN",
    "EXPLOITS",
    "FittedTextbookPolicy",
    "NeutralPolicy",
    "RandomPolicy",
    "RulePolicy",
    "RunPolicy",
    "StraightWedgePolicy",
    "TextbookFit",
    "TextbookPolicy",
    "builtin_policy",
    "exploit",
    "fit_textbook",
    "load_run",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'wedge_env.agents' has no attribute {name!r}")


#: The built-in policies by name, as the evaluate and watch commands take them.
BUILTIN = (
    "textbook",
    "fitted",
    "straight",
    "neutral",
    "random",
    *(f"exploit:{n}" for n in EXPLOITS),
    *(f"best:{f}" for f in FAMILIES),
)


def builtin_policy(name: str, params: Any, seed: int = 0) -> Any:
    """The built-in policy ``name`` (one of :data:`BUILTIN`) for an env's task parameters
    (``env.unwrapped.params``); ``textbook`` is the paper's, ``fitted`` the fitted textbook,
    ``random`` is seeded with ``seed``; ``best:FAMILY`` is the best of a rule family the
    audit's search found at the paper's task (agents/best_known.json), on any task.  An
    unknown name raises ValueError naming them all."""
    if name.startswith("exploit:") and name.removeprefix("exploit:") in EXPLOITS:
        return exploit(name.removeprefix("exploit:"), params)
    if name.startswith("best:") and name.removeprefix("best:") in FAMILIES:
        return best_known(name.removeprefix("best:"), params, task=default_task_key())
    if name not in BUILTIN:
        raise ValueError(f"unknown policy {name!r}; built-in: {', '.join(BUILTIN)}")
    if name == "fitted":
        return __getattr__("FittedTextbookPolicy")(params)
    classes = {"textbook": TextbookPolicy, "straight": StraightWedgePolicy,
               "neutral": NeutralPolicy, "random": RandomPolicy}  # fmt: skip
    kwargs = {"textbook": {"beta_m_deg": None}, "random": {"seed": seed}}.get(name, {})
    return classes[name](params, **kwargs)
