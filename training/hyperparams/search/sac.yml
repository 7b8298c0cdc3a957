# SAC search space for python -m wedge_env.training.tune --algo sac (format: training/tune.py).
# SB3 SAC decides every 0.08 s (dt 0.08 with 4 RK4 sub-steps of 0.02 s: the same physics,
# 375 decisions per 30 s episode) so that gamma looks a turn or more ahead; the reward is
# dt-invariant, so returns compare with the default task's. Each trial trains 150k decisions
# on 8 native envs (about 2 minutes on 2 cores).
# WedgeTurn-v2 (the default id): v1's values, not tuned on v2 yet.
WedgeTurn-v2:
  fixed:
    n_timesteps: 150000
    policy: MlpPolicy
    n_envs: 8
    learning_rate: !!float 1e-3
    buffer_size: 300000
    learning_starts: 5000
    batch_size: 256
    train_freq: 8
    gradient_steps: 8
    gamma: 0.98
    tau: 0.005
    ent_coef: auto
    normalize: {norm_obs: true, norm_reward: false}
    policy_kwargs: {net_arch: [128, 128]}
    env_kwargs: {dt: 0.08, n_substeps: 4, max_episode_steps: 375}
  search:
    learning_rate: {low: !!float 3e-4, high: !!float 3e-3, log: true}
    gamma: {choices: [0.95, 0.97, 0.98, 0.99]}
    batch_size: {choices: [128, 256, 512]}
    tau: {choices: [0.005, 0.01, 0.02]}
    learning_starts: {choices: [2000, 5000, 10000]}
    policy_kwargs.net_arch: {choices: [[64, 64], [128, 128]]}  # committed zips stay < 1 MB
  trial: {eval_freq: 25000, eval_episodes: 5, objective_evals: 2, startup_trials: 4}

WedgeTurn-v1:
  fixed:
    n_timesteps: 150000
    policy: MlpPolicy
    n_envs: 8
    learning_rate: !!float 1e-3
    buffer_size: 300000
    learning_starts: 5000
    batch_size: 256
    train_freq: 8
    gradient_steps: 8
    gamma: 0.98
    tau: 0.005
    ent_coef: auto
    normalize: {norm_obs: true, norm_reward: false}
    policy_kwargs: {net_arch: [128, 128]}
    env_kwargs: {dt: 0.08, n_substeps: 4, max_episode_steps: 375}
  search:
    learning_rate: {low: !!float 3e-4, high: !!float 3e-3, log: true}
    gamma: {choices: [0.95, 0.97, 0.98, 0.99]}
    batch_size: {choices: [128, 256, 512]}
    tau: {choices: [0.005, 0.01, 0.02]}
    learning_starts: {choices: [2000, 5000, 10000]}
    policy_kwargs.net_arch: {choices: [[64, 64], [128, 128]]}  # committed zips stay < 1 MB
  trial: {eval_freq: 25000, eval_episodes: 5, objective_evals: 2, startup_trials: 4}
