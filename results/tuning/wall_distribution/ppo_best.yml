# Best trial of the Optuna study 'wall_distribution': trial 46, objective 101.90
# (python -m wedge_env.training.tune; search space training/hyperparams/search/ppo_wall.yml)
WedgeTurnRandomized-v2:
  n_timesteps: 2000000
  policy: MlpPolicy
  n_envs: 64
  n_steps: 64
  n_epochs: 8
  gamma: 0.98
  gae_lambda: 0.9
  learning_rate: lin_5e-3
  clip_range: 0.3
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize:
    norm_obs: false
    norm_reward: true
  policy_kwargs:
    log_std_init: -1.2380070234029417
    net_arch:
    - 64
    - 64
  batch_size: 2048
