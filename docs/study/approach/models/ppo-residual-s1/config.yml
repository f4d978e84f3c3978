algo: ppo
env_id: FuzzyNav-Random-v0
on_top: residual
on_top_scale: 1.0
on_top_safety: true
residual_zero_init: false
timesteps: 200000
seed: 1
n_envs: 4
normalize:
  norm_obs: true
  norm_reward: true
env_kwargs:
  map_kwargs:
    n_obstacles: 10
    concave_fraction: 0.3
hyperparams:
  policy: MlpPolicy
  n_steps: 512
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))
action_noise: null
eval_freq: 20000
eval_episodes: 1
warm_start: none
warm_start_steps: 0
config_file: /work/main/agents/configs/agents/ppo.yml
args:
  compare_trial: ppo+residual
versions:
  python: 3.11.7
  platform: Linux-6.18.44-fc-v2836-x86_64-with-glibc2.36
  fuzzy_gym: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  numpy: 2.4.6
  pymunk: 7.4.0
  shapely: 2.2.0
  tensorboard: 2.22.0
  rl_zoo3: 2.9.2
result:
  seconds: 343.764494041
  env_steps: 200704
  steps_per_s: 583.8415644405164
