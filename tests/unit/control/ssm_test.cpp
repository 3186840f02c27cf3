// Speed and separation monitoring (ssm.hpp): S_p against hand-computed cases on a one-joint
// arm, the alpha-beta filter of the separation against a hand-run recursion and its settling,
// the protective stop's latch, and, over seeded random steps of the real controller on the
// SS-Arm, that a scaled command never moves a joint faster, never reverses one and stays
// inside the controller's limits.
#include "proxguard/control/ssm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "proxguard/control/controller.hpp"
#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

/// One revolute joint about the base z axis; link 1 is 1 m along x. The cylinder (radius 0.1 m)
/// runs from the base origin along the link: at q = 0 its axis is the segment (0..1, 0, 0), and
/// a point at x on it moves with (0, x, 0) m/rad.
RobotModel one_joint_arm(const test::TempDir& dir) {
  const auto file = dir.path() / "one-joint.yaml";
  std::ofstream(file) << R"(name: one-joint
convention: standard
joints:
  - name: yaw
    dh: {a_m: 1.0, alpha_rad: 0.0, d_m: 0.0, theta_offset_rad: 0.0}
    limits: {position_min_rad: -3.0, position_max_rad: 3.0, velocity_max_rad_s: 1.5, acceleration_max_rad_s2: 5.0}
home: [0.0]
flange: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
tool: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
capsules:
  - {link: 1, from: [-1, 0, 0], to: [0, 0, 0], radius_m: 0.05}
cylinders:
  - name: link
    attached_link: 1
    covered_links: [1, 1]
    radius_m: 0.1
    length_m: 1.0
    offset: {xyz: [-1, 0, 0], rpy: [0, pi/2, 0]}
    repulsive_joints: [1]
)";
  return load_robot(file);
}

SsmConfig hand_config(HumanSpeed speed, bool retreat = false) {
  SsmConfig c;
  c.human_speed = speed;
  c.retreat = retreat;            // false: eq. (1) for every motion (the hand-computed cases below)
  c.intrusion_distance_m = 0.05;  // C
  c.sensor_uncertainty_m = 0.02;  // Z_d
  c.robot_uncertainty_m = 0.01;   // Z_r
  c.resume_margin_m = 0.05;
  return c;
}

/// An obstacle at separation d beside the point x = 0.5 of the axis, on the +y side.
ProximitySummary beside(double d) {
  ProximitySummary s;
  s.num_cylinders = 1;
  s.cylinders[0].obstacle_points = 100;
  s.cylinders[0].min_distance_m = d;
  s.cylinders[0].min_point = Vec3(0.5, 0.1 + d, 0.0);
  return s;
}

JointVec one(double v) {
  JointVec q(1);
  q << v;
  return q;
}

constexpr double kTr = 0.1;  // T_r of the hand-computed cases, s

TEST(Ssm, OneJointArmMovesItsCylinderAsAssumed) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  LinkFrames f;
  forward_kinematics(m, one(0.0), f);
  const Iso3 c = cylinder_frame(m, f, 0);
  EXPECT_NEAR((c.translation() - Vec3::Zero()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((c.linear().col(2) - Vec3::UnitX()).norm(), 0.0, 1e-12);
}

// A person standing still (measured speed 0) beside an arm at rest: S_p = C + Z_d + Z_r = 0.08 m.
TEST(Ssm, StandingPersonBesideAnArmAtRest) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  SsmSupervisor ssm(m, hand_config(HumanSpeed::kMeasured));
  ObstacleMotionFilter motion(0.5, 1.0 / 6.0);
  for (int i = 0; i < 10; ++i) motion.update(beside(0.5), 1.0 / 30.0);
  ASSERT_TRUE(motion.cylinder(0).has_rate());
  EXPECT_NEAR(motion.cylinder(0).closing_speed_m_s, 0.0, 1e-12);
  SsmAssessment a;
  ssm.assess(beside(0.5), motion, one(0.0), one(0.0), one(0.0), kTr, a);
  ASSERT_TRUE(a.cylinders[0].active);
  EXPECT_NEAR(a.cylinders[0].human_speed_m_s, 0.0, 1e-12);
  EXPECT_NEAR(a.cylinders[0].stop_distance_m, 0.08, 1e-12);
  EXPECT_NEAR(a.cylinders[0].protective_m, 0.08, 1e-12);
  EXPECT_EQ(a.scale, 1.0);
  EXPECT_FALSE(a.inside_stop);
  ssm.assess(beside(0.07), motion, one(0.0), one(0.0), one(0.0), kTr, a);
  EXPECT_TRUE(a.inside_stop);
  EXPECT_EQ(a.scale, 0.0);
  EXPECT_EQ(a.limiting, 0);
}

