// joint_state_at(): hand-computed interpolation between bracketing samples, first-order
// extrapolation outside them (clamped), any sample order, and the refusals.
#include "proxguard/model/joint_interpolation.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace proxguard {
namespace {

TimedJointState sample(std::int64_t t_ns, double q0, double q1, double v0, double v1) {
  TimedJointState s;
  s.t_ns = t_ns;
  s.position_rad[0] = q0;
  s.position_rad[1] = q1;
  s.velocity_rad_s[0] = v0;
  s.velocity_rad_s[1] = v1;
  return s;
}

TEST(JointStateAt, InterpolatesBetweenTheBracketingSamples) {
  // Out of order on purpose; 10 ms apart (100 Hz), the frame 2.5 ms after the middle one.
  const std::vector<TimedJointState> s = {sample(20'000'000, 2.0, -2.0, 0.0, 4.0),
                                          sample(0, 0.0, 0.0, 0.0, 0.0),
                                          sample(10'000'000, 1.0, -1.0, 2.0, 0.0)};
  JointVec q = JointVec::Zero(2), qdot = JointVec::Zero(2);
  ASSERT_TRUE(joint_state_at(s, 12'500'000, 50'000'000, 2, q, qdot));
  EXPECT_DOUBLE_EQ(q(0), 1.25);    // 1 + 0.25 * (2 - 1)
  EXPECT_DOUBLE_EQ(q(1), -1.25);   // -1 + 0.25 * (-2 + 1)
  EXPECT_DOUBLE_EQ(qdot(0), 1.5);  // 2 + 0.25 * (0 - 2)
  EXPECT_DOUBLE_EQ(qdot(1), 1.0);  // 0 + 0.25 * (4 - 0)
  // Exactly at a sample: that sample.
  ASSERT_TRUE(joint_state_at(s, 10'000'000, 50'000'000, 2, q, qdot));
  EXPECT_DOUBLE_EQ(q(0), 1.0);
  EXPECT_DOUBLE_EQ(qdot(0), 2.0);
}

TEST(JointStateAt, ExtrapolatesFromTheNearestSampleWithinTheLimit) {
  const std::vector<TimedJointState> s = {sample(0, 0.0, 0.0, 1.0, -2.0),
                                          sample(10'000'000, 1.0, -1.0, 2.0, 0.5)};
  JointVec q = JointVec::Zero(2), qdot = JointVec::Zero(2);
  // 5 ms after the latest: q + qdot * 0.005.
  ASSERT_TRUE(joint_state_at(s, 15'000'000, 50'000'000, 2, q, qdot));
  EXPECT_DOUBLE_EQ(q(0), 1.0 + 2.0 * 0.005);
  EXPECT_DOUBLE_EQ(q(1), -1.0 + 0.5 * 0.005);
  EXPECT_DOUBLE_EQ(qdot(0), 2.0);
  // 4 ms before the earliest: backwards from it.
  ASSERT_TRUE(joint_state_at(s, -4'000'000, 50'000'000, 2, q, qdot));
  EXPECT_DOUBLE_EQ(q(0), -0.004);
  EXPECT_DOUBLE_EQ(q(1), 0.008);
  // 1 s after the latest, limit 20 ms: 20 ms of motion only.
  ASSERT_TRUE(joint_state_at(s, 1'010'000'000, 20'000'000, 2, q, qdot));
  EXPECT_DOUBLE_EQ(q(0), 1.0 + 2.0 * 0.020);
  // One sample: extrapolation either way.
  ASSERT_TRUE(joint_state_at(std::span(s).first(1), 2'000'000, 50'000'000, 2, q, qdot));
  EXPECT_DOUBLE_EQ(q(0), 0.002);
}

TEST(JointStateAt, RefusesNoSamplesAndABadJointCount) {
  const std::vector<TimedJointState> s = {sample(0, 1.0, 1.0, 0.0, 0.0)};
  JointVec q = JointVec::Constant(2, 7.0), qdot = JointVec::Constant(2, 7.0);
  EXPECT_FALSE(joint_state_at({}, 0, 0, 2, q, qdot));
  EXPECT_FALSE(joint_state_at(s, 0, 0, 0, q, qdot));
  EXPECT_FALSE(joint_state_at(s, 0, 0, kMaxJoints + 1, q, qdot));
  EXPECT_EQ(q(0), 7.0);  // untouched
  EXPECT_EQ(qdot(1), 7.0);
}

}  // namespace
}  // namespace proxguard
