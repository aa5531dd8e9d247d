# PPO hyperparameters per environment id, in the rl-baselines3-zoo format.
#
# Read by `python train.py` (agents/train.py) and by `python -m rl_zoo3.train --algo ppo
# --gym-packages bigfoot_gym --conf-file agents/hyperparams/ppo.yml`. Every block merges the
# `default:` block with the YAML merge key `<<: *default` and overrides what it lists, so both
# readers see complete blocks (agents/train.py also merges `default:` under a block that does not
# use the merge key). Keys are those of rl-baselines3-zoo: `n_envs`, `n_timesteps`, `policy`,
# `normalize` (VecNormalize: true/false or "dict(norm_obs=..., norm_reward=...)"),
# `policy_kwargs` (a string, evaluated with `dict` and `nn` = torch.nn in scope), `env_kwargs`,
# and any keyword of stable_baselines3.PPO. `lin_<value>` is a schedule that decays linearly to 0.
#
# One step is one magnetic pulse (a semi-MDP step of variable simulated duration); `gamma`
# discounts per pulse. Episodes: Speed/Uphill last 10 simulated s (about 76 pulses of the
# heel-strike gait, at most 400), the path and maze tasks up to 1000 pulses.
# The task blocks are the recipe of the committed agents (docs/TRAINING.md): 64 robots, 64
# pulses each per rollout, for `python train.py --env ID --vectorized` (the batched env, about
# 3500-4200 steps/s on two CPU cores: 2.5-4M steps in 12-19 minutes; with SB3's DummyVecEnv the
# same blocks run at about 1000 steps/s). The `default:` block is the DummyVecEnv set-up of the
# first runs (4 envs; 700k steps reach 116 mm/s on Speed in about 12 minutes).
#
# Exploration is the crux (docs/TRAINING.md). env_kwargs.action_ranges narrows the pulse height
# and length (SI: P_m in [0, 1], P_L in [5, 45] ms; the field angles keep their full ranges)
# around the paper's schemes (P_m 0.44, P_L 22.5 ms), so that the policy's initial mean pulse
# (P_m 0.5, P_L 25 ms) rocks the robot in place without falling; with the full ranges (P_m up to
# 4, P_L up to 300 ms) that mean pulse (P_m 2, P_L 150 ms) throws it over at once. A small initial
# action noise (log_std_init -1.6, std 0.2) keeps early falls rare. In 80k-step trials with the
# full ranges (std 0.37 and 1.0) and with these ranges at std 0.6, PPO settled on pulses too weak
# to switch stance (the "stalled" termination, return 0) instead of walking. The reward is the
# environments' own (fall_penalty 100).

default: &default
  policy: MlpPolicy
  n_envs: 4
  n_timesteps: 2000000
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
    action_ranges: {P_m: [0.0, 1.0], pulse_length: [0.005, 0.045]}
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.6, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

BigFoot-Speed-v0:
  <<: *default
  n_envs: 64
  n_timesteps: 3000000
  n_steps: 64
  batch_size: 1024
  # wide pulse ranges: the fastest gaits use short, strong pulses (the best constant pulse has
  # P_m 2.8, P_L 4.6 ms), outside the default ranges; the initial mean pulse (P_m 1.5, P_L 11 ms)
  # still walks
  env_kwargs:
    action_ranges: {P_m: [0.0, 3.0], pulse_length: [0.002, 0.02]}

BigFoot-Uphill-v0:
  <<: *default
  n_envs: 64
  n_timesteps: 4000000
  n_steps: 64
  batch_size: 1024
  # training conditions (evaluation leaves them out: TRAINING_CONDITIONS): slopes up to 14 deg
  # (the task's own draw is 0-6 deg), so that the agent learns the steep slopes the ladder
  # metric asks for; and, per episode, reset noise and the magnet constant, rolling friction and
  # joint damping rescaled, a little wider than the robustness test of `bigfoot evaluate --all`
  env_kwargs:
    action_ranges: {P_m: [0.0, 1.0], pulse_length: [0.005, 0.045]}
    slope_range_deg: [0.0, 14.0]
    reset_noise_scale: 0.05
    domain_randomization: {k_m: [0.93, 1.07], c_r1: [0.88, 1.12], c_r2: [0.88, 1.12], c_f1: [0.88, 1.12]}

BigFoot-Square-v0: &paths
  <<: *default
  n_envs: 64
  n_timesteps: 3000000
  n_steps: 64
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.97

BigFoot-Circle-v0:
  <<: *paths
  n_timesteps: 2500000

BigFoot-Figure8-v0:
  <<: *paths
  n_timesteps: 2500000

BigFoot-Maze-v0:
  <<: *paths
