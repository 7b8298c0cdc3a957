# Best trial of the Optuna study 'WedgeTurnRandomized-v2_ppo': trial 3, objective 98.84
# (python -m wedge_env.training.tune; search space training/hyperparams/search/ppo.yml)
WedgeTurnRandomized-v2:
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
