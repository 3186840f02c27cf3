// Fusion of per-sensor proximity summaries (fusion.hpp): hand-made summaries with the fused
// result written out by hand.
#include "proxguard/perception/fusion.hpp"

#include <gtest/gtest.h>

#include <array>
#include <limits>

namespace proxguard {
namespace {

CylinderProximity seen(int obstacles, double distance, double fsum, const Vec3& force, double app_z,
                       const Vec3& centroid, int manipulator = 0) {
  CylinderProximity c;
  c.obstacle_points = obstacles;
  c.hidden_points = obstacles / 4;
  c.obstacle_area_m2 = 0.001 * obstacles;
  c.min_distance_m = distance;
  c.min_point = Vec3(distance, 1.0, 0.0);
  c.force = force;
  c.force_magnitude_sum = fsum;
  c.application_point = Vec3(0.0, 0.0, app_z);
  c.obstacle_centroid = centroid;
  c.manipulator_points = manipulator;
  return c;
}

ProximitySummary frame(int valid, int obstacles, int hidden) {
  ProximitySummary s;
  s.num_cylinders = 3;
  s.valid_points = valid;
  s.ignored_points = valid - obstacles - 10;
  s.manipulator_points = 10;
  s.obstacle_points = obstacles;
  s.hidden_points = hidden;
  s.invalid_points = 100 - valid;
  return s;
}

// Cylinder 0: both sensors see obstacles, on opposite sides (a at 0.10 m pushing -y, b at
// 0.05 m pushing +y): the union of the points: counts and forces add, the distance is b's, the
// application point and centroid are the |f|-weighted means (weights 3 and 1). Cylinder 1:
// only a. Cylinder 2: nobody (manipulator points: the larger).
TEST(Fusion, TheFusedSummaryIsThatOfTheUnionOfTheSensorsPoints) {
  ProximitySummary a = frame(90, 20, 4);
  ProximitySummary b = frame(80, 30, 0);
  a.cylinders[0] = seen(12, 0.10, 3.0, Vec3(0.0, -2.0, 0.5), 0.2, Vec3(1.0, 2.0, 3.0), 40);
  b.cylinders[0] = seen(30, 0.05, 1.0, Vec3(0.0, 1.0, 0.0), 0.6, Vec3(5.0, -2.0, 3.0), 25);
  a.cylinders[1] = seen(8, 0.20, 1.5, Vec3(0.5, 0.0, 0.0), 0.3, Vec3(0.0, 0.0, 1.0), 5);
  b.cylinders[1].manipulator_points = 7;
  a.cylinders[2].manipulator_points = 3;
  b.cylinders[2].manipulator_points = 9;
  const std::array<ProximitySummary, 2> in{a, b};
  ProximitySummary f;
  fuse_proximity(in, f);
  EXPECT_EQ(f.num_cylinders, 3);
  const CylinderProximity& c0 = f.cylinders[0];
  EXPECT_EQ(c0.obstacle_points, 42);
  EXPECT_EQ(c0.hidden_points, 3 + 7);
  EXPECT_DOUBLE_EQ(c0.obstacle_area_m2, 0.012 + 0.030);
  EXPECT_EQ(c0.min_distance_m, 0.05);
  EXPECT_EQ(c0.min_point, Vec3(0.05, 1.0, 0.0));
  EXPECT_EQ(c0.force, Vec3(0.0, -1.0, 0.5));
  EXPECT_DOUBLE_EQ(c0.force_magnitude_sum, 4.0);
  EXPECT_NEAR(c0.application_point.z(), (3.0 * 0.2 + 1.0 * 0.6) / 4.0, 1e-15);  // 0.3
  EXPECT_NEAR((c0.obstacle_centroid - Vec3(2.0, 1.0, 3.0)).norm(), 0.0, 1e-15);
  EXPECT_EQ(c0.manipulator_points, 40);
  const CylinderProximity& c1 = f.cylinders[1];
  EXPECT_EQ(c1.obstacle_points, 8);
  EXPECT_EQ(c1.min_distance_m, 0.20);
  EXPECT_EQ(c1.force, Vec3(0.5, 0.0, 0.0));
  EXPECT_NEAR(c1.application_point.z(), 0.3, 1e-15);
  EXPECT_EQ(c1.manipulator_points, 7);
  EXPECT_EQ(f.cylinders[2].obstacle_points, 0);
  EXPECT_EQ(f.cylinders[2].min_distance_m, std::numeric_limits<double>::infinity());
  EXPECT_EQ(f.cylinders[2].force, Vec3::Zero());
  EXPECT_EQ(f.cylinders[2].manipulator_points, 9);
  // Frame counts add up.
  EXPECT_EQ(f.valid_points, 170);
  EXPECT_EQ(f.ignored_points, 60 + 40);
  EXPECT_EQ(f.manipulator_points, 20);
  EXPECT_EQ(f.obstacle_points, 50);
  EXPECT_EQ(f.hidden_points, 4);
  EXPECT_EQ(f.invalid_points, 10 + 20);
}

// Obstacle points beyond the force law's reach (no force): the nearest sensor's points.
TEST(Fusion, WithoutForceTheNearestSensorsPointsStand) {
  ProximitySummary a = frame(50, 5, 0), b = frame(50, 5, 0);
  a.cylinders[0] = seen(5, 0.3, 0.0, Vec3::Zero(), 0.1, Vec3(1.0, 0.0, 0.0));
  b.cylinders[0] = seen(6, 0.2, 0.0, Vec3::Zero(), 0.4, Vec3(2.0, 0.0, 0.0));
  const std::array<ProximitySummary, 2> in{a, b};
  ProximitySummary f;
  fuse_proximity(in, f);
  EXPECT_EQ(f.cylinders[0].obstacle_points, 11);
  EXPECT_EQ(f.cylinders[0].min_distance_m, 0.2);
  EXPECT_EQ(f.cylinders[0].application_point, Vec3(0.0, 0.0, 0.4));
  EXPECT_EQ(f.cylinders[0].obstacle_centroid, Vec3(2.0, 0.0, 0.0));
}

TEST(Fusion, OneSensorIsCopiedUnchangedAndNoneIsEmpty) {
  ProximitySummary a = frame(70, 9, 2);
  a.cylinders[1] = seen(9, 0.3, 1.5, Vec3(0.2, 0.0, 0.0), 0.5, Vec3(1.0, 1.0, 1.0), 11);
  ProximitySummary f;
  fuse_proximity(std::span<const ProximitySummary>(&a, 1), f);
  EXPECT_EQ(f.cylinders[1].obstacle_points, 9);
  EXPECT_EQ(f.cylinders[1].application_point, a.cylinders[1].application_point);
  EXPECT_EQ(f.obstacle_points, 9);
  EXPECT_EQ(f.hidden_points, 2);
  EXPECT_EQ(f.invalid_points, 30);
  fuse_proximity({}, f);
  EXPECT_EQ(f.num_cylinders, 0);
  EXPECT_EQ(f.obstacle_points, 0);
}

}  // namespace
}  // namespace proxguard
