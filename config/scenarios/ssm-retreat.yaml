# A protective stop the arm retreats from: the hand of ssm-approach.yaml (a 0.07 m ball at
# 1.6 m/s towards the SS-Arm's forearm, 2 s beside it, then away), seen only within the default
# sensing range, so it is first seen inside the protective separation distance of the arm at
# rest and the supervisor stops the arm at once. Cap mode's escape moves the forearm away from
# the hand: with ssm.retreat (the default) the latched stop lets those commands go
# (ssm.retreat_cycles, log "ssm: protective stop: the command retreats"), and the arm is back
# home once the hand has left; with ssm.retreat false it stays stopped beside the hand
# (tests/integration/daemon_integration_test.cpp, Daemon.LatchedStopLetsTheEscapeRetreat).
description: a hand at 1.6 m/s first seen inside the protective separation distance; the arm retreats from the stop
robot: ../robots/ss-arm-1.yaml
task_constraint: true
initial_joints: [0.0, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0]
duration_s: 8.0
overrides:
  # The lower arm's cylinder (radius 0.25 m) sees obstacles within 0.45 - 0.25 = 0.20 m of its
  # surface, less than the about 0.22 m the arm at rest needs at 2.0 m/s (ssm-approach.yaml
  # widens the range to 0.9 m so that the arm is slowed first).
  perception.sensing_range_m: 0.45
  ssm.human_speed: standard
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
