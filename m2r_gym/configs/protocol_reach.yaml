# Reach-v0's evaluation protocol (docs/results.md), committed before any method was run on it.
# The same rules as protocol v2 (configs/protocol.yaml): m2r compare --env m2r_gym/Reach-v0 evaluates the test
# set with final agents only; checkpoints and every development decision use the validation set (60 assemblies
# × 2 episodes, enough to rank what it selects); tuning uses the tuning set. One leaf is a locked payload, as in
# the envs' default.
version: 1
env: m2r_gym/Reach-v0
episode_seconds: 4.0
module_counts: [2, 3, 4, 5, 6]
locked_terminal: true
success_distance: 0.01      # [m]: an episode succeeds when stable with the tip closer than this at the end
sets:
  test: {split: test, seed: 8117, assemblies_per_count: 12, episodes: 2}
  validation: {split: train, seed: 31, assemblies_per_count: 12, episodes: 2}
  tuning: {split: train, seed: 3343, assemblies_per_count: 3, episodes: 1}
bootstrap: {reps: 2000, seed: 0, confidence: 0.95}
