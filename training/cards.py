"""Model cards: a README.md in each committed run folder (``results/models/*``).

Each card says what the model is (from the folder's config.yaml and evaluations.npz), what it
scored (rows copied by this command from the committed ``results/comparison.json`` and
``results/randomised/comparison.json``: no figure is typed by hand) and how to load it, with
:func:`wedge_env.agents.load_run` and with SB3 alone.  The card is not listed in the folder's
SHA256SUMS: no tool reads it.  Regenerate after the comparisons::

    python -m wedge_env.training.cards
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from wedge_env.agents.run import CONFIG, read_yaml
from wedge_env.training.cli import UserError, run_cli
from wedge_env.training.figures import read_json
from wedge_env.training.report import fmt, markdown_table, write_text

COMMAND = "python -m wedge_env.training.cards"
CARD = "README.md"
#: The reference rows beside each run's own in its score table.
REFERENCES = ("textbook", "fitted", "random")
ALGOS = {"ppo": "PPO", "sac": "SAC", "td3": "TD3"}
#: Units of a comparison's task entries (evaluate's ``task_of``: degrees, m/s, m).
UNITS = {"slope": "°", "target_speed": " m/s", "target_amplitude": "°", "target_turn_length": " m"}


@dataclasses.dataclass
class Args:
    """Write a model card (README.md) into every run folder under --models."""

    models: Path = Path("results/models")
    """the folder of committed run folders"""
    comparison: Path = Path("results/comparison.json")
    """the comparison that scored them (the evaluate command of results/README.md)"""
    randomised: Path = Path("results/randomised/comparison.json")
    """the same policies on randomised tasks (left out of the cards if missing)"""
    generalist: Path = Path("results/generalist/comparison.json")
    """the grid comparison that scored the generalist runs (trained on the task distribution)"""


def group_of(name: str, rows: dict[str, Any]) -> str | None:
    return next((g for g, r in rows.items() if name in r.get("members", ())), None)


def score_rows(name: str, rows: dict[str, Any]) -> list[list[Any]]:
    """The run's row, its group's and the references', as the comparison holds them."""
    names = [name, group_of(name, rows), *REFERENCES]
    out = []
    for n in (n for n in names if n in rows):
        r = rows[n]
        iqm, p = r["iqm"], r.get("p_improvement")
        out.append([
            f"**{n}**" if n == name else n,
            f"{fmt(r['return_mean'])} ± {fmt(r['return_std'])}",
            f"{fmt(iqm[0])} [{fmt(iqm[1])}, {fmt(iqm[2])}]",
            "–" if not p or p[0] is None else fmt(p[0]),
            fmt(r["turns_mean"]), fmt(r["turn_dx_median"]), fmt(r["speed_rmse"]),
            fmt(r["valid_share"]),
        ])  # fmt: skip
    return out


HEADER = ("policy", "return (mean ± std)", "IQM [95 % CI]", "P(> textbook)", "turns",
          "Δx per turn [m]", "speed RMSE [m/s]", "valid steps")  # fmt: skip


def trained(config: dict[str, Any]) -> str:
    """The steps trained: the planned ones, or those done where a signal stopped the run; a
    run of two stages (jax_train's finetune) gives each stage's steps and env kwargs."""
    result, planned = config.get("result") or {}, config["n_timesteps"]
    hp = config.get("hyperparams") or {}
    finetune = hp.get("finetune") or {}
    if config.get("stage") == "finetune":
        second = finetune["total_timesteps"]
        plan = (f"{planned - second:,} steps with kwargs `{json.dumps(hp.get('env_kwargs') or {})}`"
                f", then {second:,} steps of its finetune stage (the env above)")  # fmt: skip
    elif finetune:  # a policy of the first stage of a two-stage run
        plan = (f"{planned - finetune['total_timesteps']:,} steps of its first stage (a finetune "
                f"stage of {finetune['total_timesteps']:,} followed)")  # fmt: skip
    else:
        plan = f"{planned:,} steps"
    if not result.get("stopped_by"):
        return plan
    return f"{result['num_timesteps']:,} steps (of {plan}; stopped by {result['stopped_by']})"


def best_evaluation(means: Any) -> int | None:
    """The evaluation a run's ``best/`` holds: the first of the highest means, as SB3's
    EvalCallback and jax_train keep it (a mean strictly above every earlier one, from −inf:
    a NaN mean never); None where no mean is above −inf."""
    best, top = None, -math.inf
    for i, mean in enumerate(means):
        if mean > top:
            best, top = i, mean
    return best


