// Tracking supervision: hand-worked sequences of commanded and measured poses.
#include "proxguard/control/tracking.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace proxguard {
namespace {

JointVec vec3(double a, double b, double c) {
  JointVec v(3);
  v << a, b, c;
  return v;
}

TEST(Tracking, FaultsAfterTwoCyclesBeyondTheBoundAndNotBefore) {
  TrackingSupervisor t(TrackingParams{});  // 0.25 rad, 2 frames
  const JointVec meas = vec3(0.0, 0.0, 0.0);
  EXPECT_FALSE(t.update(vec3(0.0, 0.25, 0.0), meas, true));  // exactly at the bound: fine
  EXPECT_DOUBLE_EQ(t.error_rad(), 0.25);
  EXPECT_FALSE(t.update(vec3(0.0, -0.26, 0.0), meas, true));  // first cycle beyond
  EXPECT_FALSE(t.update(vec3(0.0, 0.1, 0.0), meas, true));    // back inside: count restarts
  EXPECT_FALSE(t.update(vec3(0.3, 0.0, 0.0), meas, true));
  EXPECT_TRUE(t.update(vec3(0.0, 0.0, 0.31), meas, true));  // second in a row
  EXPECT_EQ(t.faults(), 1U);
  EXPECT_DOUBLE_EQ(t.error_rad(), 0.31);
  EXPECT_DOUBLE_EQ(t.max_error_rad(), 0.31);
}

TEST(Tracking, NotCommandingNeverFaultsAndBreaksTheStreak) {
  TrackingSupervisor t(TrackingParams{});
  const JointVec meas = vec3(0.0, 0.0, 0.0);
  const JointVec far = vec3(1.0, 1.0, 1.0);
  EXPECT_FALSE(t.update(far, meas, true));
  EXPECT_FALSE(t.update(far, meas, false));  // held: the old command means nothing
  EXPECT_FALSE(t.update(far, meas, true));
  EXPECT_FALSE(t.update(far, meas, false));
  EXPECT_EQ(t.faults(), 0U);
}

TEST(Tracking, ClearsOnlyAfterTheHeldArmIsAtRestForThreeCycles) {
  TrackingSupervisor t(TrackingParams{});  // settle 0.002 rad, 3 frames
  const JointVec far = vec3(1.0, 0.0, 0.0);
  ASSERT_FALSE(t.update(far, vec3(0.0, 0.0, 0.0), true));
  ASSERT_TRUE(t.update(far, vec3(0.0, 0.0, 0.0), true));
  // Braking: 0.01 rad per cycle, then 0.0015 (at rest by the bound), a jolt, rest again.
  EXPECT_TRUE(t.update(far, vec3(0.01, 0.0, 0.0), false));
  EXPECT_TRUE(t.update(far, vec3(0.0115, 0.0, 0.0), false));     // still 1
  EXPECT_TRUE(t.update(far, vec3(0.0130, 0.0, 0.0), false));     // still 2
  EXPECT_TRUE(t.update(far, vec3(0.0230, 0.0, 0.0), false));     // moved 0.01: still 0
  EXPECT_TRUE(t.update(far, vec3(0.0230, 0.0, 0.0), false));     // 1
  EXPECT_TRUE(t.update(far, vec3(0.0235, 0.0, 0.0), false));     // 2
  EXPECT_FALSE(t.update(far, vec3(0.0235, 0.001, 0.0), false));  // 3: cleared
  EXPECT_EQ(t.faults(), 1U);
  // The fault is cleared: the next commanded cycle compares again from zero.
  EXPECT_FALSE(t.update(far, vec3(0.0, 0.0, 0.0), true));
  EXPECT_TRUE(t.update(far, vec3(0.0, 0.0, 0.0), true));
  EXPECT_EQ(t.faults(), 2U);
}

TEST(Tracking, InvalidMeasurementsCountAsBeyondTheBound) {
  TrackingSupervisor t(TrackingParams{});
  const JointVec cmd = vec3(0.0, 0.0, 0.0);
  EXPECT_FALSE(t.update(cmd, vec3(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0), true));
  EXPECT_TRUE(std::isinf(t.error_rad()));
  JointVec wrong_size(2);
  wrong_size << 0.0, 0.0;
  EXPECT_TRUE(t.update(cmd, wrong_size, true));
  // A held arm whose state is not finite never counts as at rest.
  for (int i = 0; i < 5; ++i) {
    EXPECT_TRUE(t.update(cmd, vec3(0.0, std::numeric_limits<double>::infinity(), 0.0), false));
  }
}

TEST(Tracking, ResetForgetsTheStreakButKeepsTheCount) {
  TrackingSupervisor t(TrackingParams{});
  const JointVec meas = vec3(0.0, 0.0, 0.0);
  const JointVec far = vec3(0.0, 0.5, 0.0);
  ASSERT_FALSE(t.update(far, meas, true));
  t.reset();
  EXPECT_FALSE(t.update(far, meas, true));  // one cycle after the reset
  EXPECT_TRUE(t.update(far, meas, true));
  t.reset();
  EXPECT_FALSE(t.faulted());
  EXPECT_EQ(t.faults(), 1U);
  EXPECT_DOUBLE_EQ(t.max_error_rad(), 0.5);
}

TEST(Tracking, CustomBoundsAreUsed) {
  TrackingParams p;
  p.max_error_rad = 0.05;
  p.fault_frames = 1;
  TrackingSupervisor t(p);
  EXPECT_FALSE(t.update(vec3(0.0, 0.0, 0.05), vec3(0.0, 0.0, 0.0), true));
  EXPECT_TRUE(t.update(vec3(0.0, 0.0, 0.051), vec3(0.0, 0.0, 0.0), true));
}

}  // namespace
}  // namespace proxguard
