"""Benchmarks of WedgeTurn-v0 against Gymnasium's own envs, side by side in one run.

    python -m training.benchmark            # full run (a few minutes on 2 cores)
    python -m training.benchmark --quick    # short run, smaller sizes

Writes results/benchmarks.md, results/benchmarks.json, results/benchmarks_scaling.png and
results/benchmarks_integration.png (atomic writes).  Measured:

1. single env: steps/s of ``gym.make("WedgeTurn-v0")`` vs ``gym.make("Pendulum-v1")``;
2. vector env: the native ``WedgeTurnVectorEnv`` vs ``gym.make_vec(..., "sync")`` at
   several num_envs;
3. memory per env at 65,536 envs (peak-RSS growth ÷ N, in a fresh subprocess);
4. SB3 PPO throughput with the native adapter vs a DummyVecEnv of scalar envs;
5. scaling (steps/s vs num_envs) and the integration error against the reference solver.

Timings are wall-clock on a shared machine: ratios are measured in the same run, with
the two sides interleaved, and each figure is the best of a few repeats.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import wedge_env  # noqa: F401  (registers WedgeTurn-v0)
from training.plotting import save_figure
from training.report import write_json, write_text
from wedge_env.control_functions import control_functions
from wedge_env.params import TURN_END_FRACTION, PaperSetup
from wedge_env.physics import State, force_coefficients, rhs, rk4
from wedge_env.reference import solve_reference

RESULTS = Path(__file__).resolve().parent.parent / "results"
COMMAND = "python -m training.benchmark"


# -- helpers ----------------------------------------------------------------------------------
def _best_rate(run: Callable[[], int], repeats: int) -> float:
    """Best of ``repeats`` runs of ``run`` (which returns the env-steps it made), steps/s."""
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        steps = run()
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def machine_info() -> dict[str, Any]:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        "platform": platform.platform(),
    }


# -- 1. single env ----------------------------------------------------------------------------
def bench_single(seconds: float, repeats: int) -> dict[str, Any]:
    """Steps/s of one env through gym.make (all default wrappers), random actions."""

    def runner(env_id: str) -> Callable[[], int]:
        env = gym.make(env_id)
        env.reset(seed=0)
        env.action_space.seed(0)
        pool = [env.action_space.sample() for _ in range(4096)]

        def run() -> int:
            steps, end = 0, time.perf_counter() + seconds
            while time.perf_counter() < end:
                for a in pool[:512]:
                    _, _, term, trunc, _ = env.step(a)
                    if term or trunc:
                        env.reset()
                steps += 512
                pool.append(pool.pop(0))
            return steps

        return run

    ours, pendulum = runner("WedgeTurn-v0"), runner("Pendulum-v1")
    rates = {"WedgeTurn-v0": 0.0, "Pendulum-v1": 0.0}
    for _ in range(repeats):  # interleaved, best of each
        rates["WedgeTurn-v0"] = max(rates["WedgeTurn-v0"], _best_rate(ours, 1))
        rates["Pendulum-v1"] = max(rates["Pendulum-v1"], _best_rate(pendulum, 1))
    return {
        "steps_per_s": rates,
        "ratio": rates["WedgeTurn-v0"] / rates["Pendulum-v1"],
        "goal_ratio": 1.0,
    }


# -- 2. vector env ----------------------------------------------------------------------------
def _vector_runner(env: Any, n: int, steps: int) -> Callable[[], int]:
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    k = env.single_action_space.shape[0]
    pool = rng.uniform(-1.0, 1.0, (8, n, k)).astype(np.float32)

    def run() -> int:
        for t in range(steps):
            env.step(pool[t % 8])
        return steps * n

    return run


def bench_vector(sizes: list[int], budget: float, sync_max: int, repeats: int) -> dict[str, Any]:
    """Native vs sync env-steps/s; steps per size chosen to take ~``budget`` seconds."""
    rows = []
    for n in sizes:
        native = gym.make_vec("WedgeTurn-v0", num_envs=n)
        probe = _vector_runner(native, n, 3)
        probe()
        t0 = time.perf_counter()
        probe()
        per_step = (time.perf_counter() - t0) / 3
        steps = int(min(5000, max(5, budget / per_step)))
        run = _vector_runner(native, n, steps)
        row: dict[str, Any] = {"num_envs": n, "native_steps": steps}
        sync_run = None
        if n <= sync_max:
            sync = gym.make_vec("WedgeTurn-v0", num_envs=n, vectorization_mode="sync")
            # The sync env costs ~N scalar steps per step: cap it at ~budget seconds too.
            sync_steps = int(min(5000, max(3, budget * 2.0e4 / n)))
            sync_run = _vector_runner(sync, n, sync_steps)
            row["sync_steps"] = sync_steps
        best_native = best_sync = 0.0
        for _ in range(repeats):
            best_native = max(best_native, _best_rate(run, 1))
            if sync_run is not None:
                best_sync = max(best_sync, _best_rate(sync_run, 1))
        row["native_steps_per_s"] = best_native
        if sync_run is not None:
            row["sync_steps_per_s"] = best_sync
            row["speedup"] = best_native / best_sync
        native.close()
        rows.append(row)
        print(f"  num_envs={n:6d}: {row}", flush=True)
    return {"rows": rows, "goal_steps_per_s_at_4096": 2.0e6, "goal_speedup": 30.0}


# -- 3. memory ----------------------------------------------------------------------------------
_MEMORY_SCRIPT = """
import sys, numpy as np, gymnasium as gym, wedge_env
from pathlib import Path

