"""The fidelity CLI and its integration-error study."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import wedge_env
from wedge_env.params import PaperSetup
from wedge_env.reference import solve_reference
from wedge_env.training import fidelity
from wedge_env.training.fidelity import TARGETS, run_fidelity


def test_tiny_run_writes_tables(tmp_path: Path) -> None:
    args = fidelity.Args(out=tmp_path, dt=(0.05,), turns=2, env_ids=(fidelity.ENV_ID,))
    fidelity.main(args)
    data = json.loads((tmp_path / "fidelity.json").read_text())
    rows = data["results"]
    # look-ahead and naive at dt 0.05 and the default 0.02, paper mode, v1 without rate limits
    assert len(rows) == 6 and {r["env_id"] for r in rows} == {fidelity.ENV_ID}
    assert rows[-1]["env_kwargs"] == fidelity.NO_RATE_LIMITS
    assert all(r["turns"] == 2 and r["x_err_pct"] >= 0.0 for r in rows)
    assert [r["dt"] for r in data["integration"]["by_dt"]] == list(fidelity.INTEGRATION_DTS)
    md = (tmp_path / "fidelity.md").read_text()
    assert md.count("| within tolerance |") == 1 and "## Integration error" in md


def test_integration_error_orders() -> None:
    """RK4 converges at high order under the held controls; the zero-order hold at O(dt) and
    dominates, so sub-steps do not shrink the env's error."""
    res = fidelity.integration_error((0.02, 0.01), (1, 4))
    coarse, fine = res["by_dt"]
    assert fine["rk4"] < coarse["rk4"] / 6.0  # ≥ third order (measured ≈ 15)
    assert 1.6 < coarse["hold"] / fine["hold"] < 2.4  # first order
    assert coarse["env"] == pytest.approx(coarse["hold"], rel=1e-3)
    one, four = res["by_substeps"]
    assert four["rk4"] < one["rk4"] / 20.0
    assert four["env"] == pytest.approx(one["env"], rel=0.05)  # the hold dominates


@pytest.mark.parametrize("argv", [["--dt", "0.5"], ["--env-ids", "NoSuchEnv-v0"], ["--turns", "0"]])
def test_user_errors_exit_2_with_one_line(tmp_path: Path, argv: list[str]) -> None:
    cmd = [sys.executable, "-m", "wedge_env.training.fidelity", "--out", str(tmp_path), *argv]
    bad = subprocess.run(cmd, capture_output=True, text=True)
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and "error" in bad.stderr


MODES = ("physical", "paper")


@pytest.fixture(scope="module")
def reference():
    return solve_reference(PaperSetup.paper(), 6)


@pytest.mark.parametrize("mode", MODES)
def test_fidelity_at_default_dt(reference, mode):
    default_dt = wedge_env.WedgeTurnEnv().params.dt
    r = run_fidelity(default_dt, "lookahead", mode, reference=reference)
    assert r["turns"] == 6
    assert r["x_err_pct"] <= TARGETS["x_err_pct"], r
    assert r["v_err_pct"] <= TARGETS["v_err_pct"], r
    assert r["beta_err_deg"] <= TARGETS["beta_err_deg"], r


def test_lookahead_beats_naive(reference):
    look = run_fidelity(0.02, "lookahead", reference=reference)
    naive = run_fidelity(0.02, "naive", reference=reference)
    assert naive["v_err_pct"] > 5 * look["v_err_pct"]