def kept(folder: Path, config: dict[str, Any]) -> str:
    """Which model the folder holds: its best periodic evaluation's, or its final one.  A
    run's own ``best/`` folder (SB3's or jax_train's: the evaluation with the highest mean,
    the first of equal maxima) reads its run's evaluations beside it."""
    run_best = folder.name == "best" and (folder.parent / "evaluations.npz").is_file()
    source = folder.parent if run_best else folder
    if not (source / "evaluations.npz").is_file():
        steps = (config.get("result") or {}).get("num_timesteps", config["n_timesteps"])
        return f"the final model, at step {steps:,} (no periodic evaluation)"
    evaluations = np.load(source / "evaluations.npz", allow_pickle=False)
    means = evaluations["results"].mean(axis=1)
    best, episodes = best_evaluation(means), evaluations["results"].shape[1]
    if run_best and best is not None:
        return (f"the best of its run's {len(means)} periodic evaluations (`best/`): the "
                f"policy at step {int(evaluations['timesteps'][best]):,}, mean return "
                f"{fmt(float(means[best]))} on {episodes} episodes")  # fmt: skip
    if config.get("library") == "rejax":  # a rejax run folder's policy.npz: its final policy
        return (f"the final policy, at step {int(evaluations['timesteps'][-1]):,}: its last of "
                f"{len(means)} periodic evaluations, mean return {fmt(float(means[-1]))} on "
                f"{episodes} episodes (the best: "
                f"{fmt(math.nan if best is None else float(means[best]))})")  # fmt: skip
    if best is None:
        return f"the final model (none of its {len(means)} periodic evaluations has a finite mean)"
    return (f"the best of its {len(means)} periodic evaluations: at step "
            f"{int(evaluations['timesteps'][best]):,} (of its own env), mean return "
            f"{fmt(float(means[best]))} on {episodes} episodes")  # fmt: skip


def learner_rows(config: dict[str, Any]) -> tuple[str, str, str]:
    """The algorithm, training and observation cells of :func:`what_it_is`: an SB3 run, or a
    rejax run (``training.jax_train``: policy.npz)."""
    hp, algo = config.get("hyperparams") or {}, ALGOS.get(config["algo"], config["algo"])
    if config.get("library") == "rejax":
        net, result = hp.get("agent_kwargs") or {}, config.get("result") or {}
        arch = net.get("hidden_layer_sizes", hp.get("hidden_layer_sizes"))
        return (f"rejax {algo}, MLP {arch} ({net.get('activation', '?')})",
                f"{trained(config)} on {config['n_envs']} JAX envs (WedgeTurnJax): "
                f"{fmt(result.get('train_s', math.nan))} s of training after a "
                f"{fmt(result.get('compile_s', math.nan))} s compile (wall)",
                "normalised inside `policy.npz` by rejax's frozen running statistics"
                if config.get("normalize") else "raw")  # fmt: skip
    arch = (hp.get("policy_kwargs") or {}).get("net_arch")
    norm = config.get("normalize") or {}
    return (f"Stable-Baselines3 {algo}, {hp.get('policy', '?')}" + (f" {arch}" if arch else ""),
            f"{trained(config)} on {config['n_envs']} {config['vec']} envs",
            "normalised by VecNormalize (frozen statistics in `vecnormalize.npz`)"
            if norm.get("norm_obs") else "raw (v2's observation is scaled by known "
            "ranges: no VecNormalize statistics needed)")  # fmt: skip


def what_it_is(folder: Path, config: dict[str, Any]) -> str:
    """The card's first section: algorithm, env, training and provenance."""
    versions = ", ".join(f"{k} {v}" for k, v in (config.get("versions") or {}).items())
    algorithm, training, observations = learner_rows(config)
    rows = [
        ["algorithm", algorithm],
        ["env", f"`{config['env_id']}`, kwargs `{json.dumps(config.get('env_kwargs') or {})}`"],
        *([["decides", f"every {k} steps of the env, its action repeated in between "
                       "(trained so; `load_run`'s `predict` repeats it)"]]
          if (k := config.get("action_repeat", 1)) > 1 else []),
        ["seed", config["seed"]],
        ["trained", training],
        ["model kept", kept(folder, config)],
        ["observations", observations],
        ["hyper-parameters", f"`{config.get('hyperparams_file')}` (as run: `config.yaml`)"],
        ["made with", f"wedge-env {config.get('wedge_env_version')}, commit "
                      f"`{config.get('git_commit')}`, {versions}"],
    ]  # fmt: skip
    return markdown_table(["", ""], rows, "ll")


