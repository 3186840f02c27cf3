# Two depth sensors on the SS-Arm I cell: config/proxguard.yaml's Kinect in front of the arm
# and a second one at the side. Every key not given here has its default (`proxguard config
# check` prints them all); each sensor of the list takes every key of a `sensor:` block.
# proxguard simulate and proxguardd render (sim), classify and fuse both (docs/perception.md,
# "Several sensors"); proxguardd runs one capture thread per sensor and holds when either
# stalls (monitor.min_sensors: 0, every sensor).
#   proxguard simulate --config config/proxguard-two-sensors.yaml \
#     --scenario config/scenarios/forearm-shadow.yaml
#   proxguardd --config config/proxguard-two-sensors.yaml
robot:
  description: robots/ss-arm-1.yaml
sensors:
  - name: front
    source: sim
    # 1.6 m in front (+x), 0.9 m up, looking at (0, 0, 0.55): along the forearm at the paper
    # demo's pose.
    pose:
      xyz: [1.6, 0.0, 0.9]
      rpy: [-1.7862, 0.0, 1.5708]
    sim:
      scenario: scenarios/paper-demo.yaml
  - name: side
    source: sim
    # 1.7 m to the left (+y), 0.9 m up, looking at (0.1, 0, 0.5): across the arm.
    pose:
      xyz: [0.1, 1.7, 0.9]
      rpy: [1.3397, -3.1416, 0.0]
