# Physical parameters of the M2rBot unit module (docs/assemblies.md). SI units, radians.
# Every key is optional (the defaults are these values); unknown keys are errors.
d: 0.05                 # shaft centre to connector face [m]; lattice spacing is 2d
ua:                     # outer block: carries passive connectors C2, C3, C4
  mass: 0.30
  com: [-0.015, 0.0, 0.0]
  box: [0.07, 0.10, 0.10]   # inertia taken from a solid box of these edge lengths
ub:                     # inner block: carries the active connector C1
  mass: 0.20
  com: [0.02, 0.0, 0.0]
  box: [0.06, 0.08, 0.08]
q_limit: 1.5707963267948966   # joint range is [-q_limit, q_limit]
torque_limit: 10.0      # [N·m]
armature: 0.005         # [kg·m²]
damping: 0.05           # [N·m·s/rad]
frictionloss: 0.0       # [N·m]
collision_half: 0.045   # half-size of collision cubes, < d so neighbours do not touch