// ISO 13855's speeds: 1.6 m/s from 0.5 m on, 2.0 m/s closer. Arm at rest:
// S_p = v_h T_r + 0.08 = 0.24 m (d = 0.6 m) and 0.28 m (d = 0.45 m).
TEST(Ssm, StandardApproachSpeedArmAtRest) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  SsmSupervisor ssm(m, hand_config(HumanSpeed::kStandard));
  ObstacleMotionFilter motion(0.5, 1.0 / 6.0);
  SsmAssessment a;
  ssm.assess(beside(0.6), motion, one(0.0), one(0.0), one(0.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].human_speed_m_s, 1.6, 1e-12);
  EXPECT_NEAR(a.cylinders[0].protective_m, 0.24, 1e-12);
  ssm.assess(beside(0.45), motion, one(0.0), one(0.0), one(0.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].human_speed_m_s, 2.0, 1e-12);
  EXPECT_NEAR(a.cylinders[0].protective_m, 0.28, 1e-12);
  // Measured speed without a rate yet (first frame of the obstacle): the standard's.
  SsmSupervisor measured(m, hand_config(HumanSpeed::kMeasured));
  motion.update(beside(0.6), 1.0 / 30.0);
  measured.assess(beside(0.6), motion, one(0.0), one(0.0), one(0.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].human_speed_m_s, 1.6, 1e-12);
}

// The arm moving towards the person at 1 rad/s (the closest axis point at 0.5 m/s):
// T_s = 1 / 5 = 0.2 s, S_s = 0.5 m/rad * 1^2 / (2 * 5) = 0.05 m, S_r = 0.5 * 0.1 = 0.05 m,
// S_h = 1.6 * (0.1 + 0.2) = 0.48 m: S_p = 0.48 + 0.05 + 0.05 + 0.08 = 0.66 m. At d = 0.6 m the
// scale s solves 0.05 s^2 + 0.37 s + 0.24 = 0.6: s = (-0.37 + sqrt(0.37^2 + 4 * 0.05 * 0.36)) / 0.1.
TEST(Ssm, ArmMovingTowardsThePersonIsScaled) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  SsmSupervisor ssm(m, hand_config(HumanSpeed::kStandard));
  ObstacleMotionFilter motion(0.5, 1.0 / 6.0);
  SsmAssessment a;
  ssm.assess(beside(0.6), motion, one(0.0), one(1.0), one(1.0), kTr, a);
  const SsmCylinder& c = a.cylinders[0];
  EXPECT_NEAR(c.robot_speed_m_s, 0.5, 1e-12);
  EXPECT_NEAR(c.stopping_time_s, 0.2, 1e-12);
  EXPECT_NEAR(c.stopping_distance_m, 0.05, 1e-12);
  EXPECT_NEAR(c.stop_distance_m, 0.24, 1e-12);
  EXPECT_NEAR(c.protective_m, 0.66, 1e-12);
  const double s = (-0.37 + std::sqrt(0.37 * 0.37 + 4.0 * 0.05 * 0.36)) / 0.1;
  EXPECT_NEAR(s, 0.870558, 1e-6);
  EXPECT_NEAR(c.scale, s, 1e-12);
  EXPECT_NEAR(a.scale, s, 1e-12);
  // S_p(s) = d at that scale (T_s and S_r scale with s, S_s with s^2).
  EXPECT_NEAR(0.24 + (1.6 * 0.2 + 0.5 * 0.1) * s + 0.05 * s * s, 0.6, 1e-12);
}

