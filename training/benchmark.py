"""Speed and memory of WedgeTurn against Gymnasium's own envs:
``python -m wedge_env.training.benchmark``.

Measured, with ``gymnasium.utils.performance`` where it fits: steps/s, inits/s and rgb_array
renders/s of one ``gym.make`` env (WedgeTurn-v1, WedgeTurn-v0, Pendulum-v1); env-steps/s of the
native ``WedgeTurnVectorEnv`` and of ``gym.make_vec(..., "sync")`` at several num_envs, with a
profile of one native step; memory per env at a large N (peak-RSS growth ÷ N, fresh process);
SB3 PPO env-steps/s with the native adapter and with a DummyVecEnv.  The sides of a comparison
run interleaved in one process and each figure is the best of a few repeats, because the
machine may be shared.  ``--quick`` runs small sizes.
"""

from __future__ import annotations

import dataclasses
import math
import os
import platform
import subprocess
import sys
import time
import timeit
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from wedge_env import ENV_ID
from wedge_env.training.cli import run_cli
from wedge_env.training.report import markdown_table as table
from wedge_env.training.report import (
    new_figure,
    rounded,
    save_figure,
    writable_folder,
    write_json,
    write_text,
)

COMMAND = "python -m wedge_env.training.benchmark"
SINGLE_IDS = (ENV_ID, "WedgeTurn-v0", "Pendulum-v1")
RATIOS = ((ENV_ID, "WedgeTurn-v0"), (ENV_ID, "Pendulum-v1"), ("WedgeTurn-v0", "Pendulum-v1"))


class Sizes(NamedTuple):
    seconds: float  # per timing (init and render: a quarter)
    num_envs: tuple[int, ...]
    sync_max: int  # largest sync env: its cost per env-step does not fall with N
    memory_envs: int
    ppo_envs: int
    ppo_steps: int
    repeats: int


FULL = Sizes(0.5, (1, 16, 256, 4096, 65536), 4096, 65536, 16, 32768, 5)
QUICK = Sizes(0.05, (1, 16, 256), 16, 2048, 4, 1024, 1)


@dataclasses.dataclass
class Args:
    """Benchmark WedgeTurn's speed and memory against Gymnasium's own envs."""

    out: Path = Path("results")
    """folder for benchmarks.md, benchmarks.json and benchmarks_scaling.png"""
    quick: bool = False
    """short run at small sizes"""
    ppo: bool = True
    """measure SB3 PPO throughput (imports torch)"""


def best_of(runs: dict[Any, Callable[[], float]], repeats: int) -> dict[Any, int]:
    """The best rate of each run (rounded to a whole number per second) over ``repeats``
    rounds that interleave the runs."""
    best = dict.fromkeys(runs, 0.0)
    for _ in range(repeats):
        for name, run in runs.items():
            best[name] = max(best[name], run())
    return {name: round(rate) for name, rate in best.items()}


def step_rate(env: Any, seconds: float) -> float:
    """Env-steps/s of ``env.step`` (scalar or vector) over a pool of pre-sampled actions:
    ``action_space.sample()`` costs about as much as a WedgeTurn step, so sampling one per
    step (as ``performance.benchmark_step`` does) would time the sampler too."""
    env.action_space.seed(0)
    pool = [env.action_space.sample() for _ in range(8)]
    env.reset(seed=0)
    env.step(pool[0])  # first-step checks outside the timing
    steps, start, vector = 0, time.perf_counter(), isinstance(env, gym.vector.VectorEnv)
    while time.perf_counter() - start < seconds:
        for a in pool:
            _, _, terminated, truncated, _ = env.step(a)
            if not vector and (terminated or truncated):
                env.reset()
        steps += len(pool) * getattr(env, "num_envs", 1)
    return steps / (time.perf_counter() - start)


def bench_single(size: Sizes) -> dict[str, dict[str, float]]:
    from gymnasium.utils import performance as perf

    runs, quarter = {}, size.seconds / 4
    for i in SINGLE_IDS:
        (shown := gym.make(i, render_mode="rgb_array")).reset(seed=0)
        shown.render()  # the first frame opens the renderer
        runs["steps_per_s", i] = partial(step_rate, gym.make(i), size.seconds)
        runs["benchmark_step", i] = partial(perf.benchmark_step, gym.make(i), quarter, 0)
        runs["inits_per_s", i] = partial(perf.benchmark_init, partial(gym.make, i), quarter, 0)
        runs["renders_per_s", i] = partial(perf.benchmark_render, shown, quarter)
    out: dict[str, dict[str, float]] = {}
    for (kind, i), rate in best_of(runs, size.repeats).items():
        out.setdefault(kind, {})[i] = rate
    out["ratios"] = {f"{a} / {b}": out["steps_per_s"][a] / out["steps_per_s"][b] for a, b in RATIOS}
    return out


