"""Speed and memory of WedgeTurn against Gymnasium's own envs:
``python -m wedge_env.training.benchmark``.

Measured, with ``gymnasium.utils.performance`` where it fits: steps/s, inits/s and rgb_array
renders/s of one ``gym.make`` env (WedgeTurn-v1, WedgeTurn-v0, Pendulum-v1); env-steps/s of the
native ``WedgeTurnVectorEnv`` and of ``gym.make_vec(..., "sync")`` at several num_envs, with a
profile of one native step; memory per env at a large N (peak-RSS growth ÷ N, fresh process);
SB3 PPO env-steps/s with the native adapter and with a DummyVecEnv.  The sides of a comparison
run interleaved in one process and each figure is the best of a few repeats, because the
machine may be shared.  ``--quick`` runs small sizes.

With the ``[jax]`` extra (``--jax``, on by default where JAX is installed): env-steps/s of
the NumPy native env beside :class:`wedge_env.jax_env.WedgeTurnJax` under ``jit`` + ``vmap``
in float32 and float64 (its bare ``step_env`` and gymnax's ``step`` with the same-step
autoreset) at 1k–16k envs, in a fresh process pinned to one core; the training env-steps/s
of SB3 PPO and SAC and of rejax PPO and SAC (``training.jax_train``); and the time rejax
PPO takes to beat the paper textbook and the fitted textbook (its mean returns on the
comparison's seeds 1000..1019), in training wall and CPU seconds, with the compile on its
own.  ``--beat-seeds N`` times N seeds of PPO (on the paper task, and trained on the task
distribution measured at the paper task), ``--beat-sac`` the same N seeds of rejax SAC's
time to beat the paper textbook too (up to its 600k steps each: minutes).  The same N seeds
of SB3 PPO (``training.train``) are timed on both routes too (``--no-sb3-beat``: not),
in training seconds with the periodic evaluations' own seconds taken out and with them.

A benchmark stopped before its end (Ctrl-C, SIGTERM, an error) writes the sections that
finished to ``OUT/benchmarks.partial.json`` (the form of benchmarks.json) and leaves the
last complete benchmarks.md as it was.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import math
import os
import platform
import signal
import subprocess
import sys
import time
import timeit
from collections.abc import Callable, Iterator, Sequence
from functools import partial
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from wedge_env import ENV_ID
from wedge_env.training.cli import run_cli
from wedge_env.training.report import (
    fmt,
    new_figure,
    rounded,
    save_figure,
    writable_folder,
    write_json,
    write_text,
)
from wedge_env.training.report import markdown_table as table

COMMAND = "python -m wedge_env.training.benchmark"
#: The version the default id supersedes, measured beside it (issue 19: no slower).
PREVIOUS_ID = "WedgeTurn-v1"
SINGLE_IDS = (ENV_ID, PREVIOUS_ID, "WedgeTurn-v0", "Pendulum-v1")
RATIOS = (
    (ENV_ID, PREVIOUS_ID),
    (ENV_ID, "WedgeTurn-v0"),
    (ENV_ID, "Pendulum-v1"),
    ("WedgeTurn-v0", "Pendulum-v1"),
)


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
    jax: bool = True
    """measure the JAX env and rejax training (where the [jax] extra is installed)"""
    beat_seeds: int = 1
    """seeds of rejax PPO's and SB3 PPO's time to beat the textbooks (0: none)"""
    beat_sac: bool = False
    """also time rejax SAC to beat the paper textbook, --beat-seeds seeds (at least one;
    minutes each)"""
    sb3_beat: bool = True
    """time SB3 PPO (``training.train``) to beat the textbooks, --beat-seeds seeds, on the
    paper task and trained on the task distribution (1–2 minutes a seed; not with
    --quick)"""
    eval_share: bool = True
    """run the default PPO command (``training.train --algo ppo``: about half a minute;
    --quick: 20k steps) and report its share of time in periodic evaluation"""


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

    from wedge_env.agents.run import superseded_ids_allowed

    runs, quarter = {}, size.seconds / 4
    for i in SINGLE_IDS:
        with superseded_ids_allowed():
            (shown := gym.make(i, render_mode="rgb_array")).reset(seed=0)
            shown.render()  # the first frame opens the renderer
            runs["steps_per_s", i] = partial(step_rate, gym.make(i), size.seconds)
            runs["benchmark_step", i] = partial(perf.benchmark_step, gym.make(i), quarter, 0)
            runs["unwrapped_steps_per_s", i] = partial(
                step_rate, gym.make(i).unwrapped, size.seconds
            )
        runs["inits_per_s", i] = partial(perf.benchmark_init, partial(gym.make, i), quarter, 0)
        runs["renders_per_s", i] = partial(perf.benchmark_render, shown, quarter)
    out: dict[str, dict[str, float]] = {}
    with superseded_ids_allowed():  # benchmark_init makes the ids again
        best = best_of(runs, size.repeats)
    for (kind, i), rate in best.items():
        out.setdefault(kind, {})[i] = rate
    out["ratios"] = {f"{a} / {b}": out["steps_per_s"][a] / out["steps_per_s"][b] for a, b in RATIOS}
    return out


def bench_vector(size: Sizes) -> list[dict[str, float]]:
    """Env-steps/s of the native env of :data:`ENV_ID` and of :data:`PREVIOUS_ID`, and of
    the sync env of :data:`ENV_ID`, at each num_envs (interleaved)."""
    from wedge_env.agents.run import superseded_ids_allowed

    rows = []
    for n in size.num_envs:
        modes = {"native": (ENV_ID, "vector_entry_point"), "sync": (ENV_ID, "sync"),
                 "native_previous": (PREVIOUS_ID, "vector_entry_point")}  # fmt: skip
        with superseded_ids_allowed():
            envs = {k: gym.make_vec(i, n, vectorization_mode=m) for k, (i, m) in modes.items()
                    if k != "sync" or n <= size.sync_max}  # fmt: skip
        runs = {k: partial(step_rate, e, size.seconds) for k, e in envs.items()}
        row = {"num_envs": n, "sync": math.nan, **best_of(runs, size.repeats)}
        rows.append({**row, "native_over_sync": row["native"] / row["sync"],
                     "native_over_previous": row["native"] / row["native_previous"]})  # fmt: skip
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


JAX_ENVS = (1024, 4096, 16384)
JAX_SCAN = 16  # env steps per jitted call (a lax.scan), as a training rollout runs them


def jax_env_child(dtype: str, sizes: list[int], seconds: float, repeats: int) -> None:
    """Run by :func:`bench_jax_env` in a fresh process pinned to one core: prints, as JSON,
    env-steps/s of WedgeTurnJax's bare ``step_env`` and of gymnax's ``step`` (with the
    same-step autoreset and a key split per step) under jit + vmap, each call a ``lax.scan``
    of :data:`JAX_SCAN` steps, the first call's seconds (its compile), and (float32) the
    NumPy native env at the same sizes."""
    import json

    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    import jax

    jax.config.update("jax_enable_x64", dtype == "float64")
    from wedge_env.jax_env import WedgeTurnJax

    env = WedgeTurnJax(dtype=dtype)
    params, out = env.default_params, {"dtype": dtype, "rows": []}
    for n in sizes:
        runs, compile_s = jax_env_runs(env, params, n)
        row = {"num_envs": n, **best_of(runs, repeats)}
        if dtype == "float32":
            row["numpy"] = best_of(
                {"numpy": partial(step_rate, gym.make_vec(ENV_ID, n), seconds)}, repeats
            )["numpy"]
        out["rows"].append({**row, "compile_s": compile_s})
    print(json.dumps(out))


def jax_env_runs(env: Any, params: Any, n: int) -> tuple[dict[str, Any], dict[str, float]]:
    """The timed calls of :func:`jax_env_child` at ``n`` envs (compiled and run once)."""
    import jax

    keys = jax.random.split(jax.random.PRNGKey(0), n)
    _, state = jax.vmap(env.reset, in_axes=(0, None))(keys, params)
    shape = (JAX_SCAN, n, env.num_actions)
    actions = jax.random.uniform(jax.random.PRNGKey(1), shape, env.dtype, -1.0, 1.0)
    step_env = jax.vmap(env.step_env, in_axes=(0, 0, 0, None))
    step = jax.vmap(env.step, in_axes=(0, 0, 0, None))

    def bare(s: Any) -> Any:
        return jax.lax.scan(lambda s, a: (step_env(keys, s, a, params)[1], None), s, actions)[0]

    def autoreset(s: Any, key: Any) -> Any:
        def one(carry: Any, a: Any) -> Any:
            s, key = carry
            key, sub = jax.random.split(key)
            return (step(jax.random.split(sub, n), s, a, params)[1], key), None

        return jax.lax.scan(one, (s, key), actions)[0]

    calls = {
        "step_env": (jax.jit(bare), (state,)),
        "step_autoreset": (jax.jit(autoreset), (state, jax.random.PRNGKey(2))),
    }
    compile_s = {}
    for name, (fn, args) in calls.items():
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        compile_s[name] = time.perf_counter() - start

    def rate(fn: Any, args: tuple) -> float:
        start, steps = time.perf_counter(), 0
        while time.perf_counter() - start < 0.5:
            jax.block_until_ready(fn(*args))
            steps += JAX_SCAN * n
        return steps / (time.perf_counter() - start)

    return {name: partial(rate, *call) for name, call in calls.items()}, compile_s


def bench_jax_env(size: Sizes, sizes: tuple[int, ...]) -> dict[str, Any]:
    """:func:`jax_env_child` in float32 and float64, each in a fresh process."""
    import json

    out = {}
    for dtype in ("float32", "float64"):
        code = (
            "from wedge_env.training.benchmark import jax_env_child; "
            f"jax_env_child({dtype!r}, {list(sizes)}, {size.seconds}, {size.repeats})"
        )
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        if run.returncode:
            raise RuntimeError(f"the {dtype} JAX env benchmark failed: {run.stderr[-2000:]}")
        out[dtype] = json.loads(run.stdout.strip().splitlines()[-1])["rows"]
        print(f"  JAX {dtype}: {out[dtype]}", flush=True)
    return out


def bench_sac(size: Sizes) -> dict[str, Any]:
    """Env-steps/s of SB3 SAC's ``learn`` on the native adapter (8 envs, one gradient step of
    512 per 8 env steps as the tuned entry, updates from the start), one torch thread."""
    import torch
    from stable_baselines3 import SAC

    from wedge_env.agents.sb3 import make_sb3_vec_env

    hp = {
        "train_freq": 1,
        "gradient_steps": 1,
        "batch_size": 512,
        "learning_starts": 512,
        "policy_kwargs": {"net_arch": [128, 128]},
        "seed": 0,
    }
    steps = 8 * max(size.ppo_steps // 8, 1024)

    def rate() -> float:
        model = SAC("MlpPolicy", make_sb3_vec_env(ENV_ID, 8), device="cpu", **hp)
        model.learn(total_timesteps=512)  # the buffer past learning_starts
        start = time.perf_counter()
        model.learn(total_timesteps=steps, reset_num_timesteps=False)
        return steps / (time.perf_counter() - start)

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        steps_per_s = best_of({"native": rate}, max(size.repeats // 2, 1))["native"]
    finally:
        torch.set_num_threads(threads)
    return {"n_envs": 8, "steps": steps, "hyperparameters": hp, "steps_per_s": steps_per_s}


def textbook_targets() -> dict[str, float]:
    """The paper and fitted textbooks' mean returns on the comparison's episodes (seeds
    1000..1019 of the default task): the levels a run must beat."""
    from wedge_env.agents import builtin_policy
    from wedge_env.training.evaluate import rollout

    params = gym.make(ENV_ID).unwrapped.params
    seeds = list(range(1000, 1020))
    return {
        name: float(
            np.mean([e["return"] for e in rollout(builtin_policy(name, params), ENV_ID, {}, seeds)])
        )
        for name in ("textbook", "fitted")
    }


def run_child(cmd: list[str]) -> None:
    """Run a benchmark's command in a fresh process; a failure raises with its stderr's end."""
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode:
        raise RuntimeError(f"{' '.join(cmd)} failed: {run.stderr[-2000:]}")


def jax_run(
    algo: str, seed: int, extra: Sequence[str], folder: Path, name: str | None = None
) -> dict[str, Any]:
    """One ``training.jax_train`` run (folder ``name``, default ALGO_sSEED) in a fresh process:
    its result, evaluations and the process's CPU seconds."""
    name = name or f"{algo}_s{seed}"
    cmd = [
        sys.executable,
        "-m",
        "wedge_env.training.jax_train",
        "--algo",
        algo,
        "--seed",
        str(seed),
        "--out",
        str(folder),
        "--name",
        name,
        "--checkpoint-every",
        "0",
        *extra,
    ]
    before = os.times()
    run_child(cmd)
    after = os.times()
    from wedge_env.agents.run import read_config

    out = read_config(folder / name)["result"]
    out["process_cpu_s"] = (
        after.children_user + after.children_system - before.children_user - before.children_system
    )
    with np.load(folder / name / "evaluations.npz", allow_pickle=False) as ev:
        out["curve"] = {k: ev[k].tolist() for k in ("timesteps", "wall_s", "cpu_s")}
        out["curve"]["returns"] = ev["results"].mean(axis=1).tolist()
    out["steps_per_s"] = out["num_timesteps"] / out["train_s"]
    return out


