# PPO hyperparameters in RL Baselines3 Zoo format (keyed by env id):
#   python baselines/train.py --algo ppo --env m2r_gym/Track-v0
#   rl_zoo3 train --algo ppo --gym-packages m2r_gym --env m2r_gym/Track-v0 --conf-file configs/ppo.yml
# Residual mode (the adaptive base controller) is the env default; pure RL: --env-kwargs base_controller:None
m2r_gym/Track-v0:
  n_timesteps: !!float 3e5
  policy: 'MultiInputPolicy'
  # train on −log10 of the squared tracking error: with the env's squared-error reward the few episodes
  # with the largest errors dominate the return (docs/results.md)
  env_wrapper: m2r_gym.envs.wrappers.LogTrackingReward
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_envs: 2
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.5)"
m2r_gym/Reach-v0:
  n_timesteps: !!float 2e5
  policy: 'MultiInputPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_envs: 2
  n_steps: 1024
  batch_size: 256
  gamma: 0.98
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.5)"
m2r_gym/Locomotion-v0:
  n_timesteps: !!float 5e5
  policy: 'MultiInputPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_envs: 2
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.0)"
