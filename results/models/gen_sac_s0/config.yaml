algo: sac
env_id: WedgeTurnRandomized-v2
env_kwargs:
  dt: 0.08
  n_substeps: 4
  max_episode_steps: 375
  range_obs: true
eval_env_id: WedgeTurnRandomized-v2
stop_at: null
seed: 0
n_envs: 8
vec: native
n_timesteps: 1200000
normalize:
  norm_obs: false
  norm_reward: false
  gamma: 0.95
hyperparams_file: wedge_env/training/hyperparams/sac.yml
hyperparams:
  n_timesteps: 1200000
  policy: MlpPolicy
  n_envs: 8
  learning_rate: 0.0010615360772719654
  buffer_size: 600000
  learning_starts: 10000
  batch_size: 512
  train_freq: 8
  gradient_steps: 8
  gamma: 0.95
  tau: 0.005
  ent_coef: auto
  normalize:
    norm_obs: false
    norm_reward: false
  policy_kwargs:
    net_arch:
    - 128
    - 128
  env_kwargs:
    dt: 0.08
    n_substeps: 4
    max_episode_steps: 375
    range_obs: true
resumed_from: null
wedge_env_version: 0.7.0
git_commit: 504c9b97ccea3b979b688ec2c95b56de60ed9308
versions:
  python: 3.11.7
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
created: 2026-12-25T09:33:30+0000
result:
  num_timesteps: 1200000
  stopped_by: null
  wall_time_s: 2155.83
