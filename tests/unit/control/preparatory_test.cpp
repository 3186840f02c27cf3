// Preparatory term (eqs. 4-5): the fold of eq. 4, hand-computed angles, the sensitivity against
// finite differences on a hand-built two-joint chain, and the joint step.
#include "proxguard/control/preparatory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <numbers>
#include <random>

namespace proxguard {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(Preparatory, FoldIsEquationFour) {
  EXPECT_NEAR(fold_half_turn(-170 * kDeg), 10 * kDeg, 1e-12);  // theta' + 180
  EXPECT_NEAR(fold_half_turn(-91 * kDeg), 89 * kDeg, 1e-12);   // theta' + 180
  EXPECT_NEAR(fold_half_turn(-90 * kDeg), -90 * kDeg, 1e-12);  // [-90, 90): unchanged
  EXPECT_NEAR(fold_half_turn(45 * kDeg), 45 * kDeg, 1e-12);
  EXPECT_NEAR(fold_half_turn(89 * kDeg), 89 * kDeg, 1e-12);
  EXPECT_NEAR(fold_half_turn(90 * kDeg), -90 * kDeg, 1e-12);  // theta' - 180
  EXPECT_NEAR(fold_half_turn(135 * kDeg), -45 * kDeg, 1e-12);
  EXPECT_NEAR(fold_half_turn(179 * kDeg), -1 * kDeg, 1e-12);
}

TEST(Preparatory, AngleHandComputed) {
  // Cylinder frame: origin (0, 0, 1), rotated +90 deg about z; length 0.4 -> centre (0, 0, 1.2).
  Iso3 frame = Iso3::Identity();
  frame.translate(Vec3(0, 0, 1)).rotate(Eigen::AngleAxisd(std::numbers::pi / 2, Vec3::UnitZ()));
  const Vec3 soft = Vec3::UnitX();  // base +y
  // Obstacle (-1, 1, 1.5): V_obs = (-1, 1, 0.3) base = (1, 1, 0.3) cylinder -> theta' = 45 deg.
  auto a = preparatory_angle(frame, 0.4, soft, Vec3(-1, 1, 1.5));
  ASSERT_TRUE(a.valid);
  EXPECT_NEAR((a.reference_point - Vec3(0, 0, 1.2)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(a.theta_prime_rad, 45 * kDeg, 1e-12);
  EXPECT_NEAR(a.theta_rad, 45 * kDeg, 1e-12);
  EXPECT_NEAR((a.v_obs_projected - Vec3(1, 1, 0).normalized()).norm(), 0.0, 1e-12);
  // Obstacle (-2, -1, 1.2): V_obs = (-2, -1, 0) base = (-1, 2, 0) cylinder:
  // theta' = atan2(2, -1) = 116.565 deg -> theta = -63.435 deg.
  a = preparatory_angle(frame, 0.4, soft, Vec3(-2, -1, 1.2));
  ASSERT_TRUE(a.valid);
  EXPECT_NEAR(a.theta_prime_rad, std::atan2(2.0, -1.0), 1e-12);
  EXPECT_NEAR(a.theta_rad, std::atan2(2.0, -1.0) - std::numbers::pi, 1e-12);
  EXPECT_NEAR(a.theta_rad / kDeg, -63.43494882, 1e-6);
  // Directly behind V_soft (-V_soft): theta' = -180 -> theta = 0 (equally soft).
  a = preparatory_angle(frame, 0.4, soft, Vec3(0, -1, 0.7));
  ASSERT_TRUE(a.valid);
  EXPECT_NEAR(a.theta_prime_rad, -std::numbers::pi, 1e-12);
  EXPECT_NEAR(a.theta_rad, 0.0, 1e-12);
  // On the axis line: no direction.
  EXPECT_FALSE(preparatory_angle(frame, 0.4, soft, Vec3(0, 0, 3)).valid);
}

/// Hand-built chain: joint 1 about the base z axis, then 0.3 m up, joint 2 about the (rotated) y
/// axis; the cylinder frame is the frame after joint 2 (z along the arm), length 0.4.
struct Chain {
  static Iso3 frame(double q1, double q2) {
    Iso3 f = Iso3::Identity();
    f.rotate(Eigen::AngleAxisd(q1, Vec3::UnitZ())).translate(Vec3(0, 0, 0.3));
    f.rotate(Eigen::AngleAxisd(q2, Vec3::UnitY()));
    return f;
  }
  static Jacobian6 jacobian(double q1, double q2, const Vec3& p) {
    (void)q2;
    Jacobian6 j(6, 2);
    const Vec3 a1 = Vec3::UnitZ(), o1 = Vec3::Zero();
    const Vec3 a2 = Eigen::AngleAxisd(q1, Vec3::UnitZ()) * Vec3::UnitY(), o2(0, 0, 0.3);
    j.block<3, 1>(0, 0) = a1.cross(p - o1);
    j.block<3, 1>(3, 0) = a1;
    j.block<3, 1>(0, 1) = a2.cross(p - o2);
    j.block<3, 1>(3, 1) = a2;
    return j;
  }
};

TEST(Preparatory, GradientMatchesFiniteDifferences) {
  const Vec3 soft = Vec3::UnitX();
  for (const Vec3& obstacle : {Vec3(0.4, 0.3, 0.6), Vec3(-0.2, 0.5, 0.2), Vec3(0.1, -0.6, 1.0)}) {
    for (double q1 : {0.0, 0.7}) {
      for (double q2 : {0.0, 0.4, -0.9}) {
        const Iso3 f = Chain::frame(q1, q2);
        const auto a = preparatory_angle(f, 0.4, soft, obstacle);
        ASSERT_TRUE(a.valid);
        JointVec g;
        preparatory_gradient(f, a, obstacle, Chain::jacobian(q1, q2, a.reference_point), g);
        const double h = 1e-6;
        const double d1 = (preparatory_angle(Chain::frame(q1 + h, q2), 0.4, soft, obstacle).theta_prime_rad -
                           preparatory_angle(Chain::frame(q1 - h, q2), 0.4, soft, obstacle).theta_prime_rad) /
                          (2 * h);
        const double d2 = (preparatory_angle(Chain::frame(q1, q2 + h), 0.4, soft, obstacle).theta_prime_rad -
                           preparatory_angle(Chain::frame(q1, q2 - h), 0.4, soft, obstacle).theta_prime_rad) /
                          (2 * h);
        EXPECT_NEAR(g[0], d1, 1e-6) << obstacle.transpose() << " q = " << q1 << ", " << q2;
        EXPECT_NEAR(g[1], d2, 1e-6) << obstacle.transpose() << " q = " << q1 << ", " << q2;
      }
    }
  }
}

TEST(Preparatory, LiteralEquationFiveWhenTheJointTurnsTheCylinderAboutItsAxis) {
  // q2 = 0: the cylinder axis is the base z axis = joint 1's axis, obstacle level with the
  // centre: d theta'/dq1 = -1 and the step is exactly dq1 = gain * theta (eq. 5).
  const Iso3 f = Chain::frame(0.0, 0.0);
  const Vec3 obstacle(0.3, 0.3, 0.5);  // theta = 45 deg
  const auto a = preparatory_angle(f, 0.4, Vec3::UnitX(), obstacle);
  ASSERT_NEAR(a.theta_rad, 45 * kDeg, 1e-12);
  JointVec g, dq;
  preparatory_gradient(f, a, obstacle, Chain::jacobian(0.0, 0.0, a.reference_point), g);
  EXPECT_NEAR(g[0], -1.0, 1e-12);
  std::array<bool, kMaxJoints> only_joint1{};
  only_joint1[0] = true;
  ASSERT_TRUE(preparatory_step(a, g, only_joint1, {0.3, 100.0, 0.05}, 0.033, dq));
  EXPECT_NEAR(dq[0], 0.3 * 45 * kDeg, 1e-12);
  EXPECT_EQ(dq[1], 0.0);
  // Rate limit: 0.5 rad/s * 33 ms = 0.0165 rad.
  ASSERT_TRUE(preparatory_step(a, g, only_joint1, {0.3, 0.5, 0.05}, 0.033, dq));
  EXPECT_NEAR(dq[0], 0.0165, 1e-15);
  // Only joint 2 allowed: at q2 = 0 it tilts the axis about y, which does not turn the frame
  // about z, but it moves the centre (0, 0, 0.5) by y x (0, 0, 0.2) = (0.2, 0, 0) per rad, so
  // V_obs = (0.3, 0.3, 0) changes by (-0.2, 0, 0): d theta'/dq2 = (0.3 * 0 + 0.3 * 0.2) / 0.18 = 1/3
  // and the step is dq2 = -gain * theta / (1/3).
  EXPECT_NEAR(g[1], 1.0 / 3.0, 1e-12);
  std::array<bool, kMaxJoints> only_joint2{};
  only_joint2[1] = true;
  ASSERT_TRUE(preparatory_step(a, g, only_joint2, {0.3, 100.0, 0.05}, 0.033, dq));
  EXPECT_EQ(dq[0], 0.0);
  EXPECT_NEAR(dq[1], -0.3 * 45 * kDeg * 3.0, 1e-12);
  // Below the sensitivity threshold the joint cannot turn V_obs' usefully: no step.
  EXPECT_FALSE(preparatory_step(a, g, only_joint2, {0.3, 100.0, 0.5}, 0.033, dq));
  EXPECT_EQ(dq.norm(), 0.0);
}

TEST(Preparatory, FullStepAlignsToFirstOrder) {
  const Vec3 soft = Vec3::UnitX();
  const Vec3 obstacle(0.4, 0.05, 0.9);
  double q1 = 0.2, q2 = 0.5;
  std::array<bool, kMaxJoints> both{};
  both[0] = both[1] = true;
  auto a = preparatory_angle(Chain::frame(q1, q2), 0.4, soft, obstacle);
  const double theta0 = a.theta_rad;
  ASSERT_GT(std::abs(theta0), 0.05);
  for (int it = 0; it < 4; ++it) {
    JointVec g, dq;
    const Iso3 f = Chain::frame(q1, q2);
    a = preparatory_angle(f, 0.4, soft, obstacle);
    preparatory_gradient(f, a, obstacle, Chain::jacobian(q1, q2, a.reference_point), g);
    ASSERT_TRUE(preparatory_step(a, g, both, {1.0, 1e3, 0.05}, 0.033, dq));
    q1 += dq[0];
    q2 += dq[1];
  }
  a = preparatory_angle(Chain::frame(q1, q2), 0.4, soft, obstacle);
  EXPECT_LT(std::abs(a.theta_rad), 1e-6);  // Newton on theta': quadratic convergence
}

JointVec jv(std::initializer_list<double> v) {
  JointVec q(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v) q[i++] = x;
  return q;
}

TEST(ClearanceGate, LeavesAFeasibleStepAlone) {
  std::array<JointVec, kMaxGateConstraints> a{};
  a[0] = jv({1.0, 0.0});
  JointVec dq = jv({0.5, -2.0});  // a . dq = 0.5 >= 0
  EXPECT_EQ(clearance_gate(a, 1, dq), GateResult::kUnchanged);
  EXPECT_EQ(dq, jv({0.5, -2.0}));
}

TEST(ClearanceGate, OneConstraintIsTheOrthogonalProjectionHandComputed) {
  std::array<JointVec, kMaxGateConstraints> a{};
  a[0] = jv({-1.0, 1.0});
  JointVec dq = jv({1.0, 0.0});  // a . dq = -1, |a|^2 = 2: dq + 0.5 a = (0.5, 0.5)
  EXPECT_EQ(clearance_gate(a, 1, dq), GateResult::kProjected);
  EXPECT_NEAR(dq[0], 0.5, 1e-15);
  EXPECT_NEAR(dq[1], 0.5, 1e-15);
}

TEST(ClearanceGate, OpposedConstraintsKeepOnlyTheFreeDirection) {
  std::array<JointVec, kMaxGateConstraints> a{};
  a[0] = jv({1.0, 0.0, 0.0});
  a[1] = jv({-1.0, 0.0, 0.0});
  JointVec dq = jv({-0.3, 0.2, 0.1});  // violates a[0]; after it, x = 0 satisfies both
  EXPECT_EQ(clearance_gate(a, 2, dq), GateResult::kProjected);
  EXPECT_NEAR(dq[0], 0.0, 1e-15);
  EXPECT_NEAR(dq[1], 0.2, 1e-15);
  EXPECT_NEAR(dq[2], 0.1, 1e-15);
}

TEST(ClearanceGate, NormalsThatCannotMoveAreSkippedAndCountIsClamped) {
  std::array<JointVec, kMaxGateConstraints> a{};
  a[0] = jv({0.0, 0.0});
  JointVec dq = jv({1.0, 1.0});
  EXPECT_EQ(clearance_gate(a, 1, dq), GateResult::kUnchanged);
  EXPECT_EQ(clearance_gate(a, 100, dq), GateResult::kUnchanged);  // others have size 0: skipped
  EXPECT_EQ(dq, jv({1.0, 1.0}));
}

// Seeded property test: after the gate every constraint holds (or dq = 0), and the step never
// grows (each projection onto a plane through the origin is non-expansive).
TEST(ClearanceGate, ResultIsFeasibleAndNoLargerForRandomCones) {
  std::mt19937_64 rng(20261213);
  std::normal_distribution<double> g(0.0, 1.0);
  int projected = 0, zeroed = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = 2 + trial % 6;
    const int m = 1 + trial % kMaxGateConstraints;
    std::array<JointVec, kMaxGateConstraints> a{};
    for (int k = 0; k < m; ++k) {
      a[static_cast<std::size_t>(k)].resize(n);
      for (int j = 0; j < n; ++j) a[static_cast<std::size_t>(k)][j] = g(rng);
    }
    JointVec dq(n);
    for (int j = 0; j < n; ++j) dq[j] = g(rng);
    const double before = dq.norm();
    const GateResult r = clearance_gate(a, m, dq);
    projected += r == GateResult::kProjected ? 1 : 0;
    zeroed += r == GateResult::kZeroed ? 1 : 0;
    EXPECT_LE(dq.norm(), before * (1.0 + 1e-12));
    for (int k = 0; k < m; ++k) {
      const auto& ak = a[static_cast<std::size_t>(k)];
      EXPECT_GE(ak.dot(dq), -1e-9 * ak.norm() * before) << "trial " << trial << " constraint " << k;
    }
  }
  EXPECT_GT(projected, 500);  // the test exercises the projection, not only the fallback
  EXPECT_LT(zeroed, 2000);
}

}  // namespace
}  // namespace proxguard
