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
  lead: 0.001315925543927295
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
  lead: 0.0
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
    wall_time_s: 132.4
    lead_study:
      trials: 80
      feasible: 80
      sampler: optuna TPESampler
      seed: 0
      startup_trials: 15
      best_trial: 32
      searched:
        lead:
        - 0.0
        - 0.005
        - linear
      wall_time_s: 150.1
      rms_error: 0.001558680784086713
      no_lead_rms_error: 0.0016719049202529466
    max_torque_rate: 4243.048751394005
    rms_error: 0.001558680784086713
    torque_rate: 2162.895193538791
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
    wall_time_s: 129.1
    lead_study:
      trials: 80
      feasible: 80
      sampler: optuna TPESampler
      seed: 0
      startup_trials: 15
      best_trial: 0
      searched:
        lead:
        - 0.0
        - 0.005
        - linear
      wall_time_s: 144.3
      rms_error: 0.00258342452009893
      no_lead_rms_error: 0.00258342452009893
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
    wall_time_s: 117.7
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
    wall_time_s: 122.4
    max_torque_rate: 2600.198537959572
    rms_error: 0.0015006877380577203
    torque_rate: 620.9053638851981
    paper_rms_error: 0.0077051330774216545
    paper_torque_rate: 2600.198537959572
    realism: paper
