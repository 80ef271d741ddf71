# Evaluation protocol v2 (docs/results.md), superseded by v3 (protocol.yaml: the same test and tuning sets, a
# validation set of 60 assemblies × 2 episodes). Kept for the record: every agent shipped before v3 was selected
# on this file's validation set (20 × 1).
# m2r compare evaluates the test set, and only final agents; baselines/train.py selects checkpoints on the
# validation set; m2r tune tunes the analytic controllers' gains on the tuning set. The three sets are drawn
# with their own seeds; validation and tuning come from the train split, so no development decision ever
# looks at the test split. Each set has the same number of assemblies of every module count (the strata
# of the bootstrap); within a stratum assemblies are distinct dynamics classes while the split has enough.
version: 2
env: m2r_gym/Track-v0
episode_seconds: 10.0
module_counts: [2, 3, 4, 5, 6]
locked_terminal: true       # one leaf module is a locked payload, as in the envs' default
success_rms: 0.005          # [rad]: an episode succeeds when it stays stable with an RMS error below this
sets:
  test: {split: test, seed: 5099, assemblies_per_count: 12, episodes: 2}
  validation: {split: train, seed: 7, assemblies_per_count: 4, episodes: 1}
  tuning: {split: train, seed: 1717, assemblies_per_count: 3, episodes: 1}
bootstrap: {reps: 2000, seed: 0, confidence: 0.95}
