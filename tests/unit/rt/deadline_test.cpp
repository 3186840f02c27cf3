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

// Every miss has a cause: the link's reason for a command it did not write, or the hop that made a
// written command late (the longest one).
TEST(DeadlineMonitor, EveryMissHasACause) {
  DeadlineParams p;
  p.hold_after_consecutive_misses = 100;
  DeadlineMonitor m(p);
  CycleRecord ok = cycle(1, 10 * kMs, 1 * kMs);
  EXPECT_EQ(m.classify_miss(ok), MissCause::kNone);
  CycleRecord dropped = cycle(2, 20 * kMs, 0);
  dropped.sent_ns = 0;
  dropped.not_sent = MissCause::kNotSentStaleSession;
  CycleRecord lost = cycle(3, 30 * kMs, 0);
  lost.sent_ns = 0;
  // Late by classify: receipt 0 -> classified +30 ms -> controlled +31 ms -> sent +34 ms.
  CycleRecord late_classify = cycle(4, 40 * kMs, 0);
  late_classify.classified_ns = late_classify.receipt_ns + 30 * kMs;
  late_classify.controlled_ns = late_classify.receipt_ns + 31 * kMs;
  late_classify.sent_ns = late_classify.receipt_ns + 34 * kMs;
  // Late by control: 1 ms, then 20 ms, then 13 ms.
  CycleRecord late_control = cycle(5, 80 * kMs, 0);
  late_control.classified_ns = late_control.receipt_ns + 1 * kMs;
  late_control.controlled_ns = late_control.receipt_ns + 21 * kMs;
  late_control.sent_ns = late_control.receipt_ns + 34 * kMs;
  // Late by send: 1 ms, 1 ms, then 40 ms waiting for the link.
  CycleRecord late_send = cycle(6, 120 * kMs, 0);
  late_send.classified_ns = late_send.receipt_ns + 1 * kMs;
  late_send.controlled_ns = late_send.receipt_ns + 2 * kMs;
  late_send.sent_ns = late_send.receipt_ns + 42 * kMs;
  // A held cycle is never a miss, even without a send.
  CycleRecord held = cycle(7, 200 * kMs, 1 * kMs);
  held.expect_send = false;
  held.sent_ns = 0;
  for (const auto& r : {ok, dropped, lost, late_classify, late_control, late_send, held}) m.on_cycle(r);
  EXPECT_EQ(m.misses(), 5U);
  EXPECT_EQ(m.misses_by_cause(MissCause::kNotSentStaleSession), 1U);
  EXPECT_EQ(m.misses_by_cause(MissCause::kNotSentNoOutcome), 1U);
  EXPECT_EQ(m.misses_by_cause(MissCause::kLateClassify), 1U);
  EXPECT_EQ(m.misses_by_cause(MissCause::kLateControl), 1U);
  EXPECT_EQ(m.misses_by_cause(MissCause::kLateSend), 1U);
  std::uint64_t sum = 0;
  for (int c = 0; c < kMissCauseCount; ++c) sum += m.misses_by_cause(static_cast<MissCause>(c));
  EXPECT_EQ(sum, m.misses());
  // The black box carries the cause of each cycle.
  std::vector<CycleRecord> box;
  ASSERT_EQ(m.copy_history(box, 7), 7U);
  EXPECT_EQ(box[0].miss, MissCause::kNone);
  EXPECT_EQ(box[1].miss, MissCause::kNotSentStaleSession);
  EXPECT_EQ(box[5].miss, MissCause::kLateSend);
  EXPECT_EQ(box[6].miss, MissCause::kNone);
  // Only written commands enter the receipt -> sent histogram (ok + 3 late ones).
  EXPECT_EQ(m.latency().count(), 4U);
}

