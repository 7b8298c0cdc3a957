"""Finding 6 of issue 21: every CLI answers bad input with one line "PROG: error: ..." and exit
2: bad flags, missing, corrupt or truncated files, invalid UTF-8, empty YAML, unwritable
outputs and a full disk; and a SIGINT storm while a command works exits 130 without a
traceback.  The commands run in this process (``cli()`` with ``sys.argv`` set), each case
with tiny sizes so that a case that is wrongly accepted ends soon and fails."""

from __future__ import annotations

import errno
import importlib
import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from wedge_env import ENV_ID
from wedge_env.agents.run import CHECKSUMS, checksums_text

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "results" / "models" / "ppo_s0"
#: every command with a cli(): pyproject's [project.scripts] (train, evaluate, watch) and
#: each training/*.py that has one
CLIS = sorted(p.stem for p in (ROOT / "training").glob("*.py") if "\ndef cli(" in p.read_text())
SMALL_TRAIN = ["--n-timesteps", "64", "--eval-freq", "0", "--no-tensorboard", "--no-progress-bar"]


def resum(folder: Path) -> None:
    names = [p.name for p in folder.iterdir() if p.is_file() and p.name != CHECKSUMS]
    (folder / CHECKSUMS).write_text(checksums_text(folder, names))


def run_copy(tmp: Path, name: str, change=None, sums: bool = True) -> Path:
    folder = tmp / "runs" / name
    shutil.copytree(MODEL, folder)
    if change is not None:
        change(folder)
    if sums:
        resum(folder)
    return folder


