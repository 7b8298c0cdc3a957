"""Build the package from a copy of the checkout, and a venv that holds only its wheel.

``wheel_venv`` makes the venv that the README's commands run in (tests/training/
test_readme_commands.py): the wheel installed without its dependencies, and this test venv's
installed packages on the path after it, as a plain path entry.  Its ``.pth`` files are not
run, so the editable install's import finder (setuptools' ``__editable__.*.pth``) is not
there: ``import wedge_env`` finds the wheel's copy or nothing."""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def source_files(top: str = ".") -> list[str]:
    """The repo's files under ``top``: what git tracks or would track (not what it ignores:
    .venv, build/, egg-info); outside a git checkout, every file but those."""
    git = ["git", "-C", str(ROOT), "ls-files", "--cached", "--others", "--exclude-standard"]
    res = subprocess.run([*git, "--", top], capture_output=True, text=True)
    if res.returncode == 0 and res.stdout.strip():
        return [f for f in res.stdout.splitlines() if (ROOT / f).is_file()]
    skip = {"__pycache__", ".venv", "build", "dist", ".git"}
    return [
        p.relative_to(ROOT).as_posix()
        for p in (ROOT / top).rglob("*")
        if p.is_file()
        and not skip & set(p.relative_to(ROOT).parts)
        and not any(part.endswith(".egg-info") for part in p.parts)
    ]


def build(src: Path, out: Path, *flags: str) -> Path:
    """``python -m build FLAGS`` (no isolation: the test venv's setuptools) into ``out``, from
    a copy of the checkout's sources in ``src``: a build in the checkout itself would also
    pack what an earlier build's egg-info lists."""
    for name in source_files():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    cmd = [sys.executable, "-m", "build", "--no-isolation", *flags, "--outdir", str(out), str(src)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    return out


def wheel_venv(wheel: Path, venv: Path) -> Path:
    """A venv at ``venv`` with ``wheel`` installed (``--no-deps``, this venv's pip) and this
    venv's site-packages on its path after its own; returns its python.  Fails unless that
    python imports wedge_env (and its mapped subpackages) from the new venv."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=120)  # fmt: skip
    python = venv / "bin" / "python"
    pip = [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps"]
    # Installed before the .pth below: with this venv's wedge-env in view, pip would take the
    # requirement as already satisfied.
    res = subprocess.run([*pip, "--no-index", "--quiet", str(wheel)], capture_output=True,
                         text=True, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    site = Path(sysconfig.get_path("purelib", vars={"base": str(venv), "platbase": str(venv)}))
    ours = {sysconfig.get_path("purelib"), sysconfig.get_path("platlib")}
    (site / "_test_venv_packages.pth").write_text("".join(f"{p}\n" for p in sorted(ours)))
    where = "import wedge_env as w, wedge_env.agents, wedge_env.training\n"
    where += "print(w.__file__, w.agents.__file__, w.training.__file__)"
    res = subprocess.run([str(python), "-c", where], capture_output=True, text=True,
                         cwd=venv, timeout=120)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    files = [Path(f) for f in res.stdout.split()]
    assert files and all(f.is_relative_to(venv) for f in files), files
    return python
