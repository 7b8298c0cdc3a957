command: wedge-train --algo sac --seed 0 -n 60000 --eval-freq 10000 --eval-episodes
  5 --log-dir runs/final --run-name sac_s0 --no-progress-bar --no-tensorboard --torch-threads
  1
args:
  algo: sac
  env_id: WedgeTurn-v0
  seed: 0
  total_timesteps: 60000
  n_envs: null
  env_kwargs: {}
  hyperparams_file: null
  hyperparams_override: {}
  vec: native
  eval_freq: 10000
  eval_episodes: 5
  checkpoint_freq: 0
  log_dir: runs/final
  run_name: sac_s0
  progress_bar: false
  tensorboard: false
  device: cpu
  torch_threads: 1
  trained_agent: null
  verbose: 0
hyperparams_file: /work/main/training/hyperparams/sac.yml
hyperparams:
  batch_size: 256
  buffer_size: 300000
  ent_coef: auto
  gamma: 0.99
  gradient_steps: 1
  learning_rate: 0.00073
  learning_starts: 5000
  n_envs: 4
  n_timesteps: 100000.0
  normalize: '{''norm_obs'': True, ''norm_reward'': False}'
  policy: MlpPolicy
  policy_kwargs: dict(net_arch=[256, 256])
  tau: 0.005
  train_freq: 1
resolved:
  total_timesteps: 60000
  n_envs: 4
  normalize:
    norm_obs: true
    norm_reward: false
    gamma: 0.99
  frame_stack: null
  model_kwargs:
    batch_size: 256
    buffer_size: 300000
    ent_coef: auto
    gamma: 0.99
    gradient_steps: 1
    learning_rate: 0.00073
    learning_starts: 5000
    policy: MlpPolicy
    policy_kwargs:
      net_arch:
      - 256
      - 256
      use_sde: false
    tau: 0.005
    train_freq: 1
versions:
  python: 3.11.7
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
started: 2026-12-12T20:49:03+0000
result:
  num_timesteps: 60000
  interrupted: false
  wall_time_s: 187.457
