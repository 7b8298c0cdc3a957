"""Every shell command of the README runs: each one, as written, with arguments appended that
shrink it to seconds (fewer steps, a temporary output folder).  A README command missing from
HOW fails the test, so the README cannot grow a command that no test runs.  The commands and
the README's Python examples run in a venv that holds only the built wheel (tests/_wheel.py:
the test venv's installed dependencies, not the checkout), so what they read at run time
(hyper-parameter files, the tune search spaces, the fit table) must be in the wheel."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from _wheel import build, wheel_venv

import wedge_env

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
TINY_PPO = (
    "--n-timesteps 512 --hyperparams {tmp}/ppo.yml --eval-freq 256 --eval-episodes 1"
    " --no-progress-bar"
)
#: README command -> (appended arguments, or None: run elsewhere, with the reason)
HOW: dict[str, str | tuple[None, str]] = {
    "make demo": (None, "python -m wedge_env.training.demo, its code, runs below"),
    "make test": (None, "it is what CI runs (.ci/run)"),
    'pip install -e ".[train]"': (None, "make install did it ([dev]); extras checked below"),
    'pip install -e ".[tune]"': (None, "as above; the commands below run from the built wheel"),
    'pip install -e ".[zoo]"': (None, "as above"),
    "wedge-watch textbook": "--max-steps 20",
    "wedge-watch fitted --record videos": "--max-steps 20 --gif-every 10",
    "wedge-watch results/models/ppo_s0 --record videos": "--max-steps 20 --gif-every 10",
    "python -m wedge_env.play": "",  # runs until a key quits it: it must still run after 10 s
    "wedge-train --algo ppo --seed 0": f"{TINY_PPO} --out {{tmp}}/runs --name RUN",
    "wedge-train --algo sac --seed 0": "--n-timesteps 200 --hyperparams {tmp}/sac.yml --eval-freq 0"
    " --out {tmp}/runs --no-progress-bar",
    "wedge-train --algo ppo --env-kwargs '{\"slope_deg\": [5, 9]}' --out runs --name ppo_random":
    f"{TINY_PPO} --out {{tmp}}/runs --name RUN_B",
    "wedge-train --algo ppo --resume runs/RUN --n-timesteps 500000":
    f"{TINY_PPO} --out {{tmp}}/runs",
    "wedge-evaluate --run ppo_s0=runs/RUN_A --run ppo_s1=runs/RUN_B --out runs/evaluation":
    "--episodes 1 --reps 20 --no-figures --env-kwargs '{\"max_episode_steps\": 50}'",
    "python -m wedge_env.training.tune --algo ppo --n-trials 20":
    (None, "hours; the smoke line below runs the same study, one trial cut by --budget"),
    "python -m wedge_env.training.tune --algo ppo --n-trials 1 --budget wall 10": "--budget wall 3",
    "python -m rl_zoo3.train --algo ppo --env WedgeTurn-v1 --gym-packages wedge_env "
    "-conf training/hyperparams/ppo.yml":
    "-n 512 --hyperparams n_envs:2 n_steps:128 batch_size:128 --eval-freq -1 -f {tmp}/zoo_train",
    "python -m wedge_env.training.collect results/models/ppo_s0 --which final --zoo logs": "",
    "python -m rl_zoo3.enjoy --algo ppo --env WedgeTurn-v1 --gym-packages wedge_env -f logs "
    "--exp-id 1": "--no-render -n 100",
    "python -m wedge_env.training.evaluate --policy my_controller:act":
    "--policies textbook --episodes 1 --reps 20 --no-figures --out {tmp}/mine "
    "--env-kwargs '{\"max_episode_steps\": 50}'",
    "python -c \"import runpy, sys, wedge_env; sys.argv[0] = 'record_video'; "
    "runpy.run_module('rl_zoo3.record_video', run_name='__main__')\" --algo ppo --env "
    "WedgeTurn-v1 -f logs --exp-id 1 --deterministic -o videos/zoo": "-n 50",
}  # fmt: skip


#: The README's "my_controller.py": brake on both skis, whatever it sees.
MY_CONTROLLER = """
import numpy as np


def act(obs):
    return np.array([0.0, 1.0, 1.0, 1.0, 1.0], dtype=np.float32)
"""


def readme_commands() -> list[str]:
    """The commands of the README's bash blocks: continuations joined, comments dropped."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", README.read_text(), flags=re.S):
        for line in block.replace("\\\n", " ").splitlines():
            command = " ".join(line.split("#")[0].split())
            if command:
                commands.append(command)
    return commands


def test_every_readme_command_has_a_way_to_run() -> None:
    assert set(readme_commands()) == set(HOW)


