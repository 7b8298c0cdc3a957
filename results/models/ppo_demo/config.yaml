algo: ppo
env_id: WedgeTurn-v1
env_kwargs: {}
seed: 0
n_envs: 16
vec: native
n_timesteps: 2000000
normalize:
  norm_obs: true
  norm_reward: true
  gamma: 0.999
hyperparams_file: /work/main/training/hyperparams/ppo.yml
hyperparams:
  n_timesteps: 2000000
  policy: MlpPolicy
  n_envs: 16
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.95
  learning_rate: lin_5e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs:
    log_std_init: -1
    net_arch:
    - 64
    - 64
resumed_from: null
wedge_env_version: 0.2.0
git_commit: c2bed097423954e02bcbdfb0a1229df2fb2cf33a
versions:
  python: 3.11.7
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
created: 2026-12-13T19:16:52+0000
result:
  num_timesteps: 2002944
  stopped_by: null
  wall_time_s: 837.27
