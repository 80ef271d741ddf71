# The m2r_gym benchmark card (docs/benchmark.md), version 1: every condition, its methods, and the two anchors of
# its normalised score, 0 = its one-for-all analytic baseline, 1 = its oracle (a bound, not a deployable method).
# `m2r benchmark` runs each condition with m2r compare's evaluation on the condition's protocol (test set).
# Change anything here and the version goes up: a card of another version is never mixed with this one's.
version: 1
quick:  # `m2r benchmark --quick`: a smoke run, not a result (the smallest and largest module counts only)
  assemblies_per_count: 1
  episodes: 1
  episode_seconds: 1.0
  oracle_trials: 2
  cmaes_budget: 4
  module_budget: 4
conditions:
  track:
    env: m2r_gym/Track-v0
    methods: [adaptive, adaptive_oracle_gains, residual_rl, pure_rl]
    baseline: adaptive
    oracle: adaptive_oracle_gains
  track_realism:
    env: m2r_gym/Track-v0
    realism: paper
    methods: [adaptive_realism, adaptive_oracle_gains, residual_rl]
    baseline: adaptive_realism
    oracle: adaptive_oracle_gains
  track_payload_events:
    env: m2r_gym/Track-v0
    reconfigure_prob: 0.02
    reconfigure_kinds: [payload]
    methods: [adaptive, adaptive_informed, residual_rl]
    baseline: adaptive
    oracle: adaptive_informed
  track_joint_events:
    env: m2r_gym/Track-v0
    reconfigure_prob: 0.02
    reconfigure_kinds: [payload, actuated]
    methods: [adaptive, adaptive_informed, residual_rl]
    baseline: adaptive
    oracle: adaptive_informed
  track_7_10_modules:
    env: m2r_gym/Track-v0
    n_modules: [7, 10]
    methods: [adaptive, adaptive_oracle_gains, residual_rl]
    agents: {residual_rl: track_residual_transformer}  # any size: an MLP has too few slots
    baseline: adaptive
    oracle: adaptive_oracle_gains
  locomotion:
    env: m2r_gym/Locomotion-v0
    methods: [cpg, cpg_nearest, cpg_distilled, gait_rl, residual_rl, cpg_cmaes_modules]
    baseline: cpg
    oracle: cpg_cmaes_modules
  locomotion_realism:
    env: m2r_gym/Locomotion-v0
    realism: paper
    methods: [cpg, cpg_distilled, residual_rl, cpg_cmaes_modules]
    baseline: cpg
    oracle: cpg_cmaes_modules
