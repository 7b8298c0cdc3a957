"""The README's Python example runs as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_python_example_runs(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "no python example in the README"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    assert namespace["frame"].shape == (600, 600, 3)


def comparison() -> dict:
    import json

    return json.loads((README.parent / "results" / "comparison.json").read_text())["policies"]


def test_the_score_table_is_results_comparison():
    """The table under "What a score means": one row per policy (its comparison.json name in
    backticks), the mean return, the normalised score of that mean (0 straight wedge, 1 fitted
    textbook), turns, Δx per turn and valid steps, as results/comparison.md has them; the
    best-known ceiling included."""
    policies = comparison()
    section = README.read_text().split("What a score means", 1)[1].split("\n\n", 2)[1]
    rows = re.findall(r"^\| [^|`]*`([^`]+)`[^|]* \| (-?[\d.]+) \| (-?[\d.]+) \| ([\d.]+) \| "
                      r"([\d.]+ m|–) \| ([\d.]+) % \|$", section, flags=re.M)  # fmt: skip
    assert len(rows) == section.count("\n| ") - 1  # every row but the rule parsed
    zero, one = policies["straight"]["return_mean"], policies["fitted"]["return_mean"]
    for name, mean, score, turns, dx, valid in rows:
        p = policies[name]
        assert mean == f"{p['return_mean']:.1f}", name
        assert score == f"{(p['return_mean'] - zero) / (one - zero):.2f}", name
        assert turns == f"{p['turns_mean']:.1f}", name
        median = p["turn_dx_median"]
        assert dx == ("–" if median is None else f"{median:.2f} m"), name
        assert valid == f"{100 * p['valid_share']:.0f}", name
    names = [r[0] for r in rows]
    assert {"textbook", "fitted", "straight", "best:bang_bang"} <= set(names)
    means = [policies[n]["return_mean"] for n in names]
    assert means == sorted(means, reverse=True)  # best first


def test_the_results_paragraph_quotes_results_comparison():
    """Every IQM [CI] and two-decimal mean quoted under "Results on WedgeTurn-v1" is one of
    results/comparison.json's."""
    policies = comparison()
    text = README.read_text().split("## Results on WedgeTurn-v1", 1)[1].split("\n## ", 1)[0]
    text = " ".join(text.split())
    iqms = {tuple(f"{v:.1f}" for v in p["iqm"]) for p in policies.values()}
    quoted = re.findall(r"IQM (-?[\d.]+) \[(?:95 % CI )?(-?[\d.]+), (-?[\d.]+)\]", text)
    assert quoted and set(quoted) <= iqms, set(quoted) - iqms
    means = {f"{p['return_mean']:.2f}" for p in policies.values()}
    quoted = re.findall(r"(?:mean|against) (-?\d+\.\d\d)\b", text)
    assert quoted and set(quoted) <= means, set(quoted) - means


def test_the_exploit_range_is_results_audit():
    """The README's range of the exploit rules' mean returns is results/audit's."""
    import json

    audit = json.loads((README.parent / "results" / "audit" / "comparison.json").read_text())
    means = [p["return_mean"] for n, p in audit["policies"].items() if n.startswith("exploit:")]
    text = " ".join(README.read_text().split())
    low, high = re.search(r"stop-and-go\) score (−?\d+) … (−?\d+) \(mean returns\)", text).groups()
    assert (low, high) == tuple(f"{round(v):d}".replace("-", "−") for v in (min(means), max(means)))