def test_the_readme_pip_lines_name_extras_that_exist() -> None:
    tomllib = pytest.importorskip("tomllib")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"]
    named = [m for c in readme_commands() if c.startswith("pip ")
             for m in re.findall(r"\[([\w,-]+)\]", c)]  # fmt: skip
    assert named and {e for m in named for e in m.split(",")} <= set(extras)
    assert "tune" in named and "optuna" in " ".join(extras["tune"])


def test_the_readme_loads_a_committed_run_and_plain_ppo_load_does_worse(monkeypatch) -> None:
    """The README's load_run example runs as written; the same model through a bare
    ``PPO.load``, without its VecNormalize statistics, scores far lower on that episode."""
    from stable_baselines3 import PPO

    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    (block,) = [b for b in blocks if "load_run(" in b]
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    policy, with_stats = namespace["policy"], namespace["episode_return"]
    bare = PPO.load("results/models/ppo_s0/model.zip", device="cpu")
    env = policy.make_env()
    obs, _ = env.reset(seed=1000)
    without, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(bare.predict(obs, deterministic=True)[0])
        without, done = without + float(reward), terminated or truncated
    assert with_stats > 80 and without < with_stats / 2, (with_stats, without)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A working directory with results/ linked in, and tiny hyper-parameter files."""
    tmp = tmp_path_factory.mktemp("readme")
    (tmp / "results").symlink_to(ROOT / "results")
    (tmp / "training").symlink_to(ROOT / "training")
    ppo = {"policy": "MlpPolicy", "n_envs": 2, "n_steps": 128, "batch_size": 128, "n_epochs": 1,
           "normalize": {"norm_obs": True}, "policy_kwargs": {"net_arch": [8]}}  # fmt: skip
    sac = {"policy": "MlpPolicy", "n_envs": 2, "learning_starts": 64, "batch_size": 32,
           "buffer_size": 1000, "policy_kwargs": {"net_arch": [8]}}  # fmt: skip
    ids = dict.fromkeys([wedge_env.ENV_ID, "WedgeTurn-v1"])  # the default; v1 for rl-zoo3's lines
    (tmp / "ppo.yml").write_text(yaml.safe_dump({i: ppo for i in ids}))
    (tmp / "sac.yml").write_text(yaml.safe_dump({i: sac for i in ids}))
    (tmp / "my_controller.py").write_text(MY_CONTROLLER)
    return tmp


@pytest.fixture(scope="module")
def wheel_python(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The python of a fresh venv with only the wheel built from this checkout."""
    pytest.importorskip("build")
    dist = build(tmp_path_factory.mktemp("src"), tmp_path_factory.mktemp("dist"), "--wheel")
    (wheel,) = dist.glob("*.whl")
    return wheel_venv(wheel, tmp_path_factory.mktemp("wheel") / "venv")


def run(command: str, workdir: Path, timeout: float = 300,
        python: Path = Path(sys.executable)) -> subprocess.CompletedProcess:  # fmt: skip
    """``command`` in ``workdir``: ``python`` is ``python``, a console script is its own in
    ``python``'s bin folder."""
    argv = shlex.split(command)
    if argv[0] == "python":
        argv[0] = str(python)
    elif not argv[0].startswith("/"):  # a console script of that venv
        argv[0] = str(python.with_name(argv[0]))
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
    return subprocess.run(argv, cwd=workdir, env=env, capture_output=True, text=True,
                          timeout=timeout)  # fmt: skip


