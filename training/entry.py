"""Console scripts (``wedge-train``, ``wedge-evaluate``, ``wedge-watch``) and ``python -m
wedge_env.training.MODULE``: a missing extra is named in one line, "PROG: error: this command
needs the [EXTRA] extra: pip install ..." (exit 2), instead of a traceback, when wedge-env was
installed without it."""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from typing import Any

from wedge_env.training.cli import missing_extra, quiet_exit

#: script: (module, the extra that installs its needs, the modules it needs)
NEEDS = {
    "wedge-train": ("train", "train", ("tyro", "yaml", "stable_baselines3", "torch")),
    "wedge-evaluate": ("evaluate", "train", ("tyro", "yaml", "rliable", "matplotlib")),
    "wedge-watch": ("watch", "record", ("tyro", "yaml", "pygame")),
}
#: python -m wedge_env.training.MODULE: the extra of the commands not in [train]
EXTRA = {"watch": "record", "tune": "tune"}


def fail(prog: str, message: str) -> None:
    print(f"{prog}: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def run(script: str) -> None:
    try:
        start(script)
    except KeyboardInterrupt:  # Ctrl-C while the command is imported
        quiet_exit(130)


def start(script: str) -> None:
    module, extra, needs = NEEDS[script]
    for name in needs:  # before the command's work: rliable is only imported after rollouts
        try:
            if importlib.util.find_spec(name) is None:
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        except ModuleNotFoundError as exc:
            fail(script, missing_extra(exc, extra) or str(exc))
    try:
        importlib.import_module(f"wedge_env.training.{module}").cli()
    except ModuleNotFoundError as exc:
        if (message := missing_extra(exc, extra)) is None:
            raise
        fail(script, message)


def explain_missing_extras() -> None:
    """While ``python -m wedge_env.training.MODULE`` is located (``wedge_env/training/
    __init__.py`` calls this then): a missing extra that ends the process is one line, exit 2.
    Any other uncaught exception is printed as before."""
    argv = list(getattr(sys, "orig_argv", ()))
    target = argv[argv.index("-m") + 1] if "-m" in argv[:-1] else "wedge_env.training"
    prog, extra = f"python -m {target}", EXTRA.get(target.rpartition(".")[2], "train")
    previous = sys.excepthook

    def hook(kind: type[BaseException], exc: BaseException, tb: Any) -> None:
        if isinstance(exc, KeyboardInterrupt):  # Ctrl-C before the command's own handling
            sys.stderr.flush()
            os._exit(130)
        if (message := missing_extra(exc, extra)) is None:
            previous(kind, exc, tb)
        else:
            fail(prog, message)

    sys.excepthook = hook


def train() -> None:
    run("wedge-train")


def evaluate() -> None:
    run("wedge-evaluate")


def watch() -> None:
    run("wedge-watch")
