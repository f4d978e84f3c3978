algo: sac
env_id: FuzzyNav-Random-v0
on_top: residual
on_top_scale: 1.0
on_top_safety: true
on_top_safety_version: 2
residual_zero_init: true
timesteps: 100000
seed: 3
n_envs: 1
normalize:
  norm_obs: true
  norm_reward: false
env_kwargs:
  map_kwargs:
    n_obstacles: 10
    concave_fraction: 0.3
train_maps:
  env_id: FuzzyNav-Random-v0
  seeds:
    start: 1000000
    count: null
eval_maps:
  generated-100:
    seeds:
    - - 0
      - 99
    scenarios: []
  traps:
    seeds: []
    scenarios:
    - u_trap
    - nested_trap
    - start_in_pocket
    - goal_in_pocket
  paper:
    seeds: []
    scenarios:
    - indoor
    - fig9_s1
    - fig9_s2
  clutter:
    seeds: []
    scenarios:
    - clutter_a
    - clutter_b
hyperparams:
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 300000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.99
  tau: 0.01
  train_freq: 4
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: dict(net_arch=[256, 256])
action_noise: null
eval_freq: 10000
eval_episodes: 1
warm_start: none
warm_start_steps: 0
config_file: agents/configs/agents/sac.yml
warnings: []
args:
  compare_trial: sac+residual
versions:
  python: 3.11.7
  platform: Linux-7.3.0-fc-v793-x86_64-with-glibc2.36
  fuzzy_gym: 0.2.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  numpy: 2.4.6
  pymunk: 7.4.0
  shapely: 2.2.0
  tensorboard: 2.22.0
  rl_zoo3: 2.9.2
result:
  seconds: 1167.3028130969979
  env_steps: 100000
  steps_per_s: 85.66757389600365
