"""Score policies on the project's evaluation protocol: ``wedge_env.training.evaluate``.

The same fixed episodes as ``wedge-evaluate`` (reset seeds 1000 + i, never used for model
selection), the IQM of the returns with its 95 % stratified-bootstrap CI (rliable) and the
chance to beat the paper's textbook on the same episode, beside the textbooks' own scores.
A policy is any object with SB3's ``predict(obs, state=None, episode_start=None,
deterministic=True) -> (actions, state)`` taking a batch of observations.  Needs the
``[train]`` extra (rliable, tyro).
"""

from __future__ import annotations

from typing import Any

import wedge_env
from wedge_env.training import evaluate


def score(
    policies: dict[str, Any],
    episodes: int = 20,
    env_kwargs: dict[str, Any] | None = None,
    builtins: tuple[str, ...] = ("textbook", "fitted"),
) -> dict[str, Any]:
    """Roll out ``policies`` (name -> policy) and the ``builtins`` on ``episodes`` official
    episodes of the default task, print one line per policy and return evaluate's document
    (``doc["policies"][name]``: ``iqm`` [point, low, high], ``p_improvement``, ...)."""
    args = evaluate.Args(policies=builtins, episodes=episodes, figures=False)
    kwargs = dict(env_kwargs or {})
    entries = evaluate.load_policies(args, kwargs)
    entries += [
        evaluate.Policy(name, "custom", policy, wedge_env.ENV_ID, kwargs)
        for name, policy in policies.items()
    ]
    doc, _ = evaluate.compare(entries, args)
    print(f"{len(doc['seeds'])} episodes (seeds {doc['seeds'][0]}..{doc['seeds'][-1]}):")
    for name, row in doc["policies"].items():
        iqm, low, high = row["iqm"]
        beat = f"{row['p_improvement'][0]:.2f}" if "p_improvement" in row else "–"
        print(f"  {name:>12}  IQM {iqm:6.1f} [{low:6.1f}, {high:6.1f}]  P(> textbook) {beat:>4}"
              f"  valid {row['valid_share']:.0%}")  # fmt: skip
    return doc
