// Live coverage of the sensing volumes from the depth frames themselves (status and metrics:
// "coverage" per cylinder, 0-1). Each cylinder's sensing volume (Section 2.3: the band
// 0 <= z < Kshp l of the cylinder frame, r <= rho < SR from the axis, the placement tool's
// definition in proxguard/sim/coverage.hpp) carries kCoverageSamples fixed points, drawn once
// (uniform in the annulus and along the band, in coordinates normalised to r, SR and Kshp l, so
// a run-time change of Kshp or SR moves them with the volume). A point is SEEN by a frame when
// it projects into the image, its depth is within the depth gate and the frame measured a
// surface at that pixel no nearer than the point (less kSeenToleranceM): the ray reached it, so
// the space there is known (free, or the obstacle's own surface). A pixel without a reading, or
// a surface in front (an obstacle's shadow, the arm hiding its own far side), leaves the point
// unknown. The frame's seen points are a bit mask per cylinder; several sensors' masks are
// OR-ed: coverage = popcount / kCoverageSamples. Docs: docs/perception.md, "Several sensors".
#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/perception/depth.hpp"

namespace proxguard {

/// Sample points per cylinder (one bit each of a 64-bit mask).
inline constexpr int kCoverageSamples = 64;
/// A measured surface this much nearer than a sample point still counts as reaching it (depth
/// noise of the Kinect at 2 m is about 1 cm).
inline constexpr double kSeenToleranceM = 0.02;

class CoverageProbe {
 public:
  /// `camera` at the sensor's full resolution (width x height, not decimated), the raw frame's
  /// `format` and the depth gate. Builds the sample points (seeded, the same for every probe)
  /// and the Kinect depth table. Throws ConfigError for a bad camera. Not real-time safe.
  CoverageProbe(const CameraConfig& camera, int width, int height, DepthFormat format, const DepthGate& gate);

  /// Bit i set: sample i of the cylinder's sensing volume is seen in `raw` (width x height,
  /// row-major). `pose` is the cylinder as the classifier gets it (cylinder_from_sensor,
  /// radius, length before Kshp). Real-time safe (no allocation, 64 projections).
  [[nodiscard]] std::uint64_t seen(std::span<const std::uint16_t> raw, const CylinderPose& pose, double kshp,
                                   double sensing_range_m) const noexcept;

  /// The fraction of set bits of `mask`: coverage 0-1. Real-time safe.
  [[nodiscard]] static double fraction(std::uint64_t mask) noexcept;

  /// Sample i in normalised coordinates: (u_area in [0,1), theta in radians, u_z in [0,1)).
  [[nodiscard]] const Vec3& sample(int i) const noexcept { return samples_[static_cast<std::size_t>(i)]; }

 private:
  double fx_ = 0.0, fy_ = 0.0, cx_ = 0.0, cy_ = 0.0;
  int width_ = 0, height_ = 0;
  DepthFormat format_;
  DepthGate gate_;
  float scale_m_ = 0.0F;
  KinectDepthLut lut_;
  std::array<Vec3, kCoverageSamples> samples_{};
  std::array<double, kCoverageSamples> cos_{}, sin_{};  ///< of each sample's theta
};

}  // namespace proxguard
