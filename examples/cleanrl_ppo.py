"""A CleanRL-style PPO in one file (after CleanRL's ``ppo_continuous_action.py``) on the
native vector env, with Gymnasium's own vector wrappers, then scored like ``wedge-evaluate``.

    python examples/cleanrl_ppo.py                      # 300k env steps: about 2 min
    python examples/cleanrl_ppo.py --total-timesteps 2048 --episodes 2 --max-episode-steps 100

What it shows: settings that learn here.  CleanRL's defaults (1 env, 2048 steps per update,
10 epochs, initial log-std 0) explore with a standard deviation of 1 on actions that live in
[-1, 1], so most actions hit the limits.  The defaults below start at log-std -1 (std 0.37),
normalise observations and rewards (as CleanRL does), keep the step size constant and take
the batch shape and step sizes of the tuned SB3 PPO (32 envs x 128 steps, 2 epochs, learning
rate 1.7e-3, clip 0.1, gamma 0.98).  Measured on a shared 2-core machine, 246k env steps
(50–75 s of training) and the deterministic policy scored on 5 official episodes: these
defaults 36.5; the same with log-std 0: -7.9; with the step size annealed to 0 (CleanRL's
habit): 18.3.  CleanRL's own defaults did not reach 41k steps in 3 minutes there (one env
per step), with a training return of -82 at 20k.  The default 300k steps take about 2 min
with the scoring.  Needs ``pip install -e ".[train]"`` (torch, tyro, rliable).

The native env resets a finished env on the *next* step (Gymnasium's NEXT_STEP mode, which
the vector NormalizeObservation wrapper requires): that step's action is ignored and its
reward is 0, so the update masks it out, and the observation it was given is the finished
episode's last one, which bootstraps a truncated episode's value.
"""

from __future__ import annotations

import dataclasses
import time

import gymnasium as gym
import numpy as np
import torch
import tyro
from torch import nn
from torch.distributions.normal import Normal

import wedge_env


@dataclasses.dataclass
class Args:
    """PPO on WedgeTurn-v1; the defaults learn (CleanRL's: see the module docstring)."""

    seed: int = 0
    total_timesteps: int = 300_000
    """env steps to train"""
    num_envs: int = 32
    """envs of the native vector env, stepped as one batch (CleanRL: 1)"""
    num_steps: int = 128
    """steps per env and update (CleanRL: 2048)"""
    learning_rate: float = 1.7e-3
    """Adam's step size (CleanRL: 3e-4)"""
    anneal_lr: bool = False
    """anneal the step size linearly to 0 (CleanRL: True)"""
    gamma: float = 0.98
    """discount (CleanRL: 0.99)"""
    gae_lambda: float = 0.95
    num_minibatches: int = 8
    """minibatches per epoch (CleanRL: 32)"""
    update_epochs: int = 2
    """epochs per update (CleanRL: 10)"""
    clip_coef: float = 0.1
    """PPO's clip range (CleanRL: 0.2)"""
    ent_coef: float = 0.001
    """entropy bonus (CleanRL: 0)"""
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    log_std_init: float = -1.0
    """initial log standard deviation of the actions (CleanRL: 0)"""
    episodes: int = 20
    """official episodes to score the trained policy on"""
    max_episode_steps: int | None = None
    """shorter episodes (a smoke test); None: the env's 1500"""


def env_kwargs(args: Args) -> dict:
    return {} if args.max_episode_steps is None else {"max_episode_steps": args.max_episode_steps}


def make_env(args: Args) -> tuple[gym.vector.VectorEnv, gym.wrappers.vector.NormalizeObservation]:
    """The batched env with CleanRL's wrappers, and its observation normaliser."""
    envs = gym.make_vec(wedge_env.ENV_ID, num_envs=args.num_envs, **env_kwargs(args))
    envs = gym.wrappers.vector.RecordEpisodeStatistics(envs)  # raw returns, before scaling
    normalizer = gym.wrappers.vector.NormalizeObservation(envs)
    return gym.wrappers.vector.NormalizeReward(normalizer, gamma=args.gamma), normalizer


def layer(n_in: int, n_out: int, std: float = np.sqrt(2)) -> nn.Linear:
    linear = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(linear.weight, std)
    nn.init.constant_(linear.bias, 0.0)
    return linear


class Agent(nn.Module):
    def __init__(self, n_obs: int, n_act: int, log_std_init: float) -> None:
        super().__init__()
        self.critic = nn.Sequential(layer(n_obs, 64), nn.Tanh(), layer(64, 64), nn.Tanh(),
                                    layer(64, 1, std=1.0))  # fmt: skip
        self.actor_mean = nn.Sequential(layer(n_obs, 64), nn.Tanh(), layer(64, 64), nn.Tanh(),
                                        layer(64, n_act, std=0.01))  # fmt: skip
        self.actor_logstd = nn.Parameter(torch.full((1, n_act), log_std_init))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x.clamp(-10, 10))

    def get_action_and_value(self, x: torch.Tensor, action: torch.Tensor | None = None):
        x = x.clamp(-10, 10)  # normalised observations, clipped as SB3's VecNormalize does
        mean = self.actor_mean(x)
        probs = Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action).sum(1), probs.entropy().sum(1), self.critic(x)


