// RepeatLimiter with a fake clock: the first occurrence is logged, repeats within the interval
// are counted and summarised by the first occurrence after it, reset() starts over.
#include "proxguard/rt/repeat_limiter.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>

namespace proxguard {
namespace {

constexpr std::int64_t kS = 1'000'000'000;

TEST(RepeatLimiter, FirstLoggedRepeatsSummarisedOncePerInterval) {
  RepeatLimiter lim(5 * kS);
  std::int64_t t = 100 * kS;  // an arbitrary clock origin
  const auto first = lim.occurred(t);
  EXPECT_TRUE(first.log);
  EXPECT_EQ(first.count, 1U);
  EXPECT_EQ(repeat_suffix(first), "");
  // 57 more, 0.1 s apart: t + 0.1 .. t + 5.7 s. The one at t + 5.0 s is the first at least one
  // interval after the first line: it stands for the 50 since (0.1 .. 5.0 s, spanning 4.9 s).
  int logged = 0;
  RepeatLimiter::Decision last{};
  for (int i = 1; i <= 57; ++i) {
    const auto d = lim.occurred(t + i * kS / 10);
    if (d.log) {
      ++logged;
      last = d;
      EXPECT_EQ(i, 50);
    }
  }
  EXPECT_EQ(logged, 1);
  EXPECT_EQ(last.count, 50U);
  EXPECT_EQ(last.span_ns, 49 * kS / 10);
  EXPECT_EQ(repeat_suffix(last), " (repeated 50 times in 4.9 s)");
  EXPECT_EQ(lim.pending(), 7U);  // 5.1 .. 5.7 s
  const auto rest = lim.take_pending();
  EXPECT_TRUE(rest.log);
  EXPECT_EQ(rest.count, 7U);
  EXPECT_EQ(rest.span_ns, 6 * kS / 10);
  EXPECT_FALSE(lim.take_pending().log);  // nothing left
}

TEST(RepeatLimiter, ResetLogsTheNextOccurrenceAtOnce) {
  RepeatLimiter lim(10 * kS);
  EXPECT_TRUE(lim.occurred(0).log);
  EXPECT_FALSE(lim.occurred(kS).log);
  lim.reset();
  EXPECT_EQ(lim.pending(), 0U);
  const auto d = lim.occurred(2 * kS);
  EXPECT_TRUE(d.log);
  EXPECT_EQ(d.count, 1U);
}

// Property over seeded random arrival times: every occurrence is accounted for exactly once
// (in a logged line or still pending), and logged lines are at least one interval apart.
TEST(RepeatLimiter, EveryOccurrenceCountedOnceAndLinesSpaced) {
  std::mt19937_64 rng(7);
  for (int run = 0; run < 50; ++run) {
    const std::int64_t interval = static_cast<std::int64_t>(rng() % (3 * kS)) + 1;
    RepeatLimiter lim(interval);
    std::int64_t t = 0;
    std::uint64_t accounted = 0;
    std::int64_t last_line = -1;
    const int n = 1 + static_cast<int>(rng() % 2000);
    for (int i = 0; i < n; ++i) {
      t += static_cast<std::int64_t>(rng() % (kS / 5));
      const auto d = lim.occurred(t);
      if (!d.log) continue;
      accounted += d.count;
      if (last_line >= 0) {
        EXPECT_GE(t - last_line, interval);
      }
      EXPECT_LE(d.span_ns, t - (last_line < 0 ? t : last_line));
      last_line = t;
    }
    EXPECT_EQ(accounted + lim.pending(), static_cast<std::uint64_t>(n)) << "run " << run;
  }
}

}  // namespace
}  // namespace proxguard
