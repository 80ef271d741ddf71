# Tuned gains of every analytic controller, written by `m2r tune all` (docs/tuning.md).
# The same budget for each: Optuna TPE, the same trials and seed, on the protocol's tuning set.
adaptive:
  lam: 614.7849122329217
  kd: 0.27696989028044705
  w: 3.2734427297646493
  phi: 1.0248689626481893
  gamma: 8821.567773557736
  theta_max: 5.0
  sets: 5
  q_range: 1.5707963267948966
  qd_range: 3.0
adaptive_model_free:
  lam: 514.2552422988882
  kd: 0.04343925466733307
  w: 4.852808945033628
  phi: 0.7142175392419922
  gamma: 588.9280719517643
  theta_max: 5.0
  sets: 5
  q_range: 1.5707963267948966
  qd_range: 3.0
computed_torque:
  kp: 143126.3810831903
  kd: 358.66343612967756
pd:
  kp: 3728.047672997787
  kd: 4.789031662235525
  gravity_compensation: true
study:
  adaptive:
    trials: 80
    feasible: 52
    sampler: optuna TPESampler
    seed: 0
    startup_trials: 15
    max_torque_rate: 50.0
    best_trial: 60
    rms_error: 5.472055555118498e-06
    torque_rate: 48.57647197159508
    paper_rms_error: 0.0005105347449089752
    paper_torque_rate: 14.924748301498537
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
    wall_time_s: 145.6
  adaptive_model_free:
    trials: 80
    feasible: 40
    sampler: optuna TPESampler
    seed: 0
    startup_trials: 15
    max_torque_rate: 50.0
    best_trial: 69
    rms_error: 4.5173078958336515e-05
    torque_rate: 38.16129837596097
    paper_rms_error: 0.000991911204504258
    paper_torque_rate: 12.688139482335846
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
    wall_time_s: 112.6
  computed_torque:
    trials: 80
    feasible: 32
    sampler: optuna TPESampler
    seed: 0
    startup_trials: 15
    max_torque_rate: 50.0
    best_trial: 72
    rms_error: 0.00020353614614564968
    torque_rate: 48.93255287181338
    paper_rms_error: 0.007793555737446608
    paper_torque_rate: 8.135633706055803
    searched:
      kp:
      - 100.0
      - 10000000.0
      - log
      kd:
      - 1.0
      - 10000.0
      - log
    wall_time_s: 112.5
  pd:
    trials: 80
    feasible: 37
    sampler: optuna TPESampler
    seed: 0
    startup_trials: 15
    max_torque_rate: 50.0
    best_trial: 28
    rms_error: 6.0503473294407816e-05
    torque_rate: 37.89081350957091
    paper_rms_error: 0.0018343418336146872
    paper_torque_rate: 5.11660067664799
    searched:
      kp:
      - 10.0
      - 100000.0
      - log
      kd:
      - 0.1
      - 100.0
      - log
    wall_time_s: 121.0
