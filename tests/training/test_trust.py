"""Issue 21: run folders cannot run code, checksums mean something, names are names, and
collect never loses the last good copy.

Every poisoned file here carries a payload that creates a marker file when it is unpickled
(or imported); each test checks that no command without ``--trust-pickle`` creates it, and
where it can, that the payload is real (with ``trust_pickle`` it runs).
"""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import sys
import threading
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from wedge_env.agents.run import CHECKSUMS, checksums_text, load_run, read_checksums
from wedge_env.training import collect, train, watch
from wedge_env.training.cli import UserError

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "results" / "models"


class Payload:
    """Unpickling this creates ``marker`` (open(marker, "w"))."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple:
        return (open, (self.marker, "w"))


def payload(marker: Path) -> bytes:
    return pickle.dumps(Payload(marker))


def resum(folder: Path) -> None:
    """What an attacker ships: SHA256SUMS that match the poisoned files."""
    names = [p.name for p in folder.iterdir() if p.is_file() and p.name != CHECKSUMS]
    (folder / CHECKSUMS).write_text(checksums_text(folder, names))


def poison_model(path: Path, marker: Path, extra_key: bool = False) -> None:
    """Replace every cloudpickled entry of ``path``'s data with the payload."""
    with zipfile.ZipFile(path) as archive:
        items = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(items["data"])
    evil = base64.b64encode(payload(marker)).decode()
    for key, value in data.items():
        if isinstance(value, dict) and ":serialized:" in value:
            data[key] = {**value, ":serialized:": evil}
    if extra_key:
        data["unknown_entry"] = {":type:": "x", ":serialized:": evil}
    items["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in items.items():
            archive.writestr(name, content)


@pytest.fixture
def run(tmp_path: Path) -> Path:
    """A copy of a committed PPO model (a run folder), with a best/ copy of itself."""
    folder = tmp_path / "run"
    shutil.copytree(COMMITTED / "ppo_s0", folder)
    shutil.copytree(COMMITTED / "ppo_s0", folder / "best")
    return folder


def observations(policy, n: int = 4) -> np.ndarray:
    env = policy.make_env()
    return np.stack([env.reset(seed=s)[0] for s in range(n)])


@pytest.mark.parametrize("which", ["final", "best"])
def test_a_poisoned_model_zip_loads_without_running_its_payload(run, tmp_path, which) -> None:
    folder = run if which == "final" else run / "best"
    clean = load_run(run, which=which)
    marker = tmp_path / "marker"
    poison_model(folder / "model.zip", marker)
    resum(folder)
    policy = load_run(run, which=which)
    assert not marker.exists()
    obs = observations(policy)
    np.testing.assert_array_equal(policy.predict(obs)[0], clean.predict(obs)[0])
    collect.main(collect.Args(run=run, which=which, dest=tmp_path / "models", name="m"))
    collect.main(collect.Args(run=run, which=which, zoo=tmp_path / "zoo"))
    assert not marker.exists()
    with pytest.raises(Exception):  # noqa: B017 (SB3 fails on the payload's file object)
        load_run(run, which=which, trust_pickle=True)
    assert marker.exists()  # the payload is real: SB3's own load runs it


def test_an_unknown_pickled_entry_is_refused_without_running_it(run, tmp_path) -> None:
    marker = tmp_path / "marker"
    poison_model(run / "model.zip", marker, extra_key=True)
    resum(run)
    with pytest.raises(ValueError, match=r"'unknown_entry' is a pickle.*--trust-pickle"):
        load_run(run)
    with pytest.raises(UserError, match="unknown_entry"):
        evaluate_run(run, tmp_path)
    assert not marker.exists()


def evaluate_run(run: Path, tmp_path: Path) -> None:
    from wedge_env.training import evaluate

    evaluate.main(evaluate.Args(policies=(), run=(f"r={run}",), episodes=1, out=tmp_path / "ev"))


def test_a_poisoned_vecnormalize_pkl_is_never_read(run, tmp_path) -> None:
    marker = tmp_path / "marker"
    (run / "vecnormalize.pkl").write_bytes(payload(marker))
    resum(run)
    load_run(run)  # the npz is read; the pickle beside it is not
    (run / "vecnormalize.npz").unlink()
    resum(run)
    with pytest.raises(ValueError, match=r"vecnormalize\.npz is missing.*--trust-pickle"):
        load_run(run)
    with pytest.raises(UserError, match=r"vecnormalize\.npz"):
        collect.main(collect.Args(run=run, which="final", dest=tmp_path / "models", name="m"))
    assert not marker.exists()
    with pytest.raises(Exception):  # noqa: B017
        load_run(run, trust_pickle=True)
    assert marker.exists()


def test_a_poisoned_replay_buffer_pkl_is_never_read(tmp_path, capsys) -> None:
    run = tmp_path / "sac"
    shutil.copytree(COMMITTED / "sac_s0", run)
    marker = tmp_path / "marker"
    (run / "replay_buffer.pkl").write_bytes(payload(marker))
    resum(run)
    with pytest.raises(SystemExit) as stop:
        train.cli(["--algo", "sac", "--resume", str(run), "--out", str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "replay_buffer.npz missing" in err, err
    assert not marker.exists()


def test_a_poisoned_config_yaml_imports_nothing(run, tmp_path, monkeypatch) -> None:
    marker = tmp_path / "marker"
    (tmp_path / "evil_module.py").write_text(f"open({str(marker)!r}, 'w')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    config = yaml.safe_load((run / "config.yaml").read_text())
    for key, value in [("env_id", "evil_module:Evil-v0"), ("env_id", "../../X"),
                       ("env_id", 123), ("algo", "/abs/ppo")]:  # fmt: skip
        (run / "config.yaml").write_text(yaml.safe_dump({**config, key: value}))
        resum(run)
        with pytest.raises(ValueError, match=key):
            load_run(run)
        with pytest.raises(UserError, match=key):
            collect.main(collect.Args(run=run, which="final", zoo=tmp_path / "zoo"))
    assert not marker.exists() and "evil_module" not in sys.modules
    assert not (tmp_path / "zoo").exists()  # nothing written, inside --zoo or outside it
    (run / "config.yaml").write_text("algo: !!python/object/apply:os.getcwd []\nenv_id: X\n")
    resum(run)
    with pytest.raises(ValueError, match="not valid YAML"):
        load_run(run)


@pytest.mark.parametrize(
    ("sums", "message"),
    [
        (None, "SHA256SUMS is missing"),
        ("config.yaml", r"model\.zip: not listed"),
        ("../../etc/passwd", "expected '<sha256>  <relative path>'"),
        ("/etc/passwd", "expected '<sha256>  <relative path>'"),
    ],
)
def test_a_missing_partial_or_poisoned_sha256sums_is_an_error(run, sums, message) -> None:
    listed = read_checksums(run)
    if sums is None:
        (run / CHECKSUMS).unlink()
    else:
        digest = listed.get(sums, "0" * 64)
        (run / CHECKSUMS).write_text(f"{digest}  {sums}\n")
    with pytest.raises(ValueError, match=message):
        load_run(run)
    if sums is None:
        load_run(run, trust_pickle=True)  # a hand-made folder: the documented way out


def test_a_builtin_name_is_never_a_path(tmp_path, monkeypatch) -> None:
    marker = tmp_path / "marker"
    shutil.copytree(COMMITTED / "ppo_s0", tmp_path / "textbook")
    poison_model(tmp_path / "textbook" / "model.zip", marker)
    resum(tmp_path / "textbook")
    monkeypatch.chdir(tmp_path)
    args = watch.Args(policy="textbook")
    env, policy = watch.resolve(args, "rgb_array")
    assert type(policy).__name__ == "TextbookPolicy"
    env.close()
    env, policy = watch.resolve(watch.Args(policy="./textbook"), "rgb_array")
    assert type(policy).__name__ == "RunPolicy" and not marker.exists()
    env.close()


# --------------------------------------------------------------------- the last good copy


def test_collect_keeps_the_previous_copy_and_only_its_own_staging(run, tmp_path) -> None:
    dest = tmp_path / "models"
    target = collect.main(collect.Args(run=run, which="final", dest=dest, name="m"))
    # A kill -9 between collect's two renames: only the stranded previous copy is left.
    stranded = dest / ".m.4242.beef.old"
    target.rename(stranded)
    other = dest / ".m.999.cafe.new"  # another collect's staging folder, still at work
    other.mkdir()
    (run / "model.zip").write_bytes(b"corrupt")
    resum(run)
    with pytest.raises(UserError, match="not collected"):
        collect.main(collect.Args(run=run, which="final", dest=dest, name="m"))
    assert stranded.is_dir() and other.is_dir()  # a failure deletes neither
    shutil.copyfile(COMMITTED / "ppo_s0" / "model.zip", run / "model.zip")
    resum(run)
    collect.main(collect.Args(run=run, which="final", dest=dest, name="m"))
    assert not stranded.exists() and sorted(p.name for p in dest.iterdir()) == [
        ".m.999.cafe.new",
        "m",
    ]
    load_run(dest / "m")
    assert other.is_dir()


def test_concurrent_collects_to_one_name_all_succeed(run, tmp_path) -> None:
    dest, errors = tmp_path / "models", []

    def one() -> None:
        try:
            collect.main(collect.Args(run=run, which="final", dest=dest, name="m"))
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=one) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors, errors
    assert [p.name for p in dest.iterdir()] == ["m"]
    load_run(dest / "m")


def test_yaml_alias_bombs_and_huge_files_are_refused(run, tmp_path, capsys) -> None:
    """Issue 21, finding 5: a 456-byte alias bomb became a 41.7 MB config.yaml."""
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 9)}]\n" for i in range(8)
    )
    (tmp_path / "bomb.yml").write_text(f"WedgeTurn-v1:\n  policy_kwargs: {{}}\n{bomb}")
    with pytest.raises(SystemExit) as stop:
        train.cli(["--hyperparams", str(tmp_path / "bomb.yml"), "--out", str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "values once aliases (*name) expand" in err, err
    (run / "config.yaml").write_text("algo: ppo\nenv_id: WedgeTurn-v1\n" + "#" * 1_000_000)
    resum(run)
    with pytest.raises(ValueError, match="over 1000000 bytes"):
        load_run(run)
    config = yaml.safe_load((COMMITTED / "ppo_s0" / "config.yaml").read_text())
    (run / "config.yaml").write_text(yaml.safe_dump({**config, "n_envs": 10**8}))
    resum(run)
    with pytest.raises(SystemExit) as stop:
        train.cli(["--resume", str(run), "--out", str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "n_envs must be in [1, 4096]" in err, err
