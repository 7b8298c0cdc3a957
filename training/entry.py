"""Console scripts (``wedge-train``, ``wedge-evaluate``, ``wedge-watch``): name the missing
extra instead of failing with a traceback when wedge-env was installed without it."""

from __future__ import annotations

import importlib
import importlib.util
import sys

#: script: (module, the extra that installs its needs, the modules it needs)
NEEDS = {
    "wedge-train": ("train", "train", ("tyro", "yaml", "stable_baselines3", "torch")),
    "wedge-evaluate": ("evaluate", "train", ("tyro", "yaml", "rliable", "matplotlib")),
    "wedge-watch": ("watch", "record", ("tyro", "yaml", "pygame")),
}


def run(script: str) -> None:
    module, extra, needs = NEEDS[script]
    missing = [name for name in needs if importlib.util.find_spec(name) is None]
    if missing:
        hint = f'pip install "wedge-env[{extra}]"'
        print(f"{script}: needs {', '.join(missing)}: {hint}", file=sys.stderr)
        sys.exit(2)
    importlib.import_module(f"wedge_env.training.{module}").cli()


def train() -> None:
    run("wedge-train")


def evaluate() -> None:
    run("wedge-evaluate")


def watch() -> None:
    run("wedge-watch")
