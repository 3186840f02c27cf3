# KUKA LBR iiwa 14 R820. Kinematics: standard DH with the published link lengths
# d1 = 0.36 m (base to shoulder), d3 = 0.42 m (shoulder to elbow), d5 = 0.40 m (elbow to
# wrist), d7 = 0.126 m (wrist to flange), alternating +-pi/2 twists, all a = 0:
#   T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
# Limits: position and velocity from KUKA's iiwa 14 R820 data sheet (A1..A7: +-170, +-120,
# +-170, +-120, +-170, +-120, +-175 deg; 85, 85, 100, 75, 130, 135, 135 deg/s). KUKA does not
# publish joint accelerations: the 5-10 rad/s^2 below are our assumption.
# Capsules and cylinders are our coarse approximation. Format: see ss-arm-1.yaml.
name: iiwa14
convention: standard

joints:
  - name: A1
    dh: {a_m: 0.0, alpha_rad: -pi/2, d_m: 0.36, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.9671, position_max_rad: 2.9671, velocity_max_rad_s: 1.4835, acceleration_max_rad_s2: 5.0}
  - name: A2
    dh: {a_m: 0.0, alpha_rad: pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.0944, position_max_rad: 2.0944, velocity_max_rad_s: 1.4835, acceleration_max_rad_s2: 5.0}
  - name: A3
    dh: {a_m: 0.0, alpha_rad: pi/2, d_m: 0.42, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.9671, position_max_rad: 2.9671, velocity_max_rad_s: 1.7453, acceleration_max_rad_s2: 5.0}
  - name: A4
    dh: {a_m: 0.0, alpha_rad: -pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.0944, position_max_rad: 2.0944, velocity_max_rad_s: 1.3090, acceleration_max_rad_s2: 5.0}
  - name: A5
    dh: {a_m: 0.0, alpha_rad: -pi/2, d_m: 0.40, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.9671, position_max_rad: 2.9671, velocity_max_rad_s: 2.2689, acceleration_max_rad_s2: 10.0}
  - name: A6
    dh: {a_m: 0.0, alpha_rad: pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.0944, position_max_rad: 2.0944, velocity_max_rad_s: 2.3562, acceleration_max_rad_s2: 10.0}
  - name: A7
    dh: {a_m: 0.0, alpha_rad: 0.0, d_m: 0.126, theta_offset_rad: 0.0}
    limits: {position_min_rad: -3.0543, position_max_rad: 3.0543, velocity_max_rad_s: 2.3562, acceleration_max_rad_s2: 10.0}

# Elbow bent, wrist pitched: inside the limits and away from the singular q2 = q4 = q6 = 0.
home: [0.0, 0.5, 0.0, -1.4, 0.0, 0.8, 0.0]

flange: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
tool: {xyz: [0, 0, 0.10], rpy: [0, 0, 0]}

# Coarse link geometry (standard DH: link i spans from -(a, d sin(alpha), d cos(alpha)) to the
# origin of frame i, both in frame i).
capsules:
  - {link: 0, from: [0, 0, 0], to: [0, 0, 0.16], radius_m: 0.090}     # base
  - {link: 1, from: [0, 0.20, 0], to: [0, 0, 0], radius_m: 0.080}     # A1 housing up to the shoulder
  - {link: 2, from: [0, 0, 0], to: [0, 0, 0.20], radius_m: 0.075}     # A2 housing
  - {link: 3, from: [0, -0.22, 0], to: [0, 0, 0], radius_m: 0.070}    # upper arm to the elbow
  - {link: 4, from: [0, 0, 0], to: [0, 0, 0.18], radius_m: 0.070}     # A4 housing
  - {link: 5, from: [0, 0.22, 0], to: [0, 0, 0], radius_m: 0.065}     # forearm to the wrist
  - {link: 6, from: [0, 0, 0], to: [0, 0, 0.06], radius_m: 0.060}     # wrist
  - {link: 7, from: [0, 0, -0.066], to: [0, 0, 0.10], radius_m: 0.050}  # flange and tool
  # The glass (assumed 0.12 m tall, 0.07 m across) held at the tool frame along its z axis: a
  # tool body on the last link, so the renderer draws it and the self-filter covers it.
  - {link: 7, from: [0, 0, 0.04], to: [0, 0, 0.16], radius_m: 0.035}   # the glass

cylinders:
  - name: upper_arm
    attached_link: 2
    covered_links: [2, 3]
    radius_m: 0.150   # computed minimal radius 0.075 m; 0.15 as on SS-Arm I (margin)
    repulsive_joints: [1, 2]
  - name: lower_arm
    attached_link: 4
    covered_links: [4, 7]
    radius_m: 0.325   # Section 2.2 rule: minimal radius over the joint ranges with the glass (computed 0.321 m)
    repulsive_joints: [3, 4]

# No VSJ on the iiwa; joint 2 (A2) is used so that eqs. 4-5 run unchanged. A2's axis is the
# y axis of the upper_arm frame, so V_soft = x.
preparatory:
  vsj_joint: 2
  vsj_cylinder: upper_arm
  soft_axis: [1, 0, 0]
