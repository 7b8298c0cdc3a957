library: rejax
algo: ppo
env_id: WedgeTurnRandomized-v2
env_kwargs:
  dt: 0.02
  n_substeps: 1
  max_episode_steps: 1500
eval_env_id: WedgeTurnRandomized-v2
seed: 4
n_timesteps: 36000000
n_envs: 32
normalize: true
device: cpu
chunks: 24
hyperparams_file: wedge_env/training/hyperparams/rejax_ppo.yml
hyperparams:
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
  agent_kwargs:
    activation: tanh
    hidden_layer_sizes:
    - 64
    - 64
  env_kwargs:
    dt: 0.04
    n_substeps: 2
    max_episode_steps: 750
  finetune:
    total_timesteps: 12000000
    num_steps: 256
    gamma: 0.99
    gae_lambda: 0.975
    reward_normalization_discount: 0.99
    learning_rate: 0.0003
    env_kwargs:
      dt: 0.02
      n_substeps: 1
      max_episode_steps: 1500
wedge_env_version: 0.7.0
git_commit: b8511a290b5929772b389f339f10eddee8ea137b
versions:
  python: 3.11.7
  jax: 0.10.2
  rejax: '?'
  gymnasium: 1.4.0
created: 2026-12-25T03:21:00+0000
stage: finetune
result:
  num_timesteps: 36175872
  stopped_by: null
  compile_s: 35.353
  compile_cpu_s: 35.105
  train_s: 322.147
  train_cpu_s: 319.58
  eval_s: 37.669
  last_eval_return: 116.019
