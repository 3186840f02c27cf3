// Serial-chain robot description (DH, standard or modified), forward kinematics and geometric
// Jacobians. Loading is not real-time safe (throws ConfigError); kinematics functions are
// real-time safe (no allocation, no exceptions) once the model is loaded.
#pragma once

#include <array>
#include <filesystem>
#include <string>

#include "proxguard/types.hpp"

namespace proxguard {

enum class DhConvention { kStandard, kModified };

/// One row of the DH table. Lengths in metres, angles in radians.
/// Standard (Denavit-Hartenberg): T_i = Rz(theta) Tz(d) Tx(a) Rx(alpha).
/// Modified (Craig):              T_i = Rx(alpha) Tx(a) Rz(theta) Tz(d).
/// theta = q_i + theta_offset_rad (revolute joints only).
struct DhRow {
  double a_m = 0.0;
  double alpha_rad = 0.0;
  double d_m = 0.0;
  double theta_offset_rad = 0.0;
};

struct JointLimits {
  double position_min_rad = 0.0;
  double position_max_rad = 0.0;
  double velocity_max_rad_s = 0.0;
  double acceleration_max_rad_s2 = 0.0;
};

/// A cylinder of the approximation (Section 2.2). The cylinder frame is the frame of
/// `attached_link` (1-based link index = the link moved by joint `attached_link`), offset by
/// `offset`; its z axis is the cylinder axis, z = 0 the axis start.
struct CylinderSpec {
  std::string name;
  int attached_link = 1;       ///< 1-based link index
  int first_covered_link = 1;  ///< run of covered links, 1-based, inclusive
  int last_covered_link = 1;
  double radius_m = 0.1;
  double length_m = 0.0;                            ///< computed at home pose unless overridden
  Iso3 offset = Iso3::Identity();                   ///< from the attached link frame to the cylinder frame
  std::array<bool, kMaxJoints> repulsive_joints{};  ///< joint subset used by eq. 3
};

struct RobotModel {
  std::string name;
  std::filesystem::path source;  ///< file it was loaded from (for messages)
  DhConvention convention = DhConvention::kStandard;
  int num_joints = 0;
  std::array<DhRow, kMaxJoints> dh{};
  std::array<JointLimits, kMaxJoints> limits{};
  Iso3 base = Iso3::Identity();    ///< robot base in the world/base frame
  Iso3 flange = Iso3::Identity();  ///< from the last link frame to the flange
  Iso3 tool = Iso3::Identity();    ///< from the flange to the tool (glass) frame
  JointVec home;
  int num_cylinders = 0;
  std::array<CylinderSpec, kMaxCylinders> cylinders{};
  int vsj_joint = -1;     ///< 0-based index of the variable-stiffness joint used by eq. 5, -1 none
  int vsj_cylinder = -1;  ///< cylinder whose frame defines V_obs' (eq. 4)
  Vec3 vsj_soft_axis = Vec3::UnitX();  ///< V_soft in that cylinder's frame (perpendicular to the VSJ axis)
};

/// Link frames in the base frame: frames[0] = base, frames[i] = frame of link i (moved by joint i).
struct LinkFrames {
  std::array<Iso3, kMaxJoints + 1> frames{};
  Iso3 flange = Iso3::Identity();
  Iso3 tool = Iso3::Identity();
  int num_joints = 0;
};

}  // namespace proxguard
