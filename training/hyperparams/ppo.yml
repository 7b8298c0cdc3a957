# PPO hyper-parameters, keyed by env id: rl-zoo3's format in plain YAML, read unchanged by
#   python -m wedge_env.training.train --algo ppo
#   python -m rl_zoo3.train --algo ppo --env WedgeTurn-v1 --gym-packages wedge_env \
#       -conf training/hyperparams/ppo.yml
# Nothing here is evaluated or imported (training/hyperparams/__init__.py refuses wrapper,
# callback and class keys). lin_X is a linear schedule from X to 0. The policy's activation is SB3's
# default (tanh for PPO).
#
# WedgeTurn-v1 is the best trial of the Optuna study (python -m wedge_env.training.tune
# --algo ppo; search space training/hyperparams/search/ppo.yml; every trial in
# results/tuning/ppo.md), trained for the trial's 1M env steps. How its 5 seeds compare with
# the textbooks: results/comparison.md. WedgeTurn-v0's values were tuned on v0
# (results/tuning.md).
# WedgeTurnRandomized-v2 (the task distribution, wedge_env.grid): rejax PPO's values
# (training/hyperparams/rejax_ppo.yml: 32 envs x 128 steps, 4 epochs of 8 minibatches, lr
# 1e-3 decayed linearly to 0, clip 0.1, entropy 0.001, lambda 0.95, [64, 64]) deciding every
# 0.04 s (dt 0.04 with 2 RK4 sub-steps, 750 decisions an episode: the same 30 s) for 24M
# decisions (rejax PPO's first stage; 12M left 4 of 5 seeds with a grid cell below 0.9:
# tuning.md), on the range_obs observation (wedge_env.task.RANGE_OBS: the task entries spread
# over [-1, 1] by the distribution's known ranges). No VecNormalize observation statistics,
# so a plain PPO.load works. Why, against the Optuna study's entry on the power-of-two
# observation (3M steps, 0.761-0.916): results/generalist/tuning.md. The SB3 generalists
# gen_ppo_s0..s4 (results/models/) ran it.
WedgeTurnRandomized-v2:
  n_timesteps: !!float 24e6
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
  policy_kwargs:
    log_std_init: -1.07
    net_arch: [64, 64]
  batch_size: 512
  env_kwargs: {dt: 0.04, n_substeps: 2, max_episode_steps: 750, range_obs: true}

# WedgeTurn-v2 (the default id): tuned for wall time (issue 18). Trial 24 of the Optuna study
# wall_distribution (python -m wedge_env.training.tune --env-id WedgeTurnRandomized-v2
# --eval-env-id WedgeTurn-v2 --space training/hyperparams/search/ppo_wall.yml --budget wall 25;
# every trial in results/tuning/wall_distribution/ppo.md): 64 envs x 64 steps, 2 minibatches
# of 2048, 8 epochs, lr 1e-3 decayed linearly to 0, clip 0.3, entropy 0.01, lambda 0.9,
# [64, 64], no observation normalisation; deciding every 0.04 s (dt 0.04 with 2 RK4
# sub-steps, 750 decisions an episode: the same 30 s), for 1M decisions. Chosen over the
# study's best trial, and over deciding every 0.02 s, on five seeds each
# (results/tuning/wall_distribution/validation.md): every 0.02 s, one seed in five stayed at
# the short-turn plateau (about 49) on both trials; every 0.04 s it beats the paper textbook
# on this task in 5 of 5 seeds.
WedgeTurn-v2:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_envs: 64
  n_steps: 64
  n_epochs: 8
  gamma: 0.98
  gae_lambda: 0.9
  learning_rate: lin_1e-3
  clip_range: 0.3
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: {norm_obs: false, norm_reward: true}
  policy_kwargs:
    log_std_init: -1.0405401857063277
    net_arch: [64, 64]
  batch_size: 2048
  env_kwargs: {dt: 0.04, n_substeps: 2, max_episode_steps: 750}

WedgeTurn-v1:
  n_timesteps: !!float 1e6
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
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs:
    log_std_init: -1.0673784542873874
    net_arch: [64, 64]
  batch_size: 512

WedgeTurn-v0:
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  n_envs: 16
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.95
  learning_rate: lin_5e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: {norm_obs: true, norm_reward: true}
  policy_kwargs: {log_std_init: -1, net_arch: [64, 64]}
