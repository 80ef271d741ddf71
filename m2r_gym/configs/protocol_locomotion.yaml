# Locomotion-v0's evaluation protocol v2 (docs/locomotion.md), committed before any method of the trial-budget
# axis ran on it (issue: a good gait in the few trials a real robot can afford). Larger than v1 so that it can
# rank what it selects: test 20 assemblies per module count × 2 episodes (120 × 2), validation 10 × 2 (60 × 2),
# tuning 10 × 1 (60 × 1), new seeds. The same rules: m2r compare --env m2r_gym/Locomotion-v0 evaluates the test
# set with final methods only; checkpoints, rules and every development decision use the validation set; m2r tune
# cpg tunes on the tuning set. v1 (configs/protocol_locomotion_v1.yaml) stays for the figures made on it.
version: 2
env: m2r_gym/Locomotion-v0
episode_seconds: 10.0
module_counts: [3, 4, 5, 6, 7, 8]
locked_terminal: false
success_speed: 0.01         # [m/s]: an episode succeeds when it travels faster than this without a flip or blow-up
sets:
  test: {split: test, seed: 7211, assemblies_per_count: 20, episodes: 2}
  validation: {split: train, seed: 41, assemblies_per_count: 10, episodes: 2}
  tuning: {split: train, seed: 3137, assemblies_per_count: 10, episodes: 1}
bootstrap: {reps: 2000, seed: 0, confidence: 0.95}
