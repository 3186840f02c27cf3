// Fusion of per-sensor proximity summaries (fusion.hpp): hand-made summaries with the fused
// result written out by hand.
#include "proxguard/perception/fusion.hpp"

#include <gtest/gtest.h>

#include <array>
#include <limits>

namespace proxguard {
namespace {

CylinderProximity seen(int obstacles, double distance, double fsum, double fx, int manipulator = 0) {
  CylinderProximity c;
  c.obstacle_points = obstacles;
  c.hidden_points = obstacles / 4;
  c.obstacle_area_m2 = 0.001 * obstacles;
  c.min_distance_m = distance;
  c.min_point = Vec3(distance, 0.0, 0.0);
  c.force = Vec3(fx, 0.0, 0.0);
  c.force_magnitude_sum = fsum;
  c.application_point = Vec3(0.0, 0.0, distance);
  c.obstacle_centroid = Vec3(1.0, distance, 0.0);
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

void expect_same(const CylinderProximity& a, const CylinderProximity& b, int manipulator) {
  EXPECT_EQ(a.obstacle_points, b.obstacle_points);
  EXPECT_EQ(a.hidden_points, b.hidden_points);
  EXPECT_EQ(a.obstacle_area_m2, b.obstacle_area_m2);
  EXPECT_EQ(a.min_distance_m, b.min_distance_m);
  EXPECT_EQ(a.min_point, b.min_point);
  EXPECT_EQ(a.force, b.force);
  EXPECT_EQ(a.force_magnitude_sum, b.force_magnitude_sum);
  EXPECT_EQ(a.application_point, b.application_point);
  EXPECT_EQ(a.obstacle_centroid, b.obstacle_centroid);
  EXPECT_EQ(a.manipulator_points, manipulator);
}

TEST(Fusion, EachCylinderTakesTheSensorWithTheNearestObstacleWhole) {
  ProximitySummary a = frame(90, 20, 4);
  ProximitySummary b = frame(80, 30, 0);
  // Cylinder 0: a at 0.10 m, b at 0.05 m -> b. Cylinder 1: only a sees it -> a (b's 0 points
  // at +inf do not count). Cylinder 2: nobody -> empty, manipulator points the larger.
  a.cylinders[0] = seen(12, 0.10, 3.0, 1.0, 40);
  b.cylinders[0] = seen(30, 0.05, 2.0, -2.0, 25);
  a.cylinders[1] = seen(8, 0.20, 1.0, 0.5, 5);
  b.cylinders[1].manipulator_points = 7;
  a.cylinders[2].manipulator_points = 3;
  b.cylinders[2].manipulator_points = 9;
  const std::array<ProximitySummary, 2> in{a, b};
  ProximitySummary f;
  fuse_proximity(in, f);
  EXPECT_EQ(f.num_cylinders, 3);
  expect_same(f.cylinders[0], b.cylinders[0], 40);
  expect_same(f.cylinders[1], a.cylinders[1], 7);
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

TEST(Fusion, TiesGoToTheLargerForceThenTheEarlierSensor) {
  ProximitySummary a = frame(50, 5, 0), b = frame(50, 5, 0), c = frame(50, 5, 0);
  a.cylinders[0] = seen(5, 0.1, 1.0, 1.0);
  b.cylinders[0] = seen(6, 0.1, 2.0, 2.0);
  c.cylinders[0] = seen(7, 0.1, 2.0, 3.0);
  const std::array<ProximitySummary, 3> in{a, b, c};
  ProximitySummary f;
  fuse_proximity(in, f);
  expect_same(f.cylinders[0], b.cylinders[0], 0);
}

TEST(Fusion, OneSensorIsCopiedUnchanged) {
  ProximitySummary a = frame(70, 9, 2);
  a.cylinders[1] = seen(9, 0.3, 1.5, 0.2, 11);
  ProximitySummary f;
  fuse_proximity(std::span<const ProximitySummary>(&a, 1), f);
  expect_same(f.cylinders[1], a.cylinders[1], 11);
  EXPECT_EQ(f.obstacle_points, 9);
  EXPECT_EQ(f.hidden_points, 2);
  EXPECT_EQ(f.invalid_points, 30);
}

}  // namespace
}  // namespace proxguard
