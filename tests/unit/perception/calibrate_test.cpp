// Plane calibration: synthetic plane with noise and outliers (seeded) recovers the known roll,
// pitch and height; the real TUM office frame yields a dominant plane with many inliers.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "proxguard/model/robot.hpp"
#include "proxguard/perception/calibrate.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

struct Synthetic {
  std::vector<Vec3f> points;
  int plane_points = 0;
};

// Floor points z = 0 of the base frame seen from `pose`, with Gaussian noise, plus uniform outliers.
Synthetic make_floor(const Iso3& pose, int n_plane, int n_outliers, double noise_m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(-1.5, 1.5), uo(-2.0, 2.0), uz(0.5, 4.0);
  std::normal_distribution<double> g(0.0, noise_m);
  const Iso3 inv = pose.inverse();
  Synthetic s;
  for (int i = 0; i < n_plane; ++i) {
    const Vec3 p = inv * Vec3(pose.translation().x() + ux(rng) + 2.0, pose.translation().y() + ux(rng), 0.0);
    s.points.push_back((p + Vec3(g(rng), g(rng), g(rng))).cast<float>());
  }
  for (int i = 0; i < n_outliers; ++i) s.points.push_back(Vec3(uo(rng), uo(rng), uz(rng)).cast<float>());
  s.points.push_back(Vec3f(NAN, 0, 0));  // ignored
  s.plane_points = n_plane;
  return s;
}

TEST(PlaneFit, SyntheticRecoversRollPitchHeight) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> ur(-0.3, 0.3), uh(0.6, 1.8), uy(-3.0, 3.0);
  for (int trial = 0; trial < 10; ++trial) {
    // A sensor looking roughly horizontally (optical z forward): roll about -pi/2 tilts it down.
    const double roll = -std::numbers::pi / 2 + ur(rng), pitch = ur(rng), yaw = uy(rng), h = uh(rng);
    const Iso3 pose = iso_from_xyz_rpy(Vec3(0.3, -0.2, h), Vec3(roll, pitch, yaw));
    const Synthetic s = make_floor(pose, 6000, 3000, 0.004, 100 + static_cast<std::uint64_t>(trial));
    PlaneFitOptions o;
    o.seed = 5;
    std::vector<std::uint8_t> mask;
    const PlaneFit fit = fit_plane_ransac(s.points, o, &mask);
    ASSERT_TRUE(fit.ok);
    EXPECT_EQ(fit.points, 9000);
    const SensorAlignment a = sensor_alignment(fit);
    EXPECT_NEAR(a.roll_rad, roll, 2e-3) << trial;
    EXPECT_NEAR(a.pitch_rad, pitch, 2e-3) << trial;
    EXPECT_NEAR(a.height_m, h, 2e-3) << trial;
    // Noise 4 mm (3-D) -> about 4 mm normal to the plane; outliers rejected.
    EXPECT_NEAR(fit.rms_m, 0.004, 0.0008);
    EXPECT_GE(fit.inliers, 6000 * 95 / 100);
    EXPECT_LE(fit.inliers, 6000 + 3000 / 50);  // a few outliers fall inside the 2 cm slab
    EXPECT_NEAR(fit.inlier_ratio, fit.inliers / 9000.0, 1e-12);
    // The recovered pose (with the true yaw and x, y) maps the plane points to z ~ 0.
    const Iso3 rec = a.pose(yaw, 0.3, -0.2);
    double worst = 0.0;
    for (int i = 0; i < s.plane_points; ++i)
      if (mask[static_cast<std::size_t>(i)])
        worst = std::max(worst, std::abs((rec * s.points[static_cast<std::size_t>(i)].cast<double>()).z()));
    EXPECT_LT(worst, 0.02 + 0.01);
    EXPECT_EQ(mask.size(), s.points.size());
    EXPECT_EQ(mask.back(), 0);
  }
}

