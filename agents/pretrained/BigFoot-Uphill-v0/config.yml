env_id: BigFoot-Uphill-v0
algo: ppo
seed: 0
n_envs: 64
timesteps: 4000000
vec_env: batched
device: cpu
torch_threads: 1
eval_freq: 25000
eval_episodes: 5
final_eval_episodes: 10
save_freq: 100000
env_kwargs:
  action_ranges:
    P_m:
    - 0.0
    - 1.0
    pulse_length:
    - 0.005
    - 0.045
  slope_range_deg:
  - 0.0
  - 14.0
  domain_randomization:
    k_m:
    - 0.93
    - 1.07
    c_r1:
    - 0.88
    - 1.12
    c_r2:
    - 0.88
    - 1.12
    c_f1:
    - 0.88
    - 1.12
  reset_noise_scale: 0.05
hyperparams:
  policy: MlpPolicy
  n_envs: 64
  n_timesteps: 4000000
  normalize: dict(norm_obs=True, norm_reward=True)
  env_kwargs:
    action_ranges:
      P_m:
      - 0.0
      - 1.0
      pulse_length:
      - 0.005
      - 0.045
    slope_range_deg:
    - 0.0
    - 14.0
    domain_randomization:
      k_m:
      - 0.93
      - 1.07
      c_r1:
      - 0.88
      - 1.12
      c_r2:
      - 0.88
      - 1.12
      c_f1:
      - 0.88
      - 1.12
    reset_noise_scale: 0.05
  n_steps: 64
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: dict(log_std_init=-1.6, net_arch=dict(pi=[64, 64], vf=[64, 64]))
hyperparams_overrides: {}
conf_file: /work/main/agents/hyperparams/ppo.yml
normalize:
  norm_obs: true
  norm_reward: true
  gamma: 0.99
resume: null
log_dir: /tmp/runs_updr
name: dr
progress_bar: false
verbose: 1
run_dir: /tmp/runs_updr/BigFoot-Uphill-v0/dr_s0
created: '2026-12-13T08:24:07+00:00'
versions:
  bigfoot_gym: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  python: 3.11.7