def first_beat(run: dict[str, Any], level: float) -> dict[str, Any] | None:
    """Steps, training wall and CPU seconds of the first evaluation above ``level``."""
    c = run["curve"]
    above = [i for i, r in enumerate(c["returns"]) if r > level]
    if not above:
        return None
    i = above[0]
    beat = {"steps": c["timesteps"][i], "train_s": c["wall_s"][i], "train_cpu_s": c["cpu_s"][i]}
    return beat | ({"with_eval_s": c["with_eval_s"][i]} if "with_eval_s" in c else {})


#: jax_train's arguments in the benchmark: the short runs (throughput only) and the runs
#: timed to beat the textbooks (PPO with its file's schedule, 24M decisions of 0.04 s on
#: WedgeTurn-v2, an evaluation every 0.5M, unless it beats the fitted textbook first; SAC,
#: with --beat-sac, to its file's 600k unless it beats the paper textbook first).  A shorter
#: total would shorten the learning-rate schedule with it and time another configuration.
REJAX_SHORT = {"ppo": ["--total-timesteps", "16384"], "sac": ["--total-timesteps", "40000"]}
REJAX_BEAT = {"ppo": ["--chunks", "48", "--eval-episodes", "10"],
              "sac": ["--chunks", "15", "--eval-episodes", "10"]}  # fmt: skip
