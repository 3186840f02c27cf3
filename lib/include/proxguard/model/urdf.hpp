// URDF robot descriptions: a serial chain of a URDF (liburdfdom) as a RobotModel with
// DhConvention::kUrdf, its collision geometry (meshes read with assimp, and primitives) fitted
// with one conservative capsule per collision element, and an optional YAML overlay for what a
// URDF does not carry (accelerations, home, cylinders, preparatory term, tool).
// Real-time safety: nothing here is real-time safe (file I/O, allocation, ConfigError).
// Format, chain selection, defaults: docs/robots-render-calibration.md, "Robot descriptions".
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard {

/// How a URDF becomes a chain. Every field is optional.
struct UrdfOptions {
  /// Overlay YAML; empty: `<urdf stem>.overlay.yaml` next to the URDF when that file exists.
  std::filesystem::path overlay;
  /// First link of the chain (its frame is the robot base frame); empty: the URDF's root link.
  std::string base_link;
  /// Last link of the chain (its frame, times the overlay's flange, is the flange); empty: the
  /// end of the longest chain below base_link (most movable joints, then most links, then the
  /// first in file order).
  std::string tip_link;
  /// Roots for `package://NAME/rest` mesh names: `<root>/NAME/rest`, then `<root>/rest`, for
  /// each root in order; empty: the URDF's folder, then its parent.
  std::vector<std::filesystem::path> package_paths;
  /// Where base_link / tip_link were given (a config file position), for messages; empty:
  /// the URDF file.
  std::string base_link_where;
  std::string tip_link_where;
};

/// Continuous joints have no position limits in a URDF; the chain gives them +-this (one full
/// turn each way; an overlay cannot widen it).
inline constexpr double kContinuousJointLimitRad = 2.0 * 3.14159265358979323846;
/// Acceleration limit of every joint when neither the URDF (it has none) nor the overlay gives
/// one (rad/s^2, m/s^2 for prismatic joints): the lowest of the shipped robot files.
inline constexpr double kDefaultAccelerationLimit = 5.0;

/// Load a serial chain of a URDF. Rules, each a ConfigError naming the file, the line of the
/// element where there is one and the element: XML syntax, the root element, duplicate names,
/// unknown joint types, missing parent/child links, a link with two parents, a cyclic tree,
/// non-finite or malformed origin/axis/limit numbers, lower >= upper, velocity <= 0, a missing
/// base_link/tip_link, a tip not below the base, a chain without a movable joint or with more
/// than kMaxJoints, a floating or planar joint in the chain, a missing mesh, a mesh format other
/// than STL, OBJ and DAE, a mesh without vertices, more than kMaxCapsules collision elements,
/// and the overlay's rules (as for robot YAML files). Without overlay cylinders the cylinders
/// are derived (docs); a run of links without collision geometry or length gives none, so
/// num_cylinders may be 0. Not real-time safe.
RobotModel load_urdf(const std::filesystem::path& file, const UrdfOptions& options = {});

/// A capsule around a point set: every point lies within radius_m of the segment from-to.
struct FittedCapsule {
  Vec3 from_m = Vec3::Zero();
  Vec3 to_m = Vec3::Zero();
  double radius_m = 0.0;
};

/// The conservative capsule of `points` (non-empty): the segment lies on the principal axis
/// (PCA of the points, through their mean); the radius is the largest distance of a point from
/// that axis; the segment's ends are then pulled in as far as that radius still covers every
/// point. Every point is inside by construction (checked; the radius grows by the rounding
/// error found, at most 1e-9 m). Not real-time safe (a design-time helper).
FittedCapsule fit_capsule(const std::vector<Vec3>& points);

/// Every vertex of a mesh file (STL, OBJ or DAE, by extension, case-insensitive), in the file's
/// units with the file's node transforms applied (DAE: unit size applied, up axis ignored).
/// Throws ConfigError "<label>: <rule>" on an unsupported extension, an unreadable file or a
/// mesh without vertices. Not real-time safe.
std::vector<Vec3> load_mesh_vertices(const std::filesystem::path& file, const std::string& label);

}  // namespace proxguard
