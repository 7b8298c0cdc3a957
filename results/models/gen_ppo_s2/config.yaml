algo: ppo
env_id: WedgeTurnRandomized-v2
env_kwargs: {}
eval_env_id: WedgeTurnRandomized-v2
seed: 2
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
  n_epochs: 7
  gamma: 0.98
  gae_lambda: 0.9
  learning_rate: lin_2e-3
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize:
    norm_obs: false
    norm_reward: true
  policy_kwargs:
    log_std_init: -1.0673784542873874
    net_arch:
    - 128
    - 128
  batch_size: 256
resumed_from: null
wedge_env_version: 0.7.0
git_commit: 2b9ba930a2ab7fbd2470f95d45650f95e87c04f7
versions:
  python: 3.11.7
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
created: 2026-12-24T05:34:33+0000
result:
  num_timesteps: 3002368
  stopped_by: null
  wall_time_s: 213.62
