// Reactive controller: modes and hysteresis, return to the initial pose, repulsive and
// preparatory behaviour, the task constraint, limits over seeded random inputs (the command
// never violates them, and the PXI's Hermite generator then never has to limit), no allocation.
#include "proxguard/control/controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "proxguard/core/error.hpp"
#include "proxguard/sim/trajectory.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

constexpr double kDt = 0.033;

RobotModel ss_arm() { return load_robot(test::source_dir() / "config/robots/ss-arm-1.yaml"); }

ProximitySummary empty_summary(const RobotModel& m) {
  ProximitySummary s;
  s.num_cylinders = m.num_cylinders;
  return s;
}

/// An obstacle at `obstacle` (base frame) seen by cylinder `c` at the current command: force
/// pointing from the obstacle to the closest axis point, magnitude `force_n`.
ProximitySummary obstacle_summary(const RobotModel& m, const JointVec& q, int c, const Vec3& obstacle,
                                  double force_n) {
  ProximitySummary s = empty_summary(m);
  LinkFrames f;
  forward_kinematics(m, q, f);
  const Iso3 cf = cylinder_frame(m, f, c);
  const Vec3 z = cf.linear().col(2);
  const double t = std::clamp((obstacle - cf.translation()).dot(z), 0.0,
                              m.cylinders[static_cast<std::size_t>(c)].length_m);
  const Vec3 axis_point = cf.translation() + t * z;
  auto& cp = s.cylinders[static_cast<std::size_t>(c)];
  cp.obstacle_points = 100;
  cp.obstacle_area_m2 = 0.01;
  cp.min_distance_m = (obstacle - axis_point).norm() - m.cylinders[static_cast<std::size_t>(c)].radius_m;
  cp.min_point = obstacle;
  cp.force = force_n * (axis_point - obstacle).normalized();
  cp.force_magnitude_sum = force_n;
  cp.application_point = axis_point;
  cp.obstacle_centroid = obstacle;
  s.obstacle_points = 100;
  return s;
}

TEST(Controller, NameTables) {
  EXPECT_STREQ(to_string(ControllerMode::kNormal), "normal");
  EXPECT_STREQ(to_string(ControllerMode::kCap), "cap");
  EXPECT_STREQ(to_string(ControllerMode::kHold), "hold");
  EXPECT_STREQ(to_string(ControllerStatus::kConstraintFallback), "constraint_fallback");
  EXPECT_STREQ(to_string(ControllerStatus::kBadInput), "bad_input");
}

// A resynchronisation (PXI reconnect, tracking restart) at a displaced pose keeps the nominal
// (home) pose: normal mode returns home from there, each step within the velocity limit. The
// reset pose itself is kept as measured (within the limits, no clamp into their margin).
TEST(Controller, ResetKeepsTheNominalPoseAndReturnsHome) {
  const RobotModel m = ss_arm();
  ControlConfig c;
  c.task_constraint = false;
  Controller ctrl(m, c);
  JointVec displaced = m.home;
  displaced[0] += 1.0;
  ASSERT_TRUE(ctrl.reset(displaced));
  EXPECT_EQ(ctrl.nominal(), m.home);
  EXPECT_EQ(ctrl.last_command(), displaced);
  ControllerOutput out;
  JointVec q = displaced;
  for (int k = 0; k < 150; ++k) {
    ASSERT_NE(ctrl.step(empty_summary(m), q, kDt, out), ControllerStatus::kBadInput);
    for (int j = 0; j < m.num_joints; ++j) {
      ASSERT_LE(std::abs(out.q_command[j] - q[j]),
                m.limits[static_cast<std::size_t>(j)].velocity_max_rad_s * kDt + 1e-9)
          << "step " << k << " joint " << j;
    }
    q = out.q_command;
  }
  EXPECT_LT(std::abs(q[0] - m.home[0]), 1e-3) << "normal mode must return to home after a reset";
  // A pose in the margin band (0.05 rad) is not moved by the reset: the first command is one
  // limited step from it, towards the inside.
  JointVec edge = m.home;
  edge[0] = m.limits[0].position_max_rad - 0.01;
  ASSERT_TRUE(ctrl.reset(edge));
  EXPECT_DOUBLE_EQ(ctrl.last_command()[0], edge[0]);
  ctrl.step(empty_summary(m), edge, kDt, out);
  EXPECT_LE(out.q_command[0], edge[0]);
  EXPECT_GE(out.q_command[0], edge[0] - m.limits[0].velocity_max_rad_s * kDt - 1e-9);
  // Bad input changes nothing.
  JointVec bad = m.home;
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(ctrl.reset(bad));
  EXPECT_DOUBLE_EQ(ctrl.last_command()[0], out.q_command[0]);
}

