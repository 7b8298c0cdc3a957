"""CLI plumbing shared by every ``wedge_env.training`` command: tyro parsing with one-line
errors (:func:`run_cli`), :class:`UserError`, the one ``--env-kwargs`` parser, the missing
extra in one line, ``--gym-packages`` and progress bars."""

from __future__ import annotations

import contextlib
import errno
import importlib
import io
import json
import signal
import sys
import warnings
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


class UserError(Exception):
    """Bad input (a file, an argument); the CLIs print it as one line and exit 2."""

    exit_code = 2


class Interrupted(UserError):
    """SIGINT or SIGTERM before training started (exit status 128 + the signal)."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"stopped by {signal.Signals(signum).name} before training")
        self.exit_code = 128 + signum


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
        useful = [ln for ln in lines if set(ln) - set("-") and not ln.startswith("For full help")]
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
    with ctrl_c_storm() as interrupted:
        try:
            result = run_checked(main, args, prog, check, errors)
        except KeyboardInterrupt:
            quiet_exit(130)
        if interrupted:  # a Ctrl-C that an import's callback swallowed
            quiet_exit(130)
        return result


def run_checked(
    main: Any, args: Any, prog: str, check: Any, errors: tuple[type[BaseException], ...]
) -> Any:
    """``check(args)`` then ``main(args)``, bad input as one line "PROG: error: ..." and its
    exit code."""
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
    except OSError as exc:
        if exc.errno not in OUTPUT_ERRNOS:
            raise
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"{prog}: error: cannot write{where}: {exc.strerror or exc}", file=sys.stderr)
        warnings.filterwarnings("ignore")  # the teardown's (a video writer's "unable to save")
        raise SystemExit(2) from None


@contextlib.contextmanager
def ctrl_c_storm() -> Iterator[list[bool]]:
    """While a command runs, the first SIGINT raises KeyboardInterrupt as usual and the rest of a
    storm is ignored (SIGINT and SIGTERM), so no second interrupt lands in the exit path.  A
    KeyboardInterrupt or :class:`Interrupted` (training's handler) that Python reports as
    unraisable (raised inside a weakref callback of an import lock), or a later SIGINT of
    the storm that Python can no longer hand to a handler (:func:`storm_leftover`), is not
    printed; the yielded list is then non-empty (KeyboardInterrupt) and the caller exits 130,
    or training's handler has recorded the signal and its command exits with it.
    Handlers that are not the default are left alone (training's own, a test's)."""
    interrupted: list[bool] = []
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield interrupted
        return

    def on_sigint(signum: int, frame: Any) -> None:
        for signo in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signo, signal.SIG_IGN)
        interrupted.append(True)
        raise KeyboardInterrupt

    def unraisable(info: Any) -> None:
        if not storm_leftover(info.exc_type, info.exc_value):
            previous_hook(info)

    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    previous_hook = sys.unraisablehook
    try:
        signal.signal(signal.SIGINT, on_sigint)
    except ValueError:  # not the main thread: no handlers to set
        yield interrupted
        return
    sys.unraisablehook = unraisable
    try:
        yield interrupted
    finally:
        sys.unraisablehook = previous_hook
        # After a Ctrl-C, the storm stays ignored until the exit: ours (``interrupted``), or
        # one a command's own handler took and then set to be ignored (training's
        # StopOnSignal): restoring the default handler then would let the storm's next
        # SIGINT kill the exiting process by SIGINT.
        ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        if not interrupted and not ignored:
            for signo, handler in previous.items():
                signal.signal(signo, handler)
        elif ignored:  # however the command ends now (a UserError's exit 2, ...)
            clear_unhandled_interrupt()


def storm_leftover(kind: type[BaseException], exc: BaseException | None) -> bool:
    """Whether an exception Python reports as unraisable is the trace of a Ctrl-C storm: a
    KeyboardInterrupt or training's :class:`Interrupted` raised inside a callback, or CPython's
    OSError for a SIGINT/SIGTERM that arrived before its handler was set to be ignored
    (bpo-43406: "Signal 2 ignored due to race condition")."""
    if issubclass(kind, (KeyboardInterrupt, Interrupted)):
        return True
    races = {
        f"Signal {int(s)} ignored due to race condition" for s in (signal.SIGINT, signal.SIGTERM)
    }
    return issubclass(kind, OSError) and str(exc) in races


#: A write that failed for the output's place, not for the program: a full disk or quota, a
#: file over RLIMIT_FSIZE, a read-only file system.
OUTPUT_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS)


def quiet_exit(code: int) -> None:
    """Exit with ``code`` and no traceback, ignoring further SIGINT/SIGTERM (a Ctrl-C storm).
    A signal still pending (``signal.signal`` runs pending handlers first: a second Ctrl-C
    under Python's default handler raises KeyboardInterrupt there) does not stop it."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        while True:
            try:
                signal.signal(signum, signal.SIG_IGN)
                break
            except KeyboardInterrupt:  # a pending one, handled now: set it again
                continue
            except ValueError:  # not the main thread
                break
    clear_unhandled_interrupt()
    raise SystemExit(code) from None


def clear_unhandled_interrupt() -> None:
    """Clear CPython's record of an unhandled KeyboardInterrupt, once SIGINT is ignored.

    CPython (3.8+, bpo-1054041) sets a process-wide flag when a KeyboardInterrupt leaves the
    code of an ``exec``/``eval`` of a string (dataclasses and namedtuple build their methods
    so: a Ctrl-C during an import often lands there), and under ``python -m``
    ``Py_RunMain`` then ends the process by SIGINT after finalising, even though the program
    caught the interrupt and raised SystemExit: exit -2 with nothing printed, 3 in 40 loaded
    runs here (the console scripts and ``-c`` exit through another path).  Every string
    ``exec`` clears the flag first and sets it only if it is interrupted itself, so one that
    cannot be (``"pass"``, with SIGINT ignored) clears it."""
    exec("pass")


def invoked(prog: str) -> str:
    """The command line this process was started with, as PROG ARGS (for the files it names)."""
    import shlex

    return f"{prog} {shlex.join(sys.argv[1:])}".strip()


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def env_kwargs_arg(
    value: str | dict[str, Any], flag: str = "--env-kwargs", what: str = "env arguments"
) -> dict[str, Any]:
    """The env arguments of ``--env-kwargs`` (a JSON object, or a mapping already parsed);
    UserError unless it is an object without ``render_mode`` (each command picks that).
    ``flag`` and ``what`` name another JSON-object flag in the message."""
    try:
        kwargs = json.loads(value) if isinstance(value, str) else value
        why = ""
    except json.JSONDecodeError as exc:
        kwargs, why = None, f" (not JSON: {exc})"
    if not isinstance(kwargs, dict) or "render_mode" in kwargs:
        raise UserError(
            f"{flag}: expected a JSON object of {what} (no render_mode), got {value!r}{why}"
        )
    return dict(kwargs)


#: Top-level modules that an extra installs: the extra a missing one names, None where that is
#: the command's own (tyro, PyYAML and pygame are in several); any other missing module is a bug.
EXTRA_MODULES: dict[str, str | None] = {
    **dict.fromkeys(("tyro", "yaml", "pygame", "matplotlib")),
    **dict.fromkeys(
        ("stable_baselines3", "torch", "tqdm", "rich", "tensorboard", "rliable", "arch", "pandas"),
        "train",
    ),
    **dict.fromkeys(("moviepy", "PIL"), "record"),
    "optuna": "tune",
}


def check_eval_env(env_id: str, eval_env_id: str) -> None:
    """Refuse an ``--eval-env-id`` that Gymnasium does not know or whose spaces differ from
    ``env_id``'s (another version: the policy could not act on it), naming the difference."""
    import gymnasium as gym

    for flag, name in (("--env-id", env_id), ("--eval-env-id", eval_env_id)):
        try:
            gym.spec(name)
        except gym.error.Error as exc:
            raise UserError(f"{flag} {name}: {one_line(exc)}") from None
    train_env, eval_env = gym.make(env_id), gym.make(eval_env_id)
    try:
        for name in ("observation_space", "action_space"):
            a, b = getattr(train_env, name), getattr(eval_env, name)
            if a != b:
                raise UserError(
                    f"--eval-env-id {eval_env_id}: its {name} {b} is not that of --env-id "
                    f"{env_id} ({a}); evaluate on an id of the same version"
                )
    finally:
        train_env.close()
        eval_env.close()


def missing_extra(exc: BaseException, extra: str, what: str = "this command") -> str | None:
    """The one line for a module of an extra that is not installed, e.g. 'this command needs
    the [train] extra: pip install "wedge-env[train]" (No module named 'tyro')' (``extra``: the
    command's own, for a module in several); None when ``exc`` is something else."""
    name = (getattr(exc, "name", None) or "").split(".")[0]
    if not isinstance(exc, ModuleNotFoundError) or name not in EXTRA_MODULES:
        return None
    extra = EXTRA_MODULES[name] or extra
    return f'{what} needs the [{extra}] extra: pip install "wedge-env[{extra}]" ({exc})'


def import_gym_packages(names: Sequence[str]) -> None:
    """rl-zoo3's ``--gym-packages``: import these modules before making an env, so that the
    env ids they register can be made. The user names them; importing runs their code."""
    for name in names:
        try:
            importlib.import_module(name)
        except Exception as exc:  # the user's module: any failure to import it is theirs
            raise UserError(
                f"--gym-packages {name}: {type(exc).__name__}: {one_line(exc)}"
            ) from None


def progress(iterable: Iterable[T] | None = None, *, enabled: bool = True, **kwargs: Any) -> Any:
    """A tqdm progress bar on stderr (``tqdm(iterable, **kwargs)``), off unless ``enabled``
    and stderr is a terminal; tqdm is imported only when the bar shows."""
    if enabled and sys.stderr.isatty():
        from tqdm import tqdm

        return tqdm(iterable, **kwargs)
    return _NoBar(iterable)


class _NoBar:
    """What :func:`progress` returns when the bar is off: the iterable, ``update`` and ``close``
    doing nothing."""

    def __init__(self, iterable: Iterable[Any] | None) -> None:
        self.iterable = iterable

    def __iter__(self) -> Iterator[Any]:
        return iter(self.iterable or ())

    def __enter__(self) -> _NoBar:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def update(self, n: float = 1) -> None:
        return None

    def set_postfix_str(self, s: str = "") -> None:
        return None

    def close(self) -> None:
        return None
