// Deadline monitor and latency histogram: hand-computed percentiles, misses, escalation, resume.
#include "proxguard/rt/deadline.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace proxguard {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(Histogram, BucketsAreMonotoneAndCoverTheirBounds) {
  for (int b = 1; b < LatencyHistogram::kBuckets; ++b) {
    EXPECT_GT(LatencyHistogram::upper_bound_us(b), LatencyHistogram::upper_bound_us(b - 1)) << b;
    EXPECT_EQ(LatencyHistogram::bucket_of(LatencyHistogram::upper_bound_us(b)), b) << b;
    EXPECT_EQ(LatencyHistogram::bucket_of(LatencyHistogram::upper_bound_us(b - 1) + 1), b) << b;
  }
  EXPECT_EQ(LatencyHistogram::bucket_of(0), 0);
  EXPECT_EQ(LatencyHistogram::bucket_of(63), 63);
  EXPECT_EQ(LatencyHistogram::bucket_of(64), 64);
  EXPECT_EQ(LatencyHistogram::upper_bound_us(64), 67);  // 64 + 4 - 1
}

TEST(Histogram, PercentilesOfKnownSamples) {
  LatencyHistogram h;
  for (int i = 1; i <= 100; ++i) h.add(i < 64 ? i : 50);  // 1..63 then 37 x 50
  EXPECT_EQ(h.count(), 100U);
  EXPECT_EQ(h.max_us(), 63);
  // Sorted: 1..49 (49 values), then 38 values of 50, then 51..63 (13 values).
  EXPECT_EQ(h.percentile(0.5), 50);
  EXPECT_EQ(h.percentile(0.0), 1);
  EXPECT_EQ(h.percentile(1.0), 63);
}

TEST(Histogram, PercentileWithinResolutionOfExactOnRandomData) {
  std::mt19937 rng(7);
  std::lognormal_distribution<double> dist(6.0, 1.0);
  std::vector<std::int64_t> v;
  LatencyHistogram h;
  for (int i = 0; i < 20000; ++i) {
    const auto x = static_cast<std::int64_t>(dist(rng));
    v.push_back(x);
    h.add(x);
  }
  std::sort(v.begin(), v.end());
  for (double q : {0.5, 0.99, 0.999}) {
    const auto exact = v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
    const auto got = h.percentile(q);
    EXPECT_GE(got, exact) << q;
    EXPECT_LE(static_cast<double>(got), static_cast<double>(exact) * (1.0 + 1.0 / 16) + 1.0) << q;
  }
}

CycleRecord cycle(std::uint64_t n, std::int64_t receipt, std::int64_t latency) {
  CycleRecord r;
  r.frame = n;
  r.receipt_ns = receipt;
  r.classified_ns = receipt + latency / 3;
  r.controlled_ns = receipt + latency / 2;
  r.sent_ns = receipt + latency;
  return r;
}

TEST(DeadlineMonitor, HoldsAfterKConsecutiveMissesAndResumes) {
  DeadlineParams p;
  p.hold_after_consecutive_misses = 3;
  p.resume_after_good_cycles = 2;
  DeadlineMonitor m(p);
  std::int64_t t = 1000 * kMs;
  auto frame = [&](std::uint64_t n, std::int64_t latency) {
    m.on_frame_received(t);
    m.on_cycle(cycle(n, t, latency));
    t += p.frame_period_ns;
    return m.on_tick(t - p.frame_period_ns + latency, true);
  };
  EXPECT_EQ(frame(1, 1 * kMs), HoldReason::kNone);
  EXPECT_EQ(frame(2, 40 * kMs), HoldReason::kNone);
  EXPECT_EQ(frame(3, 40 * kMs), HoldReason::kNone);
  EXPECT_EQ(m.consecutive_misses(), 2);
  EXPECT_EQ(frame(4, 40 * kMs), HoldReason::kDeadlineMisses);
  EXPECT_EQ(frame(5, 1 * kMs), HoldReason::kDeadlineMisses);  // one good cycle is not enough
  EXPECT_EQ(frame(6, 1 * kMs), HoldReason::kNone);
  EXPECT_EQ(m.misses(), 3U);
  EXPECT_EQ(m.cycles(), 6U);
  EXPECT_EQ(m.holds(), 1U);
}

