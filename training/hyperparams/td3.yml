# TD3 hyper-parameters, keyed by env id: rl-zoo3's format in plain YAML, read unchanged by
#   python -m wedge_env.training.train --algo td3
#   python -m rl_zoo3.train --algo td3 --env WedgeTurn-v1 --gym-packages wedge_env \
#       -conf training/hyperparams/td3.yml
# Nothing here is evaluated or imported (training/hyperparams/__init__.py refuses wrapper,
# callback and class keys).
#
# NOT TUNED, either version. WedgeTurn-v1 takes SAC's v1 setting (the 0.08 s decision
# interval, 8 envs, 8 gradient steps per 8 env steps, 128 x 128 nets) with Gaussian action
# noise; WedgeTurn-v0 has common TD3 defaults for low-dimensional continuous control.
# WedgeTurn-v2 (the default id): v1's values, not tuned on v2 yet.
WedgeTurn-v2:
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  n_envs: 8
  learning_rate: !!float 1e-3
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  train_freq: 8
  gradient_steps: 8
  gamma: 0.98
  noise_type: normal
  noise_std: 0.1
  normalize: {norm_obs: true, norm_reward: false}
  policy_kwargs: {net_arch: [128, 128]}
  env_kwargs: {dt: 0.08, n_substeps: 4, max_episode_steps: 375}

WedgeTurn-v1:
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  n_envs: 8
  learning_rate: !!float 1e-3
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  train_freq: 8
  gradient_steps: 8
  gamma: 0.98
  noise_type: normal
  noise_std: 0.1
  normalize: {norm_obs: true, norm_reward: false}
  policy_kwargs: {net_arch: [128, 128]}
  env_kwargs: {dt: 0.08, n_substeps: 4, max_episode_steps: 375}

WedgeTurn-v0:
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 1
  learning_rate: !!float 1e-3
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  noise_type: normal
  noise_std: 0.1
  normalize: {norm_obs: true, norm_reward: false}
  policy_kwargs: {net_arch: [256, 256]}