#: The same PPO seeds trained on the task distribution (its entry), evaluated at the paper
#: task every 250k decisions until they beat the paper textbook (deciding every 0.02 s, the
#: fixed task held PPO at a plateau of short turns, about 49, for millions of steps, and the
#: distribution did not).  Its first stage only: the entry's finetune stage is switched off.
REJAX_DIST = ["--env-id", "WedgeTurnRandomized-v2", "--eval-env-id", ENV_ID, "--chunks", "96",
              "--eval-episodes", "10", "--hyperparams", '{"finetune": null}']  # fmt: skip
#: The level each timed rejax run stops at (the levels above it are not timed).
REJAX_STOPS = {"ppo": "fitted", "sac": "textbook", "ppo_dist": "textbook"}


def bench_rejax(args: Args, size: Sizes) -> dict[str, Any]:
    """rejax PPO and SAC: training env-steps/s, compile seconds and the time to beat the
    textbooks (PPO over --beat-seeds seeds; SAC with --beat-sac), each run a
    ``training.jax_train`` process (``--quick``: short runs of both, throughput only)."""
    import tempfile

    targets = textbook_targets()
    out: dict[str, Any] = {"targets": targets, "ppo": [], "sac": []}
    short = ["--chunks", "2", "--eval-episodes", "2"]
    stop = {name: ["--stop-at", str(targets[level])] for name, level in REJAX_STOPS.items()}
    beat = {"ppo": args.beat_seeds > 0 and not args.quick, "sac": args.beat_sac}
    with tempfile.TemporaryDirectory() as tmp:
        for algo in ("ppo", "sac"):
            seeds = range(max(args.beat_seeds, 1)) if beat[algo] else [0]
            extra = REJAX_BEAT[algo] + stop[algo] if beat[algo] else REJAX_SHORT[algo] + short
            if args.quick and not beat[algo]:
                extra = ["--total-timesteps", "4096", *short]
            out[algo] = [
                jax_run(algo, seed, extra, Path(tmp)) | {"timed": beat[algo]} for seed in seeds
            ]
        if beat["ppo"]:
            extra = [*REJAX_DIST, *stop["ppo_dist"]]
            out["ppo_dist"] = [
                jax_run("ppo", seed, extra, Path(tmp), f"ppo_dist_s{seed}") | {"timed": True}
                for seed in range(args.beat_seeds)
            ]
    for run in out["ppo"] + out["sac"] + out.get("ppo_dist", []):
        run["beat"] = {name: first_beat(run, level) for name, level in targets.items()}
        print(
            f"  rejax: {run['steps_per_s']:.0f} steps/s, compile {run['compile_s']:.1f} s, "
            f"beat {run['beat']}",
            flush=True,
        )
    return out


