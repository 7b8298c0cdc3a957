# Best trial of the Optuna study 'WedgeTurn-v2_ppo': trial 5, objective 88.47
# (python -m wedge_env.training.tune; search space training/hyperparams/search/ppo.yml)
WedgeTurn-v2:
  n_timesteps: 3000000
  policy: MlpPolicy
  n_envs: 32
  n_steps: 128
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0020965875804038127
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs:
    log_std_init: -0.8455428227916648
    net_arch:
    - 128
    - 128
  batch_size: 2048
