# Speed and separation monitoring in the paper's cell: a hand (a 0.07 m ball) comes at the
# SS-Arm's forearm at 1.6 m/s, the approach speed ISO 13855 assumes for a person, stops beside
# it for 2 s and leaves at the same speed. Too fast to escape: with eq. (1) applied to every
# motion (ssm.retreat false, below) the supervisor (ssm:) first slows the arm's escape, then stops it (hold, reason ssm) while the hand is closer than the
# protective separation distance, and lets it go once the hand has left
# (tests/integration/daemon_integration_test.cpp, Daemon.FastApproachScalesThenStopsThenResumes).
description: a hand at 1.6 m/s stops beside the forearm, then leaves (speed and separation monitoring)
robot: ../robots/ss-arm-1.yaml
task_constraint: true
initial_joints: [0.0, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0]
duration_s: 8.0
overrides:
  # The lower arm's cylinder (radius 0.25 m) sees obstacles out to sensing_range_m - 0.25 from
  # its surface; the protective separation distance of the arm at rest is about 0.22 m here
  # (2.0 m/s x T_r + C + Z_d + Z_r), so with the default 0.45 m the hand would be first seen
  # inside it and the arm stopped at once, without a chance to slow down first. At 0.9 m the
  # hand is seen 0.65 m from the surface, about 13 frames before it is inside that distance.
  perception.sensing_range_m: 0.9
  ssm.human_speed: standard
  # Eq. (1) for every motion: the escape too is slowed, then stopped (with ssm.retreat, the
  # default, the escape moves the forearm away and goes on: ssm-retreat.yaml).
  ssm.retreat: false
obstacles:
  - name: hand
    shape: sphere
    radius_m: 0.07
    path:
      - {t: 0.0, xyz: [0.35, 1.2, 0.50]}
      - {t: 1.5, xyz: [0.35, 1.2, 0.50]}
      - {t: 2.0, xyz: [0.35, 0.4, 0.50]}
      - {t: 4.0, xyz: [0.35, 0.4, 0.50]}
      - {t: 4.5, xyz: [0.35, 1.2, 0.50]}
