// Repulsive term (eqs. 2-3): displacement clamp, damped least squares against an independent
// normal-equations solve, boundedness at a singular (stretched) pose, and no allocation.
#include "proxguard/control/repulsive.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "support/alloc_counter.hpp"

namespace proxguard {
namespace {

std::array<bool, kMaxJoints> mask_of(std::initializer_list<int> joints) {
  std::array<bool, kMaxJoints> m{};
  for (int j : joints) m[static_cast<std::size_t>(j)] = true;
  return m;
}

/// Independent reference on the masked columns (normal equations, no SVD):
/// k <= 3 columns: dq = (J^T J + lambda^2 I)^-1 J^T dx; k > 3: dq = J^T (J J^T + lambda^2 I)^-1 dx.
JointVec reference_dls(const Jacobian3& j, const std::array<bool, kMaxJoints>& mask, const Vec3& dx,
                       double lambda) {
  Eigen::MatrixXd sub(3, 0);
  std::vector<int> cols;
  for (Eigen::Index c = 0; c < j.cols(); ++c) {
    if (mask[static_cast<std::size_t>(c)]) cols.push_back(static_cast<int>(c));
  }
  sub.resize(3, static_cast<Eigen::Index>(cols.size()));
  for (std::size_t c = 0; c < cols.size(); ++c) sub.col(static_cast<Eigen::Index>(c)) = j.col(cols[c]);
  const auto k = sub.cols();
  Eigen::VectorXd x;
  if (k <= 3) {
    const Eigen::MatrixXd a = sub.transpose() * sub + lambda * lambda * Eigen::MatrixXd::Identity(k, k);
    x = a.ldlt().solve(sub.transpose() * dx);
  } else {
    const Mat3 a = sub * sub.transpose() + lambda * lambda * Mat3::Identity();
    x = sub.transpose() * a.ldlt().solve(dx);
  }
  JointVec dq = JointVec::Zero(j.cols());
  for (std::size_t c = 0; c < cols.size(); ++c) dq[cols[c]] = x[static_cast<Eigen::Index>(c)];
  return dq;
}

/// Planar two-link arm (lengths l1, l2, joints about z) as a 3 x 2 tip Jacobian.
Jacobian3 planar_two_link(double q1, double q2, double l1, double l2) {
  Jacobian3 j(3, 2);
  const double s1 = std::sin(q1), c1 = std::cos(q1), s12 = std::sin(q1 + q2), c12 = std::cos(q1 + q2);
  j << -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12, 0.0, 0.0;
  return j;
}

TEST(Repulsive, DisplacementIsGainTimesForceClampedPerCycle) {
  // 0.02 m/N * (3, 4, 0) N = (0.06, 0.08, 0) m, |.| = 0.1 > 0.02 -> scaled to (0.012, 0.016, 0).
  const Vec3 dx = repulsive_displacement(Vec3(3.0, 4.0, 0.0), 0.02, 0.02);
  EXPECT_NEAR(dx.x(), 0.012, 1e-15);
  EXPECT_NEAR(dx.y(), 0.016, 1e-15);
  EXPECT_EQ(dx.z(), 0.0);
  const Vec3 small = repulsive_displacement(Vec3(0.0, 0.0, -0.5), 0.02, 0.02);  // 0.01 m, not clamped
  EXPECT_NEAR(small.z(), -0.01, 1e-15);
  EXPECT_EQ(repulsive_displacement(Vec3(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0), 0.02, 0.02),
            Vec3::Zero());
}

TEST(Repulsive, GainBoundHandComputed) {
  EXPECT_NEAR(dls_gain_bound({0.05, 0.05}), 20.0, 1e-12);  // lambda_max >= eps / sqrt 2: 1 / eps
  // lambda_max = 0.01, eps = 0.1: c = 0.99, peak 1 / (2 * 0.01 * sqrt(0.99)) = 50.2519
  EXPECT_NEAR(dls_gain_bound({0.01, 0.1}), 1.0 / (0.02 * std::sqrt(0.99)), 1e-9);
}

TEST(Repulsive, WellConditionedIsTheExactInverse) {
  Jacobian3 j(3, 3);
  j << 1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.5;
  JointVec dq;
  DlsInfo info;
  ASSERT_TRUE(damped_least_squares(j, mask_of({0, 1, 2}), Vec3(0.01, 0.02, 0.03), {0.05, 0.05}, dq, &info));
  EXPECT_NEAR(dq[0], 0.01, 1e-15);
  EXPECT_NEAR(dq[1], 0.01, 1e-15);
  EXPECT_NEAR(dq[2], 0.06, 1e-15);
  EXPECT_NEAR(info.sigma_min, 0.5, 1e-15);
  EXPECT_EQ(info.lambda, 0.0);
}

TEST(Repulsive, MaskSelectsTheCylinderJointSubset) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Jacobian3 j(3, 7);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 7; ++c) j(r, c) = u(rng);
  }
  const auto mask = mask_of({2, 3});  // SS-Arm I cylinder 2: joints 3-4
  const Vec3 dx(0.01, -0.005, 0.002);
  JointVec dq;
  DlsInfo info;
  ASSERT_TRUE(damped_least_squares(j, mask, dx, {0.05, 0.05}, dq, &info));
  EXPECT_EQ(info.columns, 2);
  ASSERT_EQ(dq.size(), 7);
  for (int c : {0, 1, 4, 5, 6}) EXPECT_EQ(dq[c], 0.0);
  // Two columns: least squares (J^T J)^-1 J^T dx when not damped; compare with the damped
  // reference using the damping the law gives for this sigma_min.
  const JointVec ref = reference_dls(j, mask, dx, info.lambda);
  EXPECT_NEAR((dq - ref).norm(), 0.0, 1e-12);
  Eigen::Matrix<double, 3, 2> sub;
  sub << j.col(2), j.col(3);
  if (info.lambda == 0.0) {
    const Eigen::Vector2d ls = (sub.transpose() * sub).ldlt().solve(sub.transpose() * dx);
    EXPECT_NEAR(dq[2], ls[0], 1e-12);
    EXPECT_NEAR(dq[3], ls[1], 1e-12);
  }
}

