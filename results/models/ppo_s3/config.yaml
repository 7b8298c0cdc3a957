algo: ppo
env_id: WedgeTurn-v1
env_kwargs: {}
seed: 3
n_envs: 32
vec: native
n_timesteps: 1000000
normalize:
  norm_obs: true
  norm_reward: true
  gamma: 0.98
hyperparams_file: wedge_env/training/hyperparams/ppo.yml
hyperparams:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 32
  n_steps: 128
  n_epochs: 2
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.0017105267238723216
  clip_range: 0.1
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs:
    log_std_init: -1.0673784542873874
    net_arch:
    - 64
    - 64
  batch_size: 512
resumed_from: null
wedge_env_version: 0.3.0
git_commit: 23cd499e401573b4930adf76f0cab93fdd1d5143
versions:
  python: 3.11.7
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
created: 2026-12-13T22:01:37+0000
result:
  num_timesteps: 1003520
  stopped_by: null
  wall_time_s: 284.5
