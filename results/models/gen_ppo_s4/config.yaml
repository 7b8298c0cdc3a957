algo: ppo
env_id: WedgeTurnRandomized-v2
env_kwargs:
  dt: 0.04
  n_substeps: 2
  max_episode_steps: 750
  range_obs: true
eval_env_id: WedgeTurnRandomized-v2
stop_at: null
seed: 4
n_envs: 32
vec: native
n_timesteps: 24000000
normalize:
  norm_obs: false
  norm_reward: true
  gamma: 0.98
hyperparams_file: wedge_env/training/hyperparams/ppo.yml
hyperparams:
  n_timesteps: 24000000
  policy: MlpPolicy
  n_envs: 32
  n_steps: 128
  n_epochs: 4
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: lin_1e-3
  clip_range: 0.1
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize:
    norm_obs: false
    norm_reward: true
  policy_kwargs:
    log_std_init: -1.07
    net_arch:
    - 64
    - 64
  batch_size: 512
  env_kwargs:
    dt: 0.04
    n_substeps: 2
    max_episode_steps: 750
    range_obs: true
resumed_from: null
wedge_env_version: 0.7.0
git_commit: a17c45811dbdc60cb518ef3dd8acdc0bac715696
versions:
  python: 3.11.7
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
created: 2026-12-25T06:39:55+0000
result:
  num_timesteps: 24002560
  stopped_by: null
  wall_time_s: 3861.78
