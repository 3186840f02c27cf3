// Serial-chain robot description (DH, standard or modified, or a general chain of joint origins
// and axes as a URDF gives it), forward kinematics (x_i = F_i(q), eq. 2) and geometric
// Jacobians, and the cylinder approximation of the arm (Section 2.2).
// Real-time safety: loading is not real-time safe (throws ConfigError); the kinematics functions
// are real-time safe (no allocation, no exceptions) once the model is loaded. A RobotModel is a
// plain fixed-size value; the kinematics write into caller-provided LinkFrames / Jacobians.
// Robot file format and cylinder sizing: docs/robots-render-calibration.md, "Robot descriptions".
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>

#include "proxguard/core/types.hpp"

namespace proxguard {

/// How the chain is described: a DH table (standard or modified) or, for kUrdf, one JointSpec
/// per joint (origin transform, axis, type), as a URDF describes it.
enum class DhConvention { kStandard, kModified, kUrdf };

/// Joint kinds. DH chains are all revolute; a URDF chain may mix them. kContinuous moves like
/// kRevolute (it differs only in where its position limits come from).
enum class JointType { kRevolute, kContinuous, kPrismatic };

/// One joint of a general chain (DhConvention::kUrdf):
///   frame_i = frame_{i-1} * origin * motion(q_i),
/// motion = rotation by q_i (rad) about `axis` (revolute, continuous) or translation by q_i (m)
/// along `axis` (prismatic). Fixed joints between two movable joints are folded into `origin`.
/// The joint frame is the frame of the link the joint moves, so the joint axis passes through
/// that link's origin.
struct JointSpec {
  Iso3 origin = Iso3::Identity();  ///< from the parent link frame to the joint frame at q = 0
  Vec3 axis = Vec3::UnitZ();       ///< unit vector in the joint frame
  JointType type = JointType::kRevolute;
};

/// Most named links of a chain (movable and fixed), see RobotModel::links.
inline constexpr int kMaxLinks = 24;

/// A named link of the description: its frame is frames[moving_link] * offset (0 = the base,
/// i = the link moved by joint i). URDF chains list every link of the chain and the links fixed
/// to them; DH robots list none.
struct LinkSpec {
  std::string name;
  int moving_link = 0;
  Iso3 offset = Iso3::Identity();
};

/// One row of the DH table. Lengths in metres, angles in radians.
/// Standard (Denavit-Hartenberg): T_i = Rz(theta) Tz(d) Tx(a) Rx(alpha).
/// Modified (Craig):              T_i = Rx(alpha) Tx(a) Rz(theta) Tz(d).
/// theta = q_i + theta_offset_rad (revolute joints only). Unused for DhConvention::kUrdf.
struct DhRow {
  double a_m = 0.0;
  double alpha_rad = 0.0;
  double d_m = 0.0;
  double theta_offset_rad = 0.0;
};

/// Prismatic joints (URDF chains) keep the same fields in m, m/s and m/s^2.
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
  bool length_from_file = false;  ///< true when length_m was given in the robot file (override)
};

/// Most capsules of the true link geometry (several per link allowed; a URDF gives one per
/// collision element).
inline constexpr int kMaxCapsules = 24;

/// One capsule of the robot's true link geometry (renderer, collision and clearance checks):
/// the set of points within `radius_m` of the segment from `from_m` to `to_m`, both given in
/// the frame of `link` (0 = the robot base, 1..n = link moved by joint i).
struct CapsuleSpec {
  int link = 0;
  Vec3 from_m = Vec3::Zero();
  Vec3 to_m = Vec3::Zero();
  double radius_m = 0.05;
};

/// A capsule in the base frame (segment a-b, radius).
struct Capsule {
  Vec3 a = Vec3::Zero();
  Vec3 b = Vec3::Zero();
  double radius_m = 0.0;
};

/// Rigid-body inertia of one moving link (the link moved by joint i), in that link's frame:
/// mass, centre of mass, and the inertia tensor about the centre of mass (symmetric, positive
/// semi-definite, triangle inequalities). Used by the dynamics (dynamics.hpp) only.
struct LinkInertia {
  double mass_kg = 0.0;
  Vec3 com_m = Vec3::Zero();
  Mat3 inertia_kg_m2 = Mat3::Zero();
};

struct RobotModel {
  std::string name;
  std::filesystem::path source;  ///< file it was loaded from (for messages)
  DhConvention convention = DhConvention::kStandard;
  int num_joints = 0;
  std::array<DhRow, kMaxJoints> dh{};          ///< DH table (kStandard, kModified)
  std::array<JointSpec, kMaxJoints> joints{};  ///< general chain (kUrdf); type is read for every convention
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
  /// Spring stiffness of the VSJ (N m/rad) for the contact-compliance estimate; 0 = not given.
  double vsj_stiffness_nm_per_rad = 0.0;
  /// Link inertias (inertias[i]: the link moved by joint i), when the description gives them
  /// (URDF <inertial>, the YAML `inertia` of every joint); has_inertia false otherwise.
  bool has_inertia = false;
  std::array<LinkInertia, kMaxJoints> inertias{};
  /// Why a URDF robot has no inertias although it states some ("" otherwise): the first
  /// <inertial> that breaks a rule (named with its link and line), or the moving link without
  /// mass. A URDF robot still loads then; only the contact-hardness estimate goes without.
  std::string inertia_note;
  std::array<std::string, kMaxJoints> joint_names{};  ///< for messages and logs
  int num_capsules = 0;
  std::array<CapsuleSpec, kMaxCapsules> capsules{};  ///< true link geometry
  int num_links = 0;
  std::array<LinkSpec, kMaxLinks> links{};  ///< named links (URDF chains; none for DH robots)
};

