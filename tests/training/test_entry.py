"""The console scripts name the missing extra (exit 2) instead of a traceback."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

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
