"""python -m wedge_env.training.fit_map writes the fitted-textbook map, table and figure."""

from __future__ import annotations

import json
import math
from pathlib import Path

from wedge_env.fit import ENV_LIMITS
from wedge_env.params import PAPER
from wedge_env.training import fit_map


def test_fit_map_main_writes_the_results(tmp_path: Path):
    args = fit_map.Args(out=tmp_path, slopes=(7.0, 12.0), lengths=(4.5,), jobs=1)
    fits = fit_map.main(args)
    assert [f["ok"] for f in fits] == [True, False]
    payload = json.loads((tmp_path / "fitted_textbook.json").read_text())
    assert payload["slopes_deg"] == [7.0, 12.0] and len(payload["fits"]) == 2
    # The paper's V*, β* and A0, within the default env's action limits.
    assert (payload["target_speed"], payload["beta_m_deg"], payload["a0"]) == (
        PAPER.v0,
        PAPER.beta_m_deg,
        PAPER.a0,
    )
    assert payload["max_wedge_deg"] == round(ENV_LIMITS.max_wedge_deg, 9)
    assert payload["max_edge_deg"] == ENV_LIMITS.max_edge_deg
    text = (tmp_path / "fitted_textbook.md").read_text()
    assert "| 7 | 21.0" in text and "wedge limit" in text
    assert (tmp_path / "fitted_textbook.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fit_map_table_writes_what_the_fit_table_reads(tmp_path: Path):
    from wedge_env.fit import FitTarget, fit_textbook
    from wedge_env.fit_table import TABLE_LIMITS, FitTable

    path = tmp_path / "table.json"
    fit_map.write_table(path, jobs=1, slopes=(7.0,), units=(0.5, 4.0))
    payload = json.loads(path.read_text())
    assert payload["command"] == f"{fit_map.COMMAND} --table {path}"
    table = FitTable(payload)
    assert table.slopes.tolist() == [7.0] and table.units.tolist() == [0.5, 4.0]
    fit = fit_textbook(FitTarget(7.0, 1.0, 0.5), TABLE_LIMITS)
    assert table.values["gamma_w_deg"][0, 0] == fit.gamma_w_deg
    assert table.values["max_tilt_deg"][0, 0] == fit.max_tilt_deg
    assert math.isnan(table.values["gamma_w_deg"][0, 1])  # 4 m at 1 m/s on 7°: no fit
