# Evaluation protocol v3 (docs/results.md). v2 (protocol_v2.yaml), frozen before any agent was trained for it,
# with its validation set raised to 60 assemblies × 2 episodes (new seed) so that it can rank what it selects:
# a condition's default learned agent ships only if its validation gain's CI is above 0 (default_agents.yaml).
# The test and tuning sets are v2's, unchanged.
# m2r compare evaluates the test set, and only final agents; baselines/train.py selects checkpoints on the
# validation set; m2r tune tunes the analytic controllers' gains on the tuning set. The three sets are drawn
# with their own seeds; validation and tuning come from the train split, so no development decision ever
# looks at the test split. Each set has the same number of assemblies of every module count (the strata
# of the bootstrap); within a stratum assemblies are distinct dynamics classes while the split has enough.
version: 3
env: m2r_gym/Track-v0
episode_seconds: 10.0
module_counts: [2, 3, 4, 5, 6]
locked_terminal: true       # one leaf module is a locked payload, as in the envs' default
success_rms: 0.005          # [rad]: an episode succeeds when it stays stable with an RMS error below this
sets:
  test: {split: test, seed: 5099, assemblies_per_count: 12, episodes: 2}
  validation: {split: train, seed: 7307, assemblies_per_count: 12, episodes: 2}
  tuning: {split: train, seed: 1717, assemblies_per_count: 3, episodes: 1}
bootstrap: {reps: 2000, seed: 0, confidence: 0.95}
