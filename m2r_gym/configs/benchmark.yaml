# The m2r_gym benchmark card (docs/benchmark.md), version 2: every condition, its methods by role, and the two
# anchors of its normalised score, 0 = its one-for-all analytic baseline, 1 = its oracle (a bound, not a
# deployable method). `m2r benchmark` runs each condition with m2r compare's evaluation on the condition's protocol
# (test set). A condition with `trials` is one run scored at each of those trial budgets (a card column each,
# `<name>_k<K>`): the trial methods at every budget, the others (which use no trial) at K = 0 only.
# Change anything here and the version goes up: a card of another version is never mixed with this one's.
version: 2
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
    baseline: adaptive
    analytic: [pd, computed_torque, adaptive_model_free]
    learned: [residual_rl, pure_rl]
    oracle: adaptive_oracle_gains
  track_realism:
    env: m2r_gym/Track-v0
    realism: paper
    baseline: adaptive_realism  # its gains and reference lead tuned with the hardware on (configs/tuned_realism.yaml)
    analytic: [pd_realism, computed_torque_realism, adaptive_model_free_realism]
    learned: [residual_rl]
    oracle: adaptive_oracle_gains
  track_payload_events:
    env: m2r_gym/Track-v0
    reconfigure_prob: 0.02
    reconfigure_kinds: [payload]
    baseline: adaptive
    analytic: [pd, computed_torque]
    learned: [residual_rl]
    oracle: adaptive_informed
  track_joint_events:
    env: m2r_gym/Track-v0
    reconfigure_prob: 0.02
    reconfigure_kinds: [payload, actuated]
    baseline: adaptive
    analytic: [pd, computed_torque]
    learned: [residual_rl]
    oracle: adaptive_informed
  track_realism_events:
    env: m2r_gym/Track-v0
    realism: paper
    reconfigure_prob: 0.02
    reconfigure_kinds: [payload, actuated]
    baseline: adaptive_realism
    analytic: [pd_realism, computed_torque_realism]
    learned: [residual_rl]
    oracle: adaptive_informed
  track_7_10_modules:
    env: m2r_gym/Track-v0
    n_modules: [7, 10]
    baseline: adaptive
    analytic: [pd, computed_torque]
    learned: [residual_rl]
    agents: {residual_rl: track_residual_transformer}  # any size: an MLP has too few slots
    oracle: adaptive_oracle_gains
  locomotion:
    env: m2r_gym/Locomotion-v0
    trials: [0, 8, 32]
    baseline: cpg
    analytic: [cpg_nearest, trials_random, trials_repertoire, trials_cmaes]
    learned: [cpg_distilled, gait_rl, residual_rl, pure_rl, trials_cmaes_student, trials_ite]
    oracle: cpg_cmaes_modules  # the per-module search of 96 evaluations on the assembly itself
  locomotion_realism:
    env: m2r_gym/Locomotion-v0
    realism: paper
    trials: [0]
    baseline: cpg
    analytic: [cpg_nearest]
    learned: [cpg_distilled, residual_rl, trials_ite]
    oracle: cpg_cmaes_modules
