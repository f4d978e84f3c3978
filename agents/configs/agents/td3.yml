# TD3 hyperparameters in rl-zoo3's layout (top-level keys are env ids; "default" is the
# fallback). Observations normalised (VecNormalize, no reward normalisation). Gaussian
# exploration noise via rl-zoo3's noise_type / noise_std. Starting points, not tuned values.
FuzzyNav-v0: &td3
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 1e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[400, 300])"

FuzzyNav-Random-v0:
  <<: *td3
  n_timesteps: !!float 1e6

default:
  <<: *td3
