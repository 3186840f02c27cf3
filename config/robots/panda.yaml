# Franka Emika Panda. Kinematics: the modified (Craig) DH table published in Franka's
# documentation ("Robot and interface specifications", frankaemika.github.io/docs):
#   T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q_i) Tz(d_i), flange d = 0.107 m along z7.
# Limits: the same page's joint-space limits (position, velocity, acceleration).
# Link geometry (capsules) and cylinders are our coarse approximation of the Panda's links
# (not from Franka). Format: see ss-arm-1.yaml.
name: panda
convention: modified

joints:
  - name: panda_joint1
    dh: {a_m: 0.0, alpha_rad: 0.0, d_m: 0.333, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.8973, position_max_rad: 2.8973, velocity_max_rad_s: 2.1750, acceleration_max_rad_s2: 15.0}
  - name: panda_joint2
    dh: {a_m: 0.0, alpha_rad: -pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -1.7628, position_max_rad: 1.7628, velocity_max_rad_s: 2.1750, acceleration_max_rad_s2: 7.5}
  - name: panda_joint3
    dh: {a_m: 0.0, alpha_rad: pi/2, d_m: 0.316, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.8973, position_max_rad: 2.8973, velocity_max_rad_s: 2.1750, acceleration_max_rad_s2: 10.0}
  - name: panda_joint4
    dh: {a_m: 0.0825, alpha_rad: pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -3.0718, position_max_rad: -0.0698, velocity_max_rad_s: 2.1750, acceleration_max_rad_s2: 12.5}
  - name: panda_joint5
    dh: {a_m: -0.0825, alpha_rad: -pi/2, d_m: 0.384, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.8973, position_max_rad: 2.8973, velocity_max_rad_s: 2.6100, acceleration_max_rad_s2: 15.0}
  - name: panda_joint6
    dh: {a_m: 0.0, alpha_rad: pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -0.0175, position_max_rad: 3.7525, velocity_max_rad_s: 2.6100, acceleration_max_rad_s2: 20.0}
  - name: panda_joint7
    dh: {a_m: 0.088, alpha_rad: pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.8973, position_max_rad: 2.8973, velocity_max_rad_s: 2.6100, acceleration_max_rad_s2: 20.0}

# Franka's "ready" pose (libfranka examples), well inside the limits and not singular.
home: [0.0, -pi/4, 0.0, -3*pi/4, 0.0, pi/2, pi/4]

flange: {xyz: [0, 0, 0.107], rpy: [0, 0, 0]}
# Franka Hand TCP: 0.1034 m along the flange z, rotated -pi/4 about z (Franka docs).
tool: {xyz: [0, 0, 0.1034], rpy: [0, 0, -pi/4]}

# Coarse link geometry. Modified DH: link i spans from the origin of frame i to the origin of
# frame i+1, which lies at (a, -d sin(alpha), d cos(alpha)) of row i+1 in frame i.
capsules:
  - {link: 0, from: [0, 0, 0], to: [0, 0, 0.14], radius_m: 0.090}       # base
  - {link: 1, from: [0, 0, -0.19], to: [0, 0, 0], radius_m: 0.080}      # link 1 column
  - {link: 2, from: [0, 0, 0], to: [0, -0.316, 0], radius_m: 0.070}     # upper arm
  - {link: 3, from: [0, 0, -0.10], to: [0.0825, 0, 0], radius_m: 0.070} # elbow block
  - {link: 4, from: [0, 0, 0], to: [-0.0825, 0.384, 0], radius_m: 0.065}  # forearm
  - {link: 5, from: [0, 0, 0], to: [0, 0, 0], radius_m: 0.060}          # wrist
  - {link: 6, from: [0, 0, 0], to: [0.088, 0, 0], radius_m: 0.060}      # wrist offset
  - {link: 7, from: [0, 0, 0], to: [0, 0, 0.20], radius_m: 0.055}       # flange and hand
  # Hand housing across the finger direction (tool y = flange (1, 1, 0) / sqrt 2), assumed
  # 0.21 m wide and 0.07 m thick, 0.04 m above the flange.
  - {link: 7, from: [-0.0495, -0.0495, 0.147], to: [0.0495, 0.0495, 0.147], radius_m: 0.035}
  # The glass (assumed 0.12 m tall, 0.07 m across) between the fingertips at the tool frame,
  # along its z axis: a tool body on the last link (renderer and self-filter).
  - {link: 7, from: [0, 0, 0.1504], to: [0, 0, 0.2704], radius_m: 0.035}  # the glass

# Frame 2's z is the joint-2 axis (horizontal); the upper arm runs along -y2, so the cylinder
# frame is frame 2 rotated by +pi/2 about x. Frame 4's forearm runs along +y4 (and 0.0825 m
# aside), so the lower cylinder is frame 4 rotated by -pi/2 about x and shifted half the offset.
cylinders:
  - name: upper_arm
    attached_link: 2
    covered_links: [2, 3]
    radius_m: 0.155   # Section 2.2 rule: minimal radius over the joint ranges (computed 0.153 m)
    offset: {xyz: [0, 0, 0], rpy: [pi/2, 0, 0]}
    repulsive_joints: [1, 2]
  - name: lower_arm
    attached_link: 4
    covered_links: [4, 7]
    radius_m: 0.360   # computed minimal radius 0.359 m (the wrist offset, hand and glass swing wide)
    offset: {xyz: [-0.04125, 0, 0], rpy: [-pi/2, 0, 0]}
    repulsive_joints: [3, 4]

# The Panda has no variable-stiffness joint; joint 2 is used so that eqs. 4-5 run unchanged.
# Joint 2's axis is the y axis of the upper_arm frame, so V_soft = x.
preparatory:
  vsj_joint: 2
  vsj_cylinder: upper_arm
  soft_axis: [1, 0, 0]