/// Link frames in the base frame: frames[0] = base, frames[i] = frame of link i (moved by joint i).
struct LinkFrames {
  std::array<Iso3, kMaxJoints + 1> frames{};
  Iso3 flange = Iso3::Identity();
  Iso3 tool = Iso3::Identity();
  int num_joints = 0;
};

}  // namespace proxguard

namespace proxguard {

/// Load and validate a robot description (format: config/robots/ss-arm-1.yaml documents every
/// key). Unknown keys, missing keys, non-finite numbers, joint count outside 1..kMaxJoints,
/// min >= max limits, non-positive velocity/acceleration limits or radii, a home pose outside
/// the limits and link/joint indices out of range throw ConfigError reading
/// `<file>:<line>:<col>: <key>: <rule> (got <value>)`. Angles may be written as numbers or as `pi`, `-pi/2`,
/// `3*pi/4`. Cylinder lengths not given in the file are computed at the home pose
/// (Section 2.2: sum of the covered link lengths, see link_length()). A name ending in `.urdf`
/// is read by load_urdf(file) with default options (proxguard/model/urdf.hpp). Not real-time safe.
RobotModel load_robot(const std::filesystem::path& file);

struct Config;

/// The robot of a loaded configuration: load_robot(config.robot.description) (a URDF with the
/// config's robot.overlay, base_link, tip_link and package_paths; it must give at least one
/// cylinder), then the
/// config's `robot.home` (when non-empty) replaces the file's home; it must have num_joints
/// finite entries within the position limits (ConfigError naming `robot.home` otherwise).
/// Not real-time safe.
RobotModel load_robot(const Config& config);

/// Rotation from fixed-axis roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) and translation.
/// Real-time safe.
Iso3 iso_from_xyz_rpy(const Vec3& xyz_m, const Vec3& rpy_rad);
/// Inverse of the rotation part of iso_from_xyz_rpy (pitch in [-pi/2, pi/2]). Real-time safe.
Vec3 rpy_from_rotation(const Mat3& rotation);

/// Motion of a general joint (kUrdf) for joint value q: rotation by q about `joint.axis`
/// (revolute, continuous) or translation q * axis (prismatic), origin not included. Real-time safe.
Iso3 joint_motion(const JointSpec& joint, double q);

/// Transform of one DH row for joint value q (q + theta_offset is the DH theta).
/// Standard: Rz(theta) Tz(d) Tx(a) Rx(alpha); modified: Rx(alpha) Tx(a) Rz(theta) Tz(d).
/// Real-time safe.
Iso3 dh_transform(DhConvention convention, const DhRow& row, double q_rad);

/// Forward kinematics: out.frames[0] = model.base, out.frames[i] = frame of link i (moved by
/// joint i) in the base frame, out.flange = frames[n] * model.flange, out.tool = flange *
/// model.tool. Precondition: q.size() == model.num_joints (checked by assert only).
/// Real-time safe (no allocation, no exceptions).
void forward_kinematics(const RobotModel& model, const JointVec& q, LinkFrames& out);

/// Axis (unit, base frame) and a point on the axis of joint `joint` (0-based). Standard DH:
/// z and origin of frame i-1 (frames[joint]); modified DH: z and origin of frame i
/// (frames[joint + 1]); kUrdf: the joint's axis rotated into the base frame and the origin of
/// frames[joint + 1]. Real-time safe.
Vec3 joint_axis(const RobotModel& model, const LinkFrames& frames, int joint);
Vec3 joint_origin(const RobotModel& model, const LinkFrames& frames, int joint);

/// Geometric Jacobian (rows vx vy vz wx wy wz, base frame) of a point rigidly attached to
/// `link` (0 = base .. n), given in the base frame. Columns of joints after `link` (0-based
/// column >= link) are zero. Revolute joints: column j = [z_j x (p - o_j); z_j]; prismatic
/// joints: [z_j; 0].
/// Out-of-range `link` yields an all-zero Jacobian. Real-time safe.
void point_jacobian(const RobotModel& model, const LinkFrames& frames, int link, const Vec3& point_base,
                    Jacobian6& out);
/// Translational rows only (3 x n). Real-time safe.
void point_jacobian_translational(const RobotModel& model, const LinkFrames& frames, int link,
                                  const Vec3& point_base, Jacobian3& out);
/// Geometric Jacobian at the flange origin (frames.flange), all joints. Real-time safe.
void flange_jacobian(const RobotModel& model, const LinkFrames& frames, Jacobian6& out);

/// Length of link `link` (1..n) at the given frames: standard DH |o_i - o_{i-1}|, modified DH
/// and kUrdf |o_{i+1} - o_i|; the last link extends to the flange origin. Real-time safe.
double link_length(const RobotModel& model, const LinkFrames& frames, int link);

/// Frame of cylinder `cylinder` (0-based) in the base frame: frames[attached_link] * offset.
/// Its z axis is the cylinder axis, its origin the axis start (z = 0). Section 2.2.
/// Real-time safe.
Iso3 cylinder_frame(const RobotModel& model, const LinkFrames& frames, int cylinder);

/// Capsule `index` (0-based) of the true link geometry in the base frame. Real-time safe.
Capsule capsule_in_base(const RobotModel& model, const LinkFrames& frames, int index);

/// Section 2.2: the smallest radius such that every capsule of the covered links lies inside
/// cylinder `cylinder` (radial distance from its axis), maximised over the home pose and
/// `samples` configurations drawn uniformly within the position limits (seeded). Not real-time
/// safe (it is a design-time helper; it does not allocate either).
double minimal_cylinder_radius(const RobotModel& model, int cylinder, int samples, std::uint64_t seed);

}  // namespace proxguard
