"""The sdist and wheel build, carry their metadata, README, license and package data, and
the wheel's core needs nothing beyond gymnasium, numpy and scipy (the twine-check role).
Every file of the package folders is in the wheel, and the files the code opens at run time
(hyper-parameter files, search spaces) are read from an unpacked wheel."""

from __future__ import annotations

import email
import os
import re
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest
from _wheel import ROOT, build, source_files


def wheel_layout() -> dict[str, str]:
    """Source folder -> folder in the wheel, for every package that pyproject.toml lists."""
    tomllib = pytest.importorskip("tomllib")
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapped = config.get("package-dir", {})
    layout = {}
    for package in config["packages"]:
        prefix = max((m for m in mapped if package == m or package.startswith(m + ".")), key=len,
                     default=None)  # fmt: skip
        rest = package if prefix is None else package.removeprefix(prefix).lstrip(".")
        base = "" if prefix is None else mapped[prefix]
        source = "/".join(part for part in (base, *rest.split(".")) if part)
        layout[source] = package.replace(".", "/")
    return layout


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    """The sdist and the wheel built from it, from a copy of the checkout's sources."""
    pytest.importorskip("build")
    return build(tmp_path_factory.mktemp("src"), tmp_path_factory.mktemp("dist"))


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
    requires = meta.get_all("Requires-Dist")
    tune = [r.split(";")[0].replace(" ", "") for r in requires if 'extra == "tune"' in r]
    # tune's needs (cmaes: Optuna's CmaEsSampler, the audit's search)
    assert {r.split(">")[0] for r in tune} == {"cmaes", "optuna", "wedge-env[train]"}
    assert any(r.startswith("wedge-env[") and "tune" in r for r in requires if '"dev"' in r)
    core = [r for r in requires if "extra ==" not in r]
    assert sorted(r.split(">")[0].split("<")[0] for r in core) == ["gymnasium", "numpy", "scipy"]
    assert "wedge_env/env.py" in names and "wedge_env/training/hyperparams/ppo.yml" in names
    assert "wedge_env/agents/textbook.py" in names and "wedge_env/training/watch.py" in names
    assert any(n.endswith("licenses/LICENSE") for n in names)
    # no generic top-level import names (agents, training): everything is under wedge_env/
    assert {n.split("/")[0] for n in names if ".dist-info/" not in n} == {"wedge_env"}


def test_the_wheel_holds_every_file_of_the_package_folders(dist):
    """Modules, py.typed, the hyper-parameter files and the search spaces: a file under
    wedge_env/, agents/ or training/ that is in no listed package (a new subpackage) fails."""
    layout = wheel_layout()
    (wheel,) = dist.glob("*.whl")
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    tops = {source.split("/")[0] for source in layout}
    assert tops == {"wedge_env", "agents", "training"}
    for path in (f for top in sorted(tops) for f in source_files(top)):
        folder, _, name = path.rpartition("/")
        assert folder in layout, f"{path}: its folder is no package in pyproject.toml"
        assert f"{layout[folder]}/{name}" in names, f"{path} is not in the wheel"
    assert "wedge_env/py.typed" in names  # PEP 561: covers wedge_env.agents and .training too
    assert any(n.startswith("wedge_env/training/hyperparams/search/") for n in names)


def test_an_unpacked_wheel_reads_its_hyperparameters_and_search_spaces(dist, tmp_path):
    """What train, demo and tune open at run time, read through their own readers from the
    unpacked wheel (outside the repo), for every algorithm the CLIs take and every entry of
    every search space."""
    script = (
        "import sys, typing, wedge_env\n"
        "from wedge_env.training.train import Algo\n"
        "from wedge_env.training.hyperparams import HYPERPARAMS_DIR, read_hyperparams\n"
        "from wedge_env.training.tune import read_space\n"
        "assert HYPERPARAMS_DIR.is_relative_to(sys.argv[1]), HYPERPARAMS_DIR\n"
        "for algo in typing.get_args(Algo):\n"
        "    read_hyperparams(HYPERPARAMS_DIR / f'{algo}.yml', wedge_env.ENV_ID)\n"
        "spaces = sorted(p.stem for p in (HYPERPARAMS_DIR / 'search').glob('*.yml'))\n"
        "import yaml\n"
        "for algo in spaces:\n"
        "    path = HYPERPARAMS_DIR / 'search' / f'{algo}.yml'\n"
        "    for env_id in yaml.safe_load(path.read_text()):\n"
        "        read_space(path, env_id)\n"
        "print(' '.join(spaces))\n"
    )
    stdout = run_in_wheel(dist, tmp_path, script)
    searched = {Path(f).stem for f in source_files("training/hyperparams/search")}
    assert searched and set(stdout.split()) == searched


