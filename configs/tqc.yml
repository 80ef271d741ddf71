# TQC (sb3-contrib) hyperparameters in RL Baselines3 Zoo format (keyed by env id); see configs/ppo.yml for usage.
# Locomotion-v0's closed-loop gait (issue 27): run with --env-kwargs residual:gait, the action modulating the gait.
m2r_gym/Locomotion-v0:
  n_timesteps: !!float 2e5
  policy: 'MultiInputPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_starts: 2000
  buffer_size: 200000
  batch_size: 256
  learning_rate: !!float 3e-4
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[256, 256], n_quantiles=25, n_critics=2, log_std_init=-2.0)"
# Track-v0 (issue 28): residual="reference" or "gains" over the adaptive controller, on the condition's hardware and
# events (--env-kwargs residual:reference realism:paper controller_gains:tuned_realism); PPO's reward (configs/ppo.yml).
m2r_gym/Track-v0:
  n_timesteps: !!float 1e5
  policy: 'MultiInputPolicy'
  env_wrapper: m2r_gym.envs.wrappers.LogTrackingReward
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_starts: 1000
  buffer_size: 100000
  batch_size: 256
  learning_rate: !!float 3e-4
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[256, 256], n_quantiles=25, n_critics=2, log_std_init=-2.0)"
