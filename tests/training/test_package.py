"""The sdist and wheel build, carry their metadata, README, license and package data, and
the wheel's core needs nothing beyond gymnasium, numpy and scipy (the twine-check role)."""

from __future__ import annotations

import email
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    pytest.importorskip("build")
    out = tmp_path_factory.mktemp("dist")
    cmd = [sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(ROOT)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    return out


def test_wheel_metadata_and_contents(dist):
    (wheel,) = dist.glob("*.whl")
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        meta_name = next(n for n in names if n.endswith(".dist-info/METADATA"))
        meta = email.message_from_bytes(zf.read(meta_name))
    assert meta["Name"] == "wedge-env" and meta["Version"]
    assert (
        meta["License-Expression"] == "MIT" and meta["Description-Content-Type"] == "text/markdown"
    )
    assert "WedgeTurn-v1" in meta.get_payload()  # the README is the long description
    core = [r for r in meta.get_all("Requires-Dist") if "extra ==" not in r]
    assert sorted(r.split(">")[0].split("<")[0] for r in core) == ["gymnasium", "numpy", "scipy"]
    assert "wedge_env/env.py" in names and "wedge_env/training/hyperparams/ppo.yml" in names
    assert "wedge_env/agents/textbook.py" in names and "wedge_env/training/watch.py" in names
    assert any(n.endswith("licenses/LICENSE") for n in names)
    # no generic top-level import names (agents, training): everything is under wedge_env/
    assert {n.split("/")[0] for n in names if ".dist-info/" not in n} == {"wedge_env"}


def test_sdist_carries_the_sources(dist):
    (sdist,) = dist.glob("*.tar.gz")
    with tarfile.open(sdist) as tf:
        names = tf.getnames()
    for part in (
        "pyproject.toml",
        "README.md",
        "LICENSE",
        "wedge_env/task/dynamics.py",
        "agents/fitted.py",
    ):
        assert any(n.endswith(part) for n in names), part


def test_a_clean_venv_with_the_wheel_runs_the_env_the_textbook_and_watch(dist, tmp_path):
    """Only the wheel (plus what it requires, from the pinned versions): gym.make, the textbook
    with the core install; the watch command headless with [record]; wedge-train names its
    missing extra."""
    (wheel,) = dist.glob("*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    py, bin_ = venv / "bin" / "python", venv / "bin"
    pip = [str(py), "-m", "pip", "install", "--quiet", "-c", str(ROOT / "constraints.txt")]

    def run(*cmd: str, cwd: Path = tmp_path) -> subprocess.CompletedProcess:
        env = {"PATH": f"{bin_}:/usr/bin:/bin", "SDL_VIDEODRIVER": "dummy", "HOME": str(tmp_path)}
        return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=cwd, env=env)

    res = subprocess.run([*pip, str(wheel)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    core = (
        "import sys, gymnasium as gym, wedge_env\n"
        "from wedge_env.agents import TextbookPolicy\n"
        "env = gym.make('WedgeTurn-v1'); obs, _ = env.reset(seed=0); policy = TextbookPolicy(env)\n"
        "for _ in range(200):\n"
        "    obs, r, term, trunc, info = env.step(policy.predict(obs)[0])\n"
        "heavy = {'torch', 'stable_baselines3', 'matplotlib', 'pygame', 'yaml'}\n"
        "heavy &= set(sys.modules)\n"
        "print(info['turns_completed'], sorted(heavy))\n"
    )
    res = run(str(py), "-c", core)  # run outside the repo: the wheel, not the checkout
    assert res.returncode == 0 and res.stdout.split()[-1] == "[]", res.stderr[-2000:]
    res = run(str(bin_ / "wedge-train"), "--help")
    assert res.returncode == 2 and 'pip install "wedge-env[train]"' in res.stderr
    res = subprocess.run([*pip, f"{wheel}[record]"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    args = ["textbook", "--record", "videos", "--max-steps", "60", "--gif-every", "10"]
    res = run(str(bin_ / "wedge-watch"), *args)
    assert res.returncode == 0, res.stderr[-2000:]
    videos = {p.suffix for p in (tmp_path / "videos").iterdir()}
    assert {".mp4", ".gif"} <= videos
