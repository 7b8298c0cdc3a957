"""The fault-injection worker of tests/training/test_fault_injection.py: it imports the
commands once, then for each job read from stdin (one JSON line) forks a child that runs the
command in process and sends itself ``signal`` just before (or after) its ``kill_at``-th
``os.replace`` (every file and folder the commands write is moved into place by one), and
prints the child's wait status and how many os.replace calls it made.  Forking from a process
that imported torch but never ran it keeps each run free of the import's seconds."""

from __future__ import annotations

import json
import os
import sys


def arm(kill_at: int, signum: int, after: bool, counter: list[int]) -> None:
    real = os.replace

    def replace(src, dst, **kwargs):
        counter[0] += 1
        if counter[0] == kill_at and not after:
            os.kill(os.getpid(), signum)
        result = real(src, dst, **kwargs)
        if counter[0] == kill_at and after:
            os.kill(os.getpid(), signum)
        return result

    os.replace = replace


def child(job: dict) -> int:
    from wedge_env.training import collect, train, tune

    counter = [0]
    arm(job["kill_at"], job["signal"], job["after"], counter)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1), os.dup2(devnull, 2)
    sys.argv = [job["command"], *job["argv"]]
    code = 0
    try:
        {"train": train.cli, "collect": collect.cli, "tune": tune.cli}[job["command"]]()
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    except BaseException:
        code = 99
    with open(job["count_file"], "w") as handle:
        handle.write(str(counter[0]))
    return code


def main() -> None:
    import torch

    torch.set_num_threads(1)
    import wedge_env.training.collect
    import wedge_env.training.train
    import wedge_env.training.tune  # noqa: F401

    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        job = json.loads(line)
        os.chdir(job["cwd"])
        pid = os.fork()
        if pid == 0:
            code = 98
            try:
                code = child(job)
            finally:
                os._exit(code)
        _, status = os.waitpid(pid, 0)
        print(json.dumps({"status": status}), flush=True)


if __name__ == "__main__":
    main()