def bench_vector(size: Sizes) -> list[dict[str, float]]:
    rows = []
    for n in size.num_envs:
        modes = {"native": "vector_entry_point", "sync": "sync"}
        envs = {k: gym.make_vec(ENV_ID, n, vectorization_mode=m) for k, m in modes.items()
                if k == "native" or n <= size.sync_max}  # fmt: skip
        runs = {k: partial(step_rate, e, size.seconds) for k, e in envs.items()}
        row = {"num_envs": n, "sync": math.nan, **best_of(runs, size.repeats)}
        rows.append({**row, "native_over_sync": row["native"] / row["sync"]})
        print(f"  {rows[-1]}", flush=True)
        for e in envs.values():
            e.close()
    return rows


def profile_step(n: int) -> dict[str, float]:
    """Milliseconds of one native step at ``n`` envs and of its main parts (best of 3)."""
    from wedge_env.physics import rk4
    from wedge_env.task import observation_bounds, observe, task_step

    env = gym.make_vec(ENV_ID, num_envs=n).unwrapped
    env.reset(seed=0)
    a = env.action_space.sample()
    s, p, u, bounds = env.state, env.params, np.clip(a.T, -1, 1), observation_bounds(env.params)
    parts = {
        "env.step": lambda: env.step(a),
        "task.task_step (task and physics)": lambda: task_step(s, u, p),
        "physics.rk4": lambda: rk4(s.phys[1:5], s.episode.slope, 0.1, 0.1, p.dt, p.n_substeps),
        "task.observe": lambda: observe(s, *bounds, p.version),
        "np.sin of N float64, for scale": lambda: np.sin(s.phys.beta),
    }
    return {k: 50.0 * min(timeit.repeat(f, number=20, repeat=3)) for k, f in parts.items()}


def memory_child(n: int) -> None:
    """Run by :func:`bench_memory` in a fresh process: prints VmRSS before the env and after
    its reset, and the peak VmHWM over 20 steps [kB].  The peak is reset just before the
    baseline, so import-time peaks do not hide the growth; the actions are allocated first."""

    def kb(key: str) -> str:
        status = Path("/proc/self/status").read_text().splitlines()
        return next(s for s in status if s.startswith(key)).split()[1]

    warm = gym.make_vec(ENV_ID, num_envs=2)  # imports and first-use allocations
    a = np.zeros((n, *warm.single_action_space.shape), dtype=np.float32)
    Path("/proc/self/clear_refs").write_text("5")
    base, env = kb("VmRSS:"), gym.make_vec(ENV_ID, num_envs=n)
    env.reset(seed=0)
    after_reset = kb("VmRSS:")
    for _ in range(20):
        env.step(a)
    print(base, after_reset, kb("VmHWM:"))


def bench_memory(n: int) -> dict[str, Any]:
    code = f"from wedge_env.training.benchmark import memory_child; memory_child({n})"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    base, after_reset, peak = (1024 * int(v) for v in out.stdout.split())
    per_env = {"after_reset": (after_reset - base) / n, "peak": (peak - base) / n}
    return {"num_envs": n, "baseline_rss_bytes": base, "bytes_per_env": per_env}


