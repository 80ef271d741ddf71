# The paper's gain set ("paper"; docs/paper.md): one parameter set for every configuration, never re-tuned per
# assembly. The tuned set is configs/tuned.yaml (m2r tune, docs/tuning.md). Units: rad, s, N·m. Diagonal gains
# are the same on every joint. Every key is required; adaptive_model_free (optional) defaults to adaptive's gains.
#
# The velocity gain K_D + W/ϕ stays below M_min/dt ≈ 5 N·m·s/rad (the lightest joint drives one Ub block
# plus the armature, M ≈ 0.005 kg·m²; dt = 1 ms): above it the discrete loop chatters.
adaptive:                 # FuzzyRobustAdaptiveController
  lam: 60.0               # Λ: sliding surface s = ė + Λ e  [1/s]
  kd: 2.0                 # K_D  [N·m·s/rad]
  w: 1.0                  # W: robust gain of W·tanh(s/ϕ)  [N·m]
  phi: 0.4                # ϕ: boundary layer  [rad/s]; 0 gives sign(s)
  gamma: 50.0             # Γ: adaptation rate of θ̇_i = Γ ξ(x_i) s_i
  theta_max: 5.0          # projection radius ‖θ_i‖ ≤ θ_max  [N·m]
  sets: 5                 # Gaussian fuzzy sets per input (sets² rules per joint)
  q_range: 1.5707963267948966   # membership centres span [-q_range, q_range]  [rad]
  qd_range: 3.0           # ... and [-qd_range, qd_range]  [rad/s]
computed_torque:          # ComputedTorqueController on the nominal model
  kp: 3600.0              # Λ²  [1/s²]: a double pole at -Λ, the adaptive controller's bandwidth
  kd: 120.0               # 2Λ  [1/s]
pd:                       # PDController with gravity compensation
  kp: 120.0               # K_D·Λ  [N·m/rad]: the adaptive controller's linear feedback K_D·s ...
  kd: 2.0                 # K_D  [N·m·s/rad]  ... without its model, fuzzy and robust terms
  gravity_compensation: true