def test_every_readme_command_runs(workdir: Path, wheel_python: Path) -> None:
    """In README order, so that train makes the runs that resume and evaluate name; from the
    wheel's venv, as are the README's Python examples, after them."""
    for command in readme_commands():
        extra = HOW[command]
        if isinstance(extra, tuple):
            continue
        if command == "python -m wedge_env.play":  # opens its (dummy) window, waits for keys
            with pytest.raises(subprocess.TimeoutExpired):  # (scripted keys: env/test_play.py)
                run(command, workdir, timeout=10, python=wheel_python)
            continue
        shrunk = f"{command} {extra}".replace("{tmp}", str(workdir))
        shrunk = shrunk.replace("runs/RUN_A", f"{workdir}/runs/RUN").replace(
            "runs/RUN_B", f"{workdir}/runs/RUN_B"
        )
        shrunk = shrunk.replace("--resume runs/RUN", f"--resume {workdir}/runs/RUN")
        result = run(shrunk, workdir, python=wheel_python)
        assert result.returncode == 0, f"{shrunk}\n{result.stderr[-3000:]}"
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    for i, block in enumerate(blocks):
        (workdir / f"readme_example_{i}.py").write_text(block)
        result = run(f"python readme_example_{i}.py", workdir, python=wheel_python)
        assert result.returncode == 0, f"README example {i}\n{result.stderr[-3000:]}"
    assert len(list((workdir / "runs" / "tune").glob("*/trial_000/model.zip"))) == 1
    assert {p.suffix for p in (workdir / "videos").iterdir()} >= {".mp4", ".gif"}
    assert (workdir / "runs" / "evaluation" / "comparison.md").is_file()
    mine = json.loads((workdir / "mine" / "comparison.json").read_text())["policies"]
    assert list(mine) == ["textbook", "act"] and mine["act"]["path"] == "my_controller:act"
    assert list((workdir / "videos" / "zoo").glob("*.mp4"))  # rl_zoo3.record_video's
    assert (workdir / "logs" / "ppo" / "WedgeTurn-v1_1" / "WedgeTurn-v1.zip").is_file()
    # What the commands wrote where they ran (but for this test's own files and redirections)
    # is ignored by git, so that running them in the checkout leaves `git status` clean.
    ours = {"results", "training", "my_controller.py"}  # the user's file, written above
    ours |= {f"readme_example_{i}.py" for i in range(len(blocks))}
    ours |= set(re.findall(r"\{tmp\}/([\w.-]+)", str(HOW)))
    written = sorted(p.name + "/" * p.is_dir() for p in workdir.iterdir() if p.name not in ours)
    assert written, "the README commands wrote nothing into their working directory"
    check = ["git", "-C", str(ROOT), "check-ignore", "--no-index", "--verbose", "--non-matching"]
    res = subprocess.run([*check, *written], capture_output=True, text=True)
    unignored = [line.split("\t")[-1] for line in res.stdout.splitlines() if line.startswith("::")]
    assert res.returncode in (0, 1) and not unignored, f"not in .gitignore: {unignored}"


def test_demo_trains_and_compares(workdir: Path) -> None:
    command = (f"python -m wedge_env.training.demo --n-timesteps 4096 --episodes 2 "
               f"--runs {workdir}/demo_runs --out {workdir}/demo --no-progress-bar "
               f"--generalist {ROOT}/results/models/gen_jppo_s1")  # fmt: skip
    result = run(command, workdir, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "ppo_demo" in (workdir / "demo" / "comparison.md").read_text()
    header = "| policy | mean return | IQM [95 % CI] |"
    first, second = result.stdout.split(header)[1:3]
    names = [line.split("|")[1].strip() for line in first.strip().splitlines()[1:] if "|" in line]
    assert names[:5] == ["textbook", "fitted", "straight", "random", "ppo_demo"]
    assert "The committed generalist" in first
    grid_names = [line.split("|")[1].strip() for line in second.strip().splitlines()[1:]
                  if line.startswith("|")]  # fmt: skip
    assert grid_names == ["fitted", "straight", "generalist"]
    assert "generalist" in (workdir / "demo" / "generalist" / "comparison.md").read_text()
    assert "it/s" not in result.stderr  # no progress bar off a terminal


def make_recipe(target: str) -> str:
    """The command line of a Makefile target's recipe, with $(PY) as this interpreter."""
    text = (ROOT / "Makefile").read_text()
    recipe = re.search(rf"^{target}:.*\n\t(.+)$", text, flags=re.M)
    assert recipe, target
    return recipe.group(1).replace("$(PY)", "python")


def test_make_demo_writes_only_into_ignored_folders() -> None:
    """``make demo`` runs the demo with its defaults: every one of its outputs is git-ignored
    (``--out results/demo`` regenerates the committed demo only when asked)."""
    from wedge_env.training.demo import Args

    assert make_recipe("demo") == (
        "python -m wedge_env.training.demo --generalist results/models/gen_jppo_s1"
    )
    assert (ROOT / "results/models/gen_jppo_s1/config.yaml").is_file()
    outputs = [str(Args().runs), str(Args().out)]
    res = subprocess.run(["git", "-C", str(ROOT), "check-ignore", "--no-index", *outputs],
                         capture_output=True, text=True)  # fmt: skip
    assert res.stdout.split() == outputs, res.stdout


def test_make_audit_rewrites_the_committed_audit_unchanged(tmp_path: Path) -> None:
    """``make audit`` writes results/audit; run into a scratch folder, its tables equal the
    committed ones (but for the --out its command names), so `git status` stays clean after
    it.  The figures are drawn from the same episodes (and PNGs carry no metadata)."""
    command = make_recipe("audit")
    assert command.endswith(" --out results/audit")
    result = run(command.replace("results/audit", str(tmp_path)), tmp_path, 900)
    assert result.returncode == 0, result.stderr[-3000:]
    committed = ROOT / "results" / "audit"
    for name in ("comparison.json", "comparison.md"):
        new = (tmp_path / name).read_text().replace(str(tmp_path), "results/audit")
        assert new == (committed / name).read_text(), f"results/audit/{name} is stale: make audit"
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(
        p.name for p in (committed / "figures").iterdir()
    )
