// Cubic trajectory generator (Section 4.1): limits, C1 continuity, exact 1 kHz sampling, and the
// divergence of the paper's literal C2 scheme.
#include "proxguard/sim/trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "proxguard/core/error.hpp"

namespace proxguard {
namespace {

constexpr double kT = 0.033;      // one Kinect frame
constexpr double kPxiDt = 0.001;  // 1 kHz PXI interpolation

std::array<JointLimits, kMaxJoints> limits(double v_max, double a_max) {
  std::array<JointLimits, kMaxJoints> l{};
  for (auto& j : l) j = {-3.0, 3.0, v_max, a_max};
  return l;
}

JointVec vec(std::initializer_list<double> values) {
  JointVec v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double x : values) v[i++] = x;
  return v;
}

/// Samples one segment at 1 kHz (plus its end point) and checks every sample against the limits.
struct LimitChecker {
  double v_max, a_max;
  double worst_v = 0.0, worst_a = 0.0;
  void check_segment(const CubicTrajectory& traj, double duration) {
    JointVec q, v, a;
    const int n = static_cast<int>(std::ceil(duration / kPxiDt));
    for (int k = 0; k <= n; ++k) {
      traj.sample(std::min(k * kPxiDt, duration), q, v, a);
      worst_v = std::max(worst_v, v.cwiseAbs().maxCoeff());
      worst_a = std::max(worst_a, a.cwiseAbs().maxCoeff());
    }
  }
  void expect_within() const {
    EXPECT_LE(worst_v, v_max * (1.0 + 1e-12));
    EXPECT_LE(worst_a, a_max * (1.0 + 1e-12));
  }
};

TEST(Trajectory, StepTargetReachesTargetWithinLimitsAndC1) {
  const double v_max = 1.0, a_max = 5.0;
  CubicTrajectory traj(2, limits(v_max, a_max), TrajectoryMode::kHermite);
  traj.reset(vec({0.0, 0.5}), vec({0.0, 0.0}));
  LimitChecker checker{v_max, a_max};
  const JointVec target = vec({1.0, -0.2});
  bool saw_limited = false;
  JointVec q_end, v_end, a_end, q_start, v_start, a_start;
  for (int k = 0; k < 150; ++k) {
    if (k > 0) traj.sample(kT, q_end, v_end, a_end);
    const auto status = traj.set_target(target, JointVec::Zero(2), kT);
    ASSERT_NE(status, TrajectoryStatus::kBadInput);
    ASSERT_NE(status, TrajectoryStatus::kStartOutsideLimits);
    saw_limited |= status == TrajectoryStatus::kLimited;
    traj.sample(0.0, q_start, v_start, a_start);
    if (k > 0) {
      // C1 at every segment boundary: position and velocity continuous.
      EXPECT_NEAR((q_start - q_end).cwiseAbs().maxCoeff(), 0.0, 1e-12) << "segment " << k;
      EXPECT_NEAR((v_start - v_end).cwiseAbs().maxCoeff(), 0.0, 1e-12) << "segment " << k;
    }
    checker.check_segment(traj, kT);
  }
  checker.expect_within();
  EXPECT_TRUE(saw_limited);                 // a 1 rad step in 33 ms is far beyond the limits
  EXPECT_GT(checker.worst_v, 0.9 * v_max);  // ... and the governor does use the velocity limit
  traj.sample(kT, q_end, v_end, a_end);
  EXPECT_NEAR(q_end[0], 1.0, 1e-9);
  EXPECT_NEAR(q_end[1], -0.2, 1e-9);
  EXPECT_NEAR(v_end.norm(), 0.0, 1e-9);
  // A time-optimal move of 1 rad at v_max = 1 rad/s, a_max = 5 rad/s^2 takes 1.2 s; the governor
  // brakes at a_max / 2, so it must be done well before 150 * 33 ms = 4.95 s (checked above) and
  // cannot be done in under 1.2 s: check it was still moving after 1.1 s.
  CubicTrajectory again(1, limits(v_max, a_max), TrajectoryMode::kHermite);
  again.reset(vec({0.0}), vec({0.0}));
  for (int k = 0; k < 33; ++k) again.set_target(vec({1.0}), vec({0.0}), kT);
  again.sample(kT, q_end, v_end, a_end);
  EXPECT_LT(q_end[0], 0.999);
}

TEST(Trajectory, HeldTargetFromMovingStartStaysBoundedAndSettles) {
  const double v_max = 1.5, a_max = 8.0;
  CubicTrajectory traj(1, limits(v_max, a_max), TrajectoryMode::kHermite);
  traj.reset(vec({0.3}), vec({1.2}));  // moving fast away from the held target
  LimitChecker checker{v_max, a_max};
  double max_excursion = 0.0;
  JointVec q, v, a;
  for (int k = 0; k < 100; ++k) {
    traj.set_target(vec({0.3}), vec({0.0}), kT);
    checker.check_segment(traj, kT);
    traj.sample(kT, q, v, a);
    max_excursion = std::max(max_excursion, std::abs(q[0] - 0.3));
  }
  checker.expect_within();
  // Stopping from 1.2 rad/s at a_max takes 1.2^2 / (2 * 8) = 0.09 rad; allow the cubic its slack.
  EXPECT_LT(max_excursion, 0.2);
  EXPECT_NEAR(q[0], 0.3, 1e-9);
  EXPECT_NEAR(v[0], 0.0, 1e-9);
}

TEST(Trajectory, PxiRateSamplesTheSegmentPolynomialExactly) {
  CubicTrajectory traj(1, limits(2.0, 50.0), TrajectoryMode::kHermite);
  traj.reset(vec({0.1}), vec({0.2}));
  const double p0 = 0.1, v0 = 0.2, p1 = 0.11, v1 = 0.3;
  ASSERT_EQ(traj.set_target(vec({p1}), vec({v1}), kT), TrajectoryStatus::kOk);
  JointVec q, v, a;
  for (int k = 0; k <= 33; ++k) {
    const double t = k * kPxiDt;
    const double s = t / kT;
    // Independent evaluation: the cubic Hermite basis.
    const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
    const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
    const double expected = h00 * p0 + h10 * kT * v0 + h01 * p1 + h11 * kT * v1;
    const double dh00 = (6 * s * s - 6 * s) / kT, dh10 = (3 * s * s - 4 * s + 1) / kT;
    const double dh01 = (-6 * s * s + 6 * s) / kT, dh11 = (3 * s * s - 2 * s) / kT;
    const double expected_v = dh00 * p0 + dh10 * kT * v0 + dh01 * p1 + dh11 * kT * v1;
    traj.sample(t, q, v, a);
    EXPECT_NEAR(q[0], expected, 1e-14) << "t = " << t;
    EXPECT_NEAR(v[0], expected_v, 1e-11) << "t = " << t;
    const auto& c = traj.coefficients(0);
    EXPECT_NEAR(q[0], c[0] + c[1] * t + c[2] * t * t + c[3] * t * t * t, 1e-15);
  }
  traj.sample(kT, q, v, a);
  EXPECT_NEAR(q[0], p1, 1e-15);
  EXPECT_NEAR(v[0], v1, 1e-12);
}

TEST(Trajectory, PaperC2SchemeDivergesByTwoPlusSqrtThree) {
  // Section 4.1 literally: p, v, a continuous at the start, end position = target. With a held
  // target, (v, aT) -> [[-2, -1/2], [-6, -2]] (v, aT) per segment: eigenvalue -2 - sqrt(3).
  CubicTrajectory traj(1, limits(1.0, 5.0), TrajectoryMode::kC2);
  traj.reset(vec({0.0}), vec({0.0}));
  std::vector<double> v_end;
  JointVec q, v, a;
  for (int k = 0; k < 12; ++k) {
    traj.set_target(vec({0.01}), vec({0.0}), kT);
    traj.sample(kT, q, v, a);
    EXPECT_NEAR(q[0], 0.01, 1e-9 * std::max(1.0, std::abs(v[0])));  // it does hit every target
    v_end.push_back(v[0]);
  }
  const double expected_ratio = -2.0 - std::sqrt(3.0);  // -3.732
  for (std::size_t k = 6; k < v_end.size(); ++k) {
    EXPECT_NEAR(v_end[k] / v_end[k - 1], expected_ratio, 1e-3) << "segment " << k;
  }
  // Within ten cycles the velocity is far beyond any limit.
  EXPECT_GT(std::abs(v_end[10]), 1e3 * std::abs(v_end[1]));
  EXPECT_GT(std::abs(v_end[10]), 100.0);

  // The default Hermite generator under the same command stays bounded and settles.
  CubicTrajectory stable(1, limits(1.0, 5.0), TrajectoryMode::kHermite);
  stable.reset(vec({0.0}), vec({0.0}));
  for (int k = 0; k < 60; ++k) {
    stable.set_target(vec({0.01}), vec({0.0}), kT);
    stable.sample(kT, q, v, a);
    EXPECT_LE(std::abs(v[0]), 1.0);
  }
  EXPECT_NEAR(q[0], 0.01, 1e-12);
  EXPECT_NEAR(v[0], 0.0, 1e-12);
}

TEST(Trajectory, EstimatedVelocityTracksARamp) {
  const double v_max = 1.0, a_max = 5.0;
  CubicTrajectory traj(1, limits(v_max, a_max), TrajectoryMode::kHermite);
  traj.reset(vec({0.0}), vec({0.0}));
  LimitChecker checker{v_max, a_max};
  JointVec q, v, a;
  const double rate = 0.5;  // rad/s
  for (int k = 1; k <= 90; ++k) {
    traj.set_target(vec({rate * k * kT}), kT);
    checker.check_segment(traj, kT);
  }
  checker.expect_within();
  traj.sample(kT, q, v, a);
  EXPECT_NEAR(q[0], rate * 90 * kT, 1e-9);  // on the ramp after the start transient
  EXPECT_NEAR(v[0], rate, 1e-9);
}

TEST(Trajectory, RandomCommandsNeverViolateLimits) {
  // Seeded property test: random targets, target velocities, and arrival jitter including late
  // targets (the braking phase past the segment end); three joints with different limits.
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> target(-2.5, 2.5), vel(-3.0, 3.0), jitter(-0.005, 0.02);
  std::uniform_real_distribution<double> small(-0.05, 0.05);
  std::array<JointLimits, kMaxJoints> l{};
  l[0] = {-3.0, 3.0, 1.0, 4.0};
  l[1] = {-3.0, 3.0, 2.5, 20.0};
  l[2] = {-1.0, 1.0, 0.3, 1.0};
  CubicTrajectory traj(3, l, TrajectoryMode::kHermite);
  traj.reset(vec({0.0, 0.0, 0.0}), vec({0.0, 0.0, 0.0}));
  JointVec q, v, a, q_prev(3), v_prev(3);
  double previous_duration = 0.0;
  for (int k = 0; k < 2000; ++k) {
    JointVec qt(3), vt(3);
    const bool big = k % 7 == 0;
    for (int j = 0; j < 3; ++j) {
      qt[j] = big ? target(rng) : traj.target()[j] + small(rng);
      vt[j] = vel(rng);
    }
    const double t_switch = std::max(0.0, previous_duration + jitter(rng));
    traj.sample(t_switch, q_prev, v_prev, a);
    const auto status = traj.set_target(qt, vt, kT, t_switch);
    ASSERT_TRUE(status == TrajectoryStatus::kOk || status == TrajectoryStatus::kLimited) << to_string(status);
    traj.sample(0.0, q, v, a);
    ASSERT_NEAR((q - q_prev).cwiseAbs().maxCoeff(), 0.0, 1e-12);
    ASSERT_NEAR((v - v_prev).cwiseAbs().maxCoeff(), 0.0, 1e-12);
    previous_duration = kT;
    for (int s = 0; s <= 60; ++s) {  // also past the end: the braking phase
      traj.sample(s * kPxiDt, q, v, a);
      for (int j = 0; j < 3; ++j) {
        const auto& lj = l[static_cast<std::size_t>(j)];
        ASSERT_LE(std::abs(v[j]), lj.velocity_max_rad_s * (1.0 + 1e-12)) << "k=" << k << " j=" << j;
        ASSERT_LE(std::abs(a[j]), lj.acceleration_max_rad_s2 * (1.0 + 1e-12)) << "k=" << k << " j=" << j;
      }
    }
  }
}

TEST(Trajectory, LateTargetBrakesToRestC1) {
  CubicTrajectory traj(1, limits(1.0, 5.0), TrajectoryMode::kHermite);
  traj.reset(vec({0.0}), vec({0.8}));
  JointVec q, v, a;
  // Nothing arrives: brake from 0.8 rad/s at 5 rad/s^2: stops after 0.16 s at 0.064 rad.
  traj.sample(0.08, q, v, a);
  EXPECT_NEAR(v[0], 0.4, 1e-12);
  EXPECT_NEAR(a[0], -5.0, 1e-12);
  traj.sample(1.0, q, v, a);
  EXPECT_NEAR(q[0], 0.064, 1e-12);
  EXPECT_EQ(v[0], 0.0);
  EXPECT_EQ(a[0], 0.0);
}

TEST(Trajectory, TargetsAreClampedToPositionLimits) {
  CubicTrajectory traj(1, limits(10.0, 1000.0), TrajectoryMode::kHermite);
  traj.reset(vec({2.9}), vec({0.0}));
  traj.set_target(vec({4.0}), vec({0.0}), kT);
  EXPECT_EQ(traj.target()[0], 3.0);
}

TEST(Trajectory, BadInputLeavesTheSegmentUnchanged) {
  CubicTrajectory traj(2, limits(1.0, 5.0), TrajectoryMode::kHermite);
  traj.reset(vec({0.1, 0.2}), vec({0.0, 0.0}));
  EXPECT_EQ(traj.set_target(vec({0.1}), vec({0.0}), kT), TrajectoryStatus::kBadInput);
  EXPECT_EQ(traj.set_target(vec({0.1, std::numeric_limits<double>::quiet_NaN()}), vec({0.0, 0.0}), kT),
            TrajectoryStatus::kBadInput);
  EXPECT_EQ(traj.set_target(vec({0.1, 0.2}), vec({0.0, 0.0}), 0.0), TrajectoryStatus::kBadInput);
  JointVec q, v, a;
  traj.sample(0.5, q, v, a);
  EXPECT_EQ(q[0], 0.1);
  EXPECT_EQ(q[1], 0.2);
  EXPECT_STREQ(to_string(TrajectoryStatus::kLimited), "limited");
}

TEST(Trajectory, ConstructorRejectsBadLimits) {
  auto l = limits(1.0, 5.0);
  l[1].acceleration_max_rad_s2 = 0.0;
  try {
    CubicTrajectory traj(2, l, TrajectoryMode::kHermite);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("joint 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("acceleration_max_rad_s2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(CubicTrajectory(0, l, TrajectoryMode::kHermite), ConfigError);
}

}  // namespace
}  // namespace proxguard
