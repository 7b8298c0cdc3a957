# PPO hyper-parameters in rl-zoo3 format, keyed by env id. Used by `python -m training.train`
# (wedge-train) and, unchanged, by `python -m rl_zoo3.train --algo ppo --env WedgeTurn-v0
# --gym-packages wedge_env -conf training/hyperparams/ppo.yml`.
#
# TUNED on WedgeTurn-v0 by trying: every attempt, its command and its learning curve are in
# results/tuning.md / tuning.json (attempts p01-p14 ran on an earlier reward with a
# lost_balance termination; the final env releases the edges at 0.6 g instead, and a turn
# that ends short of the target amplitude pays its progress back). What mattered:
# - norm_reward: True. Without it the -10 termination dwarfs the 0.02/step speed reward and
#   PPO settles on a straight run that ends "too_fast" (return -9).
# - gamma 0.999 (horizon ~1000 steps = 20 s, a dozen turns) learned faster than 0.995.
# - log_std_init -1: wider exploration (-0.5, 0) mostly ended early.
# - 16 envs x 256 steps, batch 512: ~1.5x faster per env step than 8 x 256 / batch 256 (half
#   the gradient steps per sample); ~7000 env steps/s on 2 cores.
# - lr lin_5e-4; ent_coef 0.0.
# SEED-SENSITIVE: on the final env, 2M steps (~4 min per run, two runs side by side) took
# seed 0 to ~245 (textbook ~110); seed 1 stayed in the straight-wedge local optimum (~31).
# The committed models results/models/ppo_s{0,1,2} and results/comparison.md have the rest.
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