def load_run_snippet(folder: Path, config: dict[str, Any]) -> str:
    """The card's load_run example: one episode of seed 1000."""
    return f"""```python
from wedge_env.agents import load_run

policy = load_run("{folder.as_posix()}")
env = policy.make_env()  # {config["env_id"]} with the run's kwargs, from config.yaml
obs, info = env.reset(seed=1000)
episode_return, done = 0.0, False
while not done:
    obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
    episode_return, done = episode_return + reward, terminated or truncated
```
"""


def how_to_load(folder: Path, config: dict[str, Any]) -> str:
    """The card's last section: load_run, then SB3 alone."""
    algo, kwargs = ALGOS.get(config["algo"], config["algo"]), config.get("env_kwargs") or {}
    norm = (config.get("normalize") or {}).get("norm_obs")
    stats = 'venv = stats_from_npz((run / "vecnormalize.npz").read_bytes(), venv, run)\n'
    stats, raw = (stats, "venv.get_original_reward()") if norm else ("", "reward")
    needs = ("needs the frozen observation statistics" if norm else
             "takes raw observations (no VecNormalize needed)")  # fmt: skip
    return f"""With wedge-env (checks `SHA256SUMS`, unpickles nothing, applies the statistics):

{load_run_snippet(folder, config)}
With Stable-Baselines3 alone: `{algo}.load` unpickles `model.zip`'s entries (only for a file you
trust; nothing checks the sums), and the policy {needs}:

```python
from pathlib import Path

import gymnasium as gym
from stable_baselines3 import {algo}
from stable_baselines3.common.vec_env import DummyVecEnv

import wedge_env  # registers the ids
from wedge_env.agents.run import stats_from_npz

run = Path("{folder.as_posix()}")
{vec_line(config["env_id"], kwargs)}
{stats}model = {algo}.load(run / "model.zip", env=venv, device="cpu")
venv.seed(1000)
obs, episode_return, done = venv.reset(), 0.0, False
while not done:
    obs, reward, dones, infos = venv.step(model.predict(obs, deterministic=True)[0])
    episode_return, done = episode_return + float({raw}[0]), bool(dones[0])
```
"""


def vec_line(env_id: str, kwargs: dict[str, Any]) -> str:
    """The snippet's DummyVecEnv line, wrapped as ruff format wraps it past 100 characters
    (the list, then the lambda's call, then its arguments one per line)."""
    args = [f'"{env_id}"', *(f"{k}={v!r}" for k, v in kwargs.items())]
    make = f"gym.make({', '.join(args)})"
    line = f"venv = DummyVecEnv([lambda: {make}])"
    if len(line) <= 100:
        return line
    if len(f"    [lambda: {make}]") <= 100:
        return f"venv = DummyVecEnv(\n    [lambda: {make}]\n)"
    joined = " " * 12 + ", ".join(args)
    inner = joined if len(joined) <= 100 else "\n".join(" " * 12 + a + "," for a in args)
    return f"venv = DummyVecEnv(\n    [\n        lambda: gym.make(\n{inner}\n        )\n    ]\n)"


def card(folder: Path, docs: dict[str, dict[str, Any] | None]) -> str:
    """The model card of the run folder ``folder`` (its name is its name in the comparisons)."""
    config = read_yaml(folder / CONFIG, "config.yaml")
    name, main, generalist = folder.name, docs["default"], docs.get("generalist")
    assert main is not None
    rows = main["policies"]
    if name not in rows and generalist is not None and name in generalist["policies"]:
        return generalist_card(folder, config, generalist)
    if name not in rows:
        raise UserError(f"{folder}: not in the comparison (its --run names: "
                        f"{[n for n, r in rows.items() if r['kind'] == 'run']})")  # fmt: skip
    algo = ALGOS.get(config["algo"], config["algo"])
    seeds = main["seeds"]
    parts = [
        f"# {name}: {algo} on {config['env_id']}, seed {config['seed']}",
        f"Generated by `{COMMAND}` from this folder's `config.yaml` and `evaluations.npz` and "
        "from the committed comparisons; do not edit it by hand.",
        "## What it is",
        what_it_is(folder, config),
        "## Measured score",
        f"From `results/comparison.json`: {len(seeds)} episodes of the default task (seeds "
        f"{seeds[0]}..{seeds[-1]}, never used for model selection), beside its group of seeds "
        "and the references (IQM and CI by rliable; P(> textbook) on the same episodes).",
        markdown_table(HEADER, score_rows(name, rows)),
    ]
    beat = (rows[name].get("time_to_beat") or {}).get("textbook") or {}
    if beat.get("steps") is not None:
        parts.append(f"Its periodic evaluation first beat the textbook after "
                     f"{int(beat['steps']):,} steps of 0.02 s ({fmt(beat['wall_s'])} s of "
                     "training).")  # fmt: skip
    randomised = docs["randomised"]
    if randomised is not None and name in randomised["policies"]:
        drawn = {k: v for k, v in randomised["task"].items() if isinstance(v, list)}
        ranges = ", ".join(f"{k} {lo:g}–{hi:g}{UNITS.get(k, '')}" for k, (lo, hi) in drawn.items())
        parts += [f"On randomised tasks (`results/randomised/comparison.json`; drawn per "
                  f"episode: {ranges}):",
                  markdown_table(HEADER, score_rows(name, randomised["policies"]))]  # fmt: skip
    parts += ["## How to load it", how_to_load(folder, config)]
    return "\n\n".join(p.strip() for p in parts) + "\n"


