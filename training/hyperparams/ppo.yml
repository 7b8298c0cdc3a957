# PPO hyper-parameters, keyed by env id: rl-zoo3's format in plain YAML, read unchanged by
#   python -m wedge_env.training.train --algo ppo
#   python -m rl_zoo3.train --algo ppo --env WedgeTurn-v1 --gym-packages wedge_env \
#       -conf training/hyperparams/ppo.yml
# Nothing here is evaluated or imported (training/config.py refuses wrapper, callback and
# class keys). lin_X is a linear schedule from X to 0. The policy's activation is SB3's
# default (tanh for PPO).
#
# WedgeTurn-v1 is NOT TUNED yet: it starts from the WedgeTurn-v0 values below, until the
# v1 search (issue 11) replaces them. WedgeTurn-v0's values were tuned on v0; the attempts
# and the learning curves are in results/tuning.md.
WedgeTurn-v1:
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  n_envs: 16
  n_steps: 256            # 16 x 256 = 4096 env steps per update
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