#: SB3 PPO's runs timed to beat the textbooks (``training.train --algo ppo``, the packaged
#: entries, one torch thread): an evaluation of 10 episodes every 50k decisions, no
#: checkpoints or TensorBoard.  On the paper task (its entry's 1M decisions of 0.04 s, ended
#: at the fitted textbook) and trained on the task distribution, evaluated at the paper task
#: (its entry, ended at the paper textbook).
SB3_BEAT = ["--algo", "ppo", "--eval-freq", "50000", "--eval-episodes", "10", "--save-freq",
            "0", "--no-tensorboard", "--no-progress-bar"]  # fmt: skip
SB3_ROUTES = {
    "fixed": ([], "fitted"),
    "dist": (["--env-id", "WedgeTurnRandomized-v2", "--eval-env-id", ENV_ID], "textbook"),
}


def sb3_curve(npz: Path) -> dict[str, list[float]]:
    """A training run's evaluations (``training.train``'s evaluations.npz) as a curve of
    training seconds: wall and CPU seconds from the start of ``learn`` to each evaluation,
    less the evaluations' own seconds up to it (``with_eval_s``: the wall seconds with them)."""
    with np.load(npz, allow_pickle=False) as ev:
        return {
            "timesteps": ev["timesteps"].tolist(),
            "wall_s": (ev["wall_s"] - np.cumsum(ev["eval_s"])).tolist(),
            "cpu_s": (ev["cpu_s"] - np.cumsum(ev["eval_cpu_s"])).tolist(),
            "with_eval_s": ev["wall_s"].tolist(),
            "returns": ev["results"].mean(axis=1).tolist(),
        }