// Moving away at 1 rad/s: S_r and S_s are directed, so they count against S_p
// (v_r = -0.5 m/s, S_s = -0.05 m), but the person closes in while the arm stops:
// S_p = 0.24 + 1.6 * 0.2 - 0.5 * 0.1 - 0.05 = 0.46 m. At d = 0.45 m (2.0 m/s: A = 0.28,
// B = 2.0 * 0.2 - 0.05 = 0.35, D = -0.05) S_p(1) = 0.58 m and s solves
// -0.05 s^2 + 0.35 s - 0.17 = 0: s = (7 - sqrt(49 - 13.6)) / 2.
// (Without ssm.retreat: RetreatIsNotLimitedAnApproachStillIs shows the default.)
TEST(Ssm, ArmMovingAwayIsCreditedButStillScaled) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  SsmSupervisor ssm(m, hand_config(HumanSpeed::kStandard));
  ObstacleMotionFilter motion(0.5, 1.0 / 6.0);
  SsmAssessment a;
  ssm.assess(beside(0.6), motion, one(0.0), one(-1.0), one(-1.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].robot_speed_m_s, -0.5, 1e-12);
  EXPECT_NEAR(a.cylinders[0].stopping_distance_m, -0.05, 1e-12);
  EXPECT_NEAR(a.cylinders[0].protective_m, 0.46, 1e-12);
  EXPECT_EQ(a.scale, 1.0);
  ssm.assess(beside(0.45), motion, one(0.0), one(-1.0), one(-1.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].protective_m, 0.58, 1e-12);
  EXPECT_NEAR(a.scale, (7.0 - std::sqrt(49.0 - 13.6)) / 2.0, 1e-12);
  EXPECT_FALSE(a.inside_stop);
  // Closer than A = 0.28 m the escape may go on as long as some speed keeps S_p(s) <= d:
  // at d = 0.27 m, -0.05 s^2 + 0.35 s + 0.01 > 0 for every s in [0, 1]: protective stop.
  ssm.assess(beside(0.27), motion, one(0.0), one(-1.0), one(-1.0), kTr, a);
  EXPECT_TRUE(a.inside_stop);
  EXPECT_EQ(a.scale, 0.0);
}

// A fast escape is credited below A: moving away at 3 rad/s (v_r = -1.5 m/s, T_s = 0.6 s,
// S_s = 0.5 * -9 / 10 = -0.45 m) with a person at 2.0 m/s: B = 1.2 - 0.15 = 1.05, D = -0.45,
// S_p(1) = 0.28 + 1.05 - 0.45 = 0.88 m; at d = 0.2 m < A no s in [0, 1] reaches S_p(s) <= d
// (S_p(s) >= min(S_p(0), S_p(1)) = 0.28): stop. With a slow person (measured 0.1 m/s) and
// d = 0.05 m: A = 0.09, B = 0.06 - 0.15 = -0.09, D = -0.45: S_p(1) = -0.45 <= d: full speed.
TEST(Ssm, FastEscapeFromASlowPersonIsNotStopped) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  SsmSupervisor standard(m, hand_config(HumanSpeed::kStandard));
  ObstacleMotionFilter motion(0.5, 1.0 / 6.0);
  SsmAssessment a;
  standard.assess(beside(0.2), motion, one(0.0), one(-3.0), one(-3.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].protective_m, 0.88, 1e-12);
  EXPECT_TRUE(a.inside_stop);
  SsmSupervisor measured(m, hand_config(HumanSpeed::kMeasured));
  const double dt = 1.0 / 30.0;
  double d = 0.2;
  // The separation closes at 0.1 m/s - (-1.5 m/s) ... the filter sees the person's 0.1 m/s plus
  // the arm's own -1.5 m/s (moving away): d grows at 1.4 m/s.
  for (int i = 0; i < 40; ++i, d += 1.4 * dt) motion.update(beside(d), dt);
  measured.assess(beside(0.05), motion, one(0.0), one(-3.0), one(-3.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].human_speed_m_s, 0.1, 1e-6);
  EXPECT_NEAR(a.cylinders[0].protective_m, 0.09 - 0.09 - 0.45, 1e-6);
  EXPECT_EQ(a.scale, 1.0);
  EXPECT_FALSE(a.inside_stop);
}

