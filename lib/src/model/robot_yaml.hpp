// Internal: the readers of the robot YAML format that URDF overlays share (robot.cpp). Every
// reader throws ConfigError in the yaml_reader format. Not real-time safe.
#pragma once

#include "proxguard/config/yaml_reader.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard::detail {

/// A number > 0 (pi expressions allowed).
double positive(const yaml::Node& n);
/// {xyz: [..], rpy: [..]} (both optional, default zero).
Iso3 read_pose(const yaml::Node& node);
/// The rule a link inertia breaks (mass > 0 and finite; inertia finite, symmetric, positive
/// semi-definite, principal moments satisfying the triangle inequality), "" when it is valid.
std::string check_inertia(const LinkInertia& inertia);
/// {mass_kg, com_m (optional, default 0), inertia_kg_m2: [ixx, iyy, izz, ixy, ixz, iyz]}.
LinkInertia read_inertia(const yaml::Node& node);
/// root.home: num_joints angles within the limits (required key).
void read_home(const yaml::Node& root, RobotModel& m);
/// root.cylinders (required key; 1..kMaxCylinders entries).
void read_cylinders(const yaml::Node& root, RobotModel& m);
/// root.preparatory (optional).
void read_preparatory(const yaml::Node& root, RobotModel& m);
/// Cylinder lengths at home (those not given as length_m) and the soft-axis check.
void derive_at_home(const yaml::Node& root, RobotModel& m);

}  // namespace proxguard::detail
