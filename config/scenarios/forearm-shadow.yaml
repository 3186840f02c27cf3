# A ball that comes at the upper arm from behind the arm as the front sensor sees it: it moves
# along the front sensor's line of sight through the forearm (config/proxguard.yaml's sensor at
# (1.6, 0, 0.9) looks along the forearm), so the forearm and the elbow hide it from that sensor
# all the way, and without avoidance it hits the upper arm. One sensor never sees it (with
# perception.occlusion: conservative neither: space the arm hides adds nothing); a second
# sensor at the side sees it and the arm escapes (config/proxguard-two-sensors.yaml,
# docs/perception.md, "Several sensors"). Format: lib/include/proxguard/sim/scenario.hpp.
description: ball approaching the upper arm in the forearm's shadow
robot: ../robots/ss-arm-1.yaml
task_constraint: true
# The paper demo's pose: upper arm tilted 0.4 rad forward, forearm horizontal towards the sensor.
initial_joints: [0.0, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0]
duration_s: 14.0
overrides:
  controller.repulsive_gain_m_per_n: 1.0
  controller.max_displacement_m: 0.01
obstacles:
  # Along the ray from (1.6, 0, 0.9) through the forearm's middle (0.27, 0, 0.59), at 0.2 m/s;
  # its last point is 0.089 m from the upper arm's axis (capsule 0.06 + ball 0.04: contact).
  - name: ball
    shape: sphere
    radius_m: 0.04
    path:
      - {t: 0.0, xyz: [-0.60, 0.0, 0.3863]}
      - {t: 1.0, xyz: [-0.60, 0.0, 0.3863]}
      - {t: 4.0, xyz: [0.00, 0.0, 0.5264]}
      - {t: 6.0, xyz: [0.00, 0.0, 0.5264]}
      - {t: 9.0, xyz: [-0.60, 0.0, 0.3863]}
