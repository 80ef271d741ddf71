# One parameter set for every configuration (SPEC §6): the controllers are never re-tuned per assembly.
# Units: rad, s, N·m. Diagonal gains are the same on every joint.
adaptive:                 # FuzzyRobustAdaptiveController
  lam: 20.0               # Λ: sliding surface s = ė + Λ e  [1/s]
  kd: 2.0                 # K_D  [N·m·s/rad]
  w: 1.0                  # W: robust gain of W·tanh(s/ϕ)  [N·m]
  phi: 0.02               # ϕ: boundary layer  [rad/s]; 0 gives sign(s)
  gamma: 20.0             # Γ: adaptation rate of θ̇_i = Γ ξ(x_i) s_i
  theta_max: 5.0          # projection radius ‖θ_i‖ ≤ θ_max  [N·m]
  sets: 5                 # Gaussian fuzzy sets per input (sets² rules per joint)
  q_range: 1.5707963267948966   # membership centres span [-q_range, q_range]  [rad]
  qd_range: 3.0           # ... and [-qd_range, qd_range]  [rad/s]
computed_torque:          # ComputedTorqueController on the nominal model
  kp: 400.0               # [1/s²]  (double pole at -20 rad/s, the bandwidth of Λ above)
  kd: 40.0                # [1/s]
pd:                       # PDController with gravity compensation
  kp: 40.0                # [N·m/rad]  (= K_D·Λ of the adaptive controller)
  kd: 2.0                 # [N·m·s/rad]
  gravity_compensation: true
