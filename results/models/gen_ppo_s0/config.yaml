algo: ppo
env_id: WedgeTurnRandomized-v2
env_kwargs: {}
seed: 0
n_envs: 32
vec: native
n_timesteps: 3000000
normalize:
  norm_obs: false
  norm_reward: true
  gamma: 0.98
hyperparams_file: wedge_env/training/hyperparams/ppo.yml
hyperparams:
  n_timesteps: 3000000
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
    norm_obs: false
    norm_reward: true
  policy_kwargs:
    log_std_init: -1.0673784542873874
    net_arch:
    - 64
    - 64
  batch_size: 512
resumed_from: null
wedge_env_version: 0.5.0
git_commit: 0987564d52bca6dac95af8b1f61a553902eb7cde
versions:
  python: 3.11.7
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
created: 2026-12-17T00:39:46+0000
result:
  num_timesteps: 1560896
  stopped_by: SIGTERM
  wall_time_s: 1236.39