// Per-hop histograms: hand-made stamps, exact microseconds (all below 64 us: 1 us buckets).
TEST(DeadlineMonitor, PerHopLatency) {
  DeadlineMonitor m(DeadlineParams{});
  CycleRecord r;
  r.receipt_ns = 1'000'000;
  r.classified_ns = r.receipt_ns + 20'000;    // 20 us
  r.controlled_ns = r.classified_ns + 7'000;  // 7 us
  r.sent_ns = r.controlled_ns + 33'000;       // 33 us
  m.on_cycle(r);
  CycleRecord held = r;
  held.receipt_ns += 40'000'000;
  held.classified_ns = held.receipt_ns + 10'000;
  held.controlled_ns = held.classified_ns + 5'000;
  held.sent_ns = 0;
  held.expect_send = false;
  m.on_cycle(held);
  EXPECT_EQ(m.hop_latency(Hop::kClassify).count(), 2U);
  EXPECT_EQ(m.hop_latency(Hop::kClassify).max_us(), 20);
  EXPECT_EQ(m.hop_latency(Hop::kClassify).percentile(0.0), 10);
  EXPECT_EQ(m.hop_latency(Hop::kControl).max_us(), 7);
  EXPECT_EQ(m.hop_latency(Hop::kControl).percentile(0.0), 5);
  EXPECT_EQ(m.hop_latency(Hop::kSend).count(), 1U);  // the held cycle sent nothing
  EXPECT_EQ(m.hop_latency(Hop::kSend).max_us(), 33);
  EXPECT_STREQ(hop_name(Hop::kSend), "controlled_sent");
  EXPECT_STREQ(miss_cause_name(MissCause::kNotSentRingFull), "not-sent:ring-full");
}

CycleRecord sent_cycle(std::int64_t receipt) {
  CycleRecord r;
  r.receipt_ns = receipt;
  r.classified_ns = receipt + 100'000;
  r.controlled_ns = receipt + 200'000;
  return r;
}

