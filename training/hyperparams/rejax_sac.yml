# rejax SAC hyper-parameters, keyed by env id, for
#   python -m wedge_env.training.jax_train --algo sac
# rejax 0.1.3's config keys (rejax.SAC.create), plus total_timesteps and env_kwargs (the
# WedgeTurn env's arguments).  SAC takes hidden_layer_sizes at the top and the activation in
# agent_kwargs; num_epochs is the gradient steps per iteration of num_envs env steps; polyak is
# 1 - SB3's tau.  As SB3's tuned SAC (hyperparams/sac.yml), it decides every 0.08 s; the
# evaluation acts on the default task every 4 steps.
# WedgeTurn-v2 (the default id): v1's values with 16 envs and minibatches of 256, for wall
# time: one gradient step per 16 decisions instead of 8, each on half the batch, trains at
# 7.8k env-steps/s against 2.9k here (40k-step runs, one core). Trials on the paper task
# (seeds 0-4, one core each, 2026-12-24): the paper textbook beaten after 340k-540k decisions,
# 73-78 s of training for the two seeds timed on a quiet machine; v1's values needed
# 200k-440k decisions but 93-214 s (results/benchmarks.md, --beat-sac; these seconds are
# from before jax_train's replay sampler, which trains about twice as fast). With that sampler
# (its draws differ), `benchmark --beat-sac` on 2026-12-25 saw seeds 0, 1 and 3 beat it after
# 360k-600k decisions (51-87 s of training) and seeds 2 and 4 not within the 600k.
# WedgeTurnRandomized-v2 (the task distribution): WedgeTurn-v2's entry with 2 gradient steps per
# 16 decisions (SB3 SAC's update-to-data ratio, hyperparams/sac.yml): over 600k decisions,
# with 1 five seeds scored 0.686 on the evaluation grid (0.54-0.80), with 2 the weakest of them
# 0.882 (seed 2; results/generalist/tuning.md). It now runs 1.8M decisions: with rejax's
# replay sampler, at 600k the five scored 0.72-0.86 on the registered task's grid, at 1.2M
# 0.88-0.94; with jax_train's (sac_class: twice as fast), 0.82-0.93 at 1.2M and 0.87-0.93 at
# 1.8M, in 508-565 s of wall a seed (one core, the other busy). Those runs decided every
# 0.08 s on an env of dt 0.08 s, where a held control reaches its rate-limited value at once
# and the validity sees each ski's yaw averaged over the step; on the registered task (every
# 0.02 s) they scored 0.06-0.09 lower and were valid 1.4-2.6 points less often. The entry now
# decides every 4 steps of the registered task's own dynamics (action_repeat: 4, jax_train's
# ActionRepeat): 0.92-0.98 on the grid, 96.6-99.2 % valid, 596-641 s of wall a seed. The JAX
# SAC generalists gen_jsac_s0..s4 (results/models/) ran it.
WedgeTurnRandomized-v2:
  total_timesteps: 1800000
  num_envs: 16
  num_epochs: 2
  buffer_size: 300000
  fill_buffer: 10000
  batch_size: 256
  learning_rate: 0.00106
  gamma: 0.95
  polyak: 0.995
  normalize_observations: true
  hidden_layer_sizes: [128, 128]
  agent_kwargs: {activation: relu}
  action_repeat: 4
  env_kwargs: {dt: 0.02, n_substeps: 1, max_episode_steps: 1500}

WedgeTurn-v2:
  total_timesteps: 600000
  num_envs: 16
  num_epochs: 1
  buffer_size: 300000
  fill_buffer: 10000
  batch_size: 256
  learning_rate: 0.00106
  gamma: 0.95
  polyak: 0.995
  normalize_observations: true
  hidden_layer_sizes: [128, 128]
  agent_kwargs: {activation: relu}
  env_kwargs: {dt: 0.08, n_substeps: 4, max_episode_steps: 375}

WedgeTurn-v1:
  total_timesteps: 600000
  num_envs: 8
  num_epochs: 1
  buffer_size: 300000
  fill_buffer: 10000
  batch_size: 512
  learning_rate: 0.00106
  gamma: 0.95
  polyak: 0.995
  normalize_observations: true
  hidden_layer_sizes: [128, 128]
  agent_kwargs: {activation: relu}
  env_kwargs: {dt: 0.08, n_substeps: 4, max_episode_steps: 375}
