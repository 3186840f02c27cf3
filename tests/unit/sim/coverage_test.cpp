// Sensor coverage (proxguard/sim/coverage.hpp): a long rod of radius 0.1 m along the axis of its
// cylinder, seen from 3 m across: the fraction of the sensing volume hidden behind the rod
// against an independent quadrature of the rod's shadow; a sensor facing away sees nothing; a
// second sensor on the other side sees the first one's shadow; points inside the arm do not count.
#include "proxguard/sim/coverage.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

/// One joint about the base z axis; at q = 0 the cylinder (r 0.1 m, length 1 m, Kshp 1.2: the
/// band x in 0..1.2 m) lies along the base x axis, and the link capsule (radius 0.1 m) runs along
/// the same axis from x = -5 to x = 6 m. `extra` adds capsules.
RobotModel rod(const test::TempDir& dir, const std::string& extra = "") {
  const auto file = dir.path() / "rod.yaml";
  std::ofstream(file) << R"(name: rod
convention: standard
joints:
  - name: yaw
    dh: {a_m: 1.0, alpha_rad: 0.0, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -3.0, position_max_rad: 3.0, velocity_max_rad_s: 1.5, acceleration_max_rad_s2: 5.0}
home: [0.0]
capsules:
  - {link: 1, from: [-6, 0, 0], to: [5, 0, 0], radius_m: 0.1}
)" << extra << R"(cylinders:
  - {name: link, attached_link: 1, covered_links: [1, 1], radius_m: 0.1, length_m: 1.0,
     offset: {xyz: [-1, 0, 0], rpy: [0, pi/2, 0]}, repulsive_joints: [1]}
)";
  return load_robot(file);
}

/// A sensor at (0.6, y, 0) looking along -sign(y) * y (image x = base x).
CoverageSensor across(double y) {
  CoverageSensor s;
  s.name = y > 0 ? "north" : "south";
  Mat3 r;
  const double sgn = y > 0 ? 1.0 : -1.0;
  r.col(2) = Vec3(0, -sgn, 0);  // optical axis toward the rod
  r.col(0) = Vec3(1, 0, 0);
  r.col(1) = r.col(2).cross(r.col(0));
  s.base_from_sensor.linear() = r;
  s.base_from_sensor.translation() = Vec3(0.6, y, 0.0);
  return s;
}

/// Independent 2D quadrature in the plane across the rod: the share of the annulus
/// 0.1 <= rho < 0.45 (area-weighted) whose straight line to the camera at (3, 0) passes within
/// 0.1 m of the axis.
double hidden_fraction_by_quadrature() {
  const double a = 0.1, r0 = 0.1, r1 = 0.45;
  const int nr = 700, nt = 2800;
  double hidden = 0.0, total = 0.0;
  for (int i = 0; i < nr; ++i) {
    const double rho = r0 + (i + 0.5) * (r1 - r0) / nr;
    for (int j = 0; j < nt; ++j) {
      const double t = (j + 0.5) * 2.0 * std::numbers::pi / nt;
      const double qy = rho * std::cos(t), qz = rho * std::sin(t);
      // distance from the origin to the segment (3, 0) -> (qy, qz)
      const double dy = qy - 3.0, dz = qz;
      const double s = std::clamp(-3.0 * dy / (dy * dy + dz * dz), 0.0, 1.0);
      const double py = 3.0 + s * dy, pz = s * dz;
      total += rho;
      if (std::hypot(py, pz) < a) hidden += rho;
    }
  }
  return hidden / total;
}

Config cell_config() {
  Config c = default_config(test::source_dir());
  c.perception.kshp = 1.2;
  c.perception.sensing_range_m = 0.45;
  return c;
}

