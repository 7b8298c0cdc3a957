"""Writing results: atomic files with the umask's mode, Markdown tables, number format and
the figure style.

Every CLI writes through here.  A file is written to a temporary sibling, flushed to disk,
given the mode a plain ``open()`` would give it (0666 less the umask, not mkstemp's
0600), and moved into place with ``os.replace``: a reader sees the old file or the new
one, never half of one, however the writer stops.  Matplotlib is imported only by the figure
helpers (Agg backend); PNGs carry no metadata, so an unchanged figure regenerates without a diff.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import secrets
import shutil
import tempfile
import textwrap
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wedge_env.training.cli import UserError


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, ``os.replace``).  The
    temporary file is created with mode 0666, so the kernel applies the umask, as ``open()``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_staged(folder: Path, write: Callable[[Path], None]) -> Path:
    """``write(staging)`` fills ``.NAME.PID.tmp`` beside ``folder``, which is then renamed to
    ``folder`` (the previous one moved aside first, then removed): a reader finds the
    previous folder or the new one, each complete.  A previous copy stranded as
    ``.NAME.PID.old`` by a writer killed between the renames is put back first."""
    staging = folder.with_name(f".{folder.name}.{os.getpid()}.tmp")
    old = staging.with_suffix(".old")
    stranded = sorted(folder.parent.glob(f".{folder.name}.*.old"), key=os.path.getmtime)
    if stranded and not folder.exists():  # a writer killed between its two renames
        os.replace(stranded.pop(), folder)
    for path in stranded:  # older copies than the one in place
        shutil.rmtree(path, ignore_errors=True)
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    write(staging)
    if folder.exists():
        os.replace(folder, old)
    os.replace(staging, folder)
    shutil.rmtree(old, ignore_errors=True)
    return folder


def writable_folder(path: Path, flag: str = "--out") -> Path:
    """Create the folder ``path`` if missing and prove that files can be written into it,
    before any work; a UserError naming ``flag`` and the reason otherwise."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError as exc:
        raise UserError(f"{flag} {path}: cannot write there ({exc.strerror or exc})") from None
    return path


@contextlib.contextmanager
def seeded_numpy(seed: int = 0) -> Iterator[None]:
    """NumPy's global generator seeded inside the block and restored after it: rliable's
    bootstrap draws from ``np.random`` whatever ``random_state`` it is given."""
    state = np.random.get_state()  # noqa: NPY002 (the legacy global is what rliable reads)
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def write_text(path: str | Path, text: str) -> Path:
    """Atomically write UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, obj: Any) -> Path:
    """Atomically write ``obj`` as indented JSON with a trailing newline (stable key order)."""
    return write_text(path, json.dumps(obj, indent=2, ensure_ascii=False) + "\n")


def fmt(value: Any, digits: int = 3) -> str:
    """A table cell: floats of 100 or more with one decimal, smaller ones to ``digits``
    significant digits, NaN as "–", everything else as ``str``."""
    if isinstance(value, bool) or not isinstance(value, float | int):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        return "–" if math.isnan(value) else ("∞" if value > 0 else "−∞")
    return f"{value:.1f}" if abs(value) >= 100 else f"{value:.{digits}g}"


def markdown_table(
    header: Sequence[str], rows: Sequence[Sequence[Any]], align: str | None = None
) -> str:
    """A GitHub Markdown table; ``align`` is one character per column ("l" or "r",
    default: left for the first column, right for the others)."""
    align = align or "l" + "r" * (len(header) - 1)
    rule = ["---" if a == "l" else "---:" for a in align]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(fmt(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def rounded(obj: Any, digits: int = 6) -> Any:
    """``obj`` with every float rounded to ``digits`` significant digits (stable JSON)."""
    if isinstance(obj, float):
        return float(f"{obj:.{digits}g}") if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: rounded(v, digits) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [rounded(v, digits) for v in obj]
    return obj


#: Colours of the two turn directions, used by every figure that tells them apart.
LEFT_TURN_COLOR, RIGHT_TURN_COLOR = "tab:blue", "tab:red"
#: A qualitative cycle for comparing several runs (policies, parameter sets).
SERIES_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
                 "tab:pink", "tab:gray", "tab:olive", "tab:cyan")  # fmt: skip
STYLE = {"figure.dpi": 100, "savefig.dpi": 130, "font.size": 10, "axes.titlesize": 11,
         "axes.labelsize": 10, "legend.fontsize": 9, "axes.grid": True, "grid.alpha": 0.3,
         "lines.linewidth": 1.6}  # fmt: skip


def new_figure(
    nrows: int = 1, ncols: int = 1, *, width: float = 7.0, row_height: float = 2.6,
    sharex: bool | str = False, title: str | None = None,
) -> tuple[Any, np.ndarray]:  # fmt: skip
    """A figure in the project style and its axes as a 2-D array (``squeeze=False``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(nrows, ncols, figsize=(width, row_height * nrows), sharex=sharex,
                                 squeeze=False, layout="constrained")  # fmt: skip
        if title:  # wrapped to the figure's width: about 11 characters an inch at 11 pt
            fig.suptitle(textwrap.fill(title, width=int(11 * width)))
        for ax in axes.flat:
            ax.grid(True, alpha=STYLE["grid.alpha"])
    return fig, axes


def add_direction_arrows(ax: Any, x: Any, y: Any, *, n: int = 3, color: str = "k") -> None:
    """Draw ``n`` arrowheads along the polyline (x, y), pointing from its start to its end."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    for frac in np.linspace(0.0, 1.0, n + 2)[1:-1] if len(x) >= 3 else ():
        i = min(int(frac * (len(x) - 1)), len(x) - 2)
        style = {"arrowstyle": "-|>", "color": color, "lw": 0, "mutation_scale": 14}
        ax.annotate("", xy=(x[i + 1], y[i + 1]), xytext=(x[i], y[i]), arrowprops=style)


def save_figure(fig: Any, path: Path) -> Path:
    """Save ``fig`` as PNG atomically, without metadata (reproducible bytes), and close it."""
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", metadata={"Software": None})
    plt.close(fig)
    return atomic_write_bytes(path, buffer.getvalue())
