// Joint-state plausibility and freshness: hand-computed cases on a 2-joint model
// (limits +-2 rad, 1 rad/s, 4 rad/s^2; default params: margin 0.02 rad, velocity x1.5,
// acceleration x2, slack 0.005 rad / 0.2 rad/s, 0.5 rad from the command, 50 ms, run of 5).
#include "proxguard/control/state_check.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "proxguard/core/error.hpp"

namespace proxguard {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::uint32_t kSession = 7;

RobotModel two_joints() {
  RobotModel m;
  m.name = "two";
  m.num_joints = 2;
  for (int j = 0; j < 2; ++j) m.limits[static_cast<std::size_t>(j)] = JointLimits{-2.0, 2.0, 1.0, 4.0};
  m.home = JointVec::Zero(2);
  return m;
}

// State `seq` measured at seq * 10 ms and received at the same host time.
JointStateSample state(std::uint32_t seq, double q0, double q1 = 0.0, double v0 = 0.0) {
  JointStateSample s;
  s.session_id = kSession;
  s.sequence = seq;
  s.pxi_timestamp_ns = static_cast<std::uint64_t>(seq) * 10 * kMs;
  s.received_ns = static_cast<std::int64_t>(seq) * 10 * kMs;
  s.joint_count = 2;
  s.position_rad[0] = q0;
  s.position_rad[1] = q1;
  s.velocity_rad_s[0] = v0;
  return s;
}

// Feed `count` states at rest at q0 = `q` from sequence `first`; returns the last verdict.
StateVerdict warm(StateChecker& c, std::uint32_t first, int count, double q = 0.0) {
  StateVerdict v = StateVerdict::kNone;
  for (int i = 0; i < count; ++i) {
    const auto s = state(first + static_cast<std::uint32_t>(i), q);
    v = c.check(s, s.received_ns, kSession, nullptr);
  }
  return v;
}

TEST(StateCheck, OkOnlyAfterARunOfFivePlausibleStates) {
  StateChecker c(two_joints(), StateCheckParams{});
  EXPECT_EQ(warm(c, 1, 4), StateVerdict::kWarmingUp);
  EXPECT_EQ(c.run(), 4);
  EXPECT_EQ(warm(c, 5, 1), StateVerdict::kOk);
  // The same state seen again (two control cycles per PXI state) is fresh but does not count.
  const auto again = state(5, 0.0);
  EXPECT_EQ(c.check(again, again.received_ns + 5 * kMs, kSession, nullptr), StateVerdict::kOk);
}

TEST(StateCheck, PositionLimitsWithTheirMargin) {
  StateChecker c(two_joints(), StateCheckParams{});
  ASSERT_EQ(warm(c, 1, 5, 1.98), StateVerdict::kOk);
  // The bound is 2.0 + 0.02; approach it in steps of 0.015 rad (reachable in 10 ms:
  // 1.5 x 1 rad/s x 0.01 s + 0.005 = 0.02 rad).
  auto s = state(6, 1.995);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kOk);
  s = state(7, 2.010);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kOk);
  s = state(8, 2.021);  // beyond 2.02
  EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kOutsideLimits);
  EXPECT_EQ(c.run(), 0);
}

TEST(StateCheck, TwoPiAndHugeValuesAreOutsideTheLimitsAndNeverAccepted) {
  StateChecker c(two_joints(), StateCheckParams{});
  ASSERT_EQ(warm(c, 1, 5, -0.005), StateVerdict::kOk);
  for (std::uint32_t k = 0; k < 25; ++k) {  // 25 glitched states, the same value every time
    const auto s = state(6 + k, 2.0 * M_PI);
    EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kOutsideLimits) << k;
  }
  auto huge = state(200, -0.005, 1e300);
  EXPECT_EQ(c.check(huge, huge.received_ns, kSession, nullptr), StateVerdict::kOutsideLimits);
  EXPECT_EQ(c.accepted().position_rad[0], -0.005);  // the last accepted state is the good one
  EXPECT_EQ(c.rejected(StateVerdict::kOutsideLimits), 26U);
  // Good states again: warming up for 4, ok at the 5th.
  EXPECT_EQ(warm(c, 201, 4, -0.005), StateVerdict::kWarmingUp);
  EXPECT_EQ(warm(c, 205, 1, -0.005), StateVerdict::kOk);
}

TEST(StateCheck, JumpBeyondTheVelocityLimitIsTooFast) {
  StateChecker c(two_joints(), StateCheckParams{});
  ASSERT_EQ(warm(c, 1, 5, 0.0), StateVerdict::kOk);
  // 10 ms after the last accepted state: reachable 1.5 * 1 rad/s * 0.01 s + 0.005 = 0.02 rad.
  auto s = state(6, 0.0199);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kOk);
  s = state(7, 0.0199 + 0.0201);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kTooFast);
  // Measured against the last accepted state (seq 6, 0.0199): 20 ms later 0.035 rad is reachable.
  s = state(8, 0.0199 + 0.034);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kWarmingUp);
  // A reported velocity beyond 1.5 x 1 + 0.2 rad/s is too fast too.
  s = state(9, 0.0199 + 0.034, 0.0, 1.71);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kTooFast);
}

