library: rejax
algo: sac
env_id: WedgeTurnRandomized-v2
env_kwargs:
  dt: 0.08
  n_substeps: 4
  max_episode_steps: 375
eval_env_id: WedgeTurnRandomized-v2
seed: 0
n_timesteps: 1800000
n_envs: 16
normalize: true
device: cpu
chunks: 30
hyperparams_file: wedge_env/training/hyperparams/rejax_sac.yml
hyperparams:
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
  hidden_layer_sizes:
  - 128
  - 128
  agent_kwargs:
    activation: relu
  env_kwargs:
    dt: 0.08
    n_substeps: 4
    max_episode_steps: 375
wedge_env_version: 0.7.0
git_commit: 71750ff733284880caac69bdb2b35648071ee74e
versions:
  python: 3.11.7
  jax: 0.10.2
  rejax: '?'
  gymnasium: 1.4.0
created: 2026-12-25T12:20:49+0000
result:
  num_timesteps: 1800000
  stopped_by: null
  compile_s: 26.835
  compile_cpu_s: 26.493
  train_s: 491.269
  train_cpu_s: 487.741
  eval_s: 28.567
  last_eval_return: 105.569
