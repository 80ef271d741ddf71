# CrossQ (sb3-contrib) hyperparameters in RL Baselines3 Zoo format (keyed by env id); see configs/ppo.yml for usage.
# Locomotion-v0's closed-loop gait (issue 27): run with --env-kwargs residual:gait obs_mode:flat (CrossQ's
# policy reads a flat observation only). No target network; batch-renormalised critics, wider than the actor
# (the paper's 2048 units cut to 1024 for 2 cores).
m2r_gym/Locomotion-v0:
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_starts: 2000
  buffer_size: 200000
  batch_size: 256
  learning_rate: !!float 1e-3
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], qf=[1024, 1024]), log_std_init=-2.0)"
