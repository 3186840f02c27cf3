// Contact hardness (proxguard/sim/contact.hpp, body_region.hpp): hand-computed contacts of a
// one-link arm (a uniform 3 kg rod, 1 m) with a sphere, a static obstacle and a box; the
// ISO/TS 15066 table's energy limits from its forces and spring constants; the obstacles' body
// regions; and the first contact of the paper demo without avoidance.
#include "proxguard/sim/contact.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "proxguard/core/error.hpp"
#include "proxguard/sim/simulation.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

/// One revolute joint about the base z axis; link 1 is 1 m along x (a uniform rod of 3 kg:
/// M = m L^2 / 3 = 1 kg m^2), with its capsule (radius 0.05 m) from the base to the tip. The VSJ
/// is the joint (stiffness 100 N m/rad).
RobotModel rod(const test::TempDir& dir, bool inertia = true) {
  const auto file = dir.path() / "rod.yaml";
  std::string text = R"(name: rod
convention: standard
joints:
  - name: yaw
    dh: {a_m: 1.0, alpha_rad: 0.0, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -3.0, position_max_rad: 3.0, velocity_max_rad_s: 1.5, acceleration_max_rad_s2: 5.0}
    inertia: {mass_kg: 3.0, com_m: [-0.5, 0, 0], inertia_kg_m2: [0.0001, 0.25, 0.25, 0, 0, 0]}
home: [0.0]
capsules:
  - {link: 1, from: [-1, 0, 0], to: [0, 0, 0], radius_m: 0.05}
cylinders:
  - {name: link, attached_link: 1, covered_links: [1, 1], radius_m: 0.1, length_m: 1.0,
     offset: {xyz: [-1, 0, 0], rpy: [0, pi/2, 0]}, repulsive_joints: [1]}
preparatory: {vsj_joint: 1, vsj_cylinder: link, soft_axis: [0, 1, 0], vsj_stiffness_nm_per_rad: 100}
)";
  if (!inertia) text.erase(text.find("    inertia:"), text.find("home:") - text.find("    inertia:"));
  std::ofstream(file) << text;
  return load_robot(file);
}

ObstacleSpec sphere(double radius, std::vector<Waypoint> path) {
  ObstacleSpec o;
  o.shape = ObstacleShape::kSphere;
  o.radius_m = radius;
  o.path = std::move(path);
  o.body_region = default_body_region(o.shape, o.radius_m);
  return o;
}

JointVec one(double v) {
  JointVec q(1);
  q(0) = v;
  return q;
}

TEST(BodyRegions, EnergyLimitsFollowFromTheForceAndSpringConstant) {
  // E = F^2 / (2 K), transient F = 2x quasi-static (the head: none).
  EXPECT_NEAR(body_region_limits(BodyRegion::kHand).energy_limit_j, 280.0 * 280.0 / (2 * 75e3), 1e-12);
  EXPECT_NEAR(body_region_limits(BodyRegion::kHand).energy_limit_j, 0.52267, 1e-5);
  EXPECT_NEAR(body_region_limits(BodyRegion::kForearm).energy_limit_j, 1.28, 1e-12);
  EXPECT_NEAR(body_region_limits(BodyRegion::kUpperArm).energy_limit_j, 1.5, 1e-12);
  EXPECT_NEAR(body_region_limits(BodyRegion::kChest).energy_limit_j, 1.568, 1e-12);
  EXPECT_EQ(body_region_limits(BodyRegion::kHead).energy_limit_j, 0.0);  // no transient contact permitted
  EXPECT_EQ(body_region_limits(BodyRegion::kChest).effective_mass_kg, 40.0);
  for (int i = 0; i < kNumBodyRegions; ++i) {
    const auto r = static_cast<BodyRegion>(i);
    EXPECT_EQ(body_region_limits(r).region, r);
    EXPECT_EQ(parse_body_region(to_string(r)), r);
  }
  EXPECT_FALSE(parse_body_region("knee").has_value());
}