class TrainedPolicy:
    """The deterministic actor with the frozen observation statistics, as a policy with SB3's
    ``predict`` (for ``examples/score.py``)."""

    def __init__(self, agent: Agent, obs_rms: gym.wrappers.utils.RunningMeanStd) -> None:
        self.agent, self.mean, self.var = agent, obs_rms.mean.copy(), obs_rms.var.copy()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        x = (np.asarray(obs, dtype=np.float64) - self.mean) / np.sqrt(self.var + 1e-8)
        with torch.no_grad():
            mean = self.agent.actor_mean(torch.as_tensor(x, dtype=torch.float32).clamp(-10, 10))
        return np.clip(mean.numpy(), -1, 1), state


def main(args: Args) -> dict:
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)  # small nets: more threads only contend
    envs, normalizer = make_env(args)
    n_obs, n_act = envs.single_observation_space.shape[0], envs.single_action_space.shape[0]
    agent = Agent(n_obs, n_act, args.log_std_init)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)
    shape = (args.num_steps, args.num_envs)
    obs = torch.zeros((*shape, n_obs))
    actions = torch.zeros((*shape, n_act))
    logprobs, rewards, values = torch.zeros(shape), torch.zeros(shape), torch.zeros(shape)
    terminated, dones, valid = torch.zeros(shape), torch.zeros(shape), torch.zeros(shape)

    next_obs = torch.as_tensor(envs.reset(seed=args.seed)[0], dtype=torch.float32)
    autoreset = torch.zeros(args.num_envs)  # this step only resets the env (NEXT_STEP)
    iterations = max(args.total_timesteps // (args.num_envs * args.num_steps), 1)
    start, recent = time.perf_counter(), []
    for iteration in range(1, iterations + 1):
        if args.anneal_lr:
            done_share = (iteration - 1) / iterations
            optimizer.param_groups[0]["lr"] = (1 - done_share) * args.learning_rate
        for step in range(args.num_steps):
            obs[step], valid[step] = next_obs, 1.0 - autoreset
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs)
            actions[step], logprobs[step], values[step] = action, logprob, value.flatten()
            next_np, reward, term, trunc, info = envs.step(np.clip(action.numpy(), -1, 1))
            rewards[step] = torch.as_tensor(reward, dtype=torch.float32)
            terminated[step] = torch.as_tensor(term, dtype=torch.float32)
            dones[step] = autoreset = torch.as_tensor(term | trunc, dtype=torch.float32)
            next_obs = torch.as_tensor(next_np, dtype=torch.float32)
            if "episode" in info:
                recent += info["episode"]["r"][info["_episode"]].tolist()

        with torch.no_grad():  # GAE; V(obs[t + 1]) after a done at t is the final observation's
            next_value = agent.get_value(next_obs).flatten()
            advantages, last = torch.zeros(shape), torch.zeros(args.num_envs)
            for t in reversed(range(args.num_steps)):
                following = next_value if t == args.num_steps - 1 else values[t + 1]
                delta = rewards[t] + args.gamma * following * (1 - terminated[t]) - values[t]
                last = delta + args.gamma * args.gae_lambda * (1 - dones[t]) * last
                advantages[t] = last
            returns = advantages + values

        keep = valid.flatten().bool()  # the autoreset steps are no transitions
        b_obs, b_actions = obs.reshape(-1, n_obs)[keep], actions.reshape(-1, n_act)[keep]
        b_logprobs, b_advantages = logprobs.flatten()[keep], advantages.flatten()[keep]
        b_returns = returns.flatten()[keep]
        batch = len(b_obs)
        minibatch = max(batch // args.num_minibatches, 1)
        for _ in range(args.update_epochs):
            order = torch.randperm(batch)
            for lo in range(0, batch, minibatch):
                mb = order[lo : lo + minibatch]
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(
                    b_obs[mb], b_actions[mb]
                )
                ratio = (newlogprob - b_logprobs[mb]).exp()
                adv = b_advantages[mb]
                adv = (adv - adv.mean()) / (adv.std() + 1e-8) if len(mb) > 1 else adv
                clipped = ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)
                pg_loss = torch.max(-adv * ratio, -adv * clipped)
                v_loss = 0.5 * ((newvalue.flatten() - b_returns[mb]) ** 2).mean()
                loss = pg_loss.mean() - args.ent_coef * entropy.mean() + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

        if recent and (iteration % 10 == 0 or iteration == iterations):
            steps = iteration * args.num_envs * args.num_steps
            print(f"{steps:>8} steps  {time.perf_counter() - start:5.0f} s  "
                  f"training return {np.mean(recent[-20:]):6.1f}", flush=True)  # fmt: skip
    envs.close()

    from score import score  # examples/score.py: wedge_env.training.evaluate's protocol

    policy = TrainedPolicy(agent, normalizer.obs_rms)
    return score("cleanrl_ppo", policy, episodes=args.episodes, env_kwargs=env_kwargs(args))


if __name__ == "__main__":
    main(tyro.cli(Args))
