// Tests of LatestHistory (N seqlock slots written in turn): order and wrap-around in one
// thread, and under a concurrent writer with several readers (run under TSan too) every value
// read is one written value and the values of one call are distinct.
#include "proxguard/rt/latest_history.hpp"

#include <gtest/gtest.h>

#include "support/counter_record.hpp"
#include "support/sanitizer_detect.hpp"

#include <array>
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace proxguard {
namespace {

using Record = test::CounterRecord;
using test::consistent;
using test::make_record;

static_assert(noexcept(std::declval<LatestHistory<Record, 4>&>().push(std::declval<const Record&>())));
static_assert(
    noexcept(std::declval<const LatestHistory<Record, 4>&>().newest(std::declval<std::span<Record>>())));

TEST(LatestHistory, EmptyUntilTheFirstPush) {
  LatestHistory<Record, 4> h;
  std::array<Record, 4> out{};
  EXPECT_EQ(h.newest(out), 0U);
  EXPECT_EQ(h.count(), 0U);
}

TEST(LatestHistory, NewestFirstAndOnlyTheLastN) {
  LatestHistory<Record, 4> h;
  std::array<Record, 6> out{};
  for (std::uint64_t k = 1; k <= 2; ++k) h.push(make_record(k));
  ASSERT_EQ(h.newest(out), 2U);
  EXPECT_EQ(out[0].k, 2U);
  EXPECT_EQ(out[1].k, 1U);
  for (std::uint64_t k = 3; k <= 9; ++k) h.push(make_record(k));  // wraps twice
  ASSERT_EQ(h.newest(out), 4U);                                   // at most N
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(out[i].k, 9U - i) << i;
    EXPECT_TRUE(consistent(out[i]));
  }
  std::array<Record, 2> two{};
  ASSERT_EQ(h.newest(two), 2U);  // at most out.size()
  EXPECT_EQ(two[0].k, 9U);
  EXPECT_EQ(two[1].k, 8U);
  EXPECT_EQ(h.count(), 9U);
}

TEST(LatestHistory, ValuesStayConsistentUnderAConcurrentWriter) {
#if PROXGUARD_TEST_TSAN
  constexpr std::uint64_t kWrites = 100'000;
#else
  constexpr std::uint64_t kWrites = 1'000'000;
#endif
  constexpr std::size_t kN = 8;
  LatestHistory<Record, kN> h;
  std::atomic<bool> done{false};
  constexpr int kReaders = 2;
  std::array<std::uint64_t, kReaders> torn{}, duplicate{}, calls{}, values{};
  std::vector<std::thread> readers;
  for (int t = 0; t < kReaders; ++t) {
    readers.emplace_back([&, t] {
      const auto i = static_cast<std::size_t>(t);
      std::array<Record, kN> out{};
      while (!done.load(std::memory_order_acquire)) {
        const std::size_t n = h.newest(out);
        ++calls[i];
        values[i] += n;
        for (std::size_t a = 0; a < n; ++a) {
          if (!consistent(out[a])) ++torn[i];
          for (std::size_t b = a + 1; b < n; ++b) {
            if (out[a].k == out[b].k) ++duplicate[i];
          }
        }
      }
    });
  }
  for (std::uint64_t k = 1; k <= kWrites; ++k) h.push(make_record(k));
  done.store(true, std::memory_order_release);
  for (auto& th : readers) th.join();
  for (int t = 0; t < kReaders; ++t) {
    const auto i = static_cast<std::size_t>(t);
    EXPECT_EQ(torn[i], 0U) << "reader " << t;
    EXPECT_EQ(duplicate[i], 0U) << "reader " << t;
    EXPECT_GT(calls[i], 0U) << "reader " << t;
    EXPECT_GT(values[i], 0U) << "reader " << t;
  }
  std::array<Record, kN> out{};
  ASSERT_EQ(h.newest(out), kN);
  for (std::size_t a = 0; a < kN; ++a) EXPECT_EQ(out[a].k, kWrites - a);
}

}  // namespace
}  // namespace proxguard