def truncate(folder: Path, name: str = "model.zip") -> None:
    data = (folder / name).read_bytes()
    (folder / name).write_bytes(data[: len(data) // 2])


def set_config(**changes):
    def change(folder: Path) -> None:
        config = yaml.safe_load((folder / "config.yaml").read_text())
        (folder / "config.yaml").write_text(yaml.safe_dump({**config, **changes}))

    return change


@pytest.fixture
def files(tmp_path: Path) -> dict[str, str]:
    """The placeholders of the table: files and run folders, each broken one way."""
    (tmp_path / "a_file").write_text("")
    (tmp_path / "empty.yml").write_text("")
    (tmp_path / "badutf.yml").write_bytes(ENV_ID.encode() + b": {n_envs: \xff\xfe}\n")
    (tmp_path / "list.yml").write_text("- 1\n- 2\n")
    space = {ENV_ID: {"fixed": {"n_envs": 2}, "search": {"learning_rate": 5}}}
    (tmp_path / "badspace.yml").write_text(yaml.safe_dump(space))
    space = {ENV_ID: {"fixed": [], "search": {}}}
    (tmp_path / "listspace.yml").write_text(yaml.safe_dump(space))
    runs = {
        "run": run_copy(tmp_path, "good"),
        "truncated": run_copy(tmp_path, "truncated", truncate),  # and sums that match it
        "tampered": run_copy(tmp_path, "tampered", truncate, sums=False),
        "nosums": run_copy(tmp_path, "nosums", lambda f: (f / CHECKSUMS).unlink(), sums=False),
        "listkwargs": run_copy(tmp_path, "listkwargs", set_config(env_kwargs=[1])),
        "envid123": run_copy(tmp_path, "envid123", set_config(env_id=123)),
        "normstr": run_copy(tmp_path, "normstr", set_config(normalize="yes")),
        "badutfconfig": run_copy(
            tmp_path, "badutfconfig", lambda f: (f / "config.yaml").write_bytes(b"\xff\xfe")
        ),
        "emptyconfig": run_copy(
            tmp_path, "emptyconfig", lambda f: (f / "config.yaml").write_text("")
        ),
    }
    places = {"tmp": tmp_path, "file": tmp_path / "a_file", "missing": tmp_path / "nothing"}
    places |= {name: tmp_path / f"{name}.yml" for name in ("empty", "badutf", "list")}
    places |= {"badspace": tmp_path / "badspace.yml", "listspace": tmp_path / "listspace.yml"}
    return {f"{{{key}}}": str(value) for key, value in {**places, **runs}.items()}


def call(name: str, argv: list[str], monkeypatch, capsys) -> tuple[int, list[str]]:
    """Run command ``name`` in this process; its exit status and its stderr lines."""
    module = importlib.import_module(f"wedge_env.training.{name}")
    monkeypatch.setattr(sys, "argv", [f"python -m wedge_env.training.{name}", *argv])
    monkeypatch.chdir(monkeypatch_tmp(argv))
    with pytest.raises(SystemExit) as info:
        module.cli()
    err = capsys.readouterr().err
    noise = ("XDG_RUNTIME_DIR", "Warning", "warn(")
    return info.value.code, [ln for ln in err.splitlines() if not any(n in ln for n in noise)]


def monkeypatch_tmp(argv: list[str]) -> Path:
    """The working directory of a case: the first absolute folder it names (its tmp_path)."""
    for arg in argv:
        if arg.startswith("/") and "pytest" in arg:
            return Path(arg.split("/runs/")[0].split("/a_file")[0]).parent
    return Path.cwd()


CASES = [
    # bad flags and values
    ("figures", ["--no-such-flag", "1"], "Unrecognized options"),
    ("train", ["--name", "", *SMALL_TRAIN, "--out", "{tmp}/out"], "--name"),
    ("train", ["--env-kwargs", "[1]", *SMALL_TRAIN, "--out", "{tmp}/out"], "--env-kwargs"),
    ("train", ["--env-kwargs", '{"slope_deg": 90}', *SMALL_TRAIN, "--out", "{tmp}/out"],
     "slope"),
    ("tune", ["--timeout", "0", "--out", "{tmp}/t"], "--timeout"),
    ("tune", ["--heartbeat", "-1", "--out", "{tmp}/t"], "--heartbeat"),
    ("evaluate", ["--policies", "textbook", "--env-kwargs", "[1]", "--out", "{tmp}/e"],
     "--env-kwargs"),
    ("evaluate", ["--policies", "textbook", "--episodes", "0", "--out", "{tmp}/e"], "episodes"),
    ("watch", ["textbook", "--env-kwargs", "[1]", "--max-steps", "1"], "--env-kwargs"),
    ("watch", ["textbook", "--env-kwargs", '{"slope_deg": "9"}', "--max-steps", "1"], "slope"),
    ("collect", ["{run}", "--which", "final", "--name", "", "--dest", "{tmp}/m"], "--name"),
    ("fidelity", ["--dt", "0", "--out", "{tmp}/f"], "dt"),
    ("fidelity", ["--turns", "0", "--out", "{tmp}/f"], "turns"),
    ("fit_map", ["--slopes", "nan", "--out", "{tmp}/f"], "slope"),
    ("fit_map", ["--jobs", "0", "--out", "{tmp}/f"], "--jobs"),
    ("reproduce_paper", ["--turns", "0", "--out", "{tmp}/p"], "turns"),
    ("figures", ["--policies", "nosuch", "--results", "{tmp}"], "comparison.json"),
    ("fuzz", ["--steps", "0"], "--steps"),
    ("audit", ["--generations", "0", "--out", "{tmp}/a"], "--generations"),
    ("audit", ["--versions", "v9", "--no-search", "--out", "{tmp}/a"], "WedgeTurn-v9"),
    ("jax_train", ["--hyperparams", "[1]", "--out", "{tmp}/j"], "--hyperparams"),
    ("jax_train", ["--env-kwargs", "[1]", "--out", "{tmp}/j"], "--env-kwargs"),
    ("fuzz", ["--steps", "1", "--out", "{file}/x.json"], "--out"),
    # missing files
    ("train", ["--hyperparams", "{missing}", *SMALL_TRAIN, "--out", "{tmp}/out"], "cannot read"),
    ("train", ["--resume", "{missing}", *SMALL_TRAIN, "--out", "{tmp}/out"], "--resume"),
    ("tune", ["--space", "{missing}", "--out", "{tmp}/t"], "cannot read"),
    ("evaluate", ["--run", "{missing}", "--policies", "textbook", "--out", "{tmp}/e"], "nothing"),
    ("watch", ["{missing}"], "not a run directory"),
    ("collect", ["{missing}", "--dest", "{tmp}/m"], "nothing"),
    ("collect", ["{nosums}", "--which", "final", "--dest", "{tmp}/m"], "SHA256SUMS is missing"),
    ("figures", ["--results", "{missing}"], "nothing"),
    ("generalist", ["--results", "{missing}"], "no grid comparison"),
    ("cards", ["--models", "{tmp}", "--comparison", "{missing}"], "no such file"),
    ("jax_train", ["--hyperparams-file", "{missing}", "--out", "{tmp}/j"], "cannot read"),
    ("evaluate", ["--policies", "textbook", "--notes", "{missing}", "--out", "{tmp}/e"],
     "--notes"),
    # corrupt, truncated or tampered files
    ("train", ["--resume", "{truncated}", *SMALL_TRAIN, "--out", "{tmp}/out"], "model.zip"),
    ("train", ["--resume", "{tampered}", *SMALL_TRAIN, "--out", "{tmp}/out"], "SHA-256"),
    ("evaluate", ["--run", "{truncated}", "--policies", "textbook", "--episodes", "1",
                  "--out", "{tmp}/e"], "model.zip"),
    ("evaluate", ["--run", "{tampered}", "--policies", "textbook", "--out", "{tmp}/e"],
     "SHA-256"),
    ("evaluate", ["--run", "{listkwargs}", "--policies", "textbook", "--out", "{tmp}/e"],
     "env_kwargs"),
    ("watch", ["{truncated}", "--max-steps", "1"], "model.zip"),
    ("watch", ["{tampered}", "--max-steps", "1"], "SHA-256"),
    ("watch", ["{listkwargs}", "--max-steps", "1"], "env_kwargs"),
    ("collect", ["{truncated}", "--which", "final", "--dest", "{tmp}/m"], "model.zip"),
    ("collect", ["{tampered}", "--which", "final", "--dest", "{tmp}/m"], "SHA-256"),
    ("collect", ["{envid123}", "--which", "final", "--zoo", "{tmp}/z"], "env_id"),
    ("collect", ["{normstr}", "--which", "final", "--zoo", "{tmp}/z"], "normalize"),
    ("tune", ["--space", "{badspace}", "--out", "{tmp}/t"], "learning_rate"),
    ("tune", ["--space", "{listspace}", "--out", "{tmp}/t"], "mappings"),
    ("figures", ["--results", "{file}"], "comparison.json"),
    # invalid UTF-8 and empty YAML
    ("train", ["--hyperparams", "{badutf}", *SMALL_TRAIN, "--out", "{tmp}/out"], "not valid YAML"),
    ("train", ["--hyperparams", "{empty}", *SMALL_TRAIN, "--out", "{tmp}/out"], "no mapping"),
    ("train", ["--hyperparams", "{list}", *SMALL_TRAIN, "--out", "{tmp}/out"], "no mapping"),
    ("tune", ["--space", "{badutf}", "--out", "{tmp}/t"], "not valid YAML"),
    ("tune", ["--space", "{empty}", "--out", "{tmp}/t"], "needs an entry"),
    ("watch", ["{badutfconfig}", "--max-steps", "1"], "not valid YAML"),
    ("evaluate", ["--run", "{emptyconfig}", "--policies", "textbook", "--out", "{tmp}/e"],
     "not a run config"),
    ("collect", ["{badutfconfig}", "--which", "final", "--dest", "{tmp}/m"], "not valid YAML"),
    ("evaluate", ["--policies", "textbook", "--notes", "{badutf}", "--out", "{tmp}/e"],
     "--notes"),
    # unwritable outputs
    ("train", [*SMALL_TRAIN, "--out", "{file}/x"], "--out"),
    ("tune", ["--out", "{file}/x"], "--out"),
    ("tune", ["--n-trials", "0", "--best", "{file}/b.yml", "--out", "{tmp}/t"], "--best"),
    ("collect", ["{run}", "--which", "final", "--dest", "{file}/x"], "not collected"),
    ("collect", ["{run}", "--which", "final", "--zoo", "{file}/x"], "--zoo"),
    ("watch", ["textbook", "--record", "{file}/x", "--max-steps", "1"], "--record"),
    ("fit_map", ["--out", "{file}/x"], "--out"),
    ("figures", ["--results", "{tmp}", "--out", "{file}/x"], "--out"),
    ("feasibility", ["--out", "{file}/x"], "--out"),
    ("jax_train", ["--out", "{file}/x"], "--out"),
]  # fmt: skip


def case_id(case: tuple) -> str:
    name, argv, _ = case
    return f"{name}:{' '.join(argv)[:50]}"


@pytest.mark.parametrize(("name", "argv", "says"), CASES, ids=[case_id(c) for c in CASES])
def test_bad_input_is_one_line_and_exit_2(name, argv, says, files, monkeypatch, capsys):
    if name == "jax_train" and importlib.util.find_spec("rejax") is None:
        pytest.skip("jax_train checks its arguments after the [jax] extra (test_jax_train)")
    argv = [files.get(a, a) if a in files else sub(a, files) for a in argv]
    code, lines = call(name, argv, monkeypatch, capsys)
    assert code == 2 and len(lines) == 1 and "error:" in lines[0], (code, lines)
    assert says in lines[0], lines[0]


def sub(arg: str, files: dict[str, str]) -> str:
    for key, value in files.items():
        arg = arg.replace(key, value)
    return arg


def test_every_cli_is_in_the_table():
    assert {"train", "evaluate", "watch", "tune", "collect", "fidelity", "fit_map", "figures",
            "reproduce_paper", "benchmark", "demo"} <= set(CLIS)  # fmt: skip
    assert set(CLIS) - {"benchmark", "demo"} <= {name for name, _, _ in CASES}


def full_disk(*_: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def study_db(tmp: Path, space: dict, attrs: dict) -> str:
    """An SQLite study 's' with one finished trial (learning_rate 1e-3, objective 1)."""
    import optuna

    optuna.logging.disable_default_handler()  # its handler would keep an earlier test's stderr
    url = f"sqlite:///{tmp / 'study.db'}"
    study = optuna.create_study(study_name="s", storage=url, direction="maximize")
    study.set_user_attr("space", space)
    lr = optuna.distributions.FloatDistribution(1e-4, 1e-2, log=True)
    trial = optuna.trial.create_trial(
        params={"learning_rate": 1e-3}, value=1.0, distributions={"learning_rate": lr},
        user_attrs=attrs,
    )  # fmt: skip
    study.add_trial(trial)
    return url


SPACE = {"file": "a.yml", "fixed": {"n_envs": 2}, "search": {"learning_rate": {"low": 1e-4,
         "high": 1e-2, "log": True}}}  # fmt: skip


@pytest.mark.parametrize(
    ("name", "argv"),
    [
        ("evaluate", ["--policies", "textbook", "--episodes", "1", "--reps", "10",
                      "--no-figures", "--out", "{tmp}/e"]),
        ("collect", ["{run}", "--which", "final", "--dest", "{tmp}/m"]),
        ("train", [*SMALL_TRAIN, "--out", "{tmp}/out"]),
        ("tune", ["--n-trials", "0", "--report", "{tmp}/r.md", "--study-name", "s",
                  "--storage", "{study}", "--out", "{tmp}/t"]),
    ],
)  # fmt: skip
def test_a_full_disk_is_one_line_and_exit_2(name, argv, files, tmp_path, monkeypatch, capsys):
    """Every file goes through an fsync (wedge_env.training.report.atomic_write_bytes): a
    disk that fills after the writable checks fails there."""
    pytest.importorskip("optuna")
    files["{study}"] = study_db(tmp_path, SPACE, {})
    monkeypatch.setattr(os, "fsync", full_disk)
    code, lines = call(name, [sub(a, files) for a in argv], monkeypatch, capsys)
    assert code == 2 and len(lines) == 1, (code, lines)
    assert "No space left on device" in lines[0], lines[0]


def test_a_full_disk_while_recording_is_one_line_and_exit_2(tmp_path):
    """RLIMIT_FSIZE in a subprocess (Python ignores SIGXFSZ, so a write past it fails with
    EFBIG): watch --record writes its first video or GIF past the limit."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    cmd = [sys.executable, "-m", "wedge_env.training.watch", "textbook", "--record",
           str(tmp_path / "v"), "--max-steps", "40"]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=limit, timeout=300)
    lines = [ln for ln in res.stderr.splitlines() if "XDG_RUNTIME_DIR" not in ln]
    assert res.returncode == 2 and len(lines) == 1 and "error:" in lines[0], res.stderr[-2000:]


def test_tune_best_is_the_studys_own_whatever_space_is_given(files, tmp_path, monkeypatch, capsys):
    """The KeyError of `tune --n-trials 0 --best` with another --space: the best trial's own
    hyper-parameters are written; a trial without them and a space that does not cover its
    values is one line."""
    pytest.importorskip("optuna")
    hp = {"n_envs": 2, "learning_rate": 1e-3}
    files["{study}"] = study_db(tmp_path, SPACE, {"hyperparams": hp})
    (tmp_path / "other.yml").write_text(yaml.safe_dump({ENV_ID: {
        "fixed": {"n_envs": 4}, "search": {"gamma": {"low": 0.9, "high": 0.99}}}}))  # fmt: skip
    argv = ["--n-trials", "0", "--space", str(tmp_path / "other.yml"), "--best",
            str(tmp_path / "b.yml"), "--study-name", "s", "--storage", files["{study}"],
            "--out", str(tmp_path / "t")]  # fmt: skip
    from wedge_env.training import tune

    monkeypatch.setattr(sys, "argv", ["tune", *argv])
    tune.cli()
    assert yaml.safe_load((tmp_path / "b.yml").read_text()) == {ENV_ID: hp}
    (tmp_path / "study.db").unlink()
    files["{study}"] = study_db(tmp_path, {**SPACE, "search": {"gamma": {}}}, {})
    code, lines = call("tune", argv, monkeypatch, capsys)
    assert code == 2 and len(lines) == 1 and "no search space" in lines[0], lines


def loaded(pid: int, library: str) -> bool:
    with open(f"/proc/{pid}/maps") as maps:
        return library in maps.read()


def catches_sigint(pid: int) -> bool:
    """Whether the process has a handler of its own for SIGINT now (its SigCgt mask)."""
    return bool(int(signal_masks(pid).get("SigCgt", "0"), 16) >> (signal.SIGINT - 1) & 1)


def default_sigint() -> None:
    """In the child before exec: SIGINT at its default, as in a terminal.  A runner that
    starts the tests in the background (``make test &`` in a non-interactive shell) leaves
    SIGINT ignored, which every child inherits; Python then keeps it ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize(
    "argv",
    [
        ["train", "--n-timesteps", "200000", "--eval-freq", "4000", "--no-progress-bar"],
        ["evaluate", "--run", str(MODEL), "--policies", "textbook", "--episodes", "200",
         "--no-figures"],
    ],
    ids=["train", "evaluate"],
)  # fmt: skip
@pytest.mark.parametrize("delay", [0.0, 1.5])
def test_a_sigint_storm_exits_130_quietly(argv, delay, tmp_path):
    """Ten SIGINTs 20 ms apart, ``delay`` s after the command has imported torch and Python
    has installed its SIGINT handler (from then on the command handles them; before it, any
    Python program dies by the signal): exit 130, no traceback."""
    out = ["--out", str(tmp_path / "out")]
    cmd = [sys.executable, "-m", f"wedge_env.training.{argv[0]}", *argv[1:], *out]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        preexec_fn=default_sigint,
    )  # fmt: skip
    end = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < end:
        if loaded(proc.pid, "libtorch") and catches_sigint(proc.pid):
            break
        time.sleep(0.05)
    time.sleep(delay)
    masks = signal_masks(proc.pid)  # for the message: how the command handles SIGINT now
    try:
        if proc.poll() is not None:
            pytest.fail(f"ended before the storm: {proc.returncode}, {proc.stderr.read()[-2000:]}")
        assert catches_sigint(proc.pid), f"no SIGINT handler after 120 s: {masks}"
        for _ in range(10):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            time.sleep(0.02)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130 and "Traceback" not in err, (proc.returncode, err[-2000:], masks)


def signal_masks(pid: int) -> dict[str, str]:
    """The SigBlk/SigIgn/SigCgt masks of a running process (hex; bit 1 is SIGINT), or {}."""
    try:
        with open(f"/proc/{pid}/status") as status:
            lines = status.read().splitlines()
    except OSError:
        return {}
    return dict(
        line.split(":\t", 1) for line in lines if line.startswith(("SigBlk", "SigIgn", "SigCgt"))
    )


def test_an_interrupt_python_cannot_raise_is_not_reported(monkeypatch):
    """Inside a command, a KeyboardInterrupt or a training's Interrupted raised where Python
    can only report it as unraisable (a weakref callback of an import lock, caught in a
    loaded storm) is not printed (the signal is recorded and the command exits with it), nor
    CPython's OSError for a storm's SIGINT that arrived as its handler was being set to be
    ignored (seen once in 60 loaded storms); any other unraisable exception, another
    OSError included, still reaches the previous hook."""
    from types import SimpleNamespace

    from wedge_env.training.cli import Interrupted, ctrl_c_storm

    seen: list = []
    monkeypatch.setattr(sys, "unraisablehook", seen.append)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # a terminal's
    try:
        race = OSError(f"Signal {int(signal.SIGINT)} ignored due to race condition")
        other = OSError("Signal 2 is something else")
        with ctrl_c_storm():
            for exc in (KeyboardInterrupt(), Interrupted(signal.SIGINT), race, ValueError(), other):
                sys.unraisablehook(SimpleNamespace(exc_type=type(exc), exc_value=exc))
    finally:
        signal.signal(signal.SIGINT, previous)
    assert [type(info.exc_value) for info in seen] == [ValueError, OSError]
    assert seen[1].exc_value is other
    assert sys.unraisablehook == seen.append


def test_an_interrupt_inside_exec_still_exits_130(tmp_path):
    """A KeyboardInterrupt that leaves an ``exec`` of a string (where a Ctrl-C during the
    import of a dataclass or namedtuple lands) sets CPython's flag that ends a ``python -m``
    process by SIGINT after it exits; quiet_exit clears it: 130, as when the interrupt lands
    anywhere else (the storm test's -2 in loaded runs)."""
    (tmp_path / "interrupted_exec.py").write_text(
        "from wedge_env.training.cli import quiet_exit\n"
        "try:\n"
        "    exec('raise KeyboardInterrupt')\n"
        "except KeyboardInterrupt:\n"
        "    quiet_exit(130)\n"
    )
    res = subprocess.run([sys.executable, "-m", "interrupted_exec"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert (res.returncode, res.stderr) == (130, "")
