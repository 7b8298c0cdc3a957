# SAC hyper-parameters, keyed by env id: rl-zoo3's format in plain YAML, read unchanged by
#   python -m wedge_env.training.train --algo sac
#   python -m rl_zoo3.train --algo sac --env WedgeTurn-v1 --gym-packages wedge_env \
#       -conf training/hyperparams/sac.yml
# Nothing here is evaluated or imported (training/hyperparams/__init__.py refuses wrapper,
# callback and class keys). The v1 entry passes env_kwargs (an rl-zoo3 key) to gym.make;
# --env-kwargs on the command line replaces them in rl-zoo3 and is merged over them in training.train.
#
# WedgeTurn-v1 is the best trial of the Optuna study (python -m wedge_env.training.tune
# --algo sac; search space training/hyperparams/search/sac.yml; every trial in
# results/tuning/sac.md). It decides every 0.08 s (dt 0.08 with 4 RK4 sub-steps of 0.02 s,
# 375 decisions per 30 s episode) so that gamma looks about a turn ahead; training.train
# evaluates it on the default task, acting every 4 steps (agents.run.ActionRepeat), and so
# does the comparison (evaluate --default-task). training.train runs the 8 envs as the
# native batched env; rl-zoo3 uses a DummyVecEnv.
# WedgeTurn-v0: untuned starting values.
# WedgeTurn-v2 (the default id): v1's values, not tuned on v2 yet.
# WedgeTurnRandomized-v2 (the task distribution): WedgeTurn-v2's values, untuned, for 1.2M
# decisions of 0.08 s (at 600k one seed of five scored below 0.9 on the grid, at 1.2M none:
# results/generalist/tuning.md; the buffer keeps the last 600k), on the range_obs observation
# (wedge_env.task.RANGE_OBS: the task entries spread over [-1, 1] by the distribution's known
# ranges) without VecNormalize. The SB3 SAC generalists gen_sac_s0..s4 (results/models/) ran it.
WedgeTurnRandomized-v2:
  n_timesteps: !!float 1.2e6
  policy: MlpPolicy
  n_envs: 8
  learning_rate: 0.0010615360772719654
  buffer_size: 600000
  learning_starts: 10000
  batch_size: 512
  train_freq: 8
  gradient_steps: 8
  gamma: 0.95
  tau: 0.005
  ent_coef: auto
  normalize: {norm_obs: false, norm_reward: false}
  policy_kwargs:
    net_arch: [128, 128]
  env_kwargs: {dt: 0.08, n_substeps: 4, max_episode_steps: 375, range_obs: true}

WedgeTurn-v2:
  n_timesteps: !!float 1.5e5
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
  normalize: {norm_obs: true, norm_reward: false}
  policy_kwargs:
    net_arch: [128, 128]
  env_kwargs: {dt: 0.08, n_substeps: 4, max_episode_steps: 375}

WedgeTurn-v1:
  n_timesteps: !!float 1.5e5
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
  normalize: {norm_obs: true, norm_reward: false}
  policy_kwargs:
    net_arch: [128, 128]
  env_kwargs: {dt: 0.08, n_substeps: 4, max_episode_steps: 375}

WedgeTurn-v0:
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 4
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  tau: 0.005
  ent_coef: auto
  normalize: {norm_obs: true, norm_reward: false}
  policy_kwargs: {net_arch: [256, 256]}
