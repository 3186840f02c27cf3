# Test configuration with two sensors (tests/integration/daemon_two_sensors_test.cpp): the real
# walk-in recording through fakenect as `front`, placed as in tests/config/walkin.yaml (1.1 m in
# front of the base, 0.6 m up, looking at it), and the real table recording
# (../shared/data/kinect/openiss-table, 12 frames, looped) through the replay source as `side`,
# 2.6 m to the robot's left looking at the base. The test sets sensors.side.replay.path from
# PROXGUARD_DATA. Everything not named here is the default (docs/configuration.md).

perception:
  kshp: 1.2
  sensing_range_m: 0.45
  decimate: true
  min_obstacle_points: 8

sensors:
  - name: front
    source: freenect
    pose:
      xyz: [1.1, 0.0, 0.6]
      rpy: [-1.5708, 0.0, 1.5708]
    freenect:
      device: 0
  - name: side
    source: replay
    pose:
      xyz: [0.0, 2.6, 0.6]
      rpy: [-1.5708, 0.0, 3.1416]
    replay:
      path: ""
      loop: true

robot:
  description: ../../config/robots/ss-arm-1.yaml

monitor:
  min_sensors: 1            # the arm goes on with the side sensor when the walk-in ends
