// Task constraint (eqs. 6-8, Table 3): hand values of g, convergence of the full-rank projection
// from random starts near the manifold, and the slow convergence of the paper's scalar g.
#include "proxguard/control/constraint.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "support/alloc_counter.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

RobotModel ss_arm() { return load_robot(test::source_dir() / "config/robots/ss-arm-1.yaml"); }

std::array<bool, kMaxJoints> all_free() {
  std::array<bool, kMaxJoints> m{};
  m.fill(true);
  return m;
}

double tilt_at(const RobotModel& model, const JointVec& q) {
  LinkFrames f;
  forward_kinematics(model, q, f);
  return tilt_angle_rad(Vec3::UnitZ(), f.tool.linear().col(2));
}

TEST(Constraint, GHandComputed) {
  const Vec3 v_cur(std::sin(0.1), 0.0, std::cos(0.1));
  EXPECT_NEAR(constraint_g(Vec3::UnitZ(), v_cur), 1.0 - std::cos(0.1), 1e-15);  // eq. 7
  EXPECT_NEAR(tilt_angle_rad(Vec3::UnitZ(), v_cur), 0.1, 1e-15);
  EXPECT_NEAR(constraint_g(Vec3::UnitZ(), -Vec3::UnitZ()), 2.0, 1e-15);
  EXPECT_NEAR(tilt_angle_rad(Vec3::UnitZ(), Vec3(0, 1e-9, 1).normalized()), 1e-9, 1e-20);
}

TEST(Constraint, FullRankProjectionConvergesInAFewIterations) {
  const RobotModel model = ss_arm();
  std::mt19937 rng(2024);
  std::normal_distribution<double> noise(0.0, 0.06);
  ConstraintParams params;
  params.epsilon = 1e-9;
  params.max_iterations = 10;
  LinkFrames frames;
  int worst_iterations = 0;
  double worst_start_tilt = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    JointVec q0 = model.home;
    for (int j = 0; j < model.num_joints; ++j) q0[j] += noise(rng);
    worst_start_tilt = std::max(worst_start_tilt, tilt_at(model, q0));
    JointVec q = q0;
    const auto r = project_to_constraint(model, params, all_free(), q, frames);
    ASSERT_EQ(r.status, ProjectionStatus::kConverged) << "trial " << trial << " tilt " << tilt_at(model, q0);
    EXPECT_LE(r.iterations, 4) << "trial " << trial;
    EXPECT_LT(tilt_at(model, q), 1e-8);
    EXPECT_NEAR(r.tilt_rad, tilt_at(model, q), 1e-12);
    // Minimum-norm correction: the projected pose stays close to the start.
    EXPECT_LT((q - q0).cwiseAbs().maxCoeff(), 2.0 * tilt_at(model, q0) + 1e-9) << "trial " << trial;
    worst_iterations = std::max(worst_iterations, r.iterations);
  }
  EXPECT_GT(worst_start_tilt, 0.1);  // the starts are really off the manifold (> 5.7 deg)
  EXPECT_GE(worst_iterations, 2);
}

TEST(Constraint, ScalarGOfThePaperConvergesLinearly) {
  // Same starts, same tilt tolerance (1e-6 rad): |e| = sin(tilt) for the full-rank error,
  // g = 1 - cos(tilt) for the paper's scalar error.
  const RobotModel model = ss_arm();
  std::mt19937 rng(77);
  std::normal_distribution<double> noise(0.0, 0.05);
  ConstraintParams full;
  full.epsilon = std::sin(1e-6);
  ConstraintParams scalar = full;
  scalar.epsilon = 1.0 - std::cos(1e-6);
  scalar.max_iterations = 100;
  ConstraintParams scalar_budget = scalar;
  scalar_budget.max_iterations = 10;  // the default budget of controller.constraint_max_iterations
  LinkFrames frames;
  int full_sum = 0, scalar_sum = 0, scalar_failed_in_budget = 0;
  const int trials = 50;
  for (int trial = 0; trial < trials; ++trial) {
    JointVec q0 = model.home;
    for (int j = 0; j < model.num_joints; ++j) q0[j] += noise(rng);
    JointVec qf = q0, qs = q0, qb = q0;
    const auto rf = project_to_constraint(model, full, all_free(), qf, frames);
    const auto rs = project_to_constraint_scalar(model, scalar, all_free(), qs, frames);
    const auto rb = project_to_constraint_scalar(model, scalar_budget, all_free(), qb, frames);
    ASSERT_EQ(rf.status, ProjectionStatus::kConverged);
    ASSERT_EQ(rs.status, ProjectionStatus::kConverged) << trial;
    EXPECT_LT(rs.tilt_rad, 1.01e-6);
    full_sum += rf.iterations;
    scalar_sum += rs.iterations;
    scalar_failed_in_budget += rb.status == ProjectionStatus::kNotConverged ? 1 : 0;
    // Linear convergence: the tilt halves per iteration, so at least log2(tilt0 / 1e-6) - 1 steps.
    const double tilt0 = tilt_at(model, q0);
    if (tilt0 > 1e-3) {
      EXPECT_GE(rs.iterations, static_cast<int>(std::log2(tilt0 / 1e-6)) - 1) << trial;
    }
  }
  std::printf(
      "iterations to 1e-6 rad over %d starts: full-rank %d, scalar g %d; scalar g not converged in 10: %d\n",
      trials, full_sum, scalar_sum, scalar_failed_in_budget);
  EXPECT_GT(scalar_sum, 4 * full_sum) << "full " << full_sum << " scalar " << scalar_sum;
  EXPECT_GT(scalar_failed_in_budget, trials / 2);
}

