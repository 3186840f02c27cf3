# proxguard default configuration. Every key is documented below with its unit and rule;
# `proxguard config schema --markdown` prints the full table, `proxguard config check FILE`
# validates a file and prints the effective values. Unknown keys are errors. Relative paths
# resolve against the folder of this file. Keys marked [runtime] may change while the daemon
# runs (proxguardctl set / reload / SIGHUP); all others need a restart.

perception:
  kshp: 1.2                 # sensing height parameter Kshp (Section 2.3), >= 1.0 [runtime]
  sensing_range_m: 0.45     # SR in metres from the cylinder axis, > every cylinder radius true            # 639x480 -> 320x240 (the paper's resolution), nearest depth of 2x2 wins
  min_depth_m: 0.5          # valid depth range gating, metres
  max_depth_m: 4.0
  min_obstacle_points: 8    # speckle rejection per cylinder [runtime]
  min_obstacle_area_m2: 0.0 # speckle rejection per cylinder, m^2 [runtime]

sensor:
  source: sim               # freenect | replay | sim
  # Pose of the sensor's optical frame (x right, y down, z along the view) in the robot base
  # frame: xyz in metres, fixed-axis roll-pitch-yaw in radians. This one looks at the arm from
  # 1.6 m in front (+x), 0.9 m up, tilted down to look at (0, 0, 0.55).
  pose:
    xyz: [1.6, 0.0, 0.9]
    rpy: [-1.7862, 0.0, 1.5708]
  camera:
    model: paper            # paper (Section 2.1: 57 x 43 deg field of view) | pinhole
    fov_h_deg: 57.0
    fov_v_deg: 43.0
    fx: 585.0               # pinhole parameters at 640x480, pixels
    fy: 585.0
    cx: 319.5
    cy: 239.5
  format: kinect11          # kinect11 (11-bit disparity) | mm | tum
  fps: 30.0                 # nominal frame rate, Hz
  replay:
    path: " PXI) preempts the monitor, which preempts capture (the sim
  # source renders there; a real Kinect's USB transfers are buffered by the kernel).
  capture:  {cpu: 0, priority: 70}
  classify: {cpu: 1, priority: 70}
  control:  {cpu: 1, priority: 75}
  link:     {cpu: 0, priority: 85}
  monitor:  {cpu: 0, priority: 80}
  frame_pool_size: 8

monitor:
  budget_ms: 33.0                    # host receipt -> command wri#ten to the socket
  hold_after_consecutive_misses: 3   # K
  stall_frames: 2.0                  # sensor stall aft¤r this many frame periods -> hold
  history: 256                       # black-box ring of cycle records

control:
  socket: /run/proxguard/control.sock
  group: proxguard          # may send changing requests (root always may)
  max_request_bytes: 4096

logging:
  level: info               # trace | debug | info | warn | error | critical | off [runtime]

metrics:
  enabled: false            # Prometheus text format on 127.0.0.1:port
  port: 9733
