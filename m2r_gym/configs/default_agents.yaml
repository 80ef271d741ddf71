# Each Track-v0 condition's default learned agent for residual_rl (m2r compare, m2r benchmark), decided by the
# rule of docs/results.md ("Defaults that never lose"), written before the runs: the candidate ships only if its
# gain over the baseline (1 - its mean RMS error / the baseline's; paired stratified bootstrap over protocol v3's
# 60 validation assemblies x 2 episodes) has a 95 % CI above 0; otherwise residual_rl is the zero residual, the
# baseline itself. A condition not listed has no validated candidate: the zero residual too.
# Written by baselines/default_agents.py (its outputs: docs/figures/default_agents/<condition>/); do not edit by hand.
version: 1
protocol: 3
set: validation
conditions:
  track:
    agent: track_residual_ppo
    baseline: adaptive
    gain: 0.0
    ci:
    - 0.0
    - 0.0
    ships: false
  track_realism:
    agent: track_residual_realism_tuned_ppo
    baseline: adaptive_realism
    gain: -0.04337
    ci:
    - -0.17111
    - 0.03069
    ships: false
  track_events:
    agent: track_events_gains_ppo
    baseline: adaptive
    gain: -0.00096
    ci:
    - -0.01272
    - 0.0098
    ships: false
  track_7_10_modules:
    agent: track_residual_transformer
    baseline: adaptive
    gain: 0.0
    ci:
    - 0.0
    - 0.0
    ships: false