def bench_ppo(size: Sizes) -> dict[str, Any]:
    """Env-steps/s of ``PPO.learn`` with the native adapter and with a DummyVecEnv, on one
    torch thread: on a shared machine a contended thread pool times the load, not the envs."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from wedge_env.agents.sb3 import make_sb3_vec_env

    n, hp = size.ppo_envs, {"n_steps": 256, "batch_size": 1024, "n_epochs": 1, "seed": 0}
    venvs = {
        "native": partial(make_sb3_vec_env, ENV_ID, n),
        "dummy": lambda: VecMonitor(DummyVecEnv([partial(gym.make, ENV_ID)] * n)),
    }

    def rate(make: Callable[[], Any]) -> float:
        model = PPO("MlpPolicy", make(), device="cpu", **hp)
        start = time.perf_counter()
        model.learn(total_timesteps=size.ppo_steps)
        return model.num_timesteps / (time.perf_counter() - start)

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        rates = best_of({k: partial(rate, make) for k, make in venvs.items()}, size.repeats)
    finally:
        torch.set_num_threads(threads)
    ratio = rates["native"] / rates["dummy"]
    return {"n_envs": n, "hyperparameters": hp, "steps_per_s": rates, "native_over_dummy": ratio}


def machine() -> dict[str, Any]:
    info = Path("/proc/cpuinfo").read_text() if sys.platform == "linux" else ""
    cpus = [s.split(":", 1)[1].strip() for s in info.splitlines() if s.startswith("model name")]
    return {
        "cpu": (cpus or [platform.processor()])[0],
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
    }


def markdown(res: dict[str, Any]) -> str:
    m, s, mem, size = res["machine"], res["single"], res["memory"], Sizes(**res["sizes"])
    kinds = ("steps_per_s", "benchmark_step", "inits_per_s", "renders_per_s")
    cols = ("num_envs", "native", "sync", "native_over_sync")  # NaN (shown –): not run
    text = [
        f"# Benchmarks\n\nGenerated by `{res['command']}` on {res['date']} "
        f"({res['elapsed_s']:.0f} s). Machine: {m['cpu']}, {m['cores']} cores, Python "
        f"{m['python']}, NumPy {m['numpy']}, Gymnasium {m['gymnasium']}.  The sides of each "
        f"comparison run interleaved; each figure is the best of {size.repeats} timing(s) of "
        f"{size.seconds:g} s (`benchmark_*` of `gymnasium.utils.performance`: a quarter).",
        "## Single env (`gym.make`, default wrappers, random actions)\n\n*steps_per_s*: "
        "`env.step` over pre-sampled actions; *benchmark_step*: Gymnasium's, which samples "
        "each action (`action_space.sample()` costs about as much as a step).\n\n"
        + table(["env", *kinds], [[i, *(s[k][i] for k in kinds)] for i in SINGLE_IDS])
        + "\n" + table(["steps_per_s ratio", ""], list(s["ratios"].items())),
        f"## Vector env of {ENV_ID} (env-steps/s over pre-sampled actions)\n\n"
        + table([*cols[:3], "native / sync"], [[r[c] for c in cols] for r in res["vector"]])
        + f"\nThe sync env is not run above {size.sync_max} envs.\n\n"
        f"![env-steps/s against num_envs](benchmarks_scaling.png)\n\nOne native step at "
        f"{res['profile_envs']} envs:\n\n" + table(["part", "ms"], list(res["profile"].items())),
        f"## Memory\n\nAt {mem['num_envs']:,} envs (fresh process, peak-RSS growth ÷ N): "
        f"{mem['bytes_per_env']['peak']:.0f} bytes/env at the peak of reset and 20 steps, "
        f"{mem['bytes_per_env']['after_reset']:.0f} bytes/env after reset.",
    ]  # fmt: skip
    if p := res.get("ppo"):
        text.append(
            f"## SB3 PPO (env-steps/s of `model.learn`)\n\n{p['n_envs']} envs, {size.ppo_steps} "
            f"steps, {p['hyperparameters']}, both in VecMonitor, one torch thread.\n\n"
            + table(["VecEnv", "steps/s"], list(p["steps_per_s"].items()))
            + f"\nnative / DummyVecEnv = {p['native_over_dummy']:.3g}"
        )
    return "\n\n".join(t.rstrip() for t in text) + "\n"


def plot_scaling(rows: list[dict[str, Any]], path: Path) -> None:
    fig, axes = new_figure(width=6.0, row_height=4.0, title=f"{ENV_ID}: vector env throughput")
    for key, label in (("native", "native WedgeTurnVectorEnv"), ("sync", 'make_vec(..., "sync")')):
        ran = [r for r in rows if not math.isnan(r[key])]
        axes[0, 0].loglog([r["num_envs"] for r in ran], [r[key] for r in ran], "o-", label=label)
    axes[0, 0].set(xlabel="num_envs", ylabel="env-steps/s")
    axes[0, 0].legend()
    save_figure(fig, path)


def check(args: Args) -> None:
    """Raise OSError on an unusable ``--out``, before any work."""
    writable_folder(args.out)


def main(args: Args) -> dict[str, Any]:
    check(args)
    size, start = QUICK if args.quick else FULL, time.perf_counter()
    res: dict[str, Any] = {"command": COMMAND + " --quick" * args.quick, "sizes": size._asdict()}
    res.update(date=time.strftime("%Y-%m-%d %H:%M"), machine=machine())
    res["single"] = bench_single(size)
    print(f"single env: {res['single']['ratios']}\nvector env", flush=True)
    res["vector"] = bench_vector(size)
    res["profile_envs"] = min(4096, size.num_envs[-1])
    res["profile"] = profile_step(res["profile_envs"])
    res["memory"] = bench_memory(size.memory_envs)
    if args.ppo:
        res["ppo"] = bench_ppo(size)
    res["elapsed_s"] = time.perf_counter() - start
    write_json(args.out / "benchmarks.json", rounded(res))
    write_text(args.out / "benchmarks.md", markdown(res))
    plot_scaling(res["vector"], args.out / "benchmarks_scaling.png")
    print(f"wrote {args.out}/benchmarks.md, .json and benchmarks_scaling.png", flush=True)
    return res


def cli() -> None:
    run_cli(main, Args, COMMAND, check=check, errors=(OSError,))


if __name__ == "__main__":
    cli()