def run_in_wheel(dist: Path, tmp_path: Path, script: str) -> str:
    """The stdout of ``python -c script SITE`` with only the unpacked wheel (SITE) on the
    path, outside the repo; fails on a non-zero exit."""
    (wheel,) = dist.glob("*.whl")
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    env = {**os.environ, "PYTHONPATH": str(site)}
    res = subprocess.run([sys.executable, "-c", script, str(site)], capture_output=True,
                         text=True, timeout=120, cwd=tmp_path, env=env)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


def test_sdist_carries_the_sources_tests_and_docs(dist):
    (sdist,) = dist.glob("*.tar.gz")
    with tarfile.open(sdist) as tf:
        names = {n.split("/", 1)[1] for n in tf.getnames() if "/" in n}
    wanted = ["pyproject.toml", "README.md", "LICENSE", "CHANGELOG.md", "CITATION.cff"]
    for top in (*{s.split("/")[0] for s in wheel_layout()}, "tests"):
        wanted += source_files(top)
    missing = [path for path in wanted if path not in names]
    assert not missing, missing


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


def test_citation_changelog_and_readme_bibtex_agree_with_the_version():
    """CITATION.cff cites this version on its CHANGELOG date, the README's BibTeX says the
    same, and each CHANGELOG date is that of the commit that set the version (in git)."""
    yaml = pytest.importorskip("yaml")
    import wedge_env

    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    dates = dict(re.findall(r"^## (\d+\.\d+\.\d+) \((\d{4}-\d\d-\d\d)\)", (ROOT / "CHANGELOG.md")
                            .read_text(), flags=re.M))  # fmt: skip
    assert cff["type"] == "software" and "preferred-citation" not in cff  # the software
    assert (
        cff["version"] == wedge_env.__version__
        and str(cff["date-released"]) == dates[wedge_env.__version__]
    )
    (paper,) = cff["references"]
    bibtex = re.search(r"```bibtex\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)[1]
    assert (
        f"version = {{{cff['version']}}}" in bibtex
        and f"year    = {{{dates[cff['version']][:4]}}}" in bibtex
    )
    assert f"doi     = {{{paper['doi']}}}" in bibtex and paper["title"] in bibtex
    log = ["git", "-C", str(ROOT), "log", "--reverse", "--format=%H %as", "--"]
    res = subprocess.run([*log, "wedge_env/__init__.py"], capture_output=True, text=True)
    if res.returncode != 0 or not res.stdout.strip():
        pytest.skip("no git history")
    set_on: dict[str, str] = {}
    for commit, day in (line.split() for line in res.stdout.splitlines()):
        show = subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:wedge_env/__init__.py"],
                              capture_output=True, text=True)  # fmt: skip
        version = re.search(r'__version__ = "([^"]+)"', show.stdout)
        if version and version[1] not in set_on:
            set_on[version[1]] = day
    committed = {v: d for v, d in dates.items() if v in set_on}  # a bump may be uncommitted yet
    assert committed == {v: set_on[v] for v in committed}
    assert set(dates) - set(committed) <= {wedge_env.__version__}


def test_an_unpacked_wheel_interpolates_its_fit_table(dist, tmp_path):
    """The fitted textbook's table (wedge_env/fit_table.json) is package data: read from the
    unpacked wheel, it answers the paper's task without a solve; so is the feasible band
    (wedge_env/feasible_region.json) that the distribution id draws from."""
    script = (
        "import sys, wedge_env.fit_table as t, wedge_env.region as r\n"
        "from wedge_env.fit import ENV_LIMITS, FitTarget\n"
        "assert t.__file__.startswith(sys.argv[1]), t.__file__\n"
        "fit = t.shipped_table().lookup(FitTarget(7.0, 3.0, 4.5), ENV_LIMITS)\n"
        "print(fit.reason, round(fit.gamma_w_deg, 2), r.shipped_region().limits['task_version'])\n"
    )
    out = run_in_wheel(dist, tmp_path, script).split()
    assert out == ["fitted", "(table)", "21.1", "v2"]
