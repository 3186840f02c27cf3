# A moving task: the paper's arm carries the upright glass in a yaw sweep about its base (joint 1
# to +1.6 rad at t = 4 s, home at t = 8 s; the nominal pose's cosine blend peaks at 0.63 rad/s,
# about 0.39 m/s at the glass), while a person's hand stands in its path, out of the sensing
# volumes at the start. The base scenario of the task study (docs/evaluation.md, "A moving arm"); the Monte
# Carlo study replaces the obstacle with its drawn one and meets the arm where the task has
# carried it at the obstacle's arrival (monte_carlo.hpp).
description: yaw sweep with the glass upright, a hand in the way
robot: ../robots/ss-arm-1.yaml
task_constraint: true
initial_joints: [0.0, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0]
task:
  - {t: 4.0, joints: [1.6, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0]}
  - {t: 8.0, joints: [0.0, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0]}
duration_s: 14.0
overrides:
  controller.repulsive_gain_m_per_n: 1.0
  controller.max_displacement_m: 0.01
obstacles:
  - name: hand
    shape: sphere
    radius_m: 0.05
    body_region: hand
    path:
      - {t: 0.0, xyz: [0.04, 0.58, 0.59]}
