# PPO search space for python -m wedge_env.training.tune --algo ppo (format: training/tune.py).
# Every trial trains 1M env steps on the native batched env (about a minute on 2 cores), so
# the objective measures what learns well within the time-to-beat budget of issue 11.
# Starting point: 64 envs x 64 steps, batch 4096, 4 epochs, gamma 0.995, lr 1e-3 returned
# 56 after 1M and 64 after 2M steps (the paper textbook: ~80).
# WedgeTurnRandomized-v2 (the task distribution, issue 20): the committed entry (4 epochs,
# lr decaying linearly to 0, no observation normalisation) over 3M steps a trial (about 2 min
# of one core), scored on 20 episodes of the distribution every 500k steps (objective: the
# mean of the last two); the search covers what helped or was untried in
# results/generalist/tuning.md (epochs, rate, entropy, clip range, gamma, the batch shape).
WedgeTurnRandomized-v2:
  fixed:
    n_timesteps: 3000000
    policy: MlpPolicy
    n_envs: 32
    n_steps: 128
    n_epochs: 4
    gamma: 0.98
    gae_lambda: 0.95
    learning_rate: lin_1e-3
    clip_range: 0.1
    ent_coef: 0.001
    vf_coef: 0.5
    max_grad_norm: 0.5
    normalize: {norm_obs: false, norm_reward: true}
    policy_kwargs: {log_std_init: -1.0673784542873874, net_arch: [64, 64]}
  search:
    n_minibatches: {choices: [4, 8, 16]}
    n_epochs: {low: 2, high: 8}
    learning_rate: {choices: [lin_3e-4, lin_6e-4, lin_1e-3, lin_2e-3]}
    gamma: {choices: [0.97, 0.98, 0.99]}
    gae_lambda: {choices: [0.9, 0.95, 0.98]}
    clip_range: {choices: [0.1, 0.2]}
    ent_coef: {choices: [0.0, 0.001, 0.01]}
    policy_kwargs.net_arch: {choices: [[64, 64], [128, 128]]}
  trial: {eval_freq: 500000, eval_episodes: 20, objective_evals: 2, startup_trials: 4}

# WedgeTurn-v2 (the default id): v1's values as the start; n_timesteps 3M so that the wall
# budget (--budget wall 60: the return after 60 s of training) ends a trial, not its steps.
WedgeTurn-v2:
  fixed:
    n_timesteps: 3000000
    policy: MlpPolicy
    n_envs: 64
    n_steps: 64
    n_epochs: 4
    gamma: 0.995
    gae_lambda: 0.95
    learning_rate: !!float 1e-3
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
    normalize: {norm_obs: true, norm_reward: true}
    policy_kwargs: {log_std_init: -1.0, net_arch: [64, 64]}
  search:
    n_envs: {choices: [32, 64, 128, 256]}
    n_steps: {choices: [16, 32, 64, 128]}
    n_minibatches: {choices: [1, 2, 4, 8]}
    n_epochs: {low: 2, high: 10}
    learning_rate: {low: !!float 2e-4, high: !!float 5e-3, log: true}
    gamma: {choices: [0.98, 0.99, 0.995, 0.998]}
    gae_lambda: {choices: [0.9, 0.95, 0.98]}
    clip_range: {choices: [0.1, 0.2, 0.3]}
    ent_coef: {choices: [0.0, 0.001, 0.01]}
    policy_kwargs.log_std_init: {low: -2.0, high: 0.0}
    policy_kwargs.net_arch: {choices: [[64, 64], [128, 128], [256, 256]]}
  trial: {eval_freq: 100000, eval_episodes: 5, objective_evals: 2, startup_trials: 6}

WedgeTurn-v1:
  fixed:
    n_timesteps: 1000000
    policy: MlpPolicy
    n_envs: 64
    n_steps: 64
    n_epochs: 4
    gamma: 0.995
    gae_lambda: 0.95
    learning_rate: !!float 1e-3
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
    normalize: {norm_obs: true, norm_reward: true}
    policy_kwargs: {log_std_init: -1.0, net_arch: [64, 64]}
  search:
    n_envs: {choices: [32, 64, 128, 256]}
    n_steps: {choices: [16, 32, 64, 128]}
    n_minibatches: {choices: [1, 2, 4, 8]}
    n_epochs: {low: 2, high: 10}
    learning_rate: {low: !!float 2e-4, high: !!float 5e-3, log: true}
    gamma: {choices: [0.98, 0.99, 0.995, 0.998]}
    gae_lambda: {choices: [0.9, 0.95, 0.98]}
    clip_range: {choices: [0.1, 0.2, 0.3]}
    ent_coef: {choices: [0.0, 0.001, 0.01]}
    policy_kwargs.log_std_init: {low: -2.0, high: 0.0}
    policy_kwargs.net_arch: {choices: [[64, 64], [128, 128], [256, 256]]}
  trial: {eval_freq: 100000, eval_episodes: 5, objective_evals: 2, startup_trials: 6}