TEST(Constraint, TableThreeAsPrintedNeverIterates) {
  // Table 3 literally: "e <- g(q); while (|e| < eps) do q <- q - J^+ e": off the manifold the
  // loop body never runs and q comes back unprojected.
  const RobotModel model = ss_arm();
  JointVec q = model.home;
  q[1] += 0.1;
  LinkFrames f;
  forward_kinematics(model, q, f);
  const double e = constraint_g(Vec3::UnitZ(), f.tool.linear().col(2));
  int iterations = 0;
  while (std::abs(e) < 1e-6) ++iterations;  // the printed condition
  EXPECT_EQ(iterations, 0);
  EXPECT_GT(e, 1e-3);
}

TEST(Constraint, FrozenJointsDoNotMove) {
  const RobotModel model = ss_arm();
  JointVec q = model.home;
  q[0] += 0.05;
  q[1] -= 0.07;
  q[3] += 0.04;
  const JointVec q0 = q;
  std::array<bool, kMaxJoints> wrist{};
  wrist[4] = wrist[5] = wrist[6] = true;
  LinkFrames frames;
  ConstraintParams params;
  params.epsilon = 1e-9;
  const auto r = project_to_constraint(model, params, wrist, q, frames);
  ASSERT_EQ(r.status, ProjectionStatus::kConverged);
  for (int j = 0; j < 4; ++j) EXPECT_EQ(q[j], q0[j]);
  EXPECT_LT(tilt_at(model, q), 1e-8);
  // No free joint at all: singular.
  JointVec q2 = q0;
  EXPECT_EQ(project_to_constraint(model, params, std::array<bool, kMaxJoints>{}, q2, frames).status,
            ProjectionStatus::kSingular);
  EXPECT_EQ(q2, q0);
}

TEST(Constraint, UpsideDownIsNotProjected) {
  const RobotModel model = ss_arm();
  ConstraintParams params;
  JointVec q = model.home;
  LinkFrames frames;
  forward_kinematics(model, q, frames);
  params.target_axis = -frames.tool.linear().col(2);  // exactly 180 deg: no rotation axis
  EXPECT_EQ(project_to_constraint(model, params, all_free(), q, frames).status,
            ProjectionStatus::kNotConverged);
  JointVec bad(3);
  bad.setZero();
  EXPECT_EQ(project_to_constraint(model, {}, all_free(), bad, frames).status, ProjectionStatus::kBadInput);
}

// Beyond 90 deg of tilt the Gauss-Newton error e would lead upside down; the projection rotates
// the tool back above the horizon first (it returned kNotConverged here before).
TEST(Constraint, TiltsBeyondNinetyDegreesAreProjected) {
  const RobotModel model = ss_arm();
  for (const double tilt_deg : {100.0, 134.0, 170.0}) {
    for (const double azimuth : {0.0, 1.0, 2.5}) {
      ConstraintParams params;
      const double t = tilt_deg * std::numbers::pi / 180.0;
      // The home glass is upright: a target tilted by `tilt_deg` from the vertical.
      params.target_axis =
          Vec3(std::sin(t) * std::cos(azimuth), std::sin(t) * std::sin(azimuth), std::cos(t));
      params.max_iterations = 30;
      JointVec q = model.home;
      LinkFrames frames;
      ASSERT_NEAR(tilt_angle_rad(params.target_axis, Vec3::UnitZ()), t, 1e-12);
      const ProjectionResult r = project_to_constraint(model, params, all_free(), q, frames);
      EXPECT_EQ(r.status, ProjectionStatus::kConverged) << tilt_deg << " deg, azimuth " << azimuth;
      forward_kinematics(model, q, frames);
      EXPECT_LT(tilt_angle_rad(params.target_axis, frames.tool.linear().col(2)), 1e-5);
    }
  }
}

TEST(Constraint, ProjectionAllocatesNothing) {
  if (!test::kAllocCounterAvailable) GTEST_SKIP() << "allocation counter unavailable under sanitizers";
  const RobotModel model = ss_arm();
  JointVec q = model.home;
  q[2] += 0.1;
  LinkFrames frames;
  long count = 0;
  {
    test::AllocationScope scope;
    project_to_constraint(model, {}, all_free(), q, frames);
    count = scope.count();
  }
  EXPECT_EQ(count, 0);
}

}  // namespace
}  // namespace proxguard
