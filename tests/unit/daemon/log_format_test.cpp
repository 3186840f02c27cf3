// The daemon's message texts: names instead of enum numbers, "not sent" instead of a -1 us
// sentinel, and a truthful closest-obstacle sentence when no obstacle was ever seen.
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "ops/logging.hpp"
#include "proxguard/control/controller.hpp"

namespace proxguard::daemon {
namespace {

CycleRecord record_at(std::int64_t receipt_ns) {
  CycleRecord r;
  r.frame = 812;
  r.receipt_ns = receipt_ns;
  r.classified_ns = receipt_ns + 310'000;
  r.controlled_ns = receipt_ns + 322'000;
  r.sent_ns = receipt_ns + 401'500;
  r.mode = static_cast<std::uint8_t>(ControllerMode::kCap);
  return r;
}

TEST(LogFormat, CycleRecordNamesTheModeAndStages) {
  EXPECT_EQ(format_cycle_record(record_at(5'000'000'000)),
            "frame 812: classified +310 us, controlled +322 us, sent +401 us after receipt, mode cap");
}

TEST(LogFormat, UnsentCommandsSayNotSentNotMinusOne) {
  CycleRecord held = record_at(1'000'000);
  held.sent_ns = 0;
  held.expect_send = false;
  held.mode = static_cast<std::uint8_t>(ControllerMode::kHold);
  const std::string h = format_cycle_record(held);
  EXPECT_EQ(h, "frame 812: classified +310 us, controlled +322 us, not sent (held) after receipt, mode hold");
  EXPECT_EQ(h.find("-1"), std::string::npos);

  CycleRecord lost = record_at(1'000'000);
  lost.sent_ns = 0;
  lost.controlled_ns = 0;
  lost.mode = 7;  // not a ControllerMode
  EXPECT_EQ(
      format_cycle_record(lost),
      "frame 812: classified +310 us, not controlled, not sent (never written to the socket) after receipt, "
      "mode unknown");
}

TEST(LogFormat, AMissNamesItsCause) {
  CycleRecord dropped = record_at(1'000'000);
  dropped.sent_ns = 0;
  dropped.not_sent = MissCause::kNotSentStaleSession;
  dropped.miss = MissCause::kNotSentStaleSession;
  EXPECT_EQ(
      format_cycle_record(dropped),
      "frame 812: classified +310 us, controlled +322 us, not sent (stale-session) after receipt, mode cap, "
      "deadline miss: not-sent:stale-session");
  CycleRecord late = record_at(1'000'000);
  late.sent_ns = late.receipt_ns + 40'000'000;
  late.miss = MissCause::kLateSend;
  EXPECT_EQ(format_cycle_record(late),
            "frame 812: classified +310 us, controlled +322 us, sent +40000 us after receipt, mode cap, "
            "deadline miss: late:send");
}

TEST(LogFormat, SourceNames) {
  EXPECT_STREQ(source_name(SensorSource::kFreenect), "freenect");
  EXPECT_STREQ(source_name(SensorSource::kReplay), "replay");
  EXPECT_STREQ(source_name(SensorSource::kSim), "sim");
}

TEST(LogFormat, ClosestObstacleIsTruthful) {
  EXPECT_EQ(format_closest_obstacle(0.0834, false, 0.45),
            "closest obstacle 0.083 m from the cylinder surfaces");
  EXPECT_EQ(
      format_closest_obstacle(0.0002, true, 0.45),
      "closest obstacle 0.000 m from the cylinder surfaces (while held: the arm was not being moved away)");
  EXPECT_EQ(format_closest_obstacle(std::numeric_limits<double>::infinity(), true, 0.45),
            "no obstacle within the sensing range (0.45 m)");
}

}  // namespace
}  // namespace proxguard::daemon
