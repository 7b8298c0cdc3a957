library: rejax
algo: sac
env_id: WedgeTurnRandomized-v2
env_kwargs:
  dt: 0.02
  n_substeps: 1
  max_episode_steps: 1500
action_repeat: 4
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
  action_repeat: 4
  env_kwargs:
    dt: 0.02
    n_substeps: 1
    max_episode_steps: 1500
wedge_env_version: 0.7.0
git_commit: aa2b4e1b8263eaea64ccf4dd635a3df5d66c52d4
versions:
  python: 3.11.7
  jax: 0.10.2
  rejax: '?'
  gymnasium: 1.4.0
created: 2026-12-25T15:18:10+0000
result:
  num_timesteps: 1800000
  stopped_by: null
  compile_s: 24.03
  compile_cpu_s: 23.886
  train_s: 527.957
  train_cpu_s: 523.997
  eval_s: 34.329
  last_eval_return: 110.747