TEST(Coverage, TheRodsShadowMatchesAQuadrature) {
  test::TempDir dir;
  const RobotModel r = rod(dir);
  CoverageOptions o;
  o.poses = 1;
  o.samples_per_cylinder = 40000;
  const CoverageResult res = compute_coverage(cell_config(), r, {across(3.0)}, o);
  ASSERT_EQ(res.cylinders.size(), 1U);
  const double expected_seen = 1.0 - hidden_fraction_by_quadrature();
  EXPECT_GT(expected_seen, 0.8);
  EXPECT_LT(expected_seen, 0.95);
  // 40,000 points: one standard deviation is about 0.0017.
  EXPECT_NEAR(res.cylinders[0].mean, expected_seen, 0.008) << "quadrature " << expected_seen;
  EXPECT_EQ(res.cylinders[0].samples, 40000);
  EXPECT_EQ(res.cylinders[0].min, res.cylinders[0].mean);
  EXPECT_EQ(res.cylinders[0].per_sensor_mean[0], res.cylinders[0].mean);
}

TEST(Coverage, ASensorFacingAwaySeesNothingAndASecondOneSeesTheShadow) {
  test::TempDir dir;
  const RobotModel r = rod(dir);
  CoverageOptions o;
  o.poses = 1;
  o.samples_per_cylinder = 5000;
  CoverageSensor away = across(3.0);
  away.base_from_sensor.linear().col(2) *= -1.0;  // looking away from the rod
  away.base_from_sensor.linear().col(1) *= -1.0;
  EXPECT_EQ(compute_coverage(cell_config(), r, {away}, o).cylinders[0].mean, 0.0);
  // North and south: each hides what the other sees (the shadows lie on opposite sides).
  const CoverageResult both = compute_coverage(cell_config(), r, {across(3.0), across(-3.0)}, o);
  // (a sliver next to the rod's tangent points hides from both)
  EXPECT_GE(both.cylinders[0].mean, 0.995);
  EXPECT_GE(both.cylinders[0].mean,
            std::max(both.cylinders[0].per_sensor_mean[0], both.cylinders[0].per_sensor_mean[1]));
  EXPECT_LT(both.cylinders[0].per_sensor_mean[0], 0.95);
  EXPECT_NEAR(both.cylinders[0].per_sensor_mean[0], both.cylinders[0].per_sensor_mean[1], 0.03);
}

TEST(Coverage, PointsInsideTheArmAreNotCounted) {
  test::TempDir dir;
  // A ball (r 0.1 m) of the arm inside the sensing volume: its points are not free space.
  const RobotModel r = rod(dir, "  - {link: 1, from: [-0.4, 0.25, 0], to: [-0.4, 0.25, 0], radius_m: 0.1}\n");
  CoverageOptions o;
  o.poses = 3;
  o.samples_per_cylinder = 3000;
  o.keep_points = true;
  const CoverageResult res = compute_coverage(cell_config(), r, {across(3.0)}, o);
  EXPECT_LT(res.cylinders[0].samples, 3L * 3000);
  ASSERT_EQ(res.points.size(), static_cast<std::size_t>(res.cylinders[0].samples));
  int home = 0;
  for (const auto& p : res.points) {
    if (p.pose != 0) continue;
    ++home;
    // at the home pose the ball sits at (0.6, 0.25, 0) in the base frame
    EXPECT_GE((p.base_m - Vec3(0.6, 0.25, 0)).norm(), 0.1);
  }
  // the ball takes (4/3 pi 0.1^3) / (pi (0.45^2 - 0.1^2) 1.2) = 0.58 % of the volume: ~17 points
  EXPECT_GT(home, 2965);
  EXPECT_LT(home, 2996);
  EXPECT_LE(res.cylinders[0].min, res.cylinders[0].mean);
  EXPECT_GE(res.cylinders[0].worst_pose, 0);
  EXPECT_LT(res.cylinders[0].worst_pose, 3);
  EXPECT_THROW(compute_coverage(cell_config(), r, {}, o), InputError);
}

}  // namespace
}  // namespace proxguard
