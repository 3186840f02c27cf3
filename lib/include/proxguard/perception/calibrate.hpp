// Sensor alignment on a horizontal plane (the paper aligns the RGB-D sensor on the horizontal
// plane shown as Figure 7's magenta strip): a seeded RANSAC plane fit on a point set with
// least-squares refinement, and the sensor roll, pitch and height that make the plane
// horizontal at z = 0 of the base frame.
// Real-time safety: set-up code; the functions allocate (scratch inside) and are not real-time
// safe. Results are returned by value.
// Details: docs/robots-render-calibration.md, "Plane calibration".
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "proxguard/core/types.hpp"

namespace proxguard {

struct PlaneFitOptions {
  int iterations = 500;              ///< RANSAC hypotheses
  double inlier_threshold_m = 0.02;  ///< |distance| to the plane counted as inlier
  std::uint64_t seed = 1;            ///< the fit is reproducible from this seed
  int max_score_points = 30000;      ///< hypotheses are scored on an evenly strided subset
  int refine_iterations = 3;         ///< least-squares refits on the inliers of the full set
  /// When set: only planes whose normal is within max_angle_deg of +-expected_normal (sensor
  /// frame) are accepted, e.g. the base z axis predicted by the configured sensor pose, so that
  /// a wall cannot win over the floor.
  std::optional<Vec3> expected_normal;
  double max_angle_deg = 30.0;
};

/// Plane n . p + d = 0 in the sensor frame, n of unit length and oriented towards the sensor
/// (d > 0 is then the sensor's distance to the plane).
struct PlaneFit {
  bool ok = false;  ///< false: fewer than 3 points or no acceptable hypothesis
  Vec3 normal = Vec3::UnitZ();
  double d_m = 0.0;
  int inliers = 0;  ///< of the full point set
  int points = 0;   ///< finite points considered
  double inlier_ratio = 0.0;
  double rms_m = 0.0;  ///< RMS distance of the inliers to the refined plane
};

/// RANSAC (3-point hypotheses, seeded) + least-squares refinement (smallest eigenvector of the
/// inlier covariance). Non-finite points are skipped. `inlier_mask` (optional) is resized to
/// points.size() and set to 1 for inliers of the final plane. Not real-time safe.
PlaneFit fit_plane_ransac(std::span<const Vec3f> points, const PlaneFitOptions& options = {},
                          std::vector<std::uint8_t>* inlier_mask = nullptr);

/// The sensor pose that puts the fitted plane at z = 0 of the base frame with the sensor above
/// it: base z (up) = plane normal. Yaw, x and y are not observable from a plane and are set
/// to 0; the height is d_m. Fixed-axis roll-pitch-yaw as in sensor.pose (R = Rz Ry Rx):
/// n (sensor frame) = (-sin pitch, cos pitch sin roll, cos pitch cos roll).
struct SensorAlignment {
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double height_m = 0.0;
  [[nodiscard]] Iso3 pose(double yaw_rad = 0.0, double x_m = 0.0, double y_m = 0.0) const;
};
SensorAlignment sensor_alignment(const PlaneFit& plane);

}  // namespace proxguard
