# PPO hyperparameters in rl-zoo3's layout (top-level keys are env ids; "default" is the
# fallback for the per-scenario ids such as FuzzyNav-UTrap-v0). Read by
# `fuzzy-gym train --algo ppo` and by `python -m rl_zoo3.train --algo ppo --gym-packages
# fuzzy_gym --conf-file configs/agents/ppo.yml`. Starting points (rl-zoo3's continuous-
# control PPO defaults, smaller log std), not tuned values.
FuzzyNav-v0: &ppo
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  n_envs: 4
  normalize: true            # observations and rewards (VecNormalize), saved as vecnormalize.pkl
  n_steps: 512
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

FuzzyNav-Random-v0:
  <<: *ppo
  n_timesteps: !!float 1e6

default:
  <<: *ppo