def bench_sb3_beat(seeds: int, targets: dict[str, float]) -> dict[str, Any]:
    """SB3 PPO's time to beat the textbooks, ``seeds`` seeds of each route of ``SB3_ROUTES``,
    each run a ``training.train`` process."""
    import tempfile

    from wedge_env.agents.run import read_config

    out: dict[str, Any] = {"targets": targets, "args": SB3_BEAT}
    with tempfile.TemporaryDirectory() as tmp:
        for route, (extra, stop) in SB3_ROUTES.items():
            out[route] = []
            for seed in range(seeds):
                name = f"{route}_s{seed}"
                cmd = [sys.executable, "-m", "wedge_env.training.train", *SB3_BEAT, *extra,
                       "--stop-at", str(targets[stop]), "--seed", str(seed), "--out", tmp,
                       "--name", name]  # fmt: skip
                run_child(cmd)
                curve = sb3_curve(Path(tmp) / name / "evaluations.npz")
                steps = int(read_config(Path(tmp) / name)["result"]["num_timesteps"])
                beat = {n: first_beat({"curve": curve}, level) for n, level in targets.items()}
                out[route].append({"seed": seed, "num_timesteps": steps, "beat": beat})
                print(f"  SB3 PPO {name}: {steps} steps, beat {beat}", flush=True)
    return out


#: What the time-to-beat tables' steps count.
DECISIONS = (
    "*steps*: the run's decisions; an entry with dt = k × the registered task's dt "
    "(`env_kwargs`) decides once per k of its steps, and it is evaluated on the registered "
    "task acting every k steps."
)

#: The textbooks' levels, lowest first.
LEVELS = ("textbook", "fitted")


def timed_to(stop: str, level: str) -> bool:
    """Whether runs that stop at the level ``stop`` are timed to ``level``: they run on past
    the levels below it, not past it."""
    return level == stop or LEVELS.index(level) < LEVELS.index(stop)


def sb3_timed(route: str, level: str) -> bool:
    """Whether a route's runs are timed to ``level`` (their stop: ``SB3_ROUTES``)."""
    return timed_to(SB3_ROUTES[route][1], level)


def sb3_beat_markdown(sb: dict[str, Any]) -> str:
    t = sb["targets"]
    labels = {"fixed": f"on {ENV_ID}", "dist": "on WedgeTurnRandomized-v2"}
    keys = ("steps", "train_s", "train_cpu_s", "with_eval_s")
    names = ("steps", "train s", "train CPU s", "wall s with evaluations")
    head = ["run", "steps run"] + [f"{w} to beat {n} ({t[n]:.1f})" for n in t for w in names]

    def cell(route: str, beat: dict[str, Any] | None, level: str, key: str) -> Any:
        if not sb3_timed(route, level):
            return "–"
        return "never" if beat is None else fmt(round(beat[key], 1))

    rows = [
        [f"SB3 PPO {labels[route]} seed {r['seed']}", r["num_timesteps"]]
        + [cell(route, r["beat"][n], n, k) for n in t for k in keys]
        for route in labels
        for r in sb[route]
    ]
    medians = []
    for route, label in labels.items():
        for n in (n for n in t if sb3_timed(route, n)):
            times = [
                math.inf if r["beat"][n] is None else r["beat"][n]["train_s"] for r in sb[route]
            ]
            beaten = sum(map(math.isfinite, times))
            median = float(np.median(times))
            shown = f"median {median:.1f} s" if math.isfinite(median) else "no median"
            level = {"textbook": "paper", "fitted": "fitted"}.get(n, n)
            medians.append(
                f"{label}, the {level} textbook: {beaten} of {len(times)} seeds, {shown}"
            )
    return (
        "## Time to beat the textbooks (SB3 PPO)\n\n`python -m wedge_env.training.train "
        f"{' '.join(sb['args'])} --stop-at LEVEL`, the packaged hyper-parameter entries, one "
        "torch thread. *train s*: wall seconds from the start of `learn` to the first "
        "evaluation above the level, less the evaluations' own seconds (`eval_s` of "
        "evaluations.npz; *train CPU s* the same in CPU seconds); *wall s with evaluations*: "
        f"without that subtraction. *on {ENV_ID}*: the paper task, run to the fitted textbook "
        "or its 1M steps; *on WedgeTurnRandomized-v2*: trained on the task distribution, "
        f"evaluated at the paper task (`--eval-env-id {ENV_ID}`), ended at the paper "
        "textbook (–: not timed). The median counts a seed that never beats a level as "
        f"infinite (no median: half the seeds or more never did). {DECISIONS}\n\n"
        + table(head, rows)
        + "\n"
        + "".join(f"- {m}\n" for m in medians)
    )


