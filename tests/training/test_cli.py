"""Every CLI answers a bad flag with exit 2 and one line on stderr (tyro's boxed errors are
folded by wedge_env.training.config.parse_args), and --help still prints the full help."""

from __future__ import annotations

import subprocess
import sys

import pytest

CLIS = ["train", "tune", "evaluate", "demo", "collect", "watch", "fit_map", "fidelity",
        "reproduce_paper", "benchmark"]  # fmt: skip


@pytest.mark.parametrize("name", CLIS)
def test_a_bad_flag_is_one_line_and_exit_2(name):
    cmd = [sys.executable, "-m", f"training.{name}", "--no-such-flag", "1"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if "XDG_RUNTIME_DIR" not in ln]
    assert len(lines) == 1 and "error:" in lines[0], lines


def test_help_is_unchanged():
    res = subprocess.run([sys.executable, "-m", "wedge_env.training.evaluate", "--help"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert res.returncode == 0 and "--episodes" in res.stdout and "usage" in res.stdout
