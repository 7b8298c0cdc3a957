"""Print a controller's score on the project's evaluation protocol: ``evaluate.score``.

``wedge_env.training.evaluate.score`` rolls the controller out on the official episodes
(reset seeds 1000 + i, never used for model selection) beside the textbook, the fitted
textbook and random, with the IQM of the returns and its 95 % stratified-bootstrap CI
(rliable) and the chance to beat the paper's textbook on the same episode.  A controller is
any object with SB3's ``predict``, a class, or a callable ``obs -> action``.  Needs the
``[train]`` extra (rliable, tyro).
"""

from __future__ import annotations

from typing import Any

from wedge_env.training import evaluate


def score(
    name: str, policy: Any, episodes: int = 20, env_kwargs: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Score ``policy`` under ``name``, print one line per policy and return
    :func:`evaluate.score`'s result (``iqm``, ``references``, ``row``, ...)."""
    result = evaluate.score(policy, name=name, episodes=episodes, env_kwargs=env_kwargs)
    seeds = result["seeds"]
    print(f"{len(seeds)} episodes (seeds {seeds[0]}..{seeds[-1]}):")
    rows = {**result["references"], name: result}
    for label, row in rows.items():
        iqm, low, high = row["iqm"]
        print(f"  {label:>12}  IQM {iqm:6.1f} [{low:6.1f}, {high:6.1f}]")
    beat = result["p_improvement"][0]
    print(f"  P({name} > textbook) {beat:.2f}, valid {result['row']['valid_share']:.0%}")
    return result