// The link's outcome can arrive before the control thread's record: the joiner still pairs them
// (this order used to lose the write time and count a miss for a command sent in 1 ms).
TEST(CycleJoiner, PairsRecordsAndOutcomesInEitherOrder) {
  CycleJoiner j(8, 66 * kMs);
  std::vector<CycleRecord> done;
  const auto complete = [&](const CycleRecord& r) { done.push_back(r); };
  const std::int64_t t0 = 1000 * kMs;
  // Outcome first (the race), then the record.
  j.add_outcome(SendOutcome{static_cast<std::uint64_t>(t0), t0 + 900'000, MissCause::kNone});
  EXPECT_EQ(j.orphans(), 1U);
  j.add_record(sent_cycle(t0), complete);
  EXPECT_EQ(j.orphans(), 0U);
  // Record first, then outcome.
  j.add_record(sent_cycle(t0 + 33 * kMs), complete);
  j.add_outcome(SendOutcome{static_cast<std::uint64_t>(t0 + 33 * kMs), t0 + 34 * kMs, MissCause::kNone});
  // A dropped command: the reason travels into the record.
  j.add_record(sent_cycle(t0 + 66 * kMs), complete);
  j.add_outcome(SendOutcome{static_cast<std::uint64_t>(t0 + 66 * kMs), 0, MissCause::kNotSentTooOld});
  // A record whose outcome never comes, followed by one whose outcome came.
  j.add_record(sent_cycle(t0 + 99 * kMs), complete);
  j.add_record(sent_cycle(t0 + 132 * kMs), complete);
  j.add_outcome(SendOutcome{static_cast<std::uint64_t>(t0 + 132 * kMs), t0 + 133 * kMs, MissCause::kNone});
  j.flush(t0 + 140 * kMs, complete);
  // In order: the first three complete; the 4th (unknown, 41 ms old) blocks the 5th.
  ASSERT_EQ(done.size(), 3U);
  EXPECT_EQ(done[0].sent_ns, t0 + 900'000);
  EXPECT_EQ(done[1].sent_ns, t0 + 34 * kMs);
  EXPECT_EQ(done[2].sent_ns, 0);
  EXPECT_EQ(done[2].not_sent, MissCause::kNotSentTooOld);
  j.flush(t0 + 99 * kMs + 67 * kMs, complete);  // now older than give-up
  ASSERT_EQ(done.size(), 5U);
  EXPECT_EQ(done[3].not_sent, MissCause::kNotSentNoOutcome);
  EXPECT_EQ(done[4].sent_ns, t0 + 133 * kMs);
  EXPECT_EQ(j.pending(), 0U);
  // The monitor counts the two records that were not written as misses, with their causes.
  DeadlineMonitor m(DeadlineParams{});
  for (const auto& r : done) m.on_cycle(r);
  EXPECT_EQ(m.misses(), 2U);
  EXPECT_EQ(m.misses_by_cause(MissCause::kNotSentTooOld), 1U);
  EXPECT_EQ(m.misses_by_cause(MissCause::kNotSentNoOutcome), 1U);
}

// Property over seeded random interleavings: every written command is paired with its write time
// whatever the order the two rings are drained in, so no written command is counted as a miss.
TEST(CycleJoiner, RandomInterleavingsNeverLoseAWriteTime) {
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    CycleJoiner j(32, 66 * kMs);
    DeadlineMonitor m(DeadlineParams{});
    const auto complete = [&](const CycleRecord& r) { m.on_cycle(r); };
    std::vector<CycleRecord> records;
    std::vector<SendOutcome> outcomes;
    std::int64_t t = 1000 * kMs;
    std::size_t ri = 0, oi = 0;
    const int n = 300;
    for (int k = 0; k < n; ++k) {
      records.push_back(sent_cycle(t));
      outcomes.push_back(SendOutcome{static_cast<std::uint64_t>(t), t + 300'000, MissCause::kNone});
      t += 33 * kMs;
      // Drain a random number from each ring, in a random order (the monitor's 10 ms tick).
      const auto drain_records = [&] {
        std::size_t take = rng() % 3;
        while (take-- > 0 && ri < records.size()) j.add_record(records[ri++], complete);
      };
      const auto drain_outcomes = [&] {
        std::size_t take = rng() % 3;
        while (take-- > 0 && oi < outcomes.size()) j.add_outcome(outcomes[oi++]);
      };
      if (rng() % 2 != 0) {
        drain_records();
        drain_outcomes();
      } else {
        drain_outcomes();
        drain_records();
      }
      // Keep the backlog bounded like the real rings (both sides catch up within a few ticks).
      while (ri + 2 < records.size()) j.add_record(records[ri++], complete);
      while (oi + 2 < outcomes.size()) j.add_outcome(outcomes[oi++]);
      j.flush(t - 33 * kMs, complete);
    }
    while (oi < outcomes.size()) j.add_outcome(outcomes[oi++]);
    while (ri < records.size()) j.add_record(records[ri++], complete);
    j.flush(t + 100 * kMs, complete);
    EXPECT_EQ(m.cycles(), static_cast<std::uint64_t>(n)) << "seed " << seed;
    EXPECT_EQ(m.misses(), 0U) << "seed " << seed;
    EXPECT_EQ(m.latency().count(), static_cast<std::uint64_t>(n)) << "seed " << seed;
  }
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
// Two sensors, 30 Hz (sensor 0) and 15 Hz (sensor 1), each judged against its own period; with
// min_sensors 0 (all) either one stalling holds, with min_sensors 1 only both stalling does.
TEST(DeadlineMonitor, SeveralSensorsStallEachAgainstItsOwnPeriod) {
  DeadlineParams p;
  p.sensors = 2;
  p.sensor_period_ns = {33'333'333, 66'666'666, 0, 0};
  DeadlineMonitor all(p);
  p.min_sensors = 1;
  DeadlineMonitor one(p);
  const std::int64_t t0 = 100 * kMs;
  for (DeadlineMonitor* m : {&all, &one}) {
    m->on_frame_received(t0, 0);
    m->on_cycle(cycle(1, t0, kMs));
  }
  // Sensor 1 has never delivered: "all" is still starting; "one" runs on sensor 0.
  EXPECT_EQ(all.on_tick(t0 + kMs, true), HoldReason::kStarting);
  EXPECT_EQ(one.on_tick(t0 + kMs, true), HoldReason::kNone);
  EXPECT_EQ(one.stalled_sensors(), 0b10U);
  EXPECT_EQ(one.live_sensors(), 1);
  EXPECT_EQ(all.required_sensors(), 2);
  EXPECT_EQ(one.required_sensors(), 1);
  for (DeadlineMonitor* m : {&all, &one}) m->on_frame_received(t0 + 10 * kMs, 1);
  EXPECT_EQ(all.on_tick(t0 + 20 * kMs, true), HoldReason::kNone);
  EXPECT_EQ(all.stalled_sensors(), 0U);
  EXPECT_EQ(all.live_sensors(), 2);
  // 100 ms after sensor 0's frame: sensor 0 (2 x 33.3 ms) has stalled, sensor 1 (2 x 66.7 ms
  // after 110 ms) has not.
  const std::int64_t t = t0 + 100 * kMs;
  EXPECT_EQ(all.on_tick(t, true), HoldReason::kSensorStall);
  EXPECT_EQ(all.stalled_sensors(), 0b01U);
  EXPECT_EQ(one.on_tick(t, true), HoldReason::kNone);
  EXPECT_EQ(one.stalled_sensors(), 0b01U);
  // 150 ms after sensor 1's frame (> 133.3 ms): both stalled, both hold.
  EXPECT_EQ(one.on_tick(t0 + 160 * kMs, true), HoldReason::kSensorStall);
  EXPECT_EQ(one.stalled_sensors(), 0b11U);
  EXPECT_EQ(one.live_sensors(), 0);
  EXPECT_EQ(one.stalls(), 1U);
  EXPECT_EQ(all.on_tick(t0 + 160 * kMs, true), HoldReason::kSensorStall);
  EXPECT_EQ(all.stalls(), 1U);  // one stall episode, not one per sensor
  // Out-of-range sensors are ignored.
  all.on_frame_received(t0 + 170 * kMs, 2);
  all.on_frame_received(t0 + 170 * kMs, -1);
  EXPECT_EQ(all.stalled_sensors(), 0b11U);
}

// sensor-error names the stall only when a sensor in error is among the stalled ones of the
// same tick.
TEST(DeadlineMonitor, SensorErrorOnlyForAStalledSensorInError) {
  DeadlineParams p;
  p.sensors = 2;
  DeadlineMonitor m(p);
  const std::int64_t t0 = 100 * kMs;
  m.on_frame_received(t0, 0);
  m.on_frame_received(t0, 1);
  m.on_cycle(cycle(1, t0, kMs));
  EXPECT_EQ(m.on_tick(t0 + kMs, true), HoldReason::kNone);
  m.on_frame_received(t0 + 100 * kMs, 1);  // sensor 1 goes on, sensor 0 stalls
  m.set_sensor_errors(0b10U);              // ... while sensor 1 (not stalled) reports errors
  EXPECT_EQ(m.on_tick(t0 + 110 * kMs, true), HoldReason::kSensorStall);
  m.set_sensor_errors(0b01U);  // the stalled sensor itself is in error
  EXPECT_EQ(m.on_tick(t0 + 120 * kMs, true), HoldReason::kSensorError);
  m.set_sensor_errors(0U);
  EXPECT_EQ(m.on_tick(t0 + 130 * kMs, true), HoldReason::kSensorStall);
}

TEST(DeadlineMonitor, RejectsASensorCountOutsideOneToFour) {
  DeadlineParams p;
  p.sensors = 0;
  EXPECT_THROW(DeadlineMonitor{p}, std::invalid_argument);
  p.sensors = 5;
  EXPECT_THROW(DeadlineMonitor{p}, std::invalid_argument);
  p.sensors = 2;
  p.min_sensors = 3;
  EXPECT_THROW(DeadlineMonitor{p}, std::invalid_argument);
}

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
