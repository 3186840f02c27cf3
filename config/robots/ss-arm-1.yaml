# SS-Arm I (Section 3 of the paper): a 7-DoF arm with three variable-stiffness shoulder
# joints (VSJ), an elbow and a three-joint wrist, holding a glass.
#
# ASSUMPTIONS: the paper gives no dimensions, DH table, limits or link geometry. Every number
# below except the two cylinder radii (150 mm and 250 mm, Section 2.2) is a plausible choice of
# ours for an anthropomorphic arm of that class: base column 0.30 m, upper arm 0.32 m,
# forearm 0.30 m, wrist-to-flange 0.10 m, limits like those of comparable 7-DoF arms. The link
# inertias (used only by the simulator's contact-hardness estimate) are assumed too: 14.8 kg in
# all, each link a uniform solid cylinder filling its capsule (a ball for the joint housings);
# the VSJ stiffness is an assumed soft setting (100 N m/rad).
#
# Format (read by proxguard::load_robot; unknown keys are errors; angles in radians, written as
# numbers or as pi, -pi/2, 3*pi/4):
#   name, convention (standard | modified DH)
#   base:   {xyz, rpy}  robot base in the base frame (optional, default identity)
#   joints: list of {name, dh: {a_m, alpha_rad, d_m, theta_offset_rad}, limits: {...},
#           inertia (optional, every joint or none): {mass_kg, com_m, inertia_kg_m2: [ixx, iyy,
#           izz, ixy, ixz, iyz]} of the link the joint moves, in its frame, about the centre of mass}
#           standard DH: T_i = Rz(q_i + theta_offset) Tz(d) Tx(a) Rx(alpha)
#   home:   joint angles of the home pose (also defines the cylinder lengths, Section 2.2)
#   flange: {xyz, rpy} from the last link frame; tool: {xyz, rpy} from the flange
#   capsules:  the true link geometry (renderer, collisions): segment from/to in the frame of
#              `link` (0 = base, i = link moved by joint i) and a radius
#   cylinders: the approximation of Section 2.2 (see below)
#   preparatory: the preparatory term of Section 3 (eqs. 4-5)
name: ss-arm-1
convention: standard

joints:
  # Shoulder: three VSJs. Joint 1 about the vertical, joint 2 shoulder pitch, joint 3 upper-arm roll.
  - name: shoulder_yaw
    dh: {a_m: 0.0, alpha_rad: -pi/2, d_m: 0.30, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.9671, position_max_rad: 2.9671, velocity_max_rad_s: 1.5, acceleration_max_rad_s2: 5.0}
    inertia: {mass_kg: 4.0, com_m: [0, 0.15, 0], inertia_kg_m2: [0.0349, 0.0098, 0.0349, 0, 0, 0]}   # column 0.30 m, r 0.07
  - name: shoulder_pitch   # the VSJ used by the preparatory term (eq. 5)
    dh: {a_m: 0.0, alpha_rad: pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.0944, position_max_rad: 2.0944, velocity_max_rad_s: 1.5, acceleration_max_rad_s2: 5.0}
    inertia: {mass_kg: 2.5, com_m: [0, 0, 0], inertia_kg_m2: [0.0064, 0.0064, 0.0064, 0, 0, 0]}      # VSJ housing, ball r 0.08
  - name: upper_arm_roll
    dh: {a_m: 0.0, alpha_rad: pi/2, d_m: 0.32, theta_offset_rad: 0.0}   # upper arm 0.32 m (assumed)
    limits: {position_min_rad: -2.9671, position_max_rad: 2.9671, velocity_max_rad_s: 1.5, acceleration_max_rad_s2: 5.0}
    inertia: {mass_kg: 3.0, com_m: [0, -0.16, 0], inertia_kg_m2: [0.0283, 0.0054, 0.0283, 0, 0, 0]}  # tube 0.32 m, r 0.06
  # Elbow.
  - name: elbow
    dh: {a_m: 0.0, alpha_rad: -pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.0944, position_max_rad: 2.0944, velocity_max_rad_s: 1.5, acceleration_max_rad_s2: 5.0}
    inertia: {mass_kg: 1.5, com_m: [0, 0, 0], inertia_kg_m2: [0.00294, 0.00294, 0.00294, 0, 0, 0]}  # housing, ball r 0.07
  # Wrist: forearm roll, wrist pitch, flange roll.
  - name: forearm_roll
    dh: {a_m: 0.0, alpha_rad: -pi/2, d_m: 0.30, theta_offset_rad: 0.0}   # forearm 0.30 m (assumed)
    limits: {position_min_rad: -2.9671, position_max_rad: 2.9671, velocity_max_rad_s: 2.0, acceleration_max_rad_s2: 8.0}
    inertia: {mass_kg: 2.0, com_m: [0, 0.15, 0], inertia_kg_m2: [0.01625, 0.0025, 0.01625, 0, 0, 0]} # tube 0.30 m, r 0.05
  - name: wrist_pitch
    dh: {a_m: 0.0, alpha_rad: pi/2, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -2.0944, position_max_rad: 2.0944, velocity_max_rad_s: 2.0, acceleration_max_rad_s2: 8.0}
    inertia: {mass_kg: 0.8, com_m: [0, 0, 0], inertia_kg_m2: [0.0008, 0.0008, 0.0008, 0, 0, 0]}     # ball r 0.05
  - name: flange_roll
    dh: {a_m: 0.0, alpha_rad: 0.0, d_m: 0.10, theta_offset_rad: 0.0}     # wrist to flange 0.10 m (assumed)
    limits: {position_min_rad: -3.0543, position_max_rad: 3.0543, velocity_max_rad_s: 2.0, acceleration_max_rad_s2: 8.0}
    inertia: {mass_kg: 1.0, com_m: [0, 0, 0], inertia_kg_m2: [0.00384, 0.00384, 0.00101, 0, 0, 0]}  # flange, gripper, glass

