# PPO hyper-parameters in rl-zoo3 format, keyed by env id. Used by `python -m training.train`
# (wedge-train) and, unchanged, by `python -m rl_zoo3.train --algo ppo --env WedgeTurn-v0
# --gym-packages wedge_env -conf training/hyperparams/ppo.yml`.
#
# STARTING POINTS, NOT TUNED: the values below are common defaults for a small continuous-control
# task. Tuning them on WedgeTurn-v0 is a separate job of issue 4 (record attempts in results/).
WedgeTurn-v0:
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  n_envs: 8
  n_steps: 256            # rollout per env: 8 x 256 = 2048 steps per update
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"
