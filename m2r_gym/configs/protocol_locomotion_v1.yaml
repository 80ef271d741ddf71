# Locomotion-v0's evaluation protocol (docs/results.md), committed before the gait was tuned or any agent trained.
# The same rules as protocol v2 (configs/protocol.yaml): m2r compare --env m2r_gym/Locomotion-v0 evaluates the
# test set with final agents only; baselines/train.py selects checkpoints on the validation set; m2r tune cpg
# tunes the one-for-all gait on the tuning set. Every joint is actuated (Locomotion-v0's default).
version: 1
env: m2r_gym/Locomotion-v0
episode_seconds: 10.0
module_counts: [3, 4, 5, 6, 7, 8]
locked_terminal: false
success_speed: 0.01         # [m/s]: an episode succeeds when it travels faster than this without a flip or blow-up
sets:
  test: {split: test, seed: 6101, assemblies_per_count: 6, episodes: 2}
  validation: {split: train, seed: 23, assemblies_per_count: 3, episodes: 1}
  tuning: {split: train, seed: 2929, assemblies_per_count: 3, episodes: 1}
bootstrap: {reps: 2000, seed: 0, confidence: 0.95}
