# A hand that comes at the still forearm from behind a panel: the panel (0.04 m thick, 0.7 x 0.3 m,
# a clipboard or a tray) stands between the Kinect and the arm, more than SR from every cylinder
# axis, and hides the hand's whole path. docs/perception.md, "Occlusion".
description: a hand behind a panel comes at the still forearm; the sensor never sees it
robot: ../robots/ss-arm-1.yaml
task_constraint: true
initial_joints: [0.0, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0]
duration_s: 6.0
overrides:
  controller.repulsive_gain_m_per_n: 1.0
  controller.max_displacement_m: 0.01
obstacles:
  - name: panel
    shape: box
    half_extents_m: [0.02, 0.35, 0.15]
    path:
      - {t: 0.0, xyz: [0.84, 0.2, 0.68]}
  - name: hand
    shape: sphere
    radius_m: 0.07
    path:
      - {t: 0.0, xyz: [0.35, 0.9, 0.50]}
      - {t: 1.0, xyz: [0.35, 0.9, 0.50]}
      - {t: 3.5, xyz: [0.35, 0.0, 0.50]}
      - {t: 6.0, xyz: [0.35, 0.0, 0.50]}