// While the controller holds because of the misses, no command is sent (expect_send false): those
// held cycles must be able to end the hold when they are timely, and late held cycles must not.
TEST(DeadlineMonitor, HeldCyclesWithinBudgetEndAMissHold) {
  DeadlineParams p;
  p.hold_after_consecutive_misses = 3;
  p.resume_after_good_cycles = 3;
  DeadlineMonitor m(p);
  std::int64_t t = 1000 * kMs;
  auto frame = [&](std::uint64_t n, std::int64_t latency, bool sent) {
    m.on_frame_received(t);
    CycleRecord r = cycle(n, t, latency);
    if (!sent) {
      r.expect_send = false;
      r.sent_ns = 0;
    }
    m.on_cycle(r);
    t += p.frame_period_ns;
    return m.on_tick(t - p.frame_period_ns + 1 * kMs, true);  // frames keep coming: no stall
  };
  for (std::uint64_t n = 1; n <= 3; ++n) frame(n, 136 * kMs, true);  // startup backlog: 3 misses
  ASSERT_EQ(m.hold_reason(), HoldReason::kDeadlineMisses);
  // Held and late (controlled 50 ms after receipt): still unhealthy.
  EXPECT_EQ(frame(4, 100 * kMs, false), HoldReason::kDeadlineMisses);
  EXPECT_EQ(frame(5, 100 * kMs, false), HoldReason::kDeadlineMisses);
  EXPECT_EQ(frame(6, 100 * kMs, false), HoldReason::kDeadlineMisses);
  // Held and timely (controlled 0.5 ms after receipt): the third one ends the hold.
  EXPECT_EQ(frame(7, 1 * kMs, false), HoldReason::kDeadlineMisses);
  EXPECT_EQ(frame(8, 1 * kMs, false), HoldReason::kDeadlineMisses);
  EXPECT_EQ(frame(9, 1 * kMs, false), HoldReason::kNone);
  EXPECT_EQ(m.misses(), 3U);  // held cycles are never misses
  EXPECT_EQ(m.consecutive_misses(), 0);
}

TEST(DeadlineMonitor, AnUnsentCycleIsAMiss) {
  DeadlineMonitor m(DeadlineParams{});
  CycleRecord r = cycle(1, 5 * kMs, 0);
  r.sent_ns = 0;
  m.on_cycle(r);
  EXPECT_EQ(m.misses(), 1U);
  EXPECT_EQ(m.latency().count(), 0U);
}

TEST(DeadlineMonitor, StallAfterTwoFramePeriodsThenResume) {
  DeadlineParams p;
  DeadlineMonitor m(p);
  EXPECT_EQ(m.on_tick(1, true), HoldReason::kStarting);
  const std::int64_t t0 = 100 * kMs;
  m.on_frame_received(t0);
  m.on_cycle(cycle(1, t0, kMs));
  EXPECT_EQ(m.on_tick(t0 + 2 * p.frame_period_ns, true), HoldReason::kNone);  // exactly 2 periods: ok
  EXPECT_EQ(m.on_tick(t0 + 2 * p.frame_period_ns + kMs, true), HoldReason::kSensorStall);
  EXPECT_EQ(m.stalls(), 1U);
  const std::int64_t t1 = t0 + 5 * p.frame_period_ns;
  m.on_frame_received(t1);
  EXPECT_EQ(m.frame_gaps(), 1U);
  m.on_cycle(cycle(2, t1, kMs));
  EXPECT_EQ(m.on_tick(t1 + kMs, true), HoldReason::kNone);
  EXPECT_EQ(m.on_tick(t1 + kMs, false), HoldReason::kLinkDown);
  m.set_operator_hold(true);
  EXPECT_EQ(m.on_tick(t1 + kMs, true), HoldReason::kOperator);
}

