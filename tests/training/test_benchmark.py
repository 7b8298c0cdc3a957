"""The benchmark CLI: a quick run writes measured figures and ratios, and nothing else."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from wedge_env.training import benchmark

PNG = b"\x89PNG\r\n\x1a\n"


def test_quick_run_writes_positive_ratios(tmp_path: Path) -> None:
    benchmark.main(benchmark.Args(out=tmp_path / "new", quick=True))
    data = json.loads((tmp_path / "new" / "benchmarks.json").read_text())
    assert {"command", "machine", "sizes", "single", "vector", "profile", "memory", "ppo"} <= set(
        data
    )
    single = data["single"]
    for kind in ("steps_per_s", "benchmark_step", "inits_per_s", "renders_per_s"):
        assert set(single[kind]) == set(benchmark.SINGLE_IDS)
    assert list(single["ratios"]) == [f"{a} / {b}" for a, b in benchmark.RATIOS]
    assert all(r > 0 for r in single["ratios"].values())
    rows = data["vector"]
    assert [r["num_envs"] for r in rows] == list(benchmark.QUICK.num_envs)
    for r in rows:
        ran_sync = r["num_envs"] <= benchmark.QUICK.sync_max
        assert r["native"] > 0 and (r["native_over_sync"] > 0 if ran_sync else r["sync"] is None)
    assert data["memory"]["bytes_per_env"]["peak"] > 0
    assert data["ppo"]["native_over_dummy"] > 0
    assert all(ms > 0 for ms in data["profile"].values())
    md = (tmp_path / "new" / "benchmarks.md").read_text()
    assert "goal" not in md.lower()
    assert (tmp_path / "new" / "benchmarks_scaling.png").read_bytes()[:8] == PNG


def test_help_is_light_and_a_bad_out_is_one_line(tmp_path: Path) -> None:
    code = (
        "import sys, wedge_env.training.benchmark; "
        "print(sorted({'torch', 'matplotlib'} & set(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    (tmp_path / "file").write_text("")
    cmd = [
        sys.executable,
        "-m",
        "wedge_env.training.benchmark",
        "--quick",
        "--out",
        str(tmp_path / "file"),
    ]
    bad = subprocess.run(cmd, capture_output=True, text=True)
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and "error" in bad.stderr
