# Locomotion-v0's analytic gait: one CPG parameter set for every assembly (m2r_gym/control/cpg.py).
cpg:
  amplitude: 0.6
  frequency: 1.0
  phase_lag: 1.0
  ramp_seconds: 1.0
  phase_by: depth
