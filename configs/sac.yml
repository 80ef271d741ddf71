# SAC hyperparameters in RL Baselines3 Zoo format (keyed by env id); see configs/ppo.yml for usage.
m2r_gym/Track-v0:
  n_timesteps: !!float 1e5
  policy: 'MultiInputPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_starts: 2000
  buffer_size: 200000
  batch_size: 256
  learning_rate: !!float 3e-4
  gamma: 0.98
  tau: 0.02
  train_freq: 4
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-2.0)"
m2r_gym/Reach-v0:
  n_timesteps: !!float 1e5
  policy: 'MultiInputPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_starts: 2000
  batch_size: 256
  gamma: 0.98
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-2.0)"