TEST(PlaneFit, SeededAndExpectedNormalPicksTheFloor) {
  // Floor plus a larger wall: without a prior the wall dominates; with the expected normal from
  // the configured pose the floor wins.
  const Iso3 pose = iso_from_xyz_rpy(Vec3(0, 0, 1.2), Vec3(-std::numbers::pi / 2 - 0.2, 0.05, 0.0));
  Synthetic s = make_floor(pose, 3000, 0, 0.003, 9);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int i = 0; i < 6000; ++i)
    s.points.push_back(Vec3(u(rng), u(rng), 3.0).cast<float>());  // wall at z = 3 m
  PlaneFitOptions o;
  const PlaneFit wall = fit_plane_ransac(s.points, o);
  ASSERT_TRUE(wall.ok);
  EXPECT_NEAR(std::abs(wall.normal.z()), 1.0, 1e-6);
  EXPECT_NEAR(wall.d_m, 3.0, 1e-3);
  const PlaneFit again = fit_plane_ransac(s.points, o);
  EXPECT_EQ(again.inliers, wall.inliers);
  EXPECT_EQ(again.normal, wall.normal);
  o.expected_normal = pose.linear().transpose() * Vec3::UnitZ();
  const PlaneFit floor = fit_plane_ransac(s.points, o);
  ASSERT_TRUE(floor.ok);
  EXPECT_NEAR(sensor_alignment(floor).height_m, 1.2, 2e-3);
  EXPECT_NEAR(sensor_alignment(floor).roll_rad, -std::numbers::pi / 2 - 0.2, 2e-3);
  EXPECT_NEAR(sensor_alignment(floor).pitch_rad, 0.05, 2e-3);
}

TEST(PlaneFit, DegenerateInput) {
  std::vector<Vec3f> two{Vec3f(0, 0, 1), Vec3f(1, 0, 1)};
  EXPECT_FALSE(fit_plane_ransac(two).ok);
  std::vector<Vec3f> line;
  for (int i = 0; i < 100; ++i) line.emplace_back(static_cast<float>(i), 0.0F, 1.0F);
  EXPECT_FALSE(fit_plane_ransac(line).ok);
}

TEST(PlaneFit, RealTumOfficeFrame) {
  PROXGUARD_REQUIRE_DATA(file, "frames/tum-office/TUM_depth.png");
  const DepthImage img = read_depth_file(file, DepthFileFormat::kTum);
  ASSERT_EQ(img.width, 640);
  std::vector<Vec3f> pts;
  for (int r = 0; r < img.height; ++r)
    for (int c = 0; c < img.width; ++c) {
      const std::uint16_t v = img.samples[static_cast<std::size_t>(r * img.width + c)];
      if (v == 0) continue;
      const double z = v / 5000.0;
      // TUM's published default intrinsics.
      pts.emplace_back(Vec3((c - 319.5) / 525.0 * z, (r - 239.5) / 525.0 * z, z).cast<float>());
    }
  PlaneFitOptions o;
  o.inlier_threshold_m = 0.03;
  const PlaneFit fit = fit_plane_ransac(pts, o);
  ASSERT_TRUE(fit.ok);
  std::printf("TUM dominant plane: n = (%.3f %.3f %.3f) d = %.3f m, inliers %d / %d (%.3f), rms %.4f m\n",
              fit.normal.x(), fit.normal.y(), fit.normal.z(), fit.d_m, fit.inliers, fit.points,
              fit.inlier_ratio, fit.rms_m);
  // Measured (seed 1): n = (0.013, -0.885, -0.466), d = 1.743 m, 68298 of 248250 points (0.275),
  // RMS 13.6 mm: the floor (normal up = -y of the optical frame, camera tilted down ~28 deg,
  // 1.74 m above it).
  EXPECT_GT(fit.inlier_ratio, 0.2);
  EXPECT_LT(fit.rms_m, 0.03);
  EXPECT_LT(fit.normal.y(), -0.8);
  EXPECT_GT(fit.d_m, 1.2);
  EXPECT_LT(fit.d_m, 2.2);
  const SensorAlignment a = sensor_alignment(fit);
  EXPECT_NEAR(a.height_m, fit.d_m, 1e-12);
}

}  // namespace
}  // namespace proxguard