def status(key):
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024  # kB
    raise KeyError(key)

n = int(sys.argv[1])
warm = gym.make_vec("WedgeTurn-v0", num_envs=2)
warm.reset(seed=0)
for _ in range(5):
    warm.step(np.zeros((2, 5), dtype=np.float32))
a = np.zeros((n, 5), dtype=np.float32)
Path("/proc/self/clear_refs").write_text("5")  # reset the peak (VmHWM) to the current RSS
base = status("VmRSS")
env = gym.make_vec("WedgeTurn-v0", num_envs=n)
env.reset(seed=0)
after_reset = status("VmRSS")
for _ in range(20):
    env.step(a)
peak = status("VmHWM")
print(base, after_reset, peak)
"""


def bench_memory(n: int) -> dict[str, Any]:
    """Peak-RSS growth ÷ N of a native env with N envs (reset + 20 steps), fresh process.

    Linux only: the peak (VmHWM) is reset to the current RSS just before the baseline is
    read, so earlier import-time peaks do not hide the growth.  The action array of the
    loop is allocated before the baseline.
    """
    out = subprocess.run(
        [sys.executable, "-c", _MEMORY_SCRIPT, str(n)],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    base, after_reset, peak = (int(v) for v in out.stdout.split())
    return {
        "num_envs": n,
        "baseline_rss_bytes": base,
        "bytes_per_env_after_reset": (after_reset - base) / n,
        "bytes_per_env_peak": (peak - base) / n,
    }


# -- 4. SB3 PPO -------------------------------------------------------------------------------
def bench_ppo(n_envs: int, total: int, repeats: int) -> dict[str, Any]:
    """Env-steps/s of PPO.learn with the native adapter vs DummyVecEnv, same settings."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    from wedge_env.vector import make_sb3_vec_env

    hp = {"n_steps": 256, "batch_size": 1024, "n_epochs": 1, "seed": 0, "device": "cpu"}

    def make(kind: str):
        if kind == "native":
            return make_sb3_vec_env(n_envs, seed=0)
        venv = VecMonitor(DummyVecEnv([lambda: gym.make("WedgeTurn-v0")] * n_envs))
        venv.seed(0)
        return venv

    rates = {"native": 0.0, "dummy": 0.0}
    for _ in range(repeats):
        for kind in rates:
            model = PPO("MlpPolicy", make(kind), **hp)
            t0 = time.perf_counter()
            model.learn(total_timesteps=total)
            rates[kind] = max(rates[kind], model.num_timesteps / (time.perf_counter() - t0))
    return {
        "n_envs": n_envs,
        "total_timesteps": total,
        "hyperparameters": {k: v for k, v in hp.items() if k != "device"},
        "steps_per_s": rates,
        "speedup": rates["native"] / rates["dummy"],
    }


# -- 5. integration error -----------------------------------------------------------------------
def _controls_at(setup: PaperSetup, beta: float, direction: int):
    alpha = setup.slope.alpha
    return force_coefficients(control_functions(beta, direction, setup.control, alpha))