TEST(Controller, NormalModeHoldsHomeUpright) {
  const RobotModel m = ss_arm();
  Controller ctrl(m, ControlConfig{});
  ControllerOutput out;
  JointVec q = m.home;
  for (int k = 0; k < 30; ++k) {
    ASSERT_NE(ctrl.step(empty_summary(m), q, kDt, out), ControllerStatus::kBadInput);
    q = out.q_command;
    EXPECT_EQ(out.mode, ControllerMode::kNormal);
  }
  EXPECT_LT((q - m.home).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT(out.tilt_rad, 1e-5);
}

TEST(Controller, HysteresisDoesNotChatter) {
  const RobotModel m = ss_arm();
  ControlConfig cfg;
  cfg.cap_enter_frames = 2;
  cfg.cap_leave_frames = 5;
  cfg.obstacle_memory_frames = 0;  // the hysteresis alone (the memory: ObstacleMemory... below)
  Controller ctrl(m, cfg);
  ControllerOutput out;
  const Vec3 obstacle(0.45, 0.25, 0.55);
  auto frame = [&](bool present) {
    const auto s = present ? obstacle_summary(m, ctrl.last_command(), 1, obstacle, 0.2) : empty_summary(m);
    ctrl.step(s, ctrl.last_command(), kDt, out);
    return out.mode;
  };
  // Isolated obstacle frames (speckle that got through) never switch the mode.
  for (int k = 0; k < 10; ++k) {
    EXPECT_EQ(frame(k % 2 == 0), ControllerMode::kNormal) << k;
  }
  EXPECT_EQ(frame(true), ControllerMode::kNormal);
  EXPECT_EQ(frame(true), ControllerMode::kCap);  // second consecutive frame
  // Short gaps (< 5 frames) keep cap.
  for (int k = 0; k < 4; ++k) EXPECT_EQ(frame(false), ControllerMode::kCap);
  EXPECT_EQ(frame(true), ControllerMode::kCap);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(frame(false), ControllerMode::kCap);
  EXPECT_EQ(frame(false), ControllerMode::kNormal);  // fifth consecutive clear frame
}

// Velocity-aware repulsion (controller.repulsion velocity): with the obstacle closing at v the
// repulsive step of its cylinder grows by g = min(1 + v T / SR, g_max) (here T = 0.3 s, SR =
// 0.4 m: v = 0.4 m/s gives 1.3; 4 m/s gives 4, capped at 3); static mode ignores the speed;
// the step (eq. 3's dq_r for a small force, below the displacement clamp) is linear in the force,
// so dq_r grows by exactly g; the command stays inside the joint limits.
TEST(Controller, VelocityAwareRepulsionGrowsTheStepWithTheClosingSpeed) {
  const RobotModel m = ss_arm();
  const Vec3 obstacle(0.45, 0.25, 0.55);
  const auto first_cap_step = [&](RepulsionMode mode, double v) {
    ControlConfig cfg;
    cfg.repulsion = mode;
    cfg.cap_enter_frames = 1;
    cfg.task_constraint = false;
    Controller ctrl(m, cfg);
    EXPECT_TRUE(ctrl.reset(m.home));
    std::array<double, kMaxCylinders> speeds{};
    speeds[1] = v;
    ctrl.set_closing_speeds(speeds, 0.4);
    ControllerOutput out;
    ctrl.step(obstacle_summary(m, ctrl.last_command(), 1, obstacle, 0.001), ctrl.last_command(), kDt, out);
    EXPECT_EQ(out.mode, ControllerMode::kCap);
    for (int j = 0; j < m.num_joints; ++j) {
      const auto& l = m.limits[static_cast<std::size_t>(j)];
      EXPECT_LE(std::abs(out.v_command[j]), l.velocity_max_rad_s + 1e-9);
    }
    return out;
  };
  const ControllerOutput base = first_cap_step(RepulsionMode::kStatic, 0.0);
  ASSERT_GT(base.dq_repulsive.norm(), 0.0);
  EXPECT_EQ(first_cap_step(RepulsionMode::kStatic, 2.0).dq_repulsive, base.dq_repulsive);
  const ControllerOutput slow = first_cap_step(RepulsionMode::kVelocity, 0.4);
  EXPECT_NEAR(slow.repulsion_gain[1], 1.3, 1e-12);
  EXPECT_NEAR((slow.dq_repulsive - 1.3 * base.dq_repulsive).norm(), 0.0, 1e-12 * base.dq_repulsive.norm());
  const ControllerOutput fast = first_cap_step(RepulsionMode::kVelocity, 4.0);
  EXPECT_NEAR(fast.repulsion_gain[1], 3.0, 1e-12);
  EXPECT_NEAR((fast.dq_repulsive - 3.0 * base.dq_repulsive).norm(), 0.0, 1e-12 * base.dq_repulsive.norm());
  // Receding or unknown (NaN) speeds: the static step.
  EXPECT_NEAR(first_cap_step(RepulsionMode::kVelocity, -1.0).repulsion_gain[1], 1.0, 0.0);
  EXPECT_NEAR(first_cap_step(RepulsionMode::kVelocity, std::nan("")).repulsion_gain[1], 1.0, 0.0);
}

// Obstacle memory (controller.hpp): an obstacle that disappears after it was seen closer than
// obstacle_memory_distance_m keeps cap mode going on the last summary (the arm goes on moving
// away) for obstacle_memory_frames, then cap_leave_frames count; a far one that disappears
// leaves after cap_leave_frames only (and without the memory every obstacle does).
TEST(Controller, ObstacleMemoryKeepsEscapingFromAVanishedCloseObstacle) {
  const RobotModel m = ss_arm();
  ControlConfig cfg;
  cfg.cap_enter_frames = 2;
  cfg.cap_leave_frames = 5;
  cfg.obstacle_memory_distance_m = 0.10;
  cfg.obstacle_memory_frames = 12;
  cfg.repulsive_gain_m_per_n = 0.02;
  cfg.preparatory_gain = 0.0;
  const Vec3 obstacle(0.45, 0.25, 0.55);  // beside the forearm (cylinder 2)
  for (const double distance_m : {0.05, 0.30}) {
    Controller ctrl(m, cfg);
    ControllerOutput out;
    for (int k = 0; k < 6; ++k) {
      ProximitySummary s = obstacle_summary(m, ctrl.last_command(), 1, obstacle, 1.0);
      s.cylinders[1].min_distance_m = distance_m;
      ctrl.step(s, ctrl.last_command(), kDt, out);
    }
    ASSERT_EQ(out.mode, ControllerMode::kCap);
    const bool close = distance_m < cfg.obstacle_memory_distance_m;
    const int cap_frames =
        close ? cfg.obstacle_memory_frames + cfg.cap_leave_frames - 1 : cfg.cap_leave_frames - 1;
    for (int k = 0; k < cap_frames; ++k) {
      ctrl.step(empty_summary(m), ctrl.last_command(), kDt, out);
      EXPECT_EQ(out.mode, ControllerMode::kCap) << distance_m << " k=" << k;
      const bool remembering = close && k < cfg.obstacle_memory_frames;
      EXPECT_EQ((out.flags & kFlagObstacleRemembered) != 0, remembering) << distance_m << " k=" << k;
      if (remembering) {
        EXPECT_GT(out.dq_repulsive.norm(), 0.0) << "the escape goes on, k=" << k;
        EXPECT_EQ(out.dq_repulsive[0], 0.0);  // joints 3-4 of cylinder 2, as for the seen obstacle
      } else {
        EXPECT_EQ(out.dq_repulsive.norm(), 0.0);
      }
    }
    ctrl.step(empty_summary(m), ctrl.last_command(), kDt, out);
    EXPECT_EQ(out.mode, ControllerMode::kNormal) << distance_m;
  }
}

// Area floor (controller.repulsive_min_area_m2): an obstacle seen over 1/20 of the floor area,
// with the same force per area (the same proximity), gets the same first escape step as one of
// the floor area; without the floor it gets 1/20 of it (eq. 3 as is).
TEST(Controller, RepulsiveAreaFloorMakesTheEscapeIndependentOfTheVisibleArea) {
  const RobotModel m = ss_arm();
  const Vec3 obstacle(0.45, 0.25, 0.55);  // beside the forearm (cylinder 2)
  auto first_step = [&](double floor_m2, double area_m2) {
    ControlConfig cfg;
    cfg.cap_enter_frames = 1;
    cfg.preparatory_gain = 0.0;
    cfg.task_constraint = false;
    cfg.repulsive_gain_m_per_n = 0.1;  // 0.1 m/N * 0.02 N = 2 mm: below the 1 cm clamp
    cfg.repulsive_min_area_m2 = floor_m2;
    Controller ctrl(m, cfg);
    ControllerOutput out;
    const double force_per_m2 = 1.0;
    ProximitySummary s = obstacle_summary(m, m.home, 1, obstacle, force_per_m2 * area_m2);
    s.cylinders[1].obstacle_area_m2 = area_m2;
    ctrl.step(s, m.home, kDt, out);
    EXPECT_EQ(out.mode, ControllerMode::kCap);
    return JointVec(out.dq_repulsive);
  };
  const JointVec big = first_step(0.02, 0.02);
  const JointVec small = first_step(0.02, 0.001);
  const JointVec small_off = first_step(0.0, 0.001);
  ASSERT_GT(big.norm(), 1e-4);
  EXPECT_LT((small - big).norm(), 1e-9 * big.norm());
  EXPECT_LT((20.0 * small_off - big).norm(), 1e-9 * big.norm());
  EXPECT_STREQ(Controller::check([] {
                 ControlConfig c;
                 c.repulsive_min_area_m2 = -1.0;
                 return c;
               }()),
               "controller.repulsive_min_area_m2: must be >= 0");
}

// Where an escape left the arm (Monte Carlo study, seed 1, trial 128 of the default ranges),
// the wrist cannot level the glass within its range even with the arm braked. Normal mode must
// still bring the arm home (flag kFlagReturnOffManifold) rather than brake there every cycle.
TEST(Controller, NormalModeReturnsFromWhereTheWristCannotLevelTheTool) {
  RobotModel m = ss_arm();
  m.home = JointVec::Zero(7);
  m.home << 0.0, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0;  // the paper demo's initial pose
  ControlConfig c;                                     // task constraint on
  Controller ctrl(m, c);
  JointVec q = m.home;
  q << -0.44, -1.64, 0.03, 2.04, 2.92, 1.03, 3.0;
  ASSERT_TRUE(ctrl.reset(q));
  const double start_error = (q - m.home).cwiseAbs().maxCoeff();
  ControllerOutput out;
  bool flagged = false;
  for (int k = 0; k < 300; ++k) {  // 10 s
    ASSERT_NE(ctrl.step(empty_summary(m), q, kDt, out), ControllerStatus::kBadInput);
    EXPECT_EQ(out.mode, ControllerMode::kNormal);
    flagged = flagged || (out.flags & kFlagReturnOffManifold) != 0;
    for (int j = 0; j < m.num_joints; ++j) {
      const auto& l = m.limits[static_cast<std::size_t>(j)];
      ASSERT_LE(std::abs(out.q_command[j] - q[j]), l.velocity_max_rad_s * kDt + 1e-9) << k << " " << j;
      ASSERT_GE(out.q_command[j], l.position_min_rad - 1e-9) << k << " " << j;
      ASSERT_LE(out.q_command[j], l.position_max_rad + 1e-9) << k << " " << j;
    }
    q = out.q_command;
  }
  EXPECT_TRUE(flagged) << "the case no longer needs the off-manifold return";
  const double end_error = (q - m.home).cwiseAbs().maxCoeff();
  EXPECT_LT(end_error, 0.5 * start_error)
      << "start " << start_error << " rad, after 10 s " << end_error << " rad";
}

TEST(Controller, RepulsionPushesTheCylinderAwayAndTheArmReturns) {
  const RobotModel m = ss_arm();
  ControlConfig cfg;
  cfg.repulsive_gain_m_per_n = 0.02;
  cfg.preparatory_gain = 0.0;
  Controller ctrl(m, cfg);
  ControllerOutput out;
  const Vec3 obstacle(0.45, 0.25, 0.55);  // beside the forearm (cylinder 2)
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  const Vec3 p0 = obstacle_summary(m, m.home, 1, obstacle, 1.0).cylinders[1].application_point;
  double min_axis_distance0 = 1e9, min_axis_distance = 1e9;
  for (int k = 0; k < 40; ++k) {
    const auto s = obstacle_summary(m, ctrl.last_command(), 1, obstacle, 1.0);
    if (k == 0) min_axis_distance0 = (obstacle - s.cylinders[1].application_point).norm();
    ctrl.step(s, ctrl.last_command(), kDt, out);
    EXPECT_NE(out.status, ControllerStatus::kConstraintFallback);
    if (out.mode == ControllerMode::kCap) {
      // Only the repulsive joints of cylinder 2 (joints 3-4) and the projection's wrist joints move.
      EXPECT_EQ(out.dq_repulsive[0], 0.0);
      EXPECT_EQ(out.dq_repulsive[1], 0.0);
      EXPECT_LT(out.tilt_rad, 1e-5);  // glass upright while avoiding
    }
  }
  min_axis_distance =
      (obstacle - obstacle_summary(m, ctrl.last_command(), 1, obstacle, 1.0).cylinders[1].application_point)
          .norm();
  EXPECT_GT(min_axis_distance, min_axis_distance0 + 0.05) << "the forearm moved away from the obstacle";
  (void)p0;
  const JointVec displaced = ctrl.last_command();
  EXPECT_GT((displaced - m.home).cwiseAbs().maxCoeff(), 0.1);
  // Obstacle gone: after the leave hysteresis, normal mode brings the arm back to its initial pose.
  for (int k = 0; k < 200; ++k) ctrl.step(empty_summary(m), ctrl.last_command(), kDt, out);
  EXPECT_EQ(out.mode, ControllerMode::kNormal);
  EXPECT_LT((ctrl.last_command() - m.home).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT(out.tilt_rad, 1e-5);
}

TEST(Controller, PreparatoryTermAlignsVSoftWithTheObstacle) {
  const RobotModel m = ss_arm();
  ControlConfig cfg;
  cfg.repulsive_gain_m_per_n = 0.0;  // isolate the preparatory term
  cfg.preparatory_gain = 0.3;
  cfg.preparatory_rate_max_rad_s = 0.5;
  Controller ctrl(m, cfg);
  ControllerOutput out;
  const Vec3 obstacle(0.05, 0.35, 0.45);  // beside the upper arm, off V_soft (x of frame 2)
  double first_theta = 0.0;
  for (int k = 0; k < 250; ++k) {
    ctrl.step(obstacle_summary(m, ctrl.last_command(), 0, obstacle, 1.0), ctrl.last_command(), kDt, out);
    if (out.mode == ControllerMode::kCap && first_theta == 0.0) first_theta = out.theta_rad;
    if (out.mode == ControllerMode::kCap) {
      ASSERT_TRUE(out.preparatory_valid);
      // Rate limit: 0.5 rad/s * 33 ms per joint.
      EXPECT_LE(out.dq_preparatory.cwiseAbs().maxCoeff(), 0.5 * kDt + 1e-12);
      // Only the joints that move the upper-arm frame (1-2).
      for (int j = 2; j < m.num_joints; ++j) EXPECT_EQ(out.dq_preparatory[j], 0.0);
    }
  }
  EXPECT_GT(std::abs(first_theta), 0.3);
  EXPECT_LT(std::abs(out.theta_rad), 0.01) << "first theta " << first_theta;
}

TEST(Controller, HoldLatchesTheMeasuredPose) {
  const RobotModel m = ss_arm();
  Controller ctrl(m, ControlConfig{});
  ControllerOutput out;
  JointVec measured = m.home;
  measured[0] += 0.02;
  ctrl.step(empty_summary(m), measured, kDt, out);
  ctrl.set_hold(true);
  for (int k = 0; k < 60; ++k)
    ctrl.step(obstacle_summary(m, ctrl.last_command(), 1, Vec3(0.45, 0.25, 0.55), 1.0), m.home, kDt, out);
  EXPECT_EQ(out.mode, ControllerMode::kHold);
  EXPECT_LT((out.q_command - measured).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(out.dq_repulsive.norm(), 0.0);
  ctrl.set_hold(false);
  ctrl.step(empty_summary(m), m.home, kDt, out);
  EXPECT_EQ(out.mode, ControllerMode::kNormal);
}

TEST(Controller, BadInputBrakesAndReports) {
  const RobotModel m = ss_arm();
  Controller ctrl(m, ControlConfig{});
  ControllerOutput out;
  JointVec wrong(3);
  wrong.setZero();
  EXPECT_EQ(ctrl.step(empty_summary(m), wrong, kDt, out), ControllerStatus::kBadInput);
  EXPECT_EQ(ctrl.step(empty_summary(m), m.home, 0.0, out), ControllerStatus::kBadInput);
  EXPECT_EQ(out.q_command.size(), m.num_joints);
}

TEST(Controller, SetParamsValidates) {
  const RobotModel m = ss_arm();
  Controller ctrl(m, ControlConfig{});
  ControlConfig bad;
  bad.preparatory_gain = 1.5;
  EXPECT_FALSE(ctrl.set_params(bad));
  EXPECT_EQ(ctrl.params().preparatory_gain, ControlConfig{}.preparatory_gain);
  ControlConfig good;
  good.attraction_gain = 0.5;
  EXPECT_TRUE(ctrl.set_params(good));
  EXPECT_EQ(ctrl.params().attraction_gain, 0.5);
  EXPECT_STREQ(Controller::check(bad), "controller.preparatory_gain: must be in [0, 1]");
  EXPECT_THROW(Controller(m, bad), ConfigError);
  RobotModel broken = m;
  broken.vsj_joint = 3;  // joint 4 does not move the upper-arm cylinder
  EXPECT_THROW(Controller(broken, ControlConfig{}), ConfigError);
}

/// Seeded property test: random obstacles and forces (large ones that drive joints into their
/// limits), random hold requests, measured poses, dt jitter-free 33 ms, random live parameter
/// changes. Every command obeys the position (with margin), velocity and acceleration limits;
/// with interpolation-safe limits the PXI's Hermite generator follows every command unlimited.
void random_property(bool interpolation_safe, std::uint32_t seed) {
  const RobotModel m = ss_arm();
  ControlConfig cfg;
  cfg.interpolation_safe_limits = interpolation_safe;
  cfg.repulsive_gain_m_per_n = 0.05;
  cfg.max_displacement_m = 0.05;
  cfg.cap_enter_frames = 1;
  cfg.cap_leave_frames = 3;
  Controller ctrl(m, cfg);
  CubicTrajectory pxi(m.num_joints, m.limits, TrajectoryMode::kHermite);
  pxi.reset(m.home, JointVec::Zero(m.num_joints));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  ControllerOutput out;
  JointVec q_prev = m.home, v_prev = JointVec::Zero(m.num_joints);
  int limited = 0, pxi_limited = 0, cap = 0;
  for (int k = 0; k < 3000; ++k) {
    ProximitySummary s = empty_summary(m);
    if (u01(rng) < 0.7) {
      const int c = u01(rng) < 0.5 ? 0 : 1;
      const Vec3 obstacle = Vec3(0.3, 0.0, 0.5) + 0.4 * Vec3(u(rng), u(rng), u(rng));
      s = obstacle_summary(m, ctrl.last_command(), c, obstacle, std::pow(10.0, 2.0 * u(rng)));
    }
    if (u01(rng) < 0.01) ctrl.set_hold(u01(rng) < 0.5);
    if (u01(rng) < 0.01) {
      ControlConfig c2 = cfg;
      c2.preparatory_gain = u01(rng);
      c2.attraction_gain = u01(rng);
      c2.preparatory_joints = u01(rng) < 0.5 ? PreparatoryJoints::kCylinder : PreparatoryJoints::kVsj;
      ASSERT_TRUE(ctrl.set_params(c2));
    }
    JointVec measured = ctrl.last_command();
    for (int j = 0; j < m.num_joints; ++j) measured[j] += 0.01 * u(rng);
    ctrl.step(s, measured, kDt, out);
    cap += out.mode == ControllerMode::kCap ? 1 : 0;
    limited += out.status == ControllerStatus::kLimited ? 1 : 0;
    ASSERT_TRUE(out.q_command.allFinite());
    for (int j = 0; j < m.num_joints; ++j) {
      const auto& l = m.limits[static_cast<std::size_t>(j)];
      const double v = (out.q_command[j] - q_prev[j]) / kDt;  // mean velocity of the step
      ASSERT_GE(out.q_command[j], l.position_min_rad + cfg.position_margin_rad - 1e-12)
          << "k=" << k << " j=" << j;
      ASSERT_LE(out.q_command[j], l.position_max_rad - cfg.position_margin_rad + 1e-12)
          << "k=" << k << " j=" << j;
      ASSERT_LE(std::abs(v), l.velocity_max_rad_s * (1 + 1e-9)) << "k=" << k << " j=" << j;
      ASSERT_LE(std::abs(out.v_command[j]), l.velocity_max_rad_s * (1 + 1e-9)) << "k=" << k << " j=" << j;
      if (interpolation_safe) {
        // The cubic Hermite segment (q_prev, v_prev) -> (q_command, v_command) over dt, written
        // out independently of trajectory.cpp and sampled densely: within v_max and a_max.
        const double dq = out.q_command[j] - q_prev[j], v0 = v_prev[j], v1 = out.v_command[j];
        const double c2 = (3.0 * dq - kDt * (2.0 * v0 + v1)) / (kDt * kDt);
        const double c3 = (-2.0 * dq + kDt * (v0 + v1)) / (kDt * kDt * kDt);
        for (int i = 0; i <= 64; ++i) {
          const double t = kDt * i / 64.0;
          const double vt = v0 + 2.0 * c2 * t + 3.0 * c3 * t * t;
          const double at = 2.0 * c2 + 6.0 * c3 * t;
          ASSERT_LE(std::abs(vt), l.velocity_max_rad_s * (1 + 1e-9)) << "k=" << k << " j=" << j;
          ASSERT_LE(std::abs(at), l.acceleration_max_rad_s2 * (1 + 1e-9) + 1e-9) << "k=" << k << " j=" << j;
        }
        // Knot velocity blend (controller.hpp): v_k = u_k + beta (u_k - v_{k-1}).
        ASSERT_NEAR(out.v_command[j], v + kKnotVelocityBlend * (v - v0), 1e-9);
      } else {
        const double a = (v - v_prev[j]) / kDt;
        ASSERT_LE(std::abs(a), l.acceleration_max_rad_s2 * (1 + 1e-9) + 1e-9) << "k=" << k << " j=" << j;
        ASSERT_NEAR(out.v_command[j], v, 1e-9);
      }
      v_prev[j] = out.v_command[j];
    }
    q_prev = out.q_command;
    const auto ps = pxi.set_target(out.q_command, out.v_command, kDt);
    pxi_limited += ps == TrajectoryStatus::kOk ? 0 : 1;
  }
  EXPECT_GT(cap, 1000);
  EXPECT_GT(limited, 100);  // the limits were really exercised
  if (interpolation_safe) {
    EXPECT_EQ(pxi_limited, 0);
  }
}

TEST(Controller, RandomInputsNeverViolateLimits) { random_property(false, 4242); }
TEST(Controller, RandomInputsNeverViolateInterpolationSafeLimits) { random_property(true, 777); }

// Interpolation-safe limits with the blended knot velocity (controller.hpp): from rest, a large
// escape step changes a joint's velocity by (1 + beta) a_max dt / (4 - 2 beta) = a_max dt / 2 per
// cycle (beta = 1/2), twice the a_max dt / 4 of a knot velocity equal to the mean velocity, and
// the PXI's generator still follows every command without limiting.
TEST(Controller, InterpolationSafeEscapeUsesHalfTheAcceleration) {
  const RobotModel m = ss_arm();
  ControlConfig cfg;
  cfg.task_constraint = false;
  cfg.cap_enter_frames = 1;
  cfg.repulsive_gain_m_per_n = 1.0;
  cfg.max_displacement_m = 0.05;  // far more than the acceleration allows in one cycle
  cfg.preparatory_gain = 0.0;
  Controller ctrl(m, cfg);
  CubicTrajectory pxi(m.num_joints, m.limits, TrajectoryMode::kHermite);
  pxi.reset(m.home, JointVec::Zero(m.num_joints));
  ControllerOutput out;
  const Vec3 obstacle(0.45, 0.25, 0.55);  // beside the forearm (cylinder 2)
  double v_max_seen = 0.0;
  for (int k = 0; k < 3; ++k) {
    ctrl.step(obstacle_summary(m, ctrl.last_command(), 1, obstacle, 10.0), m.home, kDt, out);
    ASSERT_EQ(out.mode, ControllerMode::kCap);
    EXPECT_EQ(pxi.set_target(out.q_command, out.v_command, kDt), TrajectoryStatus::kOk) << "k=" << k;
    for (int j = 0; j < 4; ++j) {  // the arm joints (a_max 5 rad/s^2)
      const double expected_max =
          (k + 1) * 0.5 * m.limits[static_cast<std::size_t>(j)].acceleration_max_rad_s2 * kDt;
      EXPECT_LE(std::abs(out.v_command[j]), expected_max * (1 + 1e-9)) << "k=" << k << " j=" << j;
      if (k == 0) v_max_seen = std::max(v_max_seen, std::abs(out.v_command[j]));
    }
  }
  // The binding joint reaches the full a_max dt / 2 (1 - 1e-6 rounding) in the first cycle.
  EXPECT_NEAR(v_max_seen, 0.5 * 5.0 * kDt, 1e-6);
}

TEST(Controller, StepAllocatesNothing) {
  if (!test::kAllocCounterAvailable) GTEST_SKIP() << "allocation counter unavailable under sanitizers";
  const RobotModel m = ss_arm();
  ControlConfig cfg;
  cfg.cap_enter_frames = 1;
  Controller ctrl(m, cfg);
  ControllerOutput out;
  const auto s = obstacle_summary(m, m.home, 1, Vec3(0.45, 0.25, 0.55), 1.0);
  const auto s0 = obstacle_summary(m, m.home, 0, Vec3(0.05, 0.35, 0.45), 1.0);
  ctrl.step(s, m.home, kDt, out);  // outputs sized
  long count = 0;
  {
    test::AllocationScope scope;
    for (int k = 0; k < 20; ++k) {
      ctrl.step(k % 2 ? s : s0, m.home, kDt, out);
    }
    ctrl.set_hold(true);
    ctrl.step(s, m.home, kDt, out);
    ctrl.set_hold(false);
    ctrl.step(empty_summary(m), m.home, kDt, out);
    count = scope.count();
  }
  EXPECT_EQ(count, 0);
}

// Clearance gate (preparatory.hpp): over seeded random obstacles around the arm, the preparatory
// step never moves a cylinder's force application point towards its obstacle (to first order:
// J dq_p . f >= 0), and the gate is active for some of them (without it, eq. 5 turns the VSJ
// towards the obstacle and moves the distal cylinder into the obstacle's path).
TEST(Controller, PreparatoryStepNeverMovesACylinderTowardsItsObstacle) {
  const RobotModel m = ss_arm();
  ControlConfig cfg;
  cfg.task_constraint = false;
  std::mt19937_64 rng(424242);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  int gated = 0, checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Controller ctrl(m, cfg);
    ctrl.reset(m.home);
    const int c = trial % m.num_cylinders;
    const Vec3 obstacle = Vec3(0.3, 0.0, 0.6) + Vec3(u(rng), u(rng), u(rng));
    ControllerOutput out;
    JointVec q_before = ctrl.last_command();  // the summary of the last step is built here
    for (int k = 0; k < cfg.cap_enter_frames; ++k) {
      q_before = ctrl.last_command();
      ctrl.step(obstacle_summary(m, q_before, c, obstacle, 0.01), m.home, kDt, out);
    }
    if (out.mode != ControllerMode::kCap || out.dq_preparatory.isZero(0.0)) continue;
    LinkFrames f;
    const ProximitySummary sum = obstacle_summary(m, q_before, c, obstacle, 0.01);
    forward_kinematics(m, q_before, f);
    const auto& cp = sum.cylinders[static_cast<std::size_t>(c)];
    Jacobian3 j = Jacobian3::Zero(3, m.num_joints);
    point_jacobian_translational(m, f, m.cylinders[static_cast<std::size_t>(c)].attached_link,
                                 cp.application_point, j);
    const double along = (j * out.dq_preparatory).dot(cp.force.normalized());
    EXPECT_GE(along, -1e-9 * out.dq_preparatory.norm()) << "trial " << trial;
    ++checked;
    gated += (out.flags & kFlagPreparatoryGated) != 0 ? 1 : 0;
  }
  EXPECT_GT(checked, 50);
  EXPECT_GT(gated, 5);
}

}  // namespace
}  // namespace proxguard
