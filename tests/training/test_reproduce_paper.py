"""The paper-reproduction command writes sane, deterministic results."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from wedge_env.params import PAPER
from wedge_env.training import reproduce_paper
from wedge_env.training.reproduce_paper import Args

REPO = Path(__file__).resolve().parents[2]
RECORD_KEYS = {
    "turn", "t_end", "x_end", "y_end", "v_min", "v_max", "mu_eff_min", "mu_eff_max", "r_min",
}  # fmt: skip


def test_main_writes_sane_json_and_markdown(tmp_path: Path) -> None:
    reproduce_paper.main(Args(out=tmp_path, figures=False))
    data = json.loads((tmp_path / "reproduction.json").read_text())
    pair_keys = ["turns_a0_0.7_kappa_1.78", "turns_a0_0.9_kappa_1.57"]
    assert set(data) == {
        "command", "turns", "a_m", "psi_m_deg", "critical_wedge_deg", "claims", *pair_keys,
    }  # fmt: skip
    assert data["psi_m_deg"] == pytest.approx(33.4)
    assert 0.0 < data["a_m"] < 0.5
    for key in ("turns", *pair_keys):
        turns = data[key]
        assert [r["turn"] for r in turns] == list(range(6))
        assert all(set(r) == RECORD_KEYS for r in turns)
        assert all(math.isfinite(v) for r in turns for v in r.values())
        x_end = [r["x_end"] for r in turns]
        assert all(4.0 < b - a < 5.5 for a, b in zip([0.0, *x_end], x_end, strict=False))
        assert all(2.5 < r["v_min"] < r["v_max"] < 4.0 for r in turns)
        assert all(0.03 < r["mu_eff_min"] < r["mu_eff_max"] < 0.25 for r in turns)
        assert all(1.0 < r["r_min"] < 4.0 for r in turns)
    crit = data["critical_wedge_deg"]
    assert list(crit) == [str(a) for a in range(1, 26)]
    values = list(crit.values())
    assert all(a < b for a, b in itertools.pairwise(values))
    assert 33.0 < crit["5"] < 34.0
    md = (tmp_path / "REPRODUCTION.md").read_text()
    assert reproduce_paper.COMMAND in md
    lines = md.splitlines()
    header = "| # | Claim of the paper | Paper | Measured | Tolerance | Deviation | Verdict |"
    start = lines.index(header) + 2
    rows = lines[start : lines.index("", start)]
    assert len(rows) == len(data["claims"]) >= 8
    for row, claim in zip(rows, data["claims"], strict=True):
        cells = row.strip("|").strip().split(" | ")
        assert len(cells) == 7, row  # no stray '|' inside a cell
        assert cells[6] == claim["verdict"] in reproduce_paper.VERDICTS, row
        assert cells[4] == claim["tolerance"]
        assert (claim["deviation"] is None) == (claim["verdict"] == "not checkable")


def test_output_is_deterministic(tmp_path: Path) -> None:
    for name in "ab":
        reproduce_paper.main(Args(out=tmp_path / name, figures=False))
    for name in ("reproduction.json", "REPRODUCTION.md"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_figures_are_written(tmp_path: Path) -> None:
    rep = reproduce_paper.compute(4)
    for name, draw in reproduce_paper.FIGURES.items():
        draw(rep, tmp_path / name)
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary files


def test_help_and_bad_turns(tmp_path: Path) -> None:
    run = [sys.executable, "-m", "wedge_env.training.reproduce_paper"]
    help_ = subprocess.run([*run, "--help"], capture_output=True, text=True)
    assert help_.returncode == 0 and "--out" in help_.stdout
    bad = subprocess.run(
        [*run, "--turns", "2", "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "--turns" in bad.stderr and not list(tmp_path.iterdir())
    with pytest.raises(ValueError, match="at least 4"):
        reproduce_paper.main(Args(out=tmp_path, turns=3))


@pytest.fixture(scope="module")
def rep() -> reproduce_paper.Reproduction:
    return reproduce_paper.compute(6)


def _claim(rep: reproduce_paper.Reproduction, start: str) -> reproduce_paper.Claim:
    (claim,) = [c for c in rep.claims if c.text.startswith(start)]
    return claim


def _perturbed(claim: reproduce_paper.Claim, **values: float) -> str:
    return dataclasses.replace(claim, measured={**claim.measured, **values}).verdict


def test_verdicts_follow_the_measurement(rep: reproduce_paper.Reproduction) -> None:
    """Each verdict is computed from its numbers: perturbing them flips it."""
    assert reproduce_paper.verdict(None) == "not checkable"
    assert [reproduce_paper.verdict(d) for d in (0.0, 1.0, 1.5, 2.0, 2.01, math.inf)] == [
        "reproduced", "reproduced", "partly", "partly", "not reproduced", "not reproduced",
    ]  # fmt: skip
    psi = _claim(rep, f"κ = {PAPER.kappa:g} corresponds to Ψ_m = 34°")
    assert psi.measured["psi_m_deg"] == pytest.approx(33.4)
    assert psi.verdict == "partly"  # 33.4° does not round to 34°, but lies within 1°
    assert _perturbed(psi, psi_m_deg=34.3) == "reproduced"
    assert _perturbed(psi, psi_m_deg=32.0) == "not reproduced"
    spacing = _claim(rep, "Distance between two points")
    assert spacing.verdict == "reproduced"
    assert _perturbed(spacing, advance_max=5.0) == "partly"  # 11 % off
    assert _perturbed(spacing, advance_min=3.5) == "not reproduced"  # 22 % off
    before = _claim(rep, "Speed maxima just before")
    assert before.verdict == "reproduced"
    assert _perturbed(before, v_max_approach=-0.01) == "not reproduced"  # after the fall line
    assert _perturbed(before, mu_fraction=0.75) == "not reproduced"
    drift = _claim(rep, "No strong systematic")
    assert drift.verdict == "partly"
    assert _perturbed(drift, drift=0.0) == "reproduced"
    for claim in rep.claims:  # a far-off measurement is never reproduced, unless not checkable
        far = {k: 10.0 * v + 100.0 for k, v in claim.measured.items()}
        expected = "not checkable" if claim.compare is None else "not reproduced"
        assert _perturbed(claim, **far) == expected, claim.text


def test_committed_results_are_current(rep: reproduce_paper.Reproduction) -> None:
    """The committed results/paper/ is what the code generates now.

    Regenerate it with ``python -m wedge_env.training.reproduce_paper`` from the repository root.
    """
    committed = REPO / "results" / "paper"
    assert (committed / "REPRODUCTION.md").read_text() == reproduce_paper.claims_markdown(rep)
    current = json.loads(json.dumps(reproduce_paper.to_json(rep)))
    assert json.loads((committed / "reproduction.json").read_text()) == current


def test_out_defaults_to_the_working_directory() -> None:
    assert Args().out == Path("results/paper") and not Args().out.is_absolute()


def test_the_zero_drift_kappa_is_the_fits(rep: reproduce_paper.Reproduction) -> None:
    """Row 6 quotes wedge_env.fit's zero-drift κ of the paper's set-up (one function for both)."""
    from wedge_env.fit import zero_drift_kappa

    k = zero_drift_kappa(PAPER.slope_deg, PAPER.gamma_w_deg, PAPER.beta_m_deg, PAPER.a0)
    assert reproduce_paper.measure(rep).kappa0 == k
    assert f"κ = {k:.3f} at A0 = {PAPER.a0:g}" in _claim(rep, "No strong systematic").note
