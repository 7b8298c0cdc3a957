"""SB3 PPO from scratch on the native vector env, with the committed PPO hyper-parameters
(``training/hyperparams/ppo.yml``, WedgeTurn-v2's entry: tuned for wall time, deciding every
0.04 s), then scored like ``wedge-evaluate --default-task``.

    python examples/sb3_ppo.py                          # 500k decisions: about 1 min
    python examples/sb3_ppo.py --n-timesteps 4096 --episodes 2 --max-episode-steps 100

It shows the pieces that ``wedge-train`` puts together, in a screen of plain SB3:
``gym.make_vec`` gives the NumPy-batched env (here with the entry's ``dt`` 0.04 and 2 RK4
sub-steps), ``SB3VecEnvAdapter`` makes it an SB3 ``VecEnv``, ``VecNormalize`` keeps the
reward statistics (the entry normalises no observation: v2's is scaled by known ranges), and
the trained model plus those frozen statistics is a policy (``RunPolicy``), scored on the
registered task acting every 2 of its 0.02-s steps (``DecisionInterval``).

Measured here with one torch thread (2026-12-24, the other core idle): 14,100 decisions/s,
so the default 500k train in 36 s, and scoring takes about 20 s; that run scored an IQM of
97.6 against the paper textbook's 81.4.  Needs ``pip install -e ".[train]"``.
"""

from __future__ import annotations

import argparse
import time
from importlib import resources

import gymnasium as gym
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

import wedge_env
from wedge_env.agents.run import DecisionInterval, RunPolicy, constructor_kwargs
from wedge_env.agents.sb3 import SB3VecEnvAdapter


def main(n_timesteps: int = 500_000, episodes: int = 20, max_episode_steps: int | None = None,
         seed: int = 0) -> dict:  # fmt: skip
    path = resources.files("wedge_env.training") / "hyperparams" / "ppo.yml"
    hp = dict(yaml.safe_load(path.read_text())[wedge_env.ENV_ID])  # plain YAML, rl-zoo3's keys
    n_envs, normalize, policy = hp["n_envs"], hp["normalize"], hp.pop("policy")
    kwargs = {} if max_episode_steps is None else {"max_episode_steps": max_episode_steps}
    # The entry decides every 0.04 s: dt 0.04 with 2 RK4 sub-steps, 750 decisions an episode.
    train_kwargs = {**hp.get("env_kwargs", {}), **kwargs}
    torch.set_num_threads(1)  # small nets: more threads only contend (wedge-train's default)

    # SB3 resets finished envs within the step (SAME_STEP), as the adapter requires.
    venv = gym.make_vec(
        wedge_env.ENV_ID, num_envs=n_envs, autoreset_mode="same_step", **train_kwargs
    )
    env = VecMonitor(SB3VecEnvAdapter(venv.unwrapped))
    env.seed(seed)
    env = VecNormalize(env, gamma=hp["gamma"], **normalize)

    # PPO's arguments as rl-zoo3 reads the entry (lin_X: a schedule from X to 0 over the run);
    # it leaves out n_envs, normalize, env_kwargs and the tuned budget n_timesteps (1M
    # decisions; this example's is --n-timesteps).
    ppo_kwargs = constructor_kwargs(hp, n_actions=venv.single_action_space.shape[0])
    model = PPO(policy, env, seed=seed, device="cpu", **ppo_kwargs)
    start = time.perf_counter()
    model.learn(total_timesteps=n_timesteps)
    elapsed = time.perf_counter() - start
    print(f"trained {model.num_timesteps} env steps in {elapsed:.0f} s "
          f"({model.num_timesteps / elapsed:.0f} steps/s)")  # fmt: skip

    env.training, env.norm_reward = False, False  # freeze the statistics for evaluation
    config = {"algo": "ppo", "env_id": wedge_env.ENV_ID, "env_kwargs": train_kwargs}
    trained = RunPolicy(model, env, config)
    # Scored on the registered task (0.02 s steps), deciding every 2 of them, as
    # wedge-evaluate --default-task does.
    agent, _ = DecisionInterval.for_default_task(trained)

    from score import score  # examples/score.py: wedge_env.training.evaluate's protocol

    return score("ppo", agent, episodes=episodes, env_kwargs=kwargs)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n-timesteps", type=int, default=500_000, help="env steps to train")
    parser.add_argument("--episodes", type=int, default=20, help="official episodes to score")
    parser.add_argument("--max-episode-steps", type=int, default=None, help="shorter episodes")
    parser.add_argument("--seed", type=int, default=0)
    main(**vars(parser.parse_args()))
