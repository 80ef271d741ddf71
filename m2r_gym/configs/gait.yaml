# Locomotion-v0's analytic gait: one CPG parameter set for every assembly (m2r_gym/control/cpg.py),
# written by `m2r tune cpg` (docs/locomotion.md): Optuna TPE on the locomotion protocol's tuning set.
cpg:
  amplitude: 0.7515804079323263
  frequency: 2.9700775028186728
  phase_lag: 0.4387430981487575
  ramp_seconds: 1.0
  phase_by: depth
study:
  trials: 80
  feasible: 80
  sampler: optuna TPESampler
  seed: 0
  startup_trials: 15
  best_trial: 79
  forward_speed: 0.06043795063985549
  success_rate: 0.3888888888888889
  flips: 11
  start_forward_speed: 0.009232125074354029
  start_success_rate: 0.3888888888888889
  start:
    amplitude: 0.6
    frequency: 1.0
    phase_lag: 1.0
    phase_by: depth
  searched:
    amplitude:
    - 0.1
    - 1.4
    - linear
    frequency:
    - 0.2
    - 3.0
    - log
    phase_lag:
    - -3.141592653589793
    - 3.141592653589793
    - linear
    phase_by:
    - depth
    - dfs
  wall_time_s: 201.9
