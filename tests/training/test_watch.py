"""The watch command records any built-in policy headless to mp4 and GIF."""

from __future__ import annotations

import subprocess
import sys

import pytest

from wedge_env.training.watch import Args, main

pytest.importorskip("moviepy")
pytest.importorskip("PIL")


def test_records_mp4_and_gif_headless(tmp_path, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    from PIL import Image

    out = main(Args(policy="textbook", record=tmp_path, max_steps=30, episodes=2))
    assert [r["steps"] for r in out] == [30, 30]
    assert sorted(p.suffix for p in tmp_path.iterdir()) == [".gif", ".gif", ".mp4", ".mp4"]
    with Image.open(out[0]["gif"]) as gif:
        assert gif.n_frames == 10 and gif.size == (600, 600)


def test_unknown_policy_is_one_line_and_exit_2(tmp_path):
    cmd = [sys.executable, "-m", "wedge_env.training.watch", "nosuch", "--record", str(tmp_path)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "unknown policy 'nosuch'" in res.stderr and res.stderr.count("\n") == 1