def machine() -> dict[str, Any]:
    info = Path("/proc/cpuinfo").read_text() if sys.platform == "linux" else ""
    cpus = [s.split(":", 1)[1].strip() for s in info.splitlines() if s.startswith("model name")]
    return {
        "cpu": (cpus or [platform.processor()])[0],
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        # Other processes' load at the start (the figures are wall-clock rates).
        "load_average": os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan,
    }


def bench_eval_share(quick: bool) -> dict[str, Any]:
    """The default PPO command (``training.train --algo ppo``, its defaults but the run folder;
    ``quick``: 20k steps) in a fresh process: the seconds of its periodic evaluations (their
    ``eval_s`` in evaluations.npz, each with the best model's save) against the run's wall
    seconds."""
    import tempfile

    from wedge_env.agents.run import read_config

    with tempfile.TemporaryDirectory() as tmp:
        short = ["--n-timesteps", "20000"] * quick
        cmd = [sys.executable, "-m", "wedge_env.training.train", "--algo", "ppo", "--out", tmp,
               "--name", "run", "--no-progress-bar", *short]  # fmt: skip
        run_child(cmd)
        folder = Path(tmp) / "run"
        with np.load(folder / "evaluations.npz", allow_pickle=False) as ev:
            eval_s, results = ev["eval_s"], ev["results"]
        result = read_config(folder)["result"]
    wall = float(result["wall_time_s"])
    return {
        "command": " ".join(["python", *cmd[1:5], *short]),
        "num_timesteps": int(result["num_timesteps"]),
        "evaluations": len(eval_s),
        "episodes": int(results.shape[1]),
        "eval_s": float(eval_s.sum()),
        "median_eval_s": float(np.median(eval_s)),
        "wall_s": wall,
        "share": float(eval_s.sum()) / wall,
        "last_return": float(results[-1].mean()),
    }