TEST(StateCheck, VelocityChangeBeyondTheAccelerationLimit) {
  StateChecker c(two_joints(), StateCheckParams{});
  ASSERT_EQ(warm(c, 1, 5, 0.0), StateVerdict::kOk);
  // 10 ms: |dv| <= 2 x 4 rad/s^2 x 0.01 s + 0.2 = 0.28 rad/s.
  auto s = state(6, 0.001, 0.0, 0.27);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kOk);
  s = state(7, 0.004, 0.0, 0.27 + 0.29);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, nullptr), StateVerdict::kTooMuchAcceleration);
}

TEST(StateCheck, FarFromTheLastCommand) {
  StateChecker c(two_joints(), StateCheckParams{});
  ASSERT_EQ(warm(c, 1, 5, 0.0), StateVerdict::kOk);
  JointVec cmd(2);
  cmd << 0.5, -0.5;  // exactly 0.5 rad away: accepted
  auto s = state(6, 0.0);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, &cmd), StateVerdict::kOk);
  cmd << 0.0, 0.501;
  s = state(7, 0.0);
  EXPECT_EQ(c.check(s, s.received_ns, kSession, &cmd), StateVerdict::kFarFromCommand);
  EXPECT_TRUE(is_implausible(StateVerdict::kFarFromCommand));
  EXPECT_FALSE(is_implausible(StateVerdict::kStale));
}

TEST(StateCheck, OldStatesAreStaleHeartbeatsOrNot) {
  StateChecker c(two_joints(), StateCheckParams{});
  ASSERT_EQ(warm(c, 1, 5, 0.0), StateVerdict::kOk);
  const auto last = state(5, 0.0);
  // The stream stops: the newest state is the same; at 50 ms it is still fresh, after it stale.
  EXPECT_EQ(c.check(last, last.received_ns + 50 * kMs, kSession, nullptr), StateVerdict::kOk);
  EXPECT_EQ(c.check(last, last.received_ns + 50 * kMs + 1, kSession, nullptr), StateVerdict::kStale);
  // A fresh state after the stall: a new run of five.
  EXPECT_EQ(warm(c, 20, 4), StateVerdict::kWarmingUp);
  EXPECT_EQ(warm(c, 24, 1), StateVerdict::kOk);
}

TEST(StateCheck, ReplayedOldStatesDoNotAdvance) {
  StateChecker c(two_joints(), StateCheckParams{});
  ASSERT_EQ(warm(c, 1, 5, 0.0), StateVerdict::kOk);
  // Re-sent state 3, just received (fresh receipt time): its sequence went back.
  auto old = state(3, 0.0);
  old.received_ns = 60 * kMs;
  EXPECT_EQ(c.check(old, old.received_ns, kSession, nullptr), StateVerdict::kNotAdvancing);
  // A new sequence number but the PXI clock went back (an old measurement re-sent).
  auto old_time = state(6, 0.0);
  old_time.pxi_timestamp_ns = 20 * kMs;
  EXPECT_EQ(c.check(old_time, old_time.received_ns, kSession, nullptr), StateVerdict::kNotAdvancing);
  EXPECT_EQ(c.run(), 0);
}

TEST(StateCheck, OtherSessionNoStateAndJointCount) {
  StateChecker c(two_joints(), StateCheckParams{});
  ASSERT_EQ(warm(c, 1, 5, 0.0), StateVerdict::kOk);
  const auto s = state(6, 0.0);
  EXPECT_EQ(c.check(s, s.received_ns, kSession + 1, nullptr), StateVerdict::kNone);  // link: new session
  EXPECT_EQ(c.check(s, s.received_ns, 0, nullptr), StateVerdict::kNone);             // link down
  JointStateSample none;
  EXPECT_EQ(c.check(none, 0, kSession, nullptr), StateVerdict::kNone);
  auto three = state(7, 0.0);
  three.joint_count = 3;
  EXPECT_EQ(c.check(three, three.received_ns, kSession, nullptr), StateVerdict::kJointCount);
}

TEST(StateCheck, ANewSessionStartsWithoutHistory) {
  StateChecker c(two_joints(), StateCheckParams{});
  ASSERT_EQ(warm(c, 1, 5, 0.0), StateVerdict::kOk);
  // Session 8 starts at sequence 1 with the arm 1 rad away (moved while disconnected): no
  // velocity check against the old session, no sequence order across sessions; a run of five.
  for (std::uint32_t k = 1; k <= 5; ++k) {
    auto s = state(k, 1.0);
    s.session_id = kSession + 1;
    s.received_ns += 100 * kMs;
    s.pxi_timestamp_ns += 100 * kMs;
    EXPECT_EQ(c.check(s, s.received_ns, kSession + 1, nullptr),
              k < 5 ? StateVerdict::kWarmingUp : StateVerdict::kOk)
        << k;
  }
}

TEST(StateCheck, RejectsBadParams) {
  StateCheckParams p;
  p.max_age_ns = 0;
  EXPECT_THROW(StateChecker(two_joints(), p), ConfigError);
  p = StateCheckParams{};
  p.restart_after = 0;
  EXPECT_THROW(StateChecker(two_joints(), p), ConfigError);
  p = StateCheckParams{};
  p.velocity_factor = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(StateChecker(two_joints(), p), ConfigError);
}

}  // namespace
}  // namespace proxguard
