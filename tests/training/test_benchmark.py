"""The benchmark CLI: a quick run writes measured figures and ratios, and nothing else."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wedge_env.training import benchmark

PNG = b"\x89PNG\r\n\x1a\n"


def test_quick_run_writes_positive_ratios(tmp_path: Path) -> None:
    (tmp_path / "new").mkdir()
    (tmp_path / "new" / benchmark.PARTIAL).write_text("{}")  # an earlier run's, stopped
    benchmark.main(benchmark.Args(out=tmp_path / "new", quick=True, jax=False))
    assert not (tmp_path / "new" / benchmark.PARTIAL).exists()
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
    share = data["eval_share"]  # the default PPO command, 20k steps: two evaluations
    assert share["num_timesteps"] >= 20000 and share["evaluations"] == 2
    assert 0 < share["eval_s"] < share["wall_s"] and share["share"] == pytest.approx(
        share["eval_s"] / share["wall_s"], rel=1e-3
    )
    md = (tmp_path / "new" / "benchmarks.md").read_text()
    assert "## Time in periodic evaluation" in md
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


def test_time_to_beat_is_the_first_evaluation_above_the_level() -> None:
    """rejax's time to beat (benchmark.first_beat, from a jax_train run's evaluations) and its
    table: the first evaluation above the level, never where none is."""
    curve = {"timesteps": [100, 200, 300], "wall_s": [1.0, 2.0, 3.0], "cpu_s": [1.5, 3.0, 4.5],
             "returns": [50.0, 90.0, 120.0]}  # fmt: skip
    run = {"curve": curve, "compile_s": 12.0, "compile_cpu_s": 11.0, "timed": True}
    assert benchmark.first_beat(run, 80.7) == {"steps": 200, "train_s": 2.0, "train_cpu_s": 3.0}
    assert benchmark.first_beat(run, 130.0) is None
    targets = {"textbook": 80.7, "fitted": 111.0}
    run["beat"] = {n: benchmark.first_beat(run, v) for n, v in targets.items()}
    text = benchmark.beat_markdown({"targets": targets, "ppo": [run], "sac": []})
    assert (
        f"| rejax PPO on {benchmark.ENV_ID} seed 0 | 12 | 11 | 200 | 2 | 3 | 300 | 3 | 4.5 |"
        in text
    )
    # a run timed to the fitted textbook that never beat it; runs that stop at the paper
    # textbook (SAC, the distribution route) are not timed past it
    short_of = {**run, "beat": {"textbook": run["beat"]["textbook"], "fitted": None}}
    text = benchmark.beat_markdown({"targets": targets, "ppo": [short_of], "sac": [short_of],
                                    "ppo_dist": [short_of]})  # fmt: skip
    assert f"| rejax PPO on {benchmark.ENV_ID} seed 0 | 12 | 11 | 200 | 2 | 3 | never |" in text
    assert f"| rejax SAC on {benchmark.ENV_ID} seed 0 | 12 | 11 | 200 | 2 | 3 | – | – | – |" in text
    assert "| rejax PPO on WedgeTurnRandomized-v2 seed 0 | 12 | 11 | 200 | 2 | 3 | – |" in text
    short = {**run, "timed": False}
    assert "Not timed" in benchmark.beat_markdown({"targets": targets, "ppo": [short], "sac": []})


def test_sb3_time_to_beat_takes_the_evaluations_out(tmp_path: Path) -> None:
    """SB3 PPO's time to beat a textbook is the wall (and CPU) seconds to the first evaluation
    above it less the evaluations' own seconds up to it; a level never passed is "never",
    and a route's median counts it as infinite."""
    npz = tmp_path / "evaluations.npz"
    np.savez(npz, timesteps=np.array([50_000, 100_000, 150_000]),
             results=np.array([[40.0, 50.0], [80.0, 82.0], [90.0, 95.0]]),
             wall_s=np.array([6.0, 12.0, 18.0]), eval_s=np.array([1.0, 1.0, 2.0]),
             cpu_s=np.array([5.0, 10.0, 15.0]), eval_cpu_s=np.array([0.5, 0.5, 1.0]))  # fmt: skip
    curve = benchmark.sb3_curve(npz)
    assert curve["wall_s"] == [5.0, 10.0, 14.0] and curve["cpu_s"] == [4.5, 9.0, 13.0]
    beat = benchmark.first_beat({"curve": curve}, 80.4)  # the mean of 80 and 82
    assert beat == {"steps": 100_000, "train_s": 10.0, "train_cpu_s": 9.0, "with_eval_s": 12.0}
    assert benchmark.first_beat({"curve": curve}, 110.7) is None
    targets = {"textbook": 80.4, "fitted": 110.7}
    runs = [
        {"seed": s, "num_timesteps": 150_000, "beat": {"textbook": beat if s < 2 else None,
                                                       "fitted": None}}
        for s in range(3)
    ]  # fmt: skip
    md = benchmark.sb3_beat_markdown(
        {"targets": targets, "args": benchmark.SB3_BEAT, "fixed": runs, "dist": runs[:2]}
    )
    assert "| SB3 PPO on WedgeTurn-v2 seed 2 | 150000 | never |" in md
    assert "on WedgeTurn-v2, the paper textbook: 2 of 3 seeds, median 10.0 s" in md
    assert "on WedgeTurn-v2, the fitted textbook: 0 of 3 seeds, no median" in md
    # The distribution's runs end at the paper textbook: not timed to the fitted one.
    assert "| SB3 PPO on WedgeTurnRandomized-v2 seed 1 | 150000 | 100000 | 10 | 9 | 12 | – |" in md
    assert "on WedgeTurnRandomized-v2, the fitted" not in md


@pytest.mark.parametrize("stop", [KeyboardInterrupt, RuntimeError])
def test_a_stopped_run_keeps_its_finished_sections(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, stop: type[BaseException]
) -> None:
    """A benchmark stopped in its second section writes the first one's figures to
    benchmarks.partial.json and no benchmarks.md; a finished run removes the partial file."""
    out = tmp_path / "out"
    monkeypatch.setattr(benchmark, "bench_single", lambda size: {"ratios": {"a / b": 1.5}})

    def stopped(size: object) -> None:
        raise stop("stopped here")

    monkeypatch.setattr(benchmark, "bench_vector", stopped)
    with pytest.raises(stop):
        benchmark.main(benchmark.Args(out=out, quick=True, jax=False))
    data = json.loads((out / benchmark.PARTIAL).read_text())
    assert data["single"] == {"ratios": {"a / b": 1.5}} and "vector" not in data
    assert data["stopped_after_s"] >= 0 and not (out / "benchmarks.md").exists()


def test_sigterm_exits_with_143_inside_the_sections() -> None:
    import os
    import signal

    def before(signum: int, frame: object) -> None:
        raise AssertionError("the benchmark's handler was not in place")

    previous = signal.signal(signal.SIGTERM, before)
    try:
        with benchmark.sigterm_exits():
            assert signal.getsignal(signal.SIGTERM) is not before
        assert signal.getsignal(signal.SIGTERM) is before  # no stop: the old handler back
        with pytest.raises(SystemExit) as exc, benchmark.sigterm_exits():
            os.kill(os.getpid(), signal.SIGTERM)
        assert exc.value.code == 143
        # stopped: a second SIGTERM during the partial write and the exit is ignored
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, previous)