def markdown(res: dict[str, Any]) -> str:
    m, s, mem, size = res["machine"], res["single"], res["memory"], Sizes(**res["sizes"])
    kinds = ("steps_per_s", "unwrapped_steps_per_s", "benchmark_step", "inits_per_s",
             "renders_per_s")  # fmt: skip
    cols = (
        "num_envs",
        "native",
        "sync",
        "native_over_sync",
        "native_previous",
        "native_over_previous",
    )  # NaN (shown –): not run; fmt: skip
    text = [
        f"# Benchmarks\n\nGenerated by `{res['command']}` on {res['date']} "
        f"({res['elapsed_s']:.0f} s). Machine: {m['cpu']}, {m['cores']} cores, Python "
        f"{m['python']}, NumPy {m['numpy']}, Gymnasium {m['gymnasium']}, load average "
        f"{m.get('load_average', math.nan):.1f} at the start.  The sides of each "
        f"comparison run interleaved; each figure is the best of {size.repeats} timing(s) of "
        f"{size.seconds:g} s (`benchmark_*` of `gymnasium.utils.performance`: a quarter).",
        "## Single env (`gym.make`, default wrappers, random actions)\n\n*steps_per_s*: "
        "`env.step` over pre-sampled actions; *benchmark_step*: Gymnasium's, which samples "
        "each action (`action_space.sample()` costs about as much as a step); "
        "*unwrapped_steps_per_s*: `env.unwrapped.step` (no wrappers).\n\n"
        + table(["env", *kinds], [[i, *(s[k][i] for k in kinds)] for i in SINGLE_IDS])
        + "\n" + table(["steps_per_s ratio", ""], list(s["ratios"].items())),
        f"## Vector env of {ENV_ID} (env-steps/s over pre-sampled actions)\n\n"
        f"*native_previous*: the native env of {PREVIOUS_ID}, which {ENV_ID} supersedes.\n\n"
        + table([*cols[:3], "native / sync", f"native {PREVIOUS_ID}", f"native / {PREVIOUS_ID}"],
                [[r.get(c, math.nan) for c in cols] for r in res["vector"]])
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
    if e := res.get("eval_share"):
        text.append(
            f"## Time in periodic evaluation\n\n`{e['command']}` (its defaults, {ENV_ID}: "
            f"{e['num_timesteps']:,} steps, {e['evaluations']} evaluations of {e['episodes']} "
            f"episodes side by side): {e['eval_s']:.1f} s of {e['wall_s']:.1f} s in evaluation, "
            f"**{e['share']:.1%}** (median {e['median_eval_s']:.2f} s per evaluation, each "
            f"with the best model's save; `eval_s` of the run's evaluations.npz). Last "
            f"evaluation's mean return {e['last_return']:.1f}."
        )
    if "sb3_beat" in res:
        text.append(sb3_beat_markdown(res["sb3_beat"]))
    if "jax_env" in res:
        text += jax_markdown(res)
    return "\n\n".join(t.rstrip() for t in text) + "\n"


def jax_markdown(res: dict[str, Any]) -> list[str]:
    """The sections of the JAX env and of rejax training."""
    env, rj, sac = res["jax_env"], res["rejax"], res["sac"]
    f32, f64 = env["float32"], env["float64"]
    head = [
        "num_envs",
        "NumPy native",
        "JAX f32 step_env",
        "JAX f32 step (autoreset)",
        "JAX f64 step_env",
        "JAX f64 step (autoreset)",
        "f32 first call [s]",
    ]
    rows = [
        [
            a["num_envs"],
            a["numpy"],
            a["step_env"],
            a["step_autoreset"],
            b["step_env"],
            b["step_autoreset"],
            round(a["compile_s"]["step_env"], 1),
        ]
        for a, b in zip(f32, f64, strict=True)
    ]
    ppo_sb3 = res.get("ppo", {}).get("steps_per_s", {}).get("native")
    train = [
        ["SB3 PPO (native adapter, above)", ppo_sb3],
        [
            f"SB3 SAC ({sac['n_envs']} envs, native adapter, 1 gradient step per 8 env steps)",
            sac["steps_per_s"],
        ],
    ] + [
        [f"rejax {name.upper()} seed {i} (hyperparams/rejax_{name}.yml)", round(r["steps_per_s"])]
        for name in ("ppo", "sac")
        for i, r in enumerate(rj[name])
    ]
    return [
        f"## NumPy and JAX env (env-steps/s, one core)\n\nA fresh process per dtype, pinned to "
        f"one core (`sched_setaffinity`). JAX: `jit(vmap(...))`, each call a `lax.scan` of "
        f"{JAX_SCAN} steps over random actions; *step_env* is WedgeTurnJax's step alone, *step* "
        f"gymnax's with the same-step autoreset (a reset drawn every step) and a key split per "
        f"step. NumPy: `WedgeTurnVectorEnv.step` as above. The first call's seconds are its "
        f"compile.\n\n" + table(head, rows),
        "## Training env-steps/s\n\nEnv steps of training divided by its seconds (rejax: "
        "training chunks only, compile and the evaluations between chunks excluded).\n\n"
        + table(["trainer", "env-steps/s"], train),
        beat_markdown(rj),
    ]


def beat_markdown(rj: dict[str, Any]) -> str:
    t = rj["targets"]

    def cell(name: str, b: dict[str, Any] | None, level: str, key: str) -> Any:
        if not timed_to(REJAX_STOPS[name], level):
            return "–"
        return "never" if b is None else fmt(round(b[key], 1))

    head = ["run", "compile [s]", "compile CPU [s]"] + [
        f"{w} to beat {n} ({t[n]:.1f})" for n in t for w in ("steps", "train s", "train CPU s")
    ]
    labels = {"ppo": f"rejax PPO on {ENV_ID}", "sac": f"rejax SAC on {ENV_ID}",
              "ppo_dist": "rejax PPO on WedgeTurnRandomized-v2"}  # fmt: skip
    rows = [
        [f"{label} seed {i}", fmt(round(r["compile_s"], 1)), fmt(round(r["compile_cpu_s"], 1))]
        + [cell(name, r["beat"][n], n, k) for n in t for k in ("steps", "train_s", "train_cpu_s")]
        for name, label in labels.items()
        for i, r in enumerate(rj.get(name, []))
        if r["timed"]
    ]
    if not rows:
        return "## Time to beat the textbooks (rejax)\n\nNot timed in this run (--beat-seeds 0)."
    return (
        "## Time to beat the textbooks (rejax)\n\nThe first evaluation after a training chunk "
        "(deterministic episodes of the native env on the training run's evaluation seeds, "
        "`training.jax_train`) whose mean return exceeds the textbook's mean return on the "
        "comparison's seeds 1000..1019 (recomputed here). *train s*: seconds of the training "
        "chunks up to it (wall; compile and evaluations excluded), *train CPU s* the process's "
        "CPU seconds of the same (all threads); the compile is on its own. A PPO run ends at "
        "the fitted textbook, a SAC run at the paper textbook, or either at its total steps "
        "(–: a level past its end, not timed). *on WedgeTurnRandomized-v2*: PPO's entry for "
        f"the task distribution, evaluated at the paper task ({ENV_ID}, `--eval-env-id`) "
        f"every 250k decisions and ended at the paper textbook. {DECISIONS}\n\n" + table(head, rows)
    )


def plot_scaling(rows: list[dict[str, Any]], path: Path) -> None:
    fig, axes = new_figure(width=6.0, row_height=4.0, title=f"{ENV_ID}: vector env throughput")
    lines = (("native", "native WedgeTurnVectorEnv"), ("sync", 'make_vec(..., "sync")'),
             ("native_previous", f"native, {PREVIOUS_ID}"))  # fmt: skip
    for key, label in lines:
        ran = [r for r in rows if not math.isnan(r.get(key, math.nan))]
        axes[0, 0].loglog([r["num_envs"] for r in ran], [r[key] for r in ran], "o-", label=label)
    axes[0, 0].set(xlabel="num_envs", ylabel="env-steps/s")
    axes[0, 0].legend()
    save_figure(fig, path)


def check(args: Args) -> None:
    """Raise OSError on an unusable ``--out``, before any work."""
    writable_folder(args.out)


#: What a stopped benchmark leaves: the sections that finished (benchmarks.json's form).
PARTIAL = "benchmarks.partial.json"


def run_sections(args: Args, size: Sizes, res: dict[str, Any]) -> None:
    """Run the benchmark's sections in order, each one's figures put in ``res`` as it ends."""
    res["single"] = bench_single(size)
    print(f"single env: {res['single']['ratios']}\nvector env", flush=True)
    res["vector"] = bench_vector(size)
    res["profile_envs"] = min(4096, size.num_envs[-1])
    res["profile"] = profile_step(res["profile_envs"])
    res["memory"] = bench_memory(size.memory_envs)
    if args.ppo:
        res["ppo"] = bench_ppo(size)
    if args.eval_share:
        res["eval_share"] = bench_eval_share(args.quick)
        print(f"default PPO command: {res['eval_share']['share']:.1%} in evaluation", flush=True)
    if args.sb3_beat and args.beat_seeds > 0 and not args.quick:
        res["sb3_beat"] = bench_sb3_beat(args.beat_seeds, textbook_targets())
    if args.jax and importlib.util.find_spec("rejax") is not None:
        res["jax_env"] = bench_jax_env(size, size.num_envs[-1:] if args.quick else JAX_ENVS)
        res["sac"] = bench_sac(size)
        res["rejax"] = bench_rejax(args, size)


@contextlib.contextmanager
def sigterm_exits() -> Iterator[None]:
    """SIGTERM raises SystemExit(143) while the block runs (Python's default would end the
    process at once, losing what the benchmark has measured), and is ignored from then on;
    the old handler after it, unless a stop has set SIGTERM to be ignored."""

    def on_sigterm(signum: int, frame: Any) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second one: not during the exit
        raise SystemExit(128 + signum)

    try:
        previous = signal.signal(signal.SIGTERM, on_sigterm)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:  # unless a stop set SIGTERM to be ignored (this handler, or a Ctrl-C storm's)
        if signal.getsignal(signal.SIGTERM) is on_sigterm:
            signal.signal(signal.SIGTERM, previous)


def main(args: Args) -> dict[str, Any]:
    check(args)
    size, start = QUICK if args.quick else FULL, time.perf_counter()
    flags = " --quick" * args.quick + f" --beat-seeds {args.beat_seeds}" * (args.beat_seeds != 1)
    flags += " --beat-sac" * args.beat_sac + " --no-sb3-beat" * (not args.sb3_beat)
    res: dict[str, Any] = {"command": COMMAND + flags, "sizes": size._asdict()}
    res.update(date=time.strftime("%Y-%m-%d %H:%M"), machine=machine())
    partial = args.out / PARTIAL
    try:
        with sigterm_exits():
            run_sections(args, size, res)
    except BaseException:  # Ctrl-C, SIGTERM, an error: keep the sections that finished
        done = [k for k in res if k not in ("command", "sizes", "date", "machine")]
        res["stopped_after_s"] = time.perf_counter() - start
        try:
            write_json(partial, rounded(res))
            where = f"are in {partial}"
        except OSError as exc:  # the stop's own exception is the one to report
            where = f"could not be written to {partial}: {exc.strerror or exc}"
        print(f"benchmark stopped; finished sections ({', '.join(done) or 'none'}) {where}",
              file=sys.stderr, flush=True)  # fmt: skip
        raise
    res["elapsed_s"] = time.perf_counter() - start
    write_json(args.out / "benchmarks.json", rounded(res))
    write_text(args.out / "benchmarks.md", markdown(res))
    plot_scaling(res["vector"], args.out / "benchmarks_scaling.png")
    partial.unlink(missing_ok=True)  # only now: the complete files are written
    print(f"wrote {args.out}/benchmarks.md, .json and benchmarks_scaling.png", flush=True)
    return res


def cli() -> None:
    run_cli(main, Args, COMMAND, check=check, errors=(OSError,))


if __name__ == "__main__":
    cli()
