command: wedge-train --algo ppo --seed 0 -n 2000000 --eval-freq 50000 --eval-episodes
  5 --log-dir runs/final --run-name ppo_s0 --no-progress-bar --no-tensorboard --torch-threads
  1
args:
  algo: ppo
  env_id: WedgeTurn-v0
  seed: 0
  total_timesteps: 2000000
  n_envs: null
  env_kwargs: {}
  hyperparams_file: null
  hyperparams_override: {}
  vec: native
  eval_freq: 50000
  eval_episodes: 5
  checkpoint_freq: 0
  log_dir: runs/final
  run_name: ppo_s0
  progress_bar: false
  tensorboard: false
  device: cpu
  torch_threads: 1
  trained_agent: null
  verbose: 0
hyperparams_file: /work/main/training/hyperparams/ppo.yml
hyperparams:
  batch_size: 512
  clip_range: 0.2
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.999
  learning_rate: lin_5e-4
  max_grad_norm: 0.5
  n_envs: 16
  n_epochs: 10
  n_steps: 256
  n_timesteps: 2000000.0
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  policy: MlpPolicy
  policy_kwargs: dict(log_std_init=-1, net_arch=[64, 64], activation_fn=nn.Tanh)
  vf_coef: 0.5
resolved:
  total_timesteps: 2000000
  n_envs: 16
  normalize:
    norm_obs: true
    norm_reward: true
    gamma: 0.999
  frame_stack: null
  model_kwargs:
    batch_size: 512
    clip_range: 0.2
    ent_coef: 0.0
    gae_lambda: 0.95
    gamma: 0.999
    learning_rate: LinearSchedule(start=0.0005, end=0.0, end_fraction=1.0)
    max_grad_norm: 0.5
    n_epochs: 10
    n_steps: 256
    policy: MlpPolicy
    policy_kwargs:
      log_std_init: -1
      net_arch:
      - 64
      - 64
      activation_fn: torch.nn.modules.activation.Tanh
    vf_coef: 0.5
versions:
  python: 3.11.7
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
started: 2026-12-12T20:43:46+0000
result:
  num_timesteps: 2002944
  interrupted: false
  wall_time_s: 286.978
