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
/// root.home: num_joints angles within the limits (required key).
void read_home(const yaml::Node& root, RobotModel& m);
/// root.cylinders (required key; 1..kMaxCylinders entries).
void read_cylinders(const yaml::Node& root, RobotModel& m);
/// root.preparatory (optional).
void read_preparatory(const yaml::Node& root, RobotModel& m);
/// Cylinder lengths at home (those not given as length_m) and the soft-axis check.
void derive_at_home(const yaml::Node& root, RobotModel& m);

}  // namespace proxguard::detail