TEST(Repulsive, StretchedArmDoesNotBlowUp) {
  const DlsParams params{0.05, 0.05};
  const double bound = dls_gain_bound(params);
  const Vec3 dx(0.0, 0.02, 0.0);
  for (double q2 : {0.0, 1e-9, 1e-6, 1e-4, 1e-3, 1e-2, 0.05, 0.2}) {
    const Jacobian3 j = planar_two_link(0.0, q2, 0.3, 0.3);
    JointVec dq;
    DlsInfo info;
    ASSERT_TRUE(damped_least_squares(j, mask_of({0, 1}), dx, params, dq, &info)) << q2;
    EXPECT_LE(dq.norm(), bound * dx.norm() * (1 + 1e-12)) << "q2 = " << q2;
    // Independent check of the damping law: sigma_min^2 = smallest eigenvalue of J^T J.
    Eigen::Matrix2d jtj = (j.leftCols(2).transpose() * j.leftCols(2));
    const double tr = jtj.trace(), det = jtj.determinant();
    const double smin = std::sqrt(std::max(0.0, 0.5 * (tr - std::sqrt(tr * tr - 4 * det))));
    const double lambda = smin < params.sigma_threshold
                              ? params.damping_max * std::sqrt(1 - std::pow(smin / params.sigma_threshold, 2))
                              : 0.0;
    EXPECT_NEAR(info.lambda, lambda, 1e-6) << "q2 = " << q2;
    EXPECT_NEAR((dq - reference_dls(j, mask_of({0, 1}), dx, info.lambda)).norm(), 0.0, 1e-9) << q2;
  }
  // Exactly stretched: a displacement along the arm is unreachable and gives no motion.
  JointVec dq;
  ASSERT_TRUE(damped_least_squares(planar_two_link(0.0, 0.0, 0.3, 0.3), mask_of({0, 1}), Vec3(0.02, 0, 0),
                                   params, dq));
  EXPECT_NEAR(dq.norm(), 0.0, 1e-12);
  // Undamped, the near-singular pose (q2 = 1e-4) would need |dq| ~ |dx| / sigma_min ~ 600 |dx|.
  const Jacobian3 j = planar_two_link(0.0, 1e-4, 0.3, 0.3);
  const Vec3 along(0.02, 0.0, 0.0);
  const JointVec undamped = reference_dls(j, mask_of({0, 1}), along, 0.0);
  ASSERT_TRUE(damped_least_squares(j, mask_of({0, 1}), along, params, dq));
  EXPECT_GT(undamped.norm(), 100.0 * dq.norm());
  EXPECT_LE(dq.norm(), bound * along.norm());
}

TEST(Repulsive, RandomJacobiansRespectTheGainBound) {
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> scale_exp(-6.0, 0.0);
  const DlsParams params{0.04, 0.08};
  const double bound = dls_gain_bound(params);
  for (int trial = 0; trial < 500; ++trial) {
    const int n = 1 + trial % kMaxJoints;
    Jacobian3 j(3, n);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < n; ++c) j(r, c) = u(rng);
    }
    // Make one direction nearly degenerate.
    const double s = std::pow(10.0, scale_exp(rng));
    j.row(trial % 3) *= s;
    std::array<bool, kMaxJoints> mask{};
    for (int c = 0; c < n; ++c) mask[static_cast<std::size_t>(c)] = true;
    const Vec3 dx(u(rng), u(rng), u(rng));
    JointVec dq;
    DlsInfo info;
    ASSERT_TRUE(damped_least_squares(j, mask, dx, params, dq, &info));
    EXPECT_LE(dq.norm(), bound * dx.norm() * (1 + 1e-9)) << trial;
    EXPECT_NEAR((dq - reference_dls(j, mask, dx, info.lambda)).norm(), 0.0, 1e-8 * (1 + dq.norm())) << trial;
  }
}

TEST(Repulsive, DampedLeastSquaresAllocatesNothing) {
  if (!test::kAllocCounterAvailable) GTEST_SKIP() << "allocation counter unavailable under sanitizers";
  Jacobian3 j8(3, 8), j2 = planar_two_link(0.1, 0.2, 0.3, 0.3);
  j8.setRandom();
  JointVec dq(8);
  const auto all = mask_of({0, 1, 2, 3, 4, 5, 6, 7});
  long count = 0;
  {
    test::AllocationScope scope;
    damped_least_squares(j8, all, Vec3(0.01, 0.0, 0.0), {}, dq);
    damped_least_squares(j2, mask_of({0, 1}), Vec3(0.01, 0.0, 0.0), {}, dq);
    count = scope.count();
  }
  EXPECT_EQ(count, 0);
  // The counter itself works: a vector allocates.
  {
    test::AllocationScope scope;
    auto* p = new std::array<double, 64>();
    count = scope.count();
    delete p;
  }
  EXPECT_GE(count, 1);
}

}  // namespace
}  // namespace proxguard