# Home: upper arm tilted 0.4 rad forward, elbow bent 1.6 rad, wrist pitched so the flange z axis
# points horizontally forward; the glass (tool z) is then upright. Far from the joint limits and
# not singular (q2, q4, q6 away from 0; the test checks the Jacobian's smallest singular value).
home: [0.0, 0.4, 0.0, -1.6, 0.0, -0.4292, 0.0]

flange: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
# Glass frame: 0.10 m in front of the flange (between the fingers), z axis = glass axis, which is
# -x of the flange (rotation of -pi/2 about the flange y axis).
tool: {xyz: [0, 0, 0.10], rpy: [0, -pi/2, 0]}

# True link geometry (assumed radii). Standard DH: link i spans from the origin of frame i-1,
# which lies at -(a, d sin(alpha), d cos(alpha)) in frame i, to the origin of frame i.
capsules:
  - {link: 1, from: [0, 0.30, 0], to: [0, 0, 0], radius_m: 0.070}      # base column
  - {link: 2, from: [0, 0, 0], to: [0, 0, 0], radius_m: 0.080}         # shoulder VSJ housing
  - {link: 3, from: [0, -0.32, 0], to: [0, 0, 0], radius_m: 0.060}     # upper arm
  - {link: 4, from: [0, 0, 0], to: [0, 0, 0], radius_m: 0.070}         # elbow housing
  - {link: 5, from: [0, 0.30, 0], to: [0, 0, 0], radius_m: 0.050}      # forearm
  - {link: 6, from: [0, 0, 0], to: [0, 0, 0], radius_m: 0.050}         # wrist
  - {link: 7, from: [0, 0, -0.10], to: [0, 0, 0.10], radius_m: 0.045}  # wrist-to-flange and gripper
  - {link: 7, from: [0.05, 0, 0.10], to: [-0.07, 0, 0.10], radius_m: 0.035}  # the glass (0.12 m tall)

# Cylinder approximation (Section 2.2, Figure 3). The cylinder frame is the frame of
# attached_link times offset; its z axis is the cylinder axis and z = 0 the axis start. In this
# DH table frame 2 sits at the shoulder with z along the upper arm, frame 4 at the elbow with z
# along the forearm, so no offset is needed. length_m (optional) overrides the length computed at
# home as the sum of the covered link lengths (here 0.32 m and 0.40 m). repulsive_joints are the
# 1-based joints whose pseudo-inverse moves the cylinder in eq. 3 (q1 = (t1, t2), q2 = (t3, t4)).
# With the assumed capsules, minimal_cylinder_radius() gives 0.080 m and 0.247 m over the joint
# ranges, inside the paper's 0.150 m and 0.250 m (robot_test checks this for every robot).
cylinders:
  - name: upper_arm
    attached_link: 2
    covered_links: [2, 3]
    radius_m: 0.150
    repulsive_joints: [1, 2]
  - name: lower_arm
    attached_link: 4
    covered_links: [4, 7]
    radius_m: 0.250
    repulsive_joints: [3, 4]

# Preparatory term (Section 3, eqs. 4-5): the VSJ at joint 2 (1-based); V_obs' is projected on
# the x-y plane of vsj_cylinder's frame; soft_axis = V_soft in that frame, perpendicular to the
# VSJ axis (joint 2's axis is the y axis of frame 2, so V_soft = x).
# vsj_stiffness_nm_per_rad (optional): the VSJ's spring, for the contact-compliance estimate.
preparatory:
  vsj_joint: 2
  vsj_cylinder: upper_arm
  soft_axis: [1, 0, 0]
  vsj_stiffness_nm_per_rad: 100
