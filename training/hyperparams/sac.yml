# SAC hyper-parameters in rl-zoo3 format, keyed by env id. Used by `python -m training.train`
# (wedge-train) and, unchanged, by `python -m rl_zoo3.train --algo sac --env WedgeTurn-v0
# --gym-packages wedge_env -conf training/hyperparams/sac.yml`.
#
# STARTING POINTS, NOT TUNED: common SAC defaults for low-dimensional continuous control.
# Tuning them on WedgeTurn-v0 is a separate job of issue 4 (record attempts in results/).
# Tried (results/tuning.md, s01): 4 envs, lr 7.3e-4, buffer 3e5, learning_starts 5000, gamma
# 0.99 ran at ~310 env steps/s on 2 cores and had not learned by 92k steps (300 s): SAC does not
# fit the 15-minute demo on CPU; these values are left as starting points.
WedgeTurn-v0:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_envs: 1
  learning_rate: !!float 3e-4
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  tau: 0.005
  ent_coef: 'auto'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  policy_kwargs: "dict(net_arch=[256, 256])"
