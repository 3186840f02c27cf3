# proxguard configuration for the KUKA LBR iiwa 14 R820 read from its URDF (robot section); every
# other value is the one of proxguard.yaml (see there for the keys). `proxguard config check
# config/proxguard-iiwa.yaml` validates it.

perception:
  kshp: 1.2                 # sensing height parameter Kshp (Section 2.3), 1.0..3.0 [runtime]
  sensing_range_m: 0.45     # SR in metres from the cylinder axis, > every cylinder radius [runtime]
  classification: union     # union (any cylinder) | paper (Table 1 stage by stage)
  decimate: true            # 640x480 -> 320x240 (the paper's resolution), nearest depth of 2x2 wins
  min_depth_m: 0.5          # valid depth range gating, metres
  max_depth_m: 4.0
  min_obstacle_points: 8    # speckle rejection per cylinder, 0..50 points [runtime]
  min_obstacle_area_m2: 0.0 # speckle rejection per cylinder, 0..0.01 m^2 [runtime]

sensor:
  # freenect | replay | sim. `--set sensor.source=sim` runs the simulated scene below with this
  # file's robot (scenarios/iiwa-approach.yaml names none).
  source: freenect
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
    path: ""                # fakenect dump folder (INDEX.txt) or folder of 16-bit PNGs
    rate: 1.0               # 1 = recorded timing, 0 = as fast as possible
    loop: false
  sim:
    scenario: scenarios/iiwa-approach.yaml
    loop: true
    noise_m: 0.0            # extra Gaussian depth noise, metres
    rate: 1.0               # 1 = real time at sensor.fps, 0 = as fast as possible
  freenect:
    device: 0               # Kinect index

robot:
  # The KUKA iiwa from its URDF (with collision meshes) in the shared data folder, relative to
  # this file: a checkout next to that folder (as PROXGUARD_DATA's default, ../shared/data).
  # Elsewhere: --set robot.description=$PROXGUARD_DATA/robots/kuka-iiwa/model.urdf
  description: ../../shared/data/robots/kuka-iiwa/model.urdf
  overlay: robots/iiwa14.overlay.yaml   # home, velocities, accelerations, flange, tool, VSJ
  base_link: lbr_iiwa_link_0
  tip_link: lbr_iiwa_link_7
  package_paths: []         # empty: the URDF's folder and its parent
  home: []                  # joint angles in radians; empty = the overlay's home

controller:
  # dx_i = gain * f_i (eq. 3); f_i sums the sigmoid law (f_max = 1 per m^2 of obstacle surface)
  # over the obstacle's pixels, so 1.0 m/N moves a cylinder ~1 cm per cycle for a hand-sized
  # obstacle at half the sensing range. [runtime]
  repulsive_gain_m_per_n: 1.0
  max_displacement_m: 0.01       # |dx_i| clamp per 33 ms cycle [runtime]
  # f_i is scaled up as if the obstacle points covered at least this area (0.01 m^2: a 10 x 10 cm
  # patch), so a small or partly visible obstacle is escaped from like a larger one; 0 = off.
  repulsive_min_area_m2: 0.01    # [runtime]
  dls_damping_max: 0.05          # damped least squares lambda at a singularity
  dls_sigma_threshold: 0.05      # damping starts below this smallest singular value
  preparatory_gain: 0.3          # fraction of theta (eq. 4) applied per cycle [runtime]
  preparatory_rate_max_rad_s: 0.5  # [runtime]
  preparatory_joints: cylinder   # cylinder (joints moving the cylinder) | vsj (eq. 5 literally) [runtime]
  preparatory_min_sensitivity: 0.05  # rad/rad [runtime]
  interpolation_safe_limits: true    # keep the PXI's Hermite interpolation within the limits
  task_constraint: true          # hold the glass upright (eqs. 6-8)
  constraint_epsilon: 1.0e-6
  constraint_max_iterations: 10
  attraction_gain: 0.15          # normal mode: fraction of the error to home per cycle [runtime]
  cap_enter_frames: 2            # hysteresis, frames [runtime]
  cap_leave_frames: 10           # [runtime]
  # An obstacle last seen within this distance of a cylinder surface that disappears (inside the
  # cylinder, where it is labelled manipulator, or occluded) is assumed still there: cap mode
  # goes on with its last summary for up to obstacle_memory_frames frames. [runtime]
  obstacle_memory_distance_m: 0.10
  obstacle_memory_frames: 30     # frames; 0 disables [runtime]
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
  # Fits a 2-core machine: the whole hot path (sensor capture, classification, control and the
  # PXI link) runs on CPU 1, so no hand-over between them waits for the other CPU to wake; the
  # deadline monitor runs alone on CPU 0. Each consumer runs above its producer (classify over
  # capture, control over classify, link over control), so a hand-over preempts the thread that
  # made it. Measured (docs/performance.md, "Thread placement"): receipt -> sent p50 119 us and
  # p99 167-199 us with every thread on CPU 1, against 215-223 / 351-383 us with capture on CPU 0.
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
  min_sensors: 0                     # sensors that must deliver for the arm to move (0 = all)
  history: 256                       # black-box ring of cycle records
  max_tracking_error_rad: 0.25       # |commanded - measured| of any joint, 2 cycles in a row -> hold
  max_state_age_ms: 50.0             # newest joint state older than this -> hold (state-stale)

control:
  socket: /run/proxguard/control.sock
  # `proxguardctl set --persist` writes here (relative: next to this file), never into this
  # file; read after this file (and the sim scenario) at start and on reload.
  overrides_file: overrides.yaml
  group: proxguard          # may send changing requests (root always may)
  max_request_bytes: 4096
  max_clients: 64           # one more closes the client idle the longest
  idle_timeout_s: 5.0       # a client without a complete request for this long is closed

logging:
  level: info               # trace | debug | info | warn | error | critical | off [runtime]

metrics:
  enabled: false            # Prometheus text format on 127.0.0.1:port
  port: 9733
  required: false           # true: a port already in use fails the start (false: warn, no metrics)
  max_connections: 16       # open at once; more wait in the kernel's listen queue
  idle_timeout_s: 5.0       # request not sent / answer not read within this -> closed