// The order of the reasons when several apply, and the names of the joint-state, link and
// sensor reasons.
TEST(DeadlineMonitor, StateLinkAndSensorFaultsInTheirOrder) {
  DeadlineParams p;
  DeadlineMonitor m(p);
  const std::int64_t t0 = 100 * kMs;
  m.on_frame_received(t0);
  m.on_cycle(cycle(1, t0, kMs));
  ASSERT_EQ(m.on_tick(t0 + kMs, true), HoldReason::kNone);
  m.set_tracking_fault(true);
  EXPECT_EQ(m.on_tick(t0 + kMs, true), HoldReason::kTracking);
  EXPECT_EQ(m.holds(), 1U);
  m.set_state_fault(HoldReason::kStateStale);
  EXPECT_EQ(m.on_tick(t0 + kMs, true), HoldReason::kStateStale);  // the state first
  m.set_link_fault(HoldReason::kLinkFlood);
  EXPECT_EQ(m.on_tick(t0 + kMs, true), HoldReason::kLinkFlood);  // the link before the state
  EXPECT_EQ(m.on_tick(t0 + kMs, false), HoldReason::kLinkDown);
  EXPECT_EQ(m.holds(), 1U) << "one hold, whatever its reasons";
  m.set_link_fault(HoldReason::kNone);
  m.set_state_fault(HoldReason::kNone);
  m.set_tracking_fault(false);
  EXPECT_EQ(m.on_tick(t0 + kMs, true), HoldReason::kNone);
  // A stalled sensor that reports errors is named as such.
  m.set_sensor_error(true);
  EXPECT_EQ(m.on_tick(t0 + kMs, true), HoldReason::kNone) << "frames flow: no hold";
  EXPECT_EQ(m.on_tick(t0 + 3 * p.frame_period_ns, true), HoldReason::kSensorError);
  EXPECT_EQ(m.holds(), 2U);
  EXPECT_STREQ(hold_reason_name(HoldReason::kStateImplausible), "state-implausible");
  EXPECT_STREQ(hold_reason_name(HoldReason::kStateStale), "state-stale");
  EXPECT_STREQ(hold_reason_name(HoldReason::kStateJointCount), "state-joint-count");
  EXPECT_STREQ(hold_reason_name(HoldReason::kLinkFlood), "link-flood");
  EXPECT_STREQ(hold_reason_name(HoldReason::kLinkStaleSession), "link-stale-session");
  EXPECT_STREQ(hold_reason_name(HoldReason::kSensorError), "sensor-error");
  for (int r = 0; r < kNumHoldReasons; ++r) {
    EXPECT_STRNE(hold_reason_name(static_cast<HoldReason>(r)), "unknown") << r;
  }
}

TEST(DeadlineMonitor, BlackBoxKeepsTheLastNOldestFirst) {
  DeadlineParams p;
  p.history = 4;
  DeadlineMonitor m(p);
  for (std::uint64_t i = 1; i <= 10; ++i) m.on_cycle(cycle(i, static_cast<std::int64_t>(i) * kMs, kMs));
  std::vector<CycleRecord> out;
  ASSERT_EQ(m.copy_history(out, 100), 4U);
  EXPECT_EQ(out.front().frame, 7U);
  EXPECT_EQ(out.back().frame, 10U);
  ASSERT_EQ(m.copy_history(out, 2), 2U);
  EXPECT_EQ(out.front().frame, 9U);
}

TEST(DeadlineMonitor, WakeupLateness) {
  DeadlineMonitor m(DeadlineParams{});
  m.on_wakeup(100'000);
  m.on_wakeup(5 * kMs);
  EXPECT_EQ(m.max_wakeup_lateness_ns(), 5 * kMs);
  EXPECT_EQ(m.late_wakeups(), 1U);
}

}  // namespace
}  // namespace proxguard