// ssm.retreat: the same escape as above (1 rad/s away, v_r = -0.5 m/s, S_s = -0.05 m) is not
// limited at all, inside A = 0.28 m too, while its S_p is still reported; the approach of
// ArmMovingTowardsThePersonIsScaled is scaled exactly as without it; an arm at rest is not
// retreating (nothing moves), so a person closer than A still stops it.
TEST(Ssm, RetreatIsNotLimitedAnApproachStillIs) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  SsmSupervisor ssm(m, hand_config(HumanSpeed::kStandard, true));
  ObstacleMotionFilter motion(0.5, 1.0 / 6.0);
  SsmAssessment a;
  for (const double d : {0.45, 0.27, 0.05}) {
    ssm.assess(beside(d), motion, one(0.0), one(-1.0), one(-1.0), kTr, a);
    EXPECT_TRUE(a.cylinders[0].retreating) << d;
    EXPECT_EQ(a.cylinders[0].scale, 1.0) << d;
    EXPECT_EQ(a.scale, 1.0) << d;
    EXPECT_EQ(a.limiting, -1) << d;
    EXPECT_FALSE(a.inside_stop) << d;
  }
  ssm.assess(beside(0.45), motion, one(0.0), one(-1.0), one(-1.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].protective_m, 0.58, 1e-12);
  ssm.assess(beside(0.6), motion, one(0.0), one(1.0), one(1.0), kTr, a);
  EXPECT_FALSE(a.cylinders[0].retreating);
  EXPECT_NEAR(a.scale, (-0.37 + std::sqrt(0.37 * 0.37 + 4.0 * 0.05 * 0.36)) / 0.1, 1e-12);
  ssm.assess(beside(0.27), motion, one(0.0), one(0.0), one(0.0), kTr, a);
  EXPECT_FALSE(a.cylinders[0].retreating);
  EXPECT_TRUE(a.inside_stop);
}