def integrate_turn(setup: PaperSetup, t_end: float, dt: float, n_sub: int, hold: bool):
    """Time-step the paper's first (left) turn to ``t_end``; returns the final State.

    ``hold=True``: the env's scheme, controls from β at each step start held over the
    step (zero-order hold, :func:`physics.rk4` with ``n_sub`` sub-steps).  ``hold=False``:
    classical RK4 of Eqs. 10–14 with the control functions evaluated at every stage, which
    isolates the integration error from the hold's.  The step is shrunk so that a whole
    number of steps ends exactly at ``t_end``.
    """
    alpha = setup.slope.alpha
    n_steps = max(1, math.ceil(t_end / dt - 1e-9))
    h = t_end / n_steps
    s = State(setup.initial.v0, setup.initial.beta0, setup.initial.x0, setup.initial.y0)

    def f(u: State) -> State:
        return rhs(u, alpha, *_controls_at(setup, u.beta, 1))

    for _ in range(n_steps):
        if hold:
            s = rk4(s, alpha, *_controls_at(setup, s.beta, 1), h, n_sub).state
            continue
        hs = h / n_sub
        for _ in range(n_sub):
            k1 = f(s)
            k2 = f(State(*(a + 0.5 * hs * b for a, b in zip(s, k1, strict=True))))
            k3 = f(State(*(a + 0.5 * hs * b for a, b in zip(s, k2, strict=True))))
            k4 = f(State(*(a + hs * b for a, b in zip(s, k3, strict=True))))
            s = State(
                *(
                    a + hs / 6.0 * (p + 2.0 * (q + r) + w)
                    for a, p, q, r, w in zip(s, k1, k2, k3, k4, strict=True)
                )
            )
    return s


def bench_integration(dts: list[float], subs: list[int]) -> dict[str, Any]:
    """Error at the end of the paper's first turn against :func:`solve_reference`.

    The error is max(|ΔV| [m/s], |Δx| [m], |Δy| [m], |Δβ| [rad]) at the reference turn's
    end time; the reference ends the turn at β = 0.9999 β_m.
    """
    setup = PaperSetup.paper()
    ref = solve_reference(setup, 1)
    t_end = float(ref["t"][-1])
    target = np.array(
        [ref["v"][-1], TURN_END_FRACTION * setup.control.beta_m, ref["x"][-1], ref["y"][-1]]
    )

    def error(s: State) -> float:
        return float(np.max(np.abs(np.array(s) - target)))

    by_dt = [
        {
            "dt": dt,
            "hold_error": error(integrate_turn(setup, t_end, dt, 1, hold=True)),
            "stage_error": error(integrate_turn(setup, t_end, dt, 1, hold=False)),
        }
        for dt in dts
    ]
    by_sub = [
        {
            "n_substeps": n,
            "dt": 0.02,
            "hold_error": error(integrate_turn(setup, t_end, 0.02, n, hold=True)),
            "stage_error": error(integrate_turn(setup, t_end, 0.02, n, hold=False)),
        }
        for n in subs
    ]
    return {"t_end": t_end, "by_dt": by_dt, "by_substeps": by_sub}


