"""The paper-reproduction command writes sane, deterministic results."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import pytest

from training import reproduce_paper

RECORD_KEYS = {
    "turn", "t_end", "x_end", "y_end", "v_min", "v_max", "mu_eff_min", "mu_eff_max", "r_min",
}  # fmt: skip


def test_main_writes_sane_json_and_markdown(tmp_path: Path) -> None:
    assert reproduce_paper.main(["--out-dir", str(tmp_path), "--no-figures"]) == 0
    data = json.loads((tmp_path / "reproduction.json").read_text())
    pair_keys = ["turns_a0_0.7_kappa_1.78", "turns_a0_0.9_kappa_1.57"]
    assert set(data) == {"command", "turns", "a_m", "psi_m_deg", "critical_wedge_deg", *pair_keys}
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
    start = lines.index("| Claim of the paper | Paper | Reproduction | Verdict |") + 2
    claims = lines[start : lines.index("", start)]
    assert len(claims) >= 8
    verdicts = ("reproduced", "partly", "not reproduced", "not checkable")
    for row in claims:
        cells = row.strip("|").split(" | ")
        assert len(cells) == 4, row  # no stray '|' inside a cell
        assert cells[3].startswith(verdicts), row


def test_output_is_deterministic(tmp_path: Path) -> None:
    reproduce_paper.run(tmp_path / "a", figures=False)
    reproduce_paper.run(tmp_path / "b", figures=False)
    for name in ("reproduction.json", "REPRODUCTION.md"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_figures_are_written(tmp_path: Path) -> None:
    rep = reproduce_paper.compute(4)
    for name, draw in reproduce_paper.FIGURES.items():
        draw(rep, tmp_path / name)
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary files


def test_help_and_bad_turns(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        reproduce_paper.main(["--help"])
    assert info.value.code == 0
    assert "--out-dir" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        reproduce_paper.main(["--turns", "2"])
