# rejax PPO hyper-parameters, keyed by env id, for
#   python -m wedge_env.training.jax_train --algo ppo
# rejax 0.1.3's config keys (rejax.PPO.create), plus total_timesteps, env_kwargs (the
# WedgeTurn env's arguments), log_std_init and action_mean_scale (set in the initial train
# state: rejax starts the Gaussian at std 1 and every layer with flax's default init).
# hidden_layer_sizes and activation (a flax.linen function name: swish, relu, tanh, elu) go
# inside agent_kwargs.  num_envs × num_steps must split evenly into num_minibatches.  rejax has
# no learning-rate schedule (learning_rate_schedule: linear, a jax_train key, decays it to 0
# over the run with optax), and it treats the time limit as a termination.
# WedgeTurnRandomized-v2 (the task distribution, wedge_env.grid): tuned in short one-seed
# trials (results/generalist/tuning.md): v2's values with 4 epochs and a learning rate of 1e-3
# decayed linearly to 0 over the run (learning_rate_schedule: a jax_train key), deciding every
# 0.04 s (dt 0.04 with 2 RK4 sub-steps, 750 decisions an episode: the same 30 s) for 24M
# decisions. Deciding every 0.02 s for 24M decisions, the five seeds scored 0.92-0.98 over
# the grid; every 0.04 s for 12M decisions 0.94-1.01; for 24M, seed 3 (the weakest at 12M)
# 1.03 (each on its own dt-0.04 env); on the registered task the five scored 0.98-1.02. With
# the finetune stage below, the generalists gen_jppo_s0..s4 (results/models/) score 1.02-1.04
# there (results/generalist/report.md).
WedgeTurnRandomized-v2:
  total_timesteps: 24000000
  num_envs: 32
  num_steps: 128
  num_minibatches: 8
  num_epochs: 4
  learning_rate: 0.001
  learning_rate_schedule: linear
  gamma: 0.98
  gae_lambda: 0.95
  clip_eps: 0.1
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_observations: true
  normalize_rewards: true
  reward_normalization_discount: 0.98
  log_std_init: -1.07
  action_mean_scale: 0.01
  agent_kwargs: {activation: tanh, hidden_layer_sizes: [64, 64]}
  env_kwargs: {dt: 0.04, n_substeps: 2, max_episode_steps: 750}
  # Then 12M steps deciding every 0.02 s, on the registered task's dt, from the first stage's
  # networks and statistics (jax_train's finetune stage): the same 2-s horizon (gamma 0.99,
  # GAE over 256 steps with lambda 0.975), learning rate 3e-4 decayed linearly to 0. Seeds
  # 0-4 (results/generalist/tuning.md): 0.98-1.02 on the grid after the first stage, 1.02-1.04
  # after this one, 99.5-99.8 % valid.
  finetune:
    total_timesteps: 12000000
    num_steps: 256
    gamma: 0.99
    gae_lambda: 0.975
    reward_normalization_discount: 0.99
    learning_rate: 0.0003
    env_kwargs: {dt: 0.02, n_substeps: 1, max_episode_steps: 1500}

# WedgeTurn-v2 (the default id): the distribution's entry, the same values deciding every
# 0.04 s for 24M decisions (copied: the YAML reader refuses aliases). Two one-seed trials here
# (seeds 0 and 3, the other core busy) beat the paper textbook at their first evaluation (0.5M
# decisions, 4.8-5.4 s of training) and the fitted textbook after 46-47 s. Deciding every
# 0.02 s (the same values, 24M steps), seed 3 stayed at the short-turn plateau (about 49) and
# the others beat the paper textbook after 17.6-24.4 s (results/benchmarks.md of 2026-12-24
# 17:04); v1's values (2 epochs, 1.7e-3) beat it in 2 of 5 seeds (results/benchmarks.md of
# 2026-12-24 02:51).
WedgeTurn-v2:
  total_timesteps: 24000000
  num_envs: 32
  num_steps: 128
  num_minibatches: 8
  num_epochs: 4
  learning_rate: 0.001
  learning_rate_schedule: linear
  gamma: 0.98
  gae_lambda: 0.95
  clip_eps: 0.1
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_observations: true
  normalize_rewards: true
  reward_normalization_discount: 0.98
  log_std_init: -1.07
  action_mean_scale: 0.01
  agent_kwargs: {activation: tanh, hidden_layer_sizes: [64, 64]}
  env_kwargs: {dt: 0.04, n_substeps: 2, max_episode_steps: 750}

# WedgeTurn-v1: SB3's tuned entry (hyperparams/ppo.yml) in rejax's terms.
WedgeTurn-v1:
  total_timesteps: 5000000
  num_envs: 32
  num_steps: 128
  num_minibatches: 8
  num_epochs: 2
  learning_rate: 0.0017
  gamma: 0.98
  gae_lambda: 0.95
  clip_eps: 0.1
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize_observations: true
  normalize_rewards: true
  reward_normalization_discount: 0.98
  log_std_init: -1.07
  action_mean_scale: 0.01
  agent_kwargs: {activation: tanh, hidden_layer_sizes: [64, 64]}
