// The per-frame proximity summary: what the classification pass (Section 2.3) hands to the
// reactive controller (Section 3). Plain fixed-size data, trivially copyable, a few hundred
// bytes, so it can travel through an SPSC ring by value.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include "proxguard/core/types.hpp"

namespace proxguard {

/// Per-pixel label. Values are part of the PLY contract (0 ignored, 1 manipulator, 2 obstacle, 3 invalid).
enum class Label : std::uint8_t { kIgnored = 0, kManipulator = 1, kObstacle = 2, kInvalid = 3 };
/// "No cylinder decided this pixel" in the per-pixel cylinder index.
inline constexpr std::uint8_t kNoCylinder = 255;
/// "A body capsule, not a cylinder, made this pixel manipulator" (the self-filter; see
/// BodyCapsulePose) in the per-pixel cylinder index.
inline constexpr std::uint8_t kBodyCapsule = 254;

/// Proximity of obstacle points to one cylinder. All vectors in the robot base frame.
struct CylinderProximity {
  std::int32_t manipulator_points = 0;
  std::int32_t obstacle_points = 0;
  /// Of obstacle_points, those whose measured point lies outside the sensing volume: only the
  /// hidden segment behind it is in it (Occlusion::kConservative; 0 with kIgnore).
  std::int32_t hidden_points = 0;
  double obstacle_area_m2 = 0.0;  ///< sum of the surface areas the obstacle pixels cover
  /// Smallest surface distance (radial distance minus radius) of an obstacle point, metres;
  /// +infinity when there is none.
  double min_distance_m = std::numeric_limits<double>::infinity();
  Vec3 min_point = Vec3::Zero();  ///< the obstacle point at min_distance_m
  /// Sum of the repulsive forces of eq. 1 (area-weighted), pushing the cylinder away from the
  /// obstacle (direction: from the obstacle point towards the cylinder axis). Newtons (virtual).
  Vec3 force = Vec3::Zero();
  double force_magnitude_sum = 0.0;  ///< sum of |f_j| (weights of the two points below)
  /// Force-weighted application point on the cylinder axis (where dx_i is applied, eq. 3).
  Vec3 application_point = Vec3::Zero();
  /// Proximity-weighted obstacle centroid (weights = |f_j|), used for V_obs (eq. 4).
  Vec3 obstacle_centroid = Vec3::Zero();
};

/// Whole-frame summary.
struct ProximitySummary {
  std::int32_t num_cylinders = 0;
  std::array<CylinderProximity, kMaxCylinders> cylinders{};
  std::int32_t valid_points = 0;
  std::int32_t ignored_points = 0;
  std::int32_t manipulator_points = 0;
  std::int32_t obstacle_points = 0;
  /// Of obstacle_points, those whose measured point is in no sensing volume (obstacles through
  /// their hidden segment only, Occlusion::kConservative; 0 with kIgnore).
  std::int32_t hidden_points = 0;
  std::int32_t invalid_points = 0;
};

}  // namespace proxguard
