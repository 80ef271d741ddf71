# PPO with the morphology-aware ModularPolicy (architecture: gnn; docs/policies.md), in RL Baselines3 Zoo
# format: the same hyperparameters as configs/ppo.yml's MLP agents, except the policy and the observation
# normalisation (the policy standardises its token features itself, per feature and shared by all
# modules: VecNormalize's per-slot statistics do not exist for slots a run never fills).
#   python baselines/train.py --algo ppo --conf-file configs/ppo_gnn.yml --env m2r_gym/Track-v0
m2r_gym/Track-v0:
  n_timesteps: !!float 3e5
  policy: 'm2r_gym.policies.ModularPolicy'
  env_wrapper: m2r_gym.envs.wrappers.LogTrackingReward
  normalize: "dict(norm_obs=False, norm_reward=True)"
  n_envs: 2
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(architecture='gnn', log_std_init=-1.5)"
