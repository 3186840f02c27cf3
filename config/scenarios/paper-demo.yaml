# Section 4.2 of the paper: SS-Arm I holds a glass upright (task constraint) while an obstacle
# approaches the forearm from the side; without avoidance it would hit the arm. The arm avoids
# it and prepares (turns V_soft towards it), and returns to its initial pose when it leaves.
# Format: lib/include/proxguard/sim/scenario.hpp.
description: paper demo (Section 4.2, Figure 11)
robot: ../robots/ss-arm-1.yaml
task_constraint: true
# Upper arm tilted 0.4 rad forward, forearm horizontal, wrist pitched so the glass is upright
# (projected with constraint.hpp). With the forearm horizontal, the forearm cylinder's sensing
# volume does not reach the base column (which no cylinder covers in ss-arm-1.yaml; at the
# file's home pose, with the forearm 24 deg below horizontal, it would see the column as an
# obstacle).
initial_joints: [0.0, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0]
duration_s: 10.0
# Controller tuning for this scene, applied on top of --config like --set. The force law of
# eq. 1 (SigmoidForceLaw{f_max = 1 per m^2 of obstacle surface}) gives ~0.01-0.02 N for this
# ball, so the default gain of 0.02 m/N would move the arm by < 0.5 mm per cycle.
overrides:
  controller.repulsive_gain_m_per_n: 1.0
  controller.max_displacement_m: 0.01
obstacles:
  - name: ball
    shape: sphere
    radius_m: 0.07
    path:
      - {t: 0.0, xyz: [0.35, 0.9, 0.50]}
      - {t: 1.0, xyz: [0.35, 0.9, 0.50]}
      - {t: 3.5, xyz: [0.35, 0.0, 0.50]}
      - {t: 5.0, xyz: [0.35, 0.0, 0.50]}
      - {t: 6.5, xyz: [0.35, 0.9, 0.50]}