// A protective stop latched with the arm at rest (standard speeds, d = 0.27 m < A = 0.28 m):
// with ssm.retreat a command that moves the cylinder away (-0.01 rad in 1/30 s) goes unscaled
// (retreat, not hold) and the stop stays latched; a command towards the person, or no motion,
// is held (scale 0). Without ssm.retreat the retreat is held too. Once the person is beyond
// A + resume margin (0.33 m) the stop ends and commands are scaled as usual.
TEST(Ssm, LatchedStopLetsOnlyARetreatGo) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  const double dt = 1.0 / 30.0;
  for (const bool retreat : {true, false}) {
    SCOPED_TRACE(retreat ? "retreat" : "no retreat");
    SsmSupervisor ssm(m, hand_config(HumanSpeed::kStandard, retreat));
    ObstacleMotionFilter motion(0.5, 1.0 / 6.0);
    SsmAssessment a;
    ASSERT_TRUE(ssm.update_stop(beside(0.27), motion, one(0.0), one(0.0), kTr, a));
    const double away = ssm.scale_for(beside(0.27), motion, one(0.0), one(0.0), one(-0.01), dt, kTr, a);
    if (retreat) {
      EXPECT_EQ(away, 1.0);
      EXPECT_TRUE(a.retreat);
      EXPECT_FALSE(a.hold);
    } else {
      EXPECT_EQ(away, 0.0);
      EXPECT_TRUE(a.hold);
      EXPECT_FALSE(a.retreat);
    }
    EXPECT_TRUE(ssm.stopped());
    EXPECT_EQ(ssm.scale_for(beside(0.27), motion, one(0.0), one(0.0), one(0.01), dt, kTr, a), 0.0);
    EXPECT_TRUE(a.hold);
    EXPECT_FALSE(a.retreat);
    EXPECT_EQ(a.limiting, 0);
    EXPECT_EQ(ssm.scale_for(beside(0.27), motion, one(0.0), one(0.0), one(0.0), dt, kTr, a), 0.0);
    EXPECT_TRUE(a.hold);
    // A command that cannot be judged (no step length) is held too.
    EXPECT_EQ(ssm.scale_for(beside(0.27), motion, one(0.0), one(0.0), one(-0.01), 0.0, kTr, a), 0.0);
    EXPECT_TRUE(a.hold);
    // Inside the resume margin the stop holds on (0.30 < 0.28 + 0.05).
    ASSERT_TRUE(ssm.update_stop(beside(0.30), motion, one(0.0), one(0.0), kTr, a));
    EXPECT_EQ(ssm.scale_for(beside(0.30), motion, one(0.0), one(0.0), one(0.01), dt, kTr, a), 0.0);
    // Released: a slow approach (0.3 rad/s) at 0.34 m is scaled, not held.
    ASSERT_FALSE(ssm.update_stop(beside(0.34), motion, one(0.0), one(0.0), kTr, a));
    const double s = ssm.scale_for(beside(0.34), motion, one(0.0), one(0.0), one(0.01), dt, kTr, a);
    EXPECT_GT(s, 0.0);
    EXPECT_FALSE(a.hold);
  }
}

// Measured human speed: the closing speed of the separation minus the arm's own part. A
// person walking at 1 m/s towards an arm at rest; then the same closing speed while the arm
// moves towards the person at 0.5 m/s: the person's own speed is 0.5 m/s.
TEST(Ssm, MeasuredHumanSpeedIsTheClosingSpeedWithoutTheArms) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  SsmSupervisor ssm(m, hand_config(HumanSpeed::kMeasured));
  ObstacleMotionFilter motion(0.5, 1.0 / 6.0);
  const double dt = 1.0 / 30.0;
  double d = 1.0;
  for (int i = 0; i < 30; ++i, d -= 1.0 * dt) motion.update(beside(d), dt);
  EXPECT_NEAR(motion.cylinder(0).closing_speed_m_s, 1.0, 1e-9);
  SsmAssessment a;
  ssm.assess(beside(d), motion, one(0.0), one(0.0), one(0.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].human_speed_m_s, 1.0, 1e-9);
  EXPECT_NEAR(a.cylinders[0].stop_distance_m, 1.0 * kTr + 0.08, 1e-9);
  ssm.assess(beside(d), motion, one(0.0), one(1.0), one(1.0), kTr, a);
  EXPECT_NEAR(a.cylinders[0].human_speed_m_s, 0.5, 1e-9);
}

