# Version 1 of tuned_realism.yaml (before the adaptive laws' reference lead, 2026-12-25), kept for the record: the
# gains every realism result before then ran with; `--gains m2r_gym/configs/tuned_realism_v1.yaml` runs them.
# Tuned gains of every analytic controller, written by `m2r tune all --realism paper` (docs/tuning.md).
# The same budget for each: Optuna TPE, the same trials and seed, on the protocol's tuning set.
adaptive:
  lam: 69.84369492152356
  kd: 0.282086905306544
  w: 0.4607378372024703
  phi: 0.20630422327151487
  gamma: 1.0214518709231508
  theta_max: 5.0
  sets: 5
  q_range: 1.5707963267948966
  qd_range: 3.0
adaptive_model_free:
  lam: 205.33778647136376
  kd: 0.35740653092793184
  w: 0.060388674048017676
  phi: 0.3629320364395767
  gamma: 29.365171027958596
  theta_max: 5.0
  sets: 5
  q_range: 1.5707963267948966
  qd_range: 3.0
computed_torque:
  kp: 16151.018247929846
  kd: 101.57486693440212
pd:
  kp: 101.41098399593744
  kd: 0.9700306126518711
  gravity_compensation: true
study:
  adaptive:
    trials: 80
    feasible: 67
    sampler: optuna TPESampler
    seed: 0
    startup_trials: 15
    best_trial: 48
    searched:
      lam:
      - 5.0
      - 3000.0
      - log
      kd:
      - 0.01
      - 20.0
      - log
      w:
      - 0.0
      - 5.0
      - linear
      phi:
      - 0.01
      - 3.0
      - log
      gamma:
      - 1.0
      - 10000.0
      - log
    wall_time_s: 127.4
    max_torque_rate: 4243.048751394005
    rms_error: 0.0016719049202529466
    torque_rate: 2165.888321739517
    paper_rms_error: 0.01138095796838808
    paper_torque_rate: 4243.048751394005
    realism: paper
  adaptive_model_free:
    trials: 80
    feasible: 74
    sampler: optuna TPESampler
    seed: 0
    startup_trials: 15
    best_trial: 58
    searched:
      lam:
      - 5.0
      - 3000.0
      - log
      kd:
      - 0.01
      - 20.0
      - log
      w:
      - 0.0
      - 5.0
      - linear
      phi:
      - 0.01
      - 3.0
      - log
      gamma:
      - 1.0
      - 10000.0
      - log
    wall_time_s: 126.8
    max_torque_rate: 3726.784855092814
    rms_error: 0.00258342452009893
    torque_rate: 651.8019156320626
    paper_rms_error: 0.011110090517738584
    paper_torque_rate: 3726.784855092814
    realism: paper
  computed_torque:
    trials: 80
    feasible: 45
    sampler: optuna TPESampler
    seed: 0
    startup_trials: 15
    best_trial: 77
    searched:
      kp:
      - 100.0
      - 10000000.0
      - log
      kd:
      - 1.0
      - 10000.0
      - log
    wall_time_s: 136.0
    max_torque_rate: 2880.13952395471
    rms_error: 0.001439051773642144
    torque_rate: 2841.3241484708155
    paper_rms_error: 0.006634093826704752
    paper_torque_rate: 2880.13952395471
    realism: paper
  pd:
    trials: 80
    feasible: 49
    sampler: optuna TPESampler
    seed: 0
    startup_trials: 15
    best_trial: 54
    searched:
      kp:
      - 10.0
      - 100000.0
      - log
      kd:
      - 0.1
      - 100.0
      - log
    wall_time_s: 131.9
    max_torque_rate: 2600.198537959572
    rms_error: 0.0015006877380577203
    torque_rate: 620.9053638851981
    paper_rms_error: 0.0077051330774216545
    paper_torque_rate: 2600.198537959572
    realism: paper