TEST(BodyRegions, ObstaclesStandForARegionByShapeAndSize) {
  EXPECT_EQ(default_body_region(ObstacleShape::kSphere, 0.05), BodyRegion::kHand);
  EXPECT_EQ(default_body_region(ObstacleShape::kSphere, 0.08), BodyRegion::kHead);
  EXPECT_EQ(default_body_region(ObstacleShape::kCapsule, 0.04), BodyRegion::kForearm);
  EXPECT_EQ(default_body_region(ObstacleShape::kCapsule, 0.06), BodyRegion::kUpperArm);
  EXPECT_EQ(default_body_region(ObstacleShape::kBox, 0.05), BodyRegion::kChest);
  test::TempDir dir;
  const auto file = dir.path() / "s.yaml";
  std::ofstream(file)
      << "duration_s: 1\nobstacles:\n"
         "  - {shape: sphere, radius_m: 0.09, path: [{t: 0, xyz: [1, 0, 0]}]}\n"
         "  - {shape: sphere, radius_m: 0.09, body_region: chest, path: [{t: 0, xyz: [1, 0, 0]}]}\n";
  const Scenario s = load_scenario(file);
  EXPECT_EQ(s.obstacles[0].body_region, BodyRegion::kHead);
  EXPECT_EQ(s.obstacles[1].body_region, BodyRegion::kChest);
  std::ofstream(file)
      << "duration_s: 1\nobstacles:\n"
         "  - {shape: sphere, radius_m: 0.09, body_region: knee, path: [{t: 0, xyz: [1, 0, 0]}]}\n";
  try {
    (void)load_scenario(file);
    FAIL() << "knee accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(
        std::string(e.what()).find("obstacles[0].body_region: must be one of: hand, forearm, upper_arm, "
                                   "chest, head (got knee)"),
        std::string::npos)
        << e.what();
  }
}

TEST(Contact, ASphereHittingTheStillArmHandComputed) {
  // The sphere (r 0.05 m: a hand, m_H 0.6 kg) comes along -y at 1 m/s and has gone 5 mm into the
  // capsule over the rod's middle. n = +y, p = (0.5, 0.05, 0); dp/dq = z x p = (-0.05, 0.5, 0), so
  // m_R = M / 0.5^2 = 4 kg; mu = 1 / (1/0.6 + 1/4); E = mu / 2.
  test::TempDir dir;
  const RobotModel r = rod(dir);
  Scenario s;
  s.obstacles.push_back(sphere(0.05, {{0.0, Vec3(0.5, 1.0, 0)}, {1.0, Vec3(0.5, 0.0, 0)}}));
  LinkFrames f;
  forward_kinematics(r, one(0.0), f);
  const ContactMetrics c = measure_contact(s, 0.905, r, f, one(0.0));
  ASSERT_TRUE(c.valid);
  EXPECT_EQ(c.obstacle, 0);
  EXPECT_EQ(c.capsule, 0);
  EXPECT_EQ(c.link, 1);
  EXPECT_LT((c.normal - Vec3::UnitY()).norm(), 1e-6);
  EXPECT_LT((c.point_m - Vec3(0.5, 0.05, 0)).norm(), 1e-6);
  EXPECT_NEAR(c.normal_speed_m_s, 1.0, 1e-6);
  EXPECT_NEAR(c.arm_speed_m_s, 0.0, 1e-12);
  EXPECT_NEAR(c.robot_mass_kg, 4.0, 1e-5);
  EXPECT_EQ(c.region, BodyRegion::kHand);
  const double mu = 1.0 / (1.0 / 0.6 + 1.0 / 4.0);
  EXPECT_NEAR(c.reduced_mass_kg, mu, 1e-6);
  EXPECT_NEAR(c.energy_j, 0.5 * mu, 1e-6);
  EXPECT_TRUE(c.energy_known);
  EXPECT_TRUE(c.within_limit);  // 0.261 J <= 0.523 J
  // The VSJ (the only joint) moves p along (-0.05, 0.5, 0): a = 0.5 / |.|; C = 0.5^2 / 100.
  EXPECT_NEAR(c.vsj_alignment, 0.5 / std::hypot(0.05, 0.5), 1e-6);
  EXPECT_NEAR(c.vsj_compliance_m_per_n, 0.25 / 100.0, 1e-8);
}

TEST(Contact, TheArmMovingIntoAStillObstacle) {
  // The sphere stands; the arm turns at 0.5 rad/s toward it: v_n = 0.5 * 0.5 m/s.
  test::TempDir dir;
  const RobotModel r = rod(dir);
  Scenario s;
  s.obstacles.push_back(sphere(0.05, {{0.0, Vec3(0.5, 0.095, 0)}}));
  LinkFrames f;
  forward_kinematics(r, one(0.0), f);
  const ContactMetrics c = measure_contact(s, 3.0, r, f, one(0.5));
  ASSERT_TRUE(c.valid);
  EXPECT_NEAR(c.arm_speed_m_s, 0.25, 1e-6);
  EXPECT_NEAR(c.normal_speed_m_s, 0.25, 1e-6);
  const double mu = 1.0 / (1.0 / 0.6 + 1.0 / 4.0);
  EXPECT_NEAR(c.energy_j, 0.5 * mu * 0.0625, 1e-6);
  // Turning away: the contact separates, no energy.
  const ContactMetrics away = measure_contact(s, 3.0, r, f, one(-0.5));
  EXPECT_NEAR(away.normal_speed_m_s, -0.25, 1e-6);
  EXPECT_EQ(away.energy_j, 0.0);
}

