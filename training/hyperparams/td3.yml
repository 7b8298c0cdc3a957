# TD3 hyper-parameters in rl-zoo3 format, keyed by env id. Used by `python -m training.train`
# (wedge-train) and, unchanged, by `python -m rl_zoo3.train --algo td3 --env WedgeTurn-v0
# --gym-packages wedge_env -conf training/hyperparams/td3.yml`.
#
# STARTING POINTS, NOT TUNED: common TD3 defaults for low-dimensional continuous control.
WedgeTurn-v0:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_envs: 1
  learning_rate: !!float 1e-3
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  noise_type: 'normal'
  noise_std: 0.1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  policy_kwargs: "dict(net_arch=[256, 256])"
