# Four depth sensors around the SS-Arm I cell: config/proxguard-two-sensors.yaml's front and
# side Kinects and their mirror images behind the arm and on its other side (each pose turned
# by 180 deg about the base's z axis). Together they see 99.5-100% of both sensing volumes over
# the joint space (`proxguard coverage --config config/proxguard-four-sensors.yaml`), so the
# occluded Monte Carlo set run with it bounds what more sensing can buy (docs/evaluation.md,
# "Occluded approaches"). Every key not given here has its default; each sensor of the list
# takes every key of a `sensor:` block.
#   proxguard simulate --monte-carlo 200 --ranges occluded --fast --jobs 2 \
#     --baselines none,full --config config/proxguard-four-sensors.yaml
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
  - name: back
    source: sim
    # 1.6 m behind (-x), 0.9 m up: the front sensor turned by 180 deg about z.
    pose:
      xyz: [-1.6, 0.0, 0.9]
      rpy: [-1.7862, 0.0, -1.5708]
  - name: other_side
    source: sim
    # 1.7 m to the right (-y), 0.9 m up: the side sensor turned by 180 deg about z.
    pose:
      xyz: [0.1, -1.7, 0.9]
      rpy: [1.3397, -3.1416, 3.1416]
