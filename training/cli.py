"""CLI plumbing shared by every ``wedge_env.training`` command: tyro parsing with one-line
errors (:func:`run_cli`), :class:`UserError`, and the one ``--env-kwargs`` parser."""

from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path
from typing import Any


class UserError(Exception):
    """Bad input (a file, an argument); the CLIs print it as one line and exit 2."""

    exit_code = 2


def parse_args(args_type: Any, prog: str, **kwargs: Any) -> Any:
    """``tyro.cli(args_type, prog=prog)``, with tyro's boxed parse errors as one line on
    stderr ("PROG: error: ..."; exit 2); ``--help`` prints as usual."""
    import tyro

    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            return tyro.cli(args_type, prog=prog, **kwargs)
    except SystemExit as exc:
        text = captured.getvalue()
        if exc.code != 2 or not text.strip():
            sys.stderr.write(text)
            raise
        lines = [line.strip(" │╭╮╰╯─┃━") for line in text.splitlines()]
        useful = [ln for ln in lines if ln and not ln.startswith("For full helptext")]
        message = "; ".join(dict.fromkeys(useful[1:] or useful))  # skip the box title
        print(f"{prog}: error: {' '.join(message.split())}", file=sys.stderr)
        raise SystemExit(2) from None


def run_cli(main: Any, args_type: Any, prog: str, *, check: Any = None,
            errors: tuple[type[BaseException], ...] = (), **kwargs: Any) -> Any:  # fmt: skip
    """The body of every CLI: parse ``args_type`` with tyro, run ``check(args)`` (a user error
    among ``errors``), then ``main(args)``, whose result it returns.  Bad input (those errors, or
    a UserError from either) prints one line "PROG: error: ..." and exits with its exit_code.
    Started as a console script (``wedge-evaluate``), PROG is the script's name."""
    script = Path(sys.argv[0]).name
    prog = script if script.startswith("wedge-") else prog
    args = parse_args(args_type, prog, **kwargs)
    try:
        try:
            if check is not None:
                check(args)
        except errors as exc:
            raise UserError(one_line(exc)) from None
        return main(args)
    except UserError as exc:
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        raise SystemExit(exc.exit_code) from None


def invoked(prog: str) -> str:
    """The command line this process was started with, as PROG ARGS (for the files it names)."""
    import shlex

    return f"{prog} {shlex.join(sys.argv[1:])}".strip()


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def env_kwargs_arg(value: str | dict[str, Any]) -> dict[str, Any]:
    """The env arguments of ``--env-kwargs`` (a JSON object, or a mapping already parsed);
    UserError unless it is an object without ``render_mode`` (each command picks that)."""
    try:
        kwargs = json.loads(value) if isinstance(value, str) else value
        why = ""
    except json.JSONDecodeError as exc:
        kwargs, why = None, f" (not JSON: {exc})"
    if not isinstance(kwargs, dict) or "render_mode" in kwargs:
        raise UserError(
            f"--env-kwargs: expected a JSON object of env arguments (no render_mode), "
            f"got {value!r}{why}"
        )
    return dict(kwargs)