// The filter against the recursion written out by hand for three frames, then its settling
// after a step of the closing speed (the figure its header states).
TEST(Ssm, AlphaBetaFilterMatchesTheRecursionAndSettles) {
  ObstacleMotionFilter f(0.5, 0.25);
  const double dt = 0.1;
  f.update(beside(1.0), dt);  // x = 1
  EXPECT_FALSE(f.cylinder(0).has_rate());
  EXPECT_EQ(f.cylinder(0).closing_speed_m_s, 0.0);
  f.update(beside(0.9), dt);  // v = (0.9 - 1) / 0.1 = -1, x = 0.9
  EXPECT_NEAR(f.cylinder(0).closing_speed_m_s, 1.0, 1e-12);
  EXPECT_NEAR(f.cylinder(0).time_to_contact_s, 0.9, 1e-12);
  f.update(beside(0.85), dt);  // pred 0.8, r = 0.05: x = 0.825, v = -1 + 0.25 * 0.05 / 0.1 = -0.875
  EXPECT_NEAR(f.cylinder(0).distance_m, 0.825, 1e-12);
  EXPECT_NEAR(f.cylinder(0).closing_speed_m_s, 0.875, 1e-12);
  // A frame without the obstacle resets the cylinder.
  ProximitySummary none;
  none.num_cylinders = 1;
  f.update(none, dt);
  EXPECT_FALSE(f.cylinder(0).valid);
  EXPECT_EQ(f.cylinder(0).frames, 0);
  EXPECT_TRUE(std::isinf(f.cylinder(0).time_to_contact_s));

  // Defaults: a person at rest for 5 frames, then approaching at 0.5 m/s.
  ObstacleMotionFilter g(0.5, 1.0 / 6.0);
  const double t = 1.0 / 30.0;
  int settled_after = -1;
  double worst_after = 0.0;
  for (int k = 0; k < 60; ++k) {
    const double d = k < 5 ? 1.0 : 1.0 - 0.5 * (k - 5) * t;
    g.update(beside(d), t);
    const double err = std::abs(g.cylinder(0).closing_speed_m_s - 0.5) / 0.5;
    if (k >= 5 + 6) worst_after = std::max(worst_after, err);
    if (k >= 5 && err <= 0.05 && settled_after < 0) settled_after = k - 5;
  }
  EXPECT_EQ(settled_after, 6);
  EXPECT_LT(worst_after, 0.05);
}

TEST(Ssm, ProtectiveStopLatchesUntilTheMarginIsRestored) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  SsmSupervisor ssm(m, hand_config(HumanSpeed::kStandard));
  ObstacleMotionFilter motion(0.5, 1.0 / 6.0);
  SsmAssessment a;
  // Standard speed at rest: A = 0.24 m from 0.5 m on, 2.0 * 0.1 + 0.08 = 0.28 m closer.
  EXPECT_FALSE(ssm.update_stop(beside(0.30), motion, one(0.0), one(0.0), kTr, a));
  EXPECT_TRUE(ssm.update_stop(beside(0.27), motion, one(0.0), one(0.0), kTr, a));
  EXPECT_TRUE(ssm.update_stop(beside(0.30), motion, one(0.0), one(0.0), kTr, a));  // < 0.28 + 0.05
  EXPECT_FALSE(ssm.update_stop(beside(0.34), motion, one(0.0), one(0.0), kTr, a));
  EXPECT_TRUE(ssm.update_stop(beside(0.1), motion, one(0.0), one(0.0), kTr, a));
  ProximitySummary none;
  none.num_cylinders = 1;
  EXPECT_FALSE(ssm.update_stop(none, motion, one(0.0), one(0.0), kTr, a));  // the obstacle left
  SsmConfig off = hand_config(HumanSpeed::kStandard);
  off.enabled = false;
  SsmSupervisor disabled(m, off);
  EXPECT_FALSE(disabled.update_stop(beside(0.01), motion, one(0.0), one(0.0), kTr, a));
  EXPECT_EQ(disabled.scale_for(beside(0.01), motion, one(0.0), one(0.0), one(0.1), 0.033, kTr, a), 1.0);
}

// The one-joint arm's cylinder (radius 0.1 m) with the defaults: T_r = 0.033 + 0.002 + 1/30,
// at rest S_p = 2.0 T_r + 0.08 = 0.2173 m, so a sensing range below 0.3173 m is reported.
TEST(Ssm, ThinSensingBandIsReported) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  const SsmConfig c;
  const double at_rest = 2.0 * (0.033 + 0.002 + 1.0 / 30.0) + 0.08;
  const auto thin = ssm_sensing_shortfalls(m, c, 0.1 + at_rest - 0.001, 30.0);
  ASSERT_EQ(thin.size(), 1U);
  EXPECT_NE(thin[0].find("perception.sensing_range_m"), std::string::npos) << thin[0];
  EXPECT_NE(thin[0].find("cylinder link"), std::string::npos) << thin[0];
  EXPECT_TRUE(ssm_sensing_shortfalls(m, c, 0.1 + at_rest + 0.001, 30.0).empty());
  SsmConfig off;
  off.enabled = false;
  EXPECT_TRUE(ssm_sensing_shortfalls(m, off, 0.2, 30.0).empty());
}

