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
    assert "wedge_env/env.py" in names and "training/hyperparams/ppo.yml" in names
    assert any(n.endswith("licenses/LICENSE") for n in names)


def test_sdist_carries_the_sources(dist):
    (sdist,) = dist.glob("*.tar.gz")
    with tarfile.open(sdist) as tf:
        names = tf.getnames()
    for part in ("pyproject.toml", "README.md", "LICENSE", "wedge_env/task.py", "agents/fitted.py"):
        assert any(n.endswith(part) for n in names), part
