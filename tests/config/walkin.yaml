# Test configuration for the real walk-in recording (../shared/data/kinect/openiss-walkin,
# tests/integration/daemon_recording_test.cpp): the arm is placed virtually in the scene.
# The Kinect looks horizontally (along -x of the robot base) from 1.1 m in front of the base
# and 0.6 m above it. In the recording the person walks toward the sensor to 0.96-1.3 m, i.e.
# to the robot base, well inside the sensing range of the arm; the empty room's nearest
# objects (furniture at 1.75-2.0 m from the sensor, 0.3-0.8 m below it) end up 0.65 m or more
# behind the base, outside it; the walls (3.6 m) are 2.5 m behind.
# Everything else is config/proxguard.yaml.

perception:
  kshp: 1.2                 # sensing height parameter Kshp (Section 2.3), >= 1.0 [runtime]
  sensing_range_m: 0.45     # SR in metres from the cylinder axis, > every cylinder radius [runtime]
  classification: union     # union (any cylinder) | paper (Table 1 stage by stage)
  decimate: true            # 640x480 -> 320x240 (the paper's resolution), nearest depth of 2x2 wins
  min_depth_m: 0.5          # valid depth range gating, metres
  max_depth_m: 4.0
  min_obstacle_points: 8    # speckle rejection per cylinder [runtime]
  min_obstacle_area_m2: 0.0 # speckle rejection per cylinder, m^2 [runtime]

sensor:
  source: freenect            # freenect | replay | sim
  # Pose of the sensor's optical frame (x right, y down, z along the view) in the robot base
  # frame: 1.1 m in front (+x), 0.6 m up, looking horizontally at the base (-x).
  pose:
    xyz: [1.1, 0.0, 0.6]
    rpy: [-1.5708, 0.0, 1.5708]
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
    path: ""                # fakenect dump folder (INDEX.txt) or folder of 16-bit PNGs
    rate: 1.0               # 1 = recorded timing, 0 = as fast as possible
    loop: false
  sim:
    scenario: ../../config/scenarios/paper-demo.yaml
    loop: true
    noise_m: 0.0            # extra Gaussian depth noise, metres
    rate: 1.0               # 1 = real time at sensor.fps, 0 = as fast as possible
  freenect:
    device: 0               # Kinect index

robot:
  description: ../../config/robots/ss-arm-1.yaml
  home: []                  # joint angles in radians; empty = the robot file's home

controller:
  repulsive_gain_m_per_n: 0.02   # dx_i = gain * f_i (eq. 3) [runtime]
  max_displacement_m: 0.02       # |dx_i| clamp per 33 ms cycle [runtime]
  dls_damping_max: 0.05          # damped least squares lambda at a singularity
  dls_sigma_threshold: 0.05      # damping starts below this smallest singular value
  preparatory_gain: 0.3          # fraction of theta (eq. 4) applied per cycle [runtime]
  preparatory_rate_max_rad_s: 0.5  # [runtime]
  task_constraint: true          # hold the glass upright (eqs. 6-8)
  constraint_epsilon: 1.0e-6
  constraint_max_iterations: 10
  attraction_gain: 0.15          # normal mode: fraction of the error to home per cycle [runtime]
  cap_enter_frames: 2            # hysteresis, frames [runtime]
  cap_leave_frames: 10           # [runtime]
  position_margin_rad: 0.05
  trajectory: hermite            # hermite (stable) | c2 (the paper's literal scheme, unstable)

link:
  pxi:
    host: 127.0.0.1         # the PXI listens; proxguardd connects only to this peer
    port: 30330
  connect_timeout_s: 1.0
  reconnect_min_s: 0.1      # exponential back-off between these
  reconnect_max_s: 2.0
  heartbeat_period_s: 0.1
  heartbeat_timeout_s: 0.3
  pxi_rate_hz: 1000.0       # proxguard-pxi-sim: interpolation rate
  pxi_state_rate_hz: 100.0  # proxguard-pxi-sim: joint-state stream rate

realtime:
  policy: enforce           # enforce (fatal on failure) | warn (log once, go on)
  lock_memory: true
  # The default placement (config/proxguard.yaml): the hot path on CPU 1, each consumer above
  # its producer; the monitor alone on CPU 0.
  capture:  {cpu: 1, priority: 70}
  classify: {cpu: 1, priority: 72}
  control:  {cpu: 1, priority: 75}
  link:     {cpu: 1, priority: 85}
  monitor:  {cpu: 0, priority: 80}
  frame_pool_size: 8

monitor:
  budget_ms: 33.0                    # host receipt -> command written to the socket
  hold_after_consecutive_misses: 3   # K
  stall_frames: 2.0                  # sensor stall after this many frame periods -> hold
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
