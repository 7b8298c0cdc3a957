"""The console scripts name the missing extra (exit 2) instead of a traceback."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

from wedge_env.training import entry


def test_a_missing_extra_is_named(monkeypatch, capsys):
    real = importlib.util.find_spec

    def find_spec(name, *args):
        return None if name == "stable_baselines3" else real(name, *args)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    with pytest.raises(SystemExit) as exc:
        entry.train()
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1
        and 'pip install "wedge-env[train]"' in err
        and "stable_baselines3" in err
    )


def test_the_scripts_run_when_the_extra_is_there():
    code = (
        "import sys; sys.argv = ['wedge-train', '--help']; "
        "import wedge_env.training.entry as e; e.train()"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and "--algo" in res.stdout


def test_a_console_script_names_itself_in_errors(tmp_path):
    code = ("import sys; sys.argv = ['/x/bin/wedge-evaluate', '--episodes', '0', '--out', "
            f"{str(tmp_path)!r}]; import wedge_env.training.entry as e; e.evaluate()")  # fmt: skip
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and res.stderr.startswith("wedge-evaluate: error: --episodes")


#: Installed as sitecustomize.py: imports of the modules in $BLOCK_MODULES (top-level names, or
#: exact dotted ones) fail as they do where the extra is not installed.
BLOCKER = """
import os, sys

BLOCK = set(filter(None, os.environ.get("BLOCK_MODULES", "").split(",")))


class Block:
    def find_spec(self, name, path=None, target=None):
        if name in BLOCK or name.split(".")[0] in BLOCK:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, Block())
"""
TRAINING = Path(entry.__file__).parent
COMMANDS = sorted(p.stem for p in TRAINING.glob("*.py")
                  if 'if __name__ == "__main__":' in p.read_text())  # fmt: skip


def without(blocked: str, argv: list[str], tmp_path: Path) -> subprocess.CompletedProcess:
    """Run ``argv`` in a Python where the modules ``blocked`` (comma-separated) are missing."""
    (tmp_path / "sitecustomize.py").write_text(BLOCKER)
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "BLOCK_MODULES": blocked,
           "SDL_VIDEODRIVER": "dummy"}  # fmt: skip
    return subprocess.run(argv, capture_output=True, text=True, timeout=300, env=env,
                          cwd=tmp_path)  # fmt: skip


def test_the_blocker_blocks(tmp_path):
    res = without("tyro", [sys.executable, "-c", "import tyro"], tmp_path)
    assert res.returncode == 1 and "No module named 'tyro'" in res.stderr


@pytest.mark.parametrize("module", COMMANDS)
def test_python_m_names_the_missing_extra_in_one_line(module, tmp_path):
    assert {"train", "evaluate", "watch", "tune"} <= set(COMMANDS)
    res = without("tyro", [sys.executable, "-m", f"wedge_env.training.{module}", "--help"],
                  tmp_path)  # fmt: skip
    extra = entry.EXTRA.get(module, "train")
    assert res.returncode == 2 and res.stderr == (
        f"python -m wedge_env.training.{module}: error: this command needs the [{extra}] extra: "
        f"pip install \"wedge-env[{extra}]\" (No module named 'tyro')\n"
    )


def test_a_missing_module_of_no_extra_is_still_a_traceback(tmp_path):
    """A bug (a module of wedge-env itself missing) is not passed off as the user's install."""
    argv = [sys.executable, "-m", "wedge_env.training.evaluate", "--help"]
    res = without("wedge_env.training.report", argv, tmp_path)
    assert res.returncode == 1 and "Traceback" in res.stderr and "extra" not in res.stderr


def test_a_console_script_names_the_extra_of_a_module_missing_at_import(tmp_path):
    res = without("tyro", [str(Path(sys.executable).with_name("wedge-train")), "--help"], tmp_path)
    assert res.returncode == 2 and res.stderr == (
        'wedge-train: error: this command needs the [train] extra: pip install "wedge-env[train]" '
        "(No module named 'tyro')\n"
    )


def test_watching_a_run_with_only_record_names_train(tmp_path):
    run = Path(entry.__file__).parents[1] / "results" / "models" / "ppo_s0"
    script = str(Path(sys.executable).with_name("wedge-watch"))
    res = without("stable_baselines3,torch", [script, str(run), "--record", "v", "--max-steps",
                                              "5"], tmp_path)  # fmt: skip
    assert res.returncode == 2 and res.stderr == (
        "wedge-watch: error: watching a run needs the [train] extra: pip install "
        "\"wedge-env[train]\" (No module named 'stable_baselines3')\n"
    )
    builtin = without("stable_baselines3,torch", [script, "textbook", "--record", "v",
                                                  "--max-steps", "5"], tmp_path)  # fmt: skip
    assert builtin.returncode == 0, builtin.stderr  # a built-in needs only [record]


@pytest.mark.skipif(sys.version_info < (3, 11), reason="the hint is an exception note (3.11+)")
@pytest.mark.parametrize(
    ("blocked", "what"), [("yaml", "load_run"), ("stable_baselines3,torch", "loading an SB3 run")]
)
def test_load_run_without_train_ends_in_the_extra(blocked, what, tmp_path):
    """The Python API has no one-line error, but the traceback's last line names the extra."""
    run = Path(entry.__file__).parents[1] / "results" / "models" / "ppo_s0"
    code = f"from wedge_env.agents import load_run; load_run({str(run)!r})"
    res = without(blocked, [sys.executable, "-c", code], tmp_path)
    module = blocked.split(",")[0]
    assert res.returncode == 1 and res.stderr.strip().splitlines()[-2:] == [
        f"ModuleNotFoundError: No module named '{module}'",
        f'{what} needs the [train] extra: pip install "wedge-env[train]"',
    ]
