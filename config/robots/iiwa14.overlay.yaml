# Overlay of the KUKA LBR iiwa 14 R820 URDF (robot.overlay; the URDF is Bullet's
# kuka_iiwa/model.urdf, shipped in the shared data folder as robots/kuka-iiwa/model.urdf): what
# the URDF does not carry, with the numbers of iiwa14.yaml. Its chain is iiwa14.yaml's DH chain
# (same joint directions and zeros; tests/unit/model/urdf_test.cpp), so home and limits carry over.
# Format: docs/robots-render-calibration.md, "URDF".

# The URDF writes 10 rad/s for every joint; KUKA's data sheet (A1..A7: 85, 85, 100, 75, 130,
# 135, 135 deg/s).
velocity_max: [1.4835, 1.4835, 1.7453, 1.3090, 2.2689, 2.3562, 2.3562]
# KUKA publishes no joint accelerations: our assumption, as in iiwa14.yaml.
acceleration_max: [5.0, 5.0, 5.0, 5.0, 10.0, 10.0, 10.0]

# Elbow bent, wrist pitched: inside the limits and away from the singular q2 = q4 = q6 = 0.
home: [0.0, 0.5, 0.0, -1.4, 0.0, 0.8, 0.0]

# The DH flange (d7 = 0.126 m) lies 0.045 m beyond lbr_iiwa_link_7 (0.081 m above joint 6).
flange: {xyz: [0, 0, 0.045], rpy: [0, 0, 0]}
tool: {xyz: [0, 0, 0.10], rpy: [0, 0, 0]}

# Cylinders are derived from the collision meshes (upper_arm on link 2 covering 2..3, lower_arm on
# link 4 covering 4..7). The upper_arm frame is link 2 turned so that z points to the elbow
# (link 2's +y), so A2's axis (z of link 2) is -y of the cylinder frame and V_soft = x.
# No VSJ on the iiwa; joint 2 (A2) is used so that eqs. 4-5 run unchanged, as in iiwa14.yaml.
preparatory:
  vsj_joint: 2
  vsj_cylinder: upper_arm
  soft_axis: [1, 0, 0]
