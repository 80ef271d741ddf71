# RecurrentPPO (sb3-contrib, LSTM policy) in RL Baselines3 Zoo format (keyed by env id):
#   python baselines/train.py --algo recurrentppo --env m2r_gym/Track-v0
#   rl_zoo3 train --algo ppo_lstm --gym-packages m2r_gym --env m2r_gym/Track-v0 --conf-file configs/recurrentppo.yml
# The settings of configs/ppo.yml (before its log-scale reward) plus an LSTM: the hidden friction, disturbance and payload of an
# episode can only be inferred from the history of the tracking error.
m2r_gym/Track-v0:
  n_timesteps: !!float 3e5
  policy: 'MultiInputLstmPolicy'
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
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.5, lstm_hidden_size=64)"
