"""Console scripts (``wedge-train``, ``wedge-evaluate``): name the missing extra instead of
failing with a traceback when wedge-env was installed without ``[train]``."""

from __future__ import annotations

import importlib
import importlib.util
import sys

NEEDS = {
    "wedge-train": ("training.train", ("tyro", "yaml", "stable_baselines3", "torch")),
    "wedge-evaluate": ("training.evaluate", ("tyro", "yaml", "rliable", "matplotlib")),
}


def run(script: str) -> None:
    module, needs = NEEDS[script]
    missing = [name for name in needs if importlib.util.find_spec(name) is None]
    if missing:
        print(
            f'{script}: needs {", ".join(missing)}: pip install "wedge-env[train]"', file=sys.stderr
        )
        sys.exit(2)
    importlib.import_module(module).cli()


def train() -> None:
    run("wedge-train")


def evaluate() -> None:
    run("wedge-evaluate")