GRID_HEADER = ("policy", "return IQM [95 % CI]", "score IQM [95 % CI]", "valid steps", "turns")
#: The grid's references beside a generalist's row: the score's 1 and 0, and the paper's.
GRID_REFERENCES = ("fitted", "straight", "textbook")


def ci(triple: list[float]) -> str:
    return f"{fmt(triple[0])} [{fmt(triple[1])}, {fmt(triple[2])}]"


def rejax_how_to_load(folder: Path, config: dict[str, Any]) -> str:
    """:func:`how_to_load` for a rejax run: ``load_run`` (NumPy only, no JAX, no pickle)."""
    return f"""With wedge-env (checks `SHA256SUMS`, unpickles nothing; the network and its
observation statistics run in NumPy, so JAX is not needed):

{load_run_snippet(folder, config)}"""


def generalist_card(folder: Path, config: dict[str, Any], doc: dict[str, Any]) -> str:
    """The card of a run trained on the task distribution, scored on the evaluation grid."""
    name, rows, algo = folder.name, doc["policies"], ALGOS.get(config["algo"], config["algo"])
    rejax = config.get("library") == "rejax"
    drawn = "(slope, target speed and turn size drawn per episode, `wedge_env.grid`)"
    library = "rejax's" if rejax else "Stable-Baselines3"
    intro = (
        f"A generalist: one policy trained with {library} {algo} on the task distribution "
        f"{drawn} with the hyper-parameter entry `{config['env_id']}` (how it was chosen: "
        "`results/generalist/tuning.md`)."
    )
    table = [[f"**{n}**" if n == name else n, ci(rows[n]["iqm"]), ci(rows[n]["score_iqm"]),
              fmt(rows[n]["valid_share"]), fmt(rows[n]["turns_mean"])]
             for n in (name, *GRID_REFERENCES) if n in rows]  # fmt: skip
    parts = [
        f"# {name}: {algo} on {config['env_id']}, seed {config['seed']}",
        f"Generated by `{COMMAND}` from this folder's `config.yaml` and from the committed "
        "`results/generalist/comparison.json`; do not edit it by hand.",
        "## What it is",
        intro,
        what_it_is(folder, config),
        "## Measured score",
        f"From `results/generalist/comparison.json` (`{doc['command']}`): "
        f"{rows[name]['episodes']} episodes of the fixed evaluation grid (its tasks × seeds). "
        "The score is 1 for the fitted textbook and 0 for the straight wedge on each episode's "
        "task and seed; IQM and 95 % CI by rliable.",
        markdown_table(GRID_HEADER, table),
        "## How to load it",
        (rejax_how_to_load if rejax else how_to_load)(folder, config),
    ]
    return "\n\n".join(p.strip() for p in parts) + "\n"


def main(args: Args) -> list[Path]:
    docs = {"default": read_json(args.comparison), "randomised": read_json(args.randomised),
            "generalist": read_json(args.generalist)}  # fmt: skip
    if docs["default"] is None:
        raise UserError(f"--comparison {args.comparison}: no such file (run evaluate first)")
    folders = sorted(p.parent for p in args.models.glob(f"*/{CONFIG}"))
    if not folders:
        raise UserError(f"--models {args.models}: no run folder (*/{CONFIG}) in it")
    written = [write_text(folder / CARD, card(folder, docs)) for folder in folders]
    print("\n".join(f"wrote {path}" for path in written))
    return written


def cli() -> None:
    run_cli(main, Args, COMMAND)


if __name__ == "__main__":
    cli()
