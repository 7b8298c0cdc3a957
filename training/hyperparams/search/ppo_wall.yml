# SB3 PPO search space for wall time on the task distribution (issue 18: the time to beat the
# paper textbook at the paper task, goal <= 30 s):
#   python -m wedge_env.training.tune --algo ppo --env-id WedgeTurnRandomized-v2 \
#       --eval-env-id WedgeTurn-v2 --space training/hyperparams/search/ppo_wall.yml \
#       --budget wall 25 --study-name wall_distribution
# Each trial trains on the distribution and is scored at the paper task (WedgeTurn-v2): its
# value is the return there after 25 s of training, evaluations included. Start: the
# committed distribution entry (training/hyperparams/ppo.yml), which beats the paper textbook
# after 35-59 s. n_timesteps is searched because the learning rate decays linearly over it.
WedgeTurnRandomized-v2:
  fixed:
    n_timesteps: 3000000
    policy: MlpPolicy
    n_envs: 32
    n_steps: 128
    n_epochs: 7
    gamma: 0.98
    gae_lambda: 0.9
    learning_rate: lin_2e-3
    clip_range: 0.2
    ent_coef: 0.01
    vf_coef: 0.5
    max_grad_norm: 0.5
    normalize: {norm_obs: false, norm_reward: true}
    policy_kwargs: {log_std_init: -1.0673784542873874, net_arch: [128, 128]}
  search:
    n_timesteps: {choices: [1000000, 2000000, 3000000]}
    n_envs: {choices: [16, 32, 64]}
    n_steps: {choices: [64, 128, 256]}
    n_minibatches: {choices: [2, 4, 8, 16]}
    n_epochs: {low: 2, high: 8}
    learning_rate: {choices: [lin_1e-3, lin_2e-3, lin_3e-3, lin_5e-3]}
    gamma: {choices: [0.98, 0.99]}
    gae_lambda: {choices: [0.9, 0.95]}
    clip_range: {choices: [0.1, 0.2, 0.3]}
    ent_coef: {choices: [0.0, 0.01]}
    policy_kwargs.log_std_init: {low: -1.6, high: -0.5}
    policy_kwargs.net_arch: {choices: [[64, 64], [128, 128]]}
  trial: {eval_freq: 200000, eval_episodes: 10, objective_evals: 2, startup_trials: 8}
