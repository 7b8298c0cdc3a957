# PPO hyper-parameters in rl-zoo3 format, keyed by env id. Used by `python -m training.train`
# (wedge-train) and, unchanged, by `python -m rl_zoo3.train --algo ppo --env WedgeTurn-v0
# --gym-packages wedge_env -conf training/hyperparams/ppo.yml`.
#
# TUNED on WedgeTurn-v0 (default env, lost_balance at 0.6 g) by trying: every attempt, its
# command and its learning curve are in results/tuning.md / tuning.json. What mattered:
# - norm_reward: True. Without it the -10 termination dwarfs the 0.02/step speed reward and
#   PPO settles on a straight run that ends "too_fast" (return -9).
# - gamma 0.999 (horizon ~1000 steps = 20 s, a dozen turns) learned faster than 0.995; 0.99
#   cannot see the termination 10 s ahead.
# - log_std_init -1: wider exploration (-0.5, 0) mostly ends in lost_balance.
# - 16 envs x 256 steps, batch 512: ~1.5x faster per env step than 8 x 256 / batch 256 (half
#   the gradient steps per sample); ~6500-7600 env steps/s on 2 cores (load 1-2).
# - lr lin_5e-4; ent_coef 0.0: 0.01 rescued seed 1 once at 1M steps but not at 2M, and capped
#   seeds 0 and 2 at ~90-100 (the wider policy brakes to 2.65 m/s to stay under 0.6 g).
# SEED-SENSITIVE: in 1.5M steps (~205-230 s) seed 0 reaches 124 (textbook ~110 on this eval),
# seed 2 130 (p14); seed 3 59 and seed 1 30 (stuck in the straight wedge). See results/tuning.md.
WedgeTurn-v0:
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  n_envs: 16
  n_steps: 256            # rollout per env: 16 x 256 = 4096 steps per update
  batch_size: 512
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.95
  learning_rate: lin_5e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  policy_kwargs: "dict(log_std_init=-1, net_arch=[64, 64], activation_fn=nn.Tanh)"
