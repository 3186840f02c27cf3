#include "proxguard/perception/coverage_probe.hpp"

#include <bit>
#include <cmath>
#include <numbers>
#include <random>

#include "proxguard/perception/camera.hpp"

namespace proxguard {

CoverageProbe::CoverageProbe(const CameraConfig& camera, int width, int height, DepthFormat format,
                             const DepthGate& gate)
    : width_(width),
      height_(height),
      format_(format),
      gate_(gate),
      scale_m_(depth_scale_m(format)),
      lut_(gate) {
  const Camera cam(camera, width, height, false);
  fx_ = cam.fx();
  fy_ = cam.fy();
  cx_ = cam.cx();
  cy_ = cam.cy();
  std::mt19937_64 rng(20121);  // fixed: every probe, every run, the same points
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    const double u_area = u01(rng);
    const double theta = 2.0 * std::numbers::pi * u01(rng);
    const double u_z = u01(rng);
    samples_[i] = Vec3(u_area, theta, u_z);
    cos_[i] = std::cos(theta);
    sin_[i] = std::sin(theta);
  }
}

std::uint64_t CoverageProbe::seen(std::span<const std::uint16_t> raw, const CylinderPose& pose, double kshp,
                                  double sensing_range_m) const noexcept {
  if (raw.size() < static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_)) return 0;
  const double r_in = pose.radius_m, r_out = std::max(sensing_range_m, pose.radius_m);
  const double band = kshp * pose.length_m;
  const Iso3 sensor_from_cylinder = pose.cylinder_from_sensor.inverse();
  std::uint64_t mask = 0;
  for (int i = 0; i < kCoverageSamples; ++i) {
    const Vec3& s = samples_[static_cast<std::size_t>(i)];
    const double rho = std::sqrt(r_in * r_in + s.x() * (r_out * r_out - r_in * r_in));
    const Vec3 p = sensor_from_cylinder * Vec3(rho * cos_[static_cast<std::size_t>(i)],
                                               rho * sin_[static_cast<std::size_t>(i)], band * s.z());
    const double z = p.z();
    if (!(z >= static_cast<double>(gate_.min_m) && z <= static_cast<double>(gate_.max_m))) continue;
    const long col = std::lround(fx_ * p.x() / z + cx_);
    const long row = std::lround(fy_ * p.y() / z + cy_);
    if (col < 0 || col >= width_ || row < 0 || row >= height_) continue;
    const std::uint16_t v =
        raw[static_cast<std::size_t>(row) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(col)];
    float d = kInvalidDepth;
    if (format_ == DepthFormat::kKinect11) {
      d = lut_(v);
    } else if (v != 0) {
      d = gate_.apply(static_cast<float>(v) * scale_m_);
    }
    if (d == kInvalidDepth) continue;  // no reading: unknown
    if (static_cast<double>(d) >= z - kSeenToleranceM) mask |= std::uint64_t{1} << static_cast<unsigned>(i);
  }
  return mask;
}

double CoverageProbe::fraction(std::uint64_t mask) noexcept {
  return static_cast<double>(std::popcount(mask)) / static_cast<double>(kCoverageSamples);
}

}  // namespace proxguard
