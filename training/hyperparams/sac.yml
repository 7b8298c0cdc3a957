# SAC hyper-parameters in rl-zoo3 format, keyed by env id. Used by `python -m training.train`
# (wedge-train) and, unchanged, by `python -m rl_zoo3.train --algo sac --env WedgeTurn-v0
# --gym-packages wedge_env -conf training/hyperparams/sac.yml`.
#
# STARTING POINTS, NOT TUNED: SAC costs one gradient step per 4 env steps here and runs at
# ~300 env steps/s on 2 CPU cores (PPO: ~7000), so it was given only the budget below and
# no search. Tried (results/tuning.md, s01, on the earlier lost_balance env): these values had
# not learned by 92k steps. The committed SAC models (results/models/sac_s*) use this file.
WedgeTurn-v0:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_envs: 4
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  tau: 0.005
  ent_coef: 'auto'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  policy_kwargs: "dict(net_arch=[256, 256])"
