// Camera model: the paper's projection (Section 2.1) by hand, pinhole scaling under
// decimation, the pose convention, and the TUM frame against its published intrinsics.
#include "proxguard/perception/camera.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "proxguard/core/error.hpp"
#include "proxguard/perception/depth.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

TEST(Camera, PaperProjectionByHand) {
  // 320x240 (the paper's resolution): w = 160, h = 120, phi_max = 28.5 deg, psi_max = 21.5 deg.
  const Camera cam(CameraConfig{}, 640, 480, true);
  ASSERT_EQ(cam.width(), 320);
  ASSERT_EQ(cam.height(), 240);
  const double deg = std::numbers::pi / 180.0;
  // Pixel (row 0, col 319): u = 319 + 0.5 - 160 = 159.5, v = 0.5 - 120 = -119.5.
  const float d = 2.0F;
  const Vec3f p = cam.unproject(0, 319, d);
  EXPECT_NEAR(p.x(), 2.0 * 159.5 / 160.0 * std::tan(28.5 * deg), 1e-6);
  EXPECT_NEAR(p.y(), 2.0 * -119.5 / 120.0 * std::tan(21.5 * deg), 1e-6);
  EXPECT_EQ(p.z(), 2.0F);
  // Image centre lies between pixels 159 and 160: symmetric rays.
  EXPECT_FLOAT_EQ(cam.column_ray_x()[159], -cam.column_ray_x()[160]);
  EXPECT_NEAR(cam.fx(), 160.0 / std::tan(28.5 * deg), 1e-9);
  // Pixel footprint d^2 / (fx fy).
  EXPECT_NEAR(cam.pixel_area_m2(2.0F), 4.0 / (cam.fx() * cam.fy()), 1e-9);
  // Per-pixel tables agree with the separable ones.
  EXPECT_EQ(cam.ray_x()[5 * 320 + 7], cam.column_ray_x()[7]);
  EXPECT_EQ(cam.ray_y()[5 * 320 + 7], cam.row_ray_y()[5]);
}

TEST(Camera, PinholeScaledWhenDecimated) {
  CameraConfig cfg;
  cfg.model = CameraModelKind::kPinhole;
  cfg.fx = 580.0;
  cfg.fy = 590.0;
  cfg.cx = 319.5;
  cfg.cy = 239.5;
  const Camera full(cfg, 640, 480, false);
  const Camera half(cfg, 640, 480, true);
  EXPECT_DOUBLE_EQ(half.fx(), 290.0);
  EXPECT_DOUBLE_EQ(half.cx(), 159.5);
  EXPECT_DOUBLE_EQ(half.cy(), 119.5);
  // Decimated pixel (r, c) covers full pixels 2r..2r+1: its ray is the mean of their rays.
  for (int c : {0, 100, 319}) {
    const float mean = 0.5F * (full.column_ray_x()[2 * c] + full.column_ray_x()[2 * c + 1]);
    EXPECT_NEAR(half.column_ray_x()[c], mean, 1e-6F);
  }
  EXPECT_NEAR(full.unproject(239, 319, 1.0F).x(), -0.5 / 580.0, 1e-7);
}

TEST(Camera, RejectsBadConfig) {
  CameraConfig cfg;
  cfg.fov_h_deg = 0.0;
  EXPECT_THROW(Camera(cfg, 640, 480, false), ConfigError);
  EXPECT_THROW(Camera(CameraConfig{}, 641, 480, true), ConfigError);
  cfg = CameraConfig{};
  cfg.model = CameraModelKind::kPinhole;
  cfg.fx = -1.0;
  EXPECT_THROW(Camera(cfg, 640, 480, false), ConfigError);
}

TEST(Pose, FixedAxisRollPitchYaw) {
  Pose pose;
  pose.xyz = Vec3(1.0, 2.0, 3.0);
  pose.rpy = Vec3(0.3, -0.2, 0.7);
  const Iso3 t = pose.isometry();
  const auto rx = [](double a) {
    Mat3 m;
    m << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
    return m;
  };
  const auto ry = [](double a) {
    Mat3 m;
    m << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
    return m;
  };
  const auto rz = [](double a) {
    Mat3 m;
    m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
    return m;
  };
  EXPECT_TRUE(t.linear().isApprox(rz(0.7) * ry(-0.2) * rx(0.3), 1e-12));
  EXPECT_TRUE(t.translation().isApprox(pose.xyz));
  // Pure yaw of 90 deg maps x to y.
  pose.rpy = Vec3(0.0, 0.0, std::numbers::pi / 2);
  EXPECT_TRUE((pose.isometry().linear() * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-12));
}

TEST(RealData, TumPngUnprojectsConsistentlyWithFx525) {
  PROXGUARD_REQUIRE_DATA(file, "frames/tum-office/TUM_depth.png");
  const DepthImage img = read_depth_file(file, DepthFileFormat::kTum);
  CameraConfig cfg;
  cfg.model = CameraModelKind::kPinhole;
  cfg.fx = cfg.fy = 525.0;
  cfg.cx = 319.5;
  cfg.cy = 239.5;
  const Camera cam(cfg, 640, 480, false);
  std::vector<float> m(img.samples.size());
  decode_depth(img.samples.data(), 640, 480, DepthFormat::kTum, KinectDepthLut{}, DepthGate{0.1F, 20.0F},
               false, m.data());
  // Unprojecting then projecting with TUM's published intrinsics returns each pixel, and the
  // decoded depth equals value / 5000 m.
  int checked = 0;
  for (int r = 0; r < 480; r += 17) {
    for (int c = 0; c < 640; c += 13) {
      const std::size_t i = static_cast<std::size_t>(r) * 640 + static_cast<std::size_t>(c);
      if (!(m[i] < kInvalidDepth)) continue;
      const Vec3 p = cam.unproject(r, c, m[i]).cast<double>();
      EXPECT_NEAR(525.0 * p.x() / p.z() + 319.5, c, 1e-3);
      EXPECT_NEAR(525.0 * p.y() / p.z() + 239.5, r, 1e-3);
      EXPECT_NEAR(p.z(), img.samples[i] / 5000.0, 1e-6);
      ++checked;
    }
  }
  EXPECT_GT(checked, 500);
}

}  // namespace
}  // namespace proxguard
