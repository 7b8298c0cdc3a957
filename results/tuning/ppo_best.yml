# Best trial of the Optuna study 'WedgeTurn-v1_ppo': trial 1, objective 102.20
# (python -m wedge_env.training.tune; search space training/hyperparams/search/ppo.yml)
WedgeTurn-v1:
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
