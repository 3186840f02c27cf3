// The live coverage probe against frames whose answer is known by hand: a wall behind the whole
// sensing volume shows all of it, a wall in front of it none, pixels without a reading none,
// and a wall that is near on the left half of the image and far on the right shows exactly the
// samples right of the image centre.
#include "proxguard/perception/coverage_probe.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <vector>

namespace proxguard {
namespace {

constexpr int kW = 640, kH = 480;

// A cylinder lying along the sensor's x axis from x = -0.25 to 0.25 m at 1.5 m depth (radius
// 0.05 m, length 0.5 m, Kshp 1, SR 0.3 m): its volume spans depths 1.2-1.8 m, well inside the
// image.
CylinderPose lying_cylinder() {
  Eigen::Matrix3d sensor_from_cylinder;
  sensor_from_cylinder.col(0) = Vec3(0, 1, 0);  // x_cyl = sensor y
  sensor_from_cylinder.col(1) = Vec3(0, 0, 1);  // y_cyl = sensor z
  sensor_from_cylinder.col(2) = Vec3(1, 0, 0);  // axis = sensor x
  Iso3 t = Iso3::Identity();
  t.linear() = sensor_from_cylinder;
  t.translation() = Vec3(-0.25, 0.0, 1.5);
  CylinderPose p;
  p.cylinder_from_sensor = t.inverse();
  p.radius_m = 0.05;
  p.length_m = 0.5;
  return p;
}

std::vector<std::uint16_t> wall_mm(int left_mm, int right_mm) {
  std::vector<std::uint16_t> f(static_cast<std::size_t>(kW * kH));
  for (int r = 0; r < kH; ++r)
    for (int c = 0; c < kW; ++c)
      f[static_cast<std::size_t>(r * kW + c)] = static_cast<std::uint16_t>(c < kW / 2 ? left_mm : right_mm);
  return f;
}

TEST(CoverageProbe, WallsBehindInFrontAndMissingReadings) {
  const CoverageProbe probe(CameraConfig{}, kW, kH, DepthFormat::kMillimetre, DepthGate{0.5F, 4.0F});
  const CylinderPose pose = lying_cylinder();
  EXPECT_EQ(probe.seen(wall_mm(3000, 3000), pose, 1.0, 0.3), ~std::uint64_t{0});
  EXPECT_DOUBLE_EQ(CoverageProbe::fraction(~std::uint64_t{0}), 1.0);
  EXPECT_EQ(probe.seen(wall_mm(1000, 1000), pose, 1.0, 0.3), 0U);
  EXPECT_EQ(probe.seen(wall_mm(0, 0), pose, 1.0, 0.3), 0U);
  // A wall exactly through the cylinder's axis depth: the samples behind it (depth > 1.52 m) are hidden.
  const std::uint64_t through = probe.seen(wall_mm(1500, 1500), pose, 1.0, 0.3);
  EXPECT_GT(std::popcount(through), 8);
  EXPECT_LT(std::popcount(through), 56);
  // A frame shorter than width x height is no frame: nothing seen.
  const auto full = wall_mm(3000, 3000);
  EXPECT_EQ(probe.seen(std::span<const std::uint16_t>(full.data(), 100), pose, 1.0, 0.3), 0U);
}

TEST(CoverageProbe, HalfAWallHidesTheSamplesOnItsSide) {
  const CoverageProbe probe(CameraConfig{}, kW, kH, DepthFormat::kMillimetre, DepthGate{0.5F, 4.0F});
  const std::uint64_t mask = probe.seen(wall_mm(1000, 3000), lying_cylinder(), 1.0, 0.3);
  int checked = 0;
  for (int i = 0; i < kCoverageSamples; ++i) {
    // The sample's sensor x is -0.25 + 0.5 u_z: right of the centre column when u_z > 0.5. Those
    // within 2 cm of it (a few pixels at these depths) are left out as rounding-dependent.
    const double x = -0.25 + 0.5 * probe.sample(i).z();
    if (std::abs(x) < 0.02) continue;
    ++checked;
    EXPECT_EQ((mask >> static_cast<unsigned>(i)) & 1U, x > 0.0 ? 1U : 0U) << "sample " << i << " x " << x;
  }
  EXPECT_GT(checked, 50);
}

TEST(CoverageProbe, KinectRawFramesAndTheGate) {
  // Raw 2047 is "no reading"; a Kinect frame of the far wall shows everything, and a gate that
  // ends before the volume shows nothing.
  KinectDepthLut lut;
  std::uint16_t far_raw = 0;
  for (int v = 0; v < 2047; ++v) {
    const float m = lut(static_cast<std::uint16_t>(v));
    if (m >= 3.0F && m != kInvalidDepth) {
      far_raw = static_cast<std::uint16_t>(v);
      break;
    }
  }
  ASSERT_GT(far_raw, 0);
  const std::vector<std::uint16_t> far(static_cast<std::size_t>(kW * kH), far_raw);
  const std::vector<std::uint16_t> none(static_cast<std::size_t>(kW * kH), 2047);
  const CoverageProbe probe(CameraConfig{}, kW, kH, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F});
  EXPECT_EQ(probe.seen(far, lying_cylinder(), 1.0, 0.3), ~std::uint64_t{0});
  EXPECT_EQ(probe.seen(none, lying_cylinder(), 1.0, 0.3), 0U);
  const CoverageProbe short_gate(CameraConfig{}, kW, kH, DepthFormat::kKinect11, DepthGate{0.5F, 1.1F});
  EXPECT_EQ(short_gate.seen(far, lying_cylinder(), 1.0, 0.3), 0U);
}

}  // namespace
}  // namespace proxguard