TEST(Ssm, BadConfigIsRejectedByName) {
  test::TempDir dir;
  const RobotModel m = one_joint_arm(dir);
  SsmConfig c;
  c.intrusion_distance_m = -0.1;
  try {
    SsmSupervisor s(m, c);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("ssm.intrusion_distance_m"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ObstacleMotionFilter(0.0, 0.1), ConfigError);
  EXPECT_THROW(ObstacleMotionFilter(1.0, 2.0), ConfigError);
}

// Over seeded random poses, obstacles and scales on the SS-Arm with its real controller: the
// scaled command never moves a joint faster than the controller's and never reverses one, stays
// inside the acceleration box |u - v_prev| <= a dt / (4 - 2 beta) and the velocity limit, and
// the next step starts from it.
// Both without the task constraint and with it (then the wrist is re-levelled after the
// scaling; the random poses start tilted, so there the wrist's steps are mostly the levelling
// itself, which the scaling leaves alone within each joint's own step).
TEST(Ssm, ScaledCommandsNeverSpeedUpAnyJoint) {
  for (const bool constraint : {false, true}) {
    SCOPED_TRACE(constraint ? "task constraint" : "no task constraint");
    const RobotModel m = load_robot(test::source_dir() / "config/robots/ss-arm-1.yaml");
    ControlConfig cc;
    cc.task_constraint = constraint;
    std::mt19937_64 rng(20261220);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double dt = 1.0 / 30.0;
    const double beta = kKnotVelocityBlend;
    int scaled = 0;
    for (int trial = 0; trial < 200; ++trial) {
      Controller ctl(m, cc);
      JointVec q = m.home;
      for (int j = 0; j < m.num_joints; ++j) {
        const auto& l = m.limits[static_cast<std::size_t>(j)];
        q[j] = std::clamp(q[j] + 0.6 * (unit(rng) - 0.5), l.position_min_rad + 0.1, l.position_max_rad - 0.1);
      }
      ASSERT_TRUE(ctl.reset(q));
      ProximitySummary s;
      s.num_cylinders = m.num_cylinders;
      const int c = static_cast<int>(unit(rng) * m.num_cylinders);
      LinkFrames f;
      forward_kinematics(m, q, f);
      const Iso3 cf = cylinder_frame(m, f, c);
      const Vec3 axis_point = cf * Vec3(0.0, 0.0, 0.5 * m.cylinders[static_cast<std::size_t>(c)].length_m);
      const Vec3 obstacle = axis_point + cf.linear() * Vec3(0.3, 0.1 * (unit(rng) - 0.5), 0.0);
      auto& cp = s.cylinders[static_cast<std::size_t>(c)];
      cp.obstacle_points = 100;
      cp.obstacle_area_m2 = 0.01;
      cp.min_distance_m = (obstacle - axis_point).norm() - m.cylinders[static_cast<std::size_t>(c)].radius_m;
      cp.min_point = obstacle;
      cp.force = 20.0 * (axis_point - obstacle).normalized();
      cp.force_magnitude_sum = 20.0;
      cp.application_point = axis_point;
      cp.obstacle_centroid = obstacle;
      s.obstacle_points = 100;
      ControllerOutput out;
      // A few steps so that the arm moves (cap mode after cap_enter_frames), then scale one.
      const int steps = 3 + static_cast<int>(unit(rng) * 8);
      for (int k = 0; k < steps; ++k) ctl.step(s, ctl.last_command(), dt, out);
      const JointVec q_before = ctl.last_command();
      const JointVec v_before = ctl.last_velocity();
      ctl.step(s, q_before, dt, out);
      const JointVec u_cmd = (out.q_command - q_before) / dt;
      const double scale = trial % 10 == 0 ? 0.0 : unit(rng);
      ctl.scale_command(scale, dt, out);
      EXPECT_NE(out.flags & kFlagSsmScaled, 0U);
      for (int j = 0; j < m.num_joints; ++j) {
        const auto& l = m.limits[static_cast<std::size_t>(j)];
        const double u = (out.q_command[j] - q_before[j]) / dt;
        EXPECT_LE(std::abs(u), std::abs(u_cmd[j]) + 1e-12) << "trial " << trial << " joint " << j;
        EXPECT_GE(u * u_cmd[j], -1e-18) << "reversed: trial " << trial << " joint " << j;
        EXPECT_LE(std::abs(u - v_before[j]), l.acceleration_max_rad_s2 * dt / (4.0 - 2.0 * beta) + 1e-9)
            << "trial " << trial << " joint " << j;
        EXPECT_LE(std::abs(out.v_command[j]), l.velocity_max_rad_s + 1e-9);
        EXPECT_NEAR(out.v_command[j], u + beta * (u - v_before[j]), 1e-12);
      }
      EXPECT_EQ((ctl.last_command() - out.q_command).norm(), 0.0);
      EXPECT_EQ((ctl.last_velocity() - out.v_command).norm(), 0.0);
      bool slowed = false;
      for (int j = 0; j < m.num_joints; ++j)
        slowed = slowed || std::abs(out.q_command[j] - q_before[j]) < std::abs(u_cmd[j]) * dt - 1e-12;
      if (slowed) ++scaled;
    }
    EXPECT_GT(scaled, constraint ? 15 : 100);  // not vacuous: commands were slowed
  }
}

// scale 0 from steady motion brakes within the acceleration limit and no further; scale >= 1,
// a non-finite scale or a controller that has not stepped change nothing.
TEST(Ssm, ScaleZeroBrakesAtTheAccelerationLimit) {
  const RobotModel m = load_robot(test::source_dir() / "config/robots/ss-arm-1.yaml");
  Controller ctl(m, ControlConfig{});
  ControllerOutput out;
  ctl.scale_command(0.0, 0.033, out);  // before any step: nothing
  EXPECT_EQ(out.flags & kFlagSsmScaled, 0U);
  JointVec q = m.home;
  q[0] += 0.5;  // away from home: normal mode moves back at the limits
  ASSERT_TRUE(ctl.reset(q));
  ProximitySummary s;
  s.num_cylinders = m.num_cylinders;
  const double dt = 1.0 / 30.0;
  for (int k = 0; k < 10; ++k) ctl.step(s, ctl.last_command(), dt, out);
  const JointVec q_before = ctl.last_command();
  const JointVec v_before = ctl.last_velocity();
  ASSERT_GT(std::abs(v_before[0]), 0.1);
  ctl.step(s, q_before, dt, out);
  const JointVec unchanged = out.q_command;
  ctl.scale_command(1.0, dt, out);
  ctl.scale_command(std::numeric_limits<double>::quiet_NaN(), dt, out);
  EXPECT_EQ((out.q_command - unchanged).norm(), 0.0);
  ctl.scale_command(0.0, dt, out);
  const double a = m.limits[0].acceleration_max_rad_s2 * dt / (4.0 - 2.0 * kKnotVelocityBlend);
  const double u = (out.q_command[0] - q_before[0]) / dt;
  const double expected = v_before[0] > 0 ? std::max(0.0, v_before[0] - a) : std::min(0.0, v_before[0] + a);
  EXPECT_NEAR(u, expected, 2e-6 * a);  // the limiter keeps 1e-6 of the limit in reserve
}

}  // namespace
}  // namespace proxguard
