# The KUKA LBR iiwa 14, loaded from its URDF (config/proxguard-iiwa.yaml), holds a glass upright
# while a ball comes at its forearm from the side, dwells where the forearm was and leaves:
# the scene of paper-demo.yaml for the iiwa. Without avoidance the ball hits the forearm; with it
# the arm escapes, turns the VSJ (joint 2, config/robots/iiwa14.overlay.yaml) towards the ball,
# keeps the glass upright and returns to its initial pose. No `robot` key: the scene runs the
# config's robot.
# Format: lib/include/proxguard/sim/scenario.hpp.
description: iiwa 14 from its URDF, ball at the forearm
task_constraint: true
# Shoulder 0.4 rad forward, elbow -1.3 rad, wrist -1.7 rad: the forearm about horizontal at
# z = 0.72 m, the flange's z axis (the glass) vertical (q2 - q4 + q6 = 0 in this plane).
initial_joints: [0.0, 0.4, 0.0, -1.3, 0.0, -1.7, 0.0]
duration_s: 10.0
obstacles:
  - name: ball
    shape: sphere
    radius_m: 0.07
    path:
      - {t: 0.0, xyz: [0.40, 0.9, 0.72]}
      - {t: 1.0, xyz: [0.40, 0.9, 0.72]}
      - {t: 3.5, xyz: [0.40, 0.0, 0.72]}
      - {t: 5.0, xyz: [0.40, 0.0, 0.72]}
      - {t: 6.5, xyz: [0.40, 0.9, 0.72]}