# -- output -----------------------------------------------------------------------------------
def _plots(results: dict[str, Any], out: Path) -> list[str]:
    import matplotlib.pyplot as plt

    written = []
    rows = results["vector"]["rows"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.loglog(
        [r["num_envs"] for r in rows],
        [r["native_steps_per_s"] for r in rows],
        "o-",
        label="native WedgeTurnVectorEnv",
    )
    sync = [r for r in rows if "sync_steps_per_s" in r]
    ax.loglog(
        [r["num_envs"] for r in sync],
        [r["sync_steps_per_s"] for r in sync],
        "s--",
        label='make_vec(..., "sync")',
    )
    ax.axhline(2e6, color="grey", lw=0.8, ls=":", label="goal 2M at 4096")
    ax.set_xlabel("num_envs")
    ax.set_ylabel("env-steps/s")
    ax.set_title("WedgeTurn-v0 vector throughput")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = out / "benchmarks_scaling.png"
    save_figure(fig, path)
    written.append(path.name)

    integ = results["integration"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    dts = [r["dt"] for r in integ["by_dt"]]
    a1.loglog(dts, [r["hold_error"] for r in integ["by_dt"]], "o-", label="held controls (env)")
    a1.loglog(dts, [r["stage_error"] for r in integ["by_dt"]], "s-", label="controls per stage")
    a1.set_xlabel("dt [s] (1 RK4 sub-step)")
    a1.set_ylabel("max error at turn end")
    a1.legend()
    a1.grid(True, which="both", alpha=0.3)
    subs = [r["n_substeps"] for r in integ["by_substeps"]]
    a2.loglog(subs, [r["hold_error"] for r in integ["by_substeps"]], "o-", label="held controls")
    a2.loglog(subs, [r["stage_error"] for r in integ["by_substeps"]], "s-", label="per stage")
    a2.set_xlabel("RK4 sub-steps per dt = 0.02 s")
    a2.legend()
    a2.grid(True, which="both", alpha=0.3)
    fig.suptitle("Integration error vs reference solver (paper set-up, first turn)")
    fig.tight_layout()
    path = out / "benchmarks_integration.png"
    save_figure(fig, path)
    written.append(path.name)
    return written


def _fmt(x: float) -> str:
    return f"{x:,.0f}"


def markdown(results: dict[str, Any]) -> str:
    m, s, v = results["machine"], results["single"], results["vector"]
    lines = [
        "# Benchmarks",
        "",
        f"Generated by `{results['command']}` on {results['date']}.",
        f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, NumPy {m['numpy']}, "
        f"Gymnasium {m['gymnasium']}.  The cores are shared with other work, so absolute "
        "figures are noisy; the ratios come from the two sides interleaved in the same run "
        "(best of the repeats).",
        "",
        "## 1. Single env (gym.make, default wrappers, random actions)",
        "",
        "| Env | steps/s |",
        "|---|---|",
        *(f"| {k} | {_fmt(r)} |" for k, r in s["steps_per_s"].items()),
        "",
        f"Ratio WedgeTurn-v0 / Pendulum-v1 = **{s['ratio']:.2f}** (goal ≥ {s['goal_ratio']}).",
        "",
        "## 2. Vector env (env-steps/s)",
        "",
        "| num_envs | native | steps timed | sync | steps timed | native / sync |",
        "|---|---|---|---|---|---|",
    ]
    for r in v["rows"]:
        sync = _fmt(r["sync_steps_per_s"]) if "sync_steps_per_s" in r else "not run"
        lines.append(
            f"| {r['num_envs']} | {_fmt(r['native_steps_per_s'])} | {r['native_steps']} | "
            f"{sync} | {r.get('sync_steps', '–')} | "
            + (f"{r['speedup']:.1f}×" if "speedup" in r else "–")
            + " |"
        )
    lines += [
        "",
        "Goals at 4096 envs: ≥ 2,000,000 env-steps/s and ≥ 30× sync.  The sync env is "
        "timed for fewer steps at large num_envs (about N·steps ≈ 20,000·budget), and not "
        f"run above {results['settings']['sync_max_envs']} envs (its cost per env-step is "
        "flat in N, so its rate there equals the rate at smaller N).",
        "",
        "## 3. Memory",
        "",
    ]
    mem = results["memory"]
    lines += [
        f"At {mem['num_envs']:,} envs (fresh subprocess, growth of peak RSS over the "
        f"baseline ÷ N): **{mem['bytes_per_env_peak']:.0f} bytes/env** at peak during "
        f"steps, {mem['bytes_per_env_after_reset']:.0f} bytes/env after reset.",
        "",
    ]
    if "ppo" in results:
        p = results["ppo"]
        lines += [
            "## 4. SB3 PPO throughput (env-steps/s of model.learn)",
            "",
            f"n_envs = {p['n_envs']}, total_timesteps = {p['total_timesteps']}, "
            f"hyper-parameters {p['hyperparameters']}, both wrapped in VecMonitor.",
            "",
            "| VecEnv | steps/s |",
            "|---|---|",
            *(f"| {k} | {_fmt(r)} |" for k, r in p["steps_per_s"].items()),
            "",
            f"Native / DummyVecEnv = **{p['speedup']:.2f}×**.",
            "",
        ]
    i = results["integration"]
    lines += [
        "## 5. Scaling and integration error",
        "",
        "![steps/s vs num_envs](benchmarks_scaling.png)",
        "",
        "Integration error: max(|ΔV|, |Δx|, |Δy|, |Δβ|) at the end of the paper's first "
        f"turn (t = {i['t_end']:.4f} s) against `wedge_env.reference.solve_reference`.  "
        "*Held controls* is the env's scheme (controls from β at each step start, held over "
        "the step: a zero-order hold, O(dt)); *per stage* evaluates the control functions "
        "at every RK4 stage and isolates the integration error (O(dt⁴)) from the hold.",
        "",
        "| dt [s] | held controls | per stage |",
        "|---|---|---|",
        *(f"| {r['dt']} | {r['hold_error']:.2e} | {r['stage_error']:.2e} |" for r in i["by_dt"]),
        "",
        "| sub-steps (dt = 0.02 s) | held controls | per stage |",
        "|---|---|---|",
        *(
            f"| {r['n_substeps']} | {r['hold_error']:.2e} | {r['stage_error']:.2e} |"
            for r in i["by_substeps"]
        ),
        "",
        "![integration error](benchmarks_integration.png)",
        "",
    ]
    if results.get("profile"):
        lines += ["## Profile of the native step", "", results["profile"], ""]
    return "\n".join(lines)


def profile_step(n: int) -> str:
    """Time of the parts of one native step at ``n`` envs (best of repeats, ms)."""
    from wedge_env.physics import State as PState
    from wedge_env.task import action_to_controls, observe, task_step
    from wedge_env.vector import WedgeTurnVectorEnv

    env = WedgeTurnVectorEnv(num_envs=n)
    env.reset(seed=0)
    a = np.random.default_rng(0).uniform(-1, 1, (n, 5)).astype(np.float32)
    for _ in range(5):
        env.step(a)
    s, p = env.state, env.params
    u = env._validated_actions(a, None)
    c = action_to_controls(u, p)
    mu, turn = force_coefficients(c)
    out = task_step(s, u, p)

    def t(f: Callable[[], Any], reps: int = 50) -> float:
        best = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            for _ in range(reps):
                f()
            best = min(best, (time.perf_counter() - t0) / reps)
        return best * 1e3

    parts = {
        "whole env.step": t(lambda: env.step(a)),
        "task_step (all task + physics)": t(lambda: task_step(s, u, p)),
        "  rk4 (4 stages, 8 sin/cos)": t(
            lambda: rk4(PState(s.v, s.beta, s.x, s.y), s.slope, mu, turn, p.dt)
        ),
        "  action_to_controls + force_coefficients": t(
            lambda: force_coefficients(action_to_controls(u, p))
        ),
        "observe": t(lambda: observe(s, env._obs_low, env._obs_high)),
        "batched info": t(lambda: env._add_step_info({}, out, out.reason > 0, None)),
        "action validation + clip": t(lambda: env._validated_actions(a, None)),
        "one np.sin of N float64": t(lambda: np.sin(s.beta)),
        "one multiply of N float64": t(lambda: s.beta * s.v),
    }
    rows = [f"| part (num_envs = {n}) | ms per step |", "|---|---|"]
    rows += [f"| {k} | {v:.3f} |" for k, v in parts.items()]
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short run, smaller sizes")
    parser.add_argument("--out", type=Path, default=RESULTS, help="output directory")
    parser.add_argument("--no-ppo", action="store_true", help="skip the SB3 PPO benchmark")
    parser.add_argument(
        "--sync-max-envs", type=int, default=None, help="largest num_envs for the sync env"
    )
    args = parser.parse_args(argv)
    out: Path = args.out
    quick = args.quick
    sizes = [1, 16, 256, 4096] if quick else [1, 16, 256, 4096, 65536]
    sync_max = args.sync_max_envs or (256 if quick else 4096)
    repeats = 2 if quick else 3
    t_start = time.perf_counter()
    results: dict[str, Any] = {
        "command": COMMAND + (" --quick" if quick else ""),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "machine": machine_info(),
        "settings": {"quick": quick, "sync_max_envs": sync_max, "repeats": repeats},
    }
    print("1. single env", flush=True)
    results["single"] = bench_single(0.5 if quick else 1.5, repeats)
    print(f"  {results['single']}", flush=True)
    print("2. vector env", flush=True)
    results["vector"] = bench_vector(sizes, 0.4 if quick else 1.5, sync_max, repeats)
    print("3. memory", flush=True)
    results["memory"] = bench_memory(8192 if quick else 65536)
    print(f"  {results['memory']}", flush=True)
    if not args.no_ppo:
        print("4. PPO", flush=True)
        results["ppo"] = bench_ppo(16, 8192 if quick else 32768, 1)
        print(f"  {results['ppo']}", flush=True)
    print("5. integration error", flush=True)
    dts = [0.1, 0.05, 0.02, 0.01, 0.005] if quick else [0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002]
    results["integration"] = bench_integration(dts, [1, 2, 4, 8, 16])
    results["profile"] = profile_step(4096)
    results["elapsed_s"] = time.perf_counter() - t_start
    out.mkdir(parents=True, exist_ok=True)
    results["figures"] = _plots(results, out)
    write_json(out / "benchmarks.json", results)
    write_text(out / "benchmarks.md", markdown(results))
    print(f"wrote {out}/benchmarks.md, .json and {results['figures']}", flush=True)
    return results


if __name__ == "__main__":
    main()
