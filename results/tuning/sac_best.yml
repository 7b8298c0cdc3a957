# Best trial of the Optuna study 'WedgeTurn-v1_sac': trial 0, objective 76.07
# (python -m wedge_env.training.tune; search space training/hyperparams/search/sac.yml)
WedgeTurn-v1:
  n_timesteps: 150000
  policy: MlpPolicy
  n_envs: 8
  learning_rate: 0.0010615360772719654
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 512
  train_freq: 8
  gradient_steps: 8
  gamma: 0.95
  tau: 0.005
  ent_coef: auto
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs:
    net_arch:
    - 128
    - 128
  env_kwargs:
    dt: 0.08
    n_substeps: 4
    max_episode_steps: 375