TEST(Contact, ABoxAgainstTheTipMeetsTheRigidArm) {
  // A box (the chest, m_H 40 kg) comes along -x at 0.5 m/s onto the end cap: n = +x, along the
  // rod, which no joint moves that way: m_R = +inf, mu = m_H, E = 40 * 0.25 / 2 = 5 J > 1.568 J.
  test::TempDir dir;
  const RobotModel r = rod(dir);
  Scenario s;
  ObstacleSpec box;
  box.shape = ObstacleShape::kBox;
  box.half_extents_m = Vec3(0.1, 0.2, 0.2);
  box.path = {{0.0, Vec3(2.145, 0, 0)}, {2.0, Vec3(1.145, 0, 0)}};
  box.body_region = default_body_region(box.shape, 0.0);
  s.obstacles.push_back(box);
  LinkFrames f;
  forward_kinematics(r, one(0.0), f);
  const ContactMetrics c = measure_contact(s, 2.0 - 1e-9, r, f, one(0.0));
  ASSERT_TRUE(c.valid);
  EXPECT_EQ(c.region, BodyRegion::kChest);
  EXPECT_LT((c.normal - Vec3::UnitX()).norm(), 1e-6);
  EXPECT_LT((c.point_m - Vec3(1.05, 0, 0)).norm(), 1e-6);
  EXPECT_NEAR(c.normal_speed_m_s, 0.5, 1e-6);
  EXPECT_TRUE(std::isinf(c.robot_mass_kg));
  EXPECT_EQ(c.reduced_mass_kg, 40.0);
  EXPECT_NEAR(c.energy_j, 5.0, 1e-5);
  EXPECT_FALSE(c.within_limit);
  // Along the rod the VSJ cannot yield: a = 0, C = 0.
  EXPECT_NEAR(c.vsj_alignment, 0.0, 1e-6);
  EXPECT_NEAR(c.vsj_compliance_m_per_n, 0.0, 1e-9);
}

TEST(Contact, WithoutInertiasTheEnergyIsUnknownNotAboveTheLimit) {
  test::TempDir dir;
  const RobotModel r = rod(dir, false);
  ASSERT_FALSE(r.has_inertia);
  Scenario s;
  s.obstacles.push_back(sphere(0.05, {{0.0, Vec3(0.5, 1.0, 0)}, {1.0, Vec3(0.5, 0.0, 0)}}));
  LinkFrames f;
  forward_kinematics(r, one(0.0), f);
  const ContactMetrics c = measure_contact(s, 0.905, r, f, one(0.0));
  ASSERT_TRUE(c.valid);
  EXPECT_NEAR(c.normal_speed_m_s, 1.0, 1e-6);  // the kinematics do not need inertias
  EXPECT_TRUE(std::isnan(c.robot_mass_kg));
  EXPECT_TRUE(std::isnan(c.energy_j));
  EXPECT_FALSE(c.energy_known);
  EXPECT_FALSE(c.within_limit);
}

TEST(Contact, NoObstacleIsNoContact) {
  test::TempDir dir;
  const RobotModel r = rod(dir);
  LinkFrames f;
  forward_kinematics(r, one(0.0), f);
  EXPECT_FALSE(measure_contact(Scenario{}, 0.0, r, f, one(0.0)).valid);
}

TEST(Contact, ThePaperDemoWithoutAvoidanceHitsTheStillArm) {
  // The ball (r 0.07 m: a head by default) comes along -y at 0.36 m/s onto the arm, which does
  // not move without avoidance: v_n is the ball's speed along the normal, E = mu v_n^2 / 2.
  const SimulationResult r = simulate_files(test::source_dir() / "config/proxguard.yaml",
                                            test::source_dir() / "config/scenarios/paper-demo.yaml",
                                            Baseline::kNone, 1, {}, nullptr, true);
  const ContactMetrics& c = r.contact;
  ASSERT_TRUE(c.valid);
  EXPECT_NEAR(c.t_s, r.first_collision_s, 1.0 / 30.0 + 1e-9);
  EXPECT_EQ(c.region, BodyRegion::kHead);
  EXPECT_NEAR(c.arm_speed_m_s, 0.0, 1e-9);
  EXPECT_GT(c.normal_speed_m_s, 0.0);
  EXPECT_LE(c.normal_speed_m_s, 0.36 + 1e-9);
  EXPECT_GT(c.robot_mass_kg, 0.0);
  EXPECT_TRUE(std::isfinite(c.robot_mass_kg));
  EXPECT_DOUBLE_EQ(c.reduced_mass_kg, 1.0 / (1.0 / 4.4 + 1.0 / c.robot_mass_kg));
  EXPECT_DOUBLE_EQ(c.energy_j, 0.5 * c.reduced_mass_kg * c.normal_speed_m_s * c.normal_speed_m_s);
  EXPECT_TRUE(c.energy_known);
  EXPECT_FALSE(c.within_limit);  // a head: no transient contact is within the limit
  EXPECT_NEAR(c.normal.norm(), 1.0, 1e-9);
}

}  // namespace
}  // namespace proxguard
