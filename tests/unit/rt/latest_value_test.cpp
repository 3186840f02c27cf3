// Tests of LatestValue (seqlock): versions, single-thread semantics, and snapshot consistency
// under a concurrent writer with several readers (run under TSan too).
#include "proxguard/rt/latest_value.hpp"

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

static_assert(noexcept(std::declval<LatestValue<Record>&>().write(std::declval<const Record&>())));
static_assert(noexcept(std::declval<const LatestValue<Record>&>().try_read(std::declval<Record&>())));

TEST(LatestValue, InitialValueHasVersionZero) {
  LatestValue<Record> lv(make_record(7));
  Record r;
  std::uint64_t version = 99;
  ASSERT_TRUE(lv.try_read(r, &version));
  EXPECT_EQ(version, 0U);
  EXPECT_EQ(r.k, 7U);
  EXPECT_TRUE(consistent(r));
  EXPECT_EQ(lv.version(), 0U);
}

TEST(LatestValue, ReadReturnsTheLastWrite) {
  LatestValue<Record> lv;
  for (std::uint64_t k = 1; k <= 5; ++k) lv.write(make_record(k * 10));
  Record r;
  std::uint64_t version = 0;
  ASSERT_TRUE(lv.read(r, &version));
  EXPECT_EQ(version, 5U);
  EXPECT_EQ(r.k, 50U);
  EXPECT_TRUE(consistent(r));
  EXPECT_EQ(lv.version(), 5U);
}

TEST(LatestValue, OddSizedPayloadRoundTrips) {
  struct Odd {
    std::array<char, 13> c{};
  };
  LatestValue<Odd> lv;
  Odd in;
  for (std::size_t i = 0; i < in.c.size(); ++i) in.c[i] = static_cast<char>('a' + i);
  lv.write(in);
  Odd out;
  ASSERT_TRUE(lv.try_read(out));
  EXPECT_EQ(out.c, in.c);
}

TEST(LatestValue, SnapshotsStayConsistentUnderAConcurrentWriter) {
#if PROXGUARD_TEST_TSAN
  constexpr std::uint64_t kWrites = 100'000;
#else
  constexpr std::uint64_t kWrites = 1'000'000;
#endif
  LatestValue<Record> lv(make_record(0));
  std::atomic<bool> done{false};
  constexpr int kReaders = 2;
  std::array<std::uint64_t, kReaders> torn{};
  std::array<std::uint64_t, kReaders> backwards{};
  std::array<std::uint64_t, kReaders> good{};
  std::array<std::uint64_t, kReaders> version_mismatch{};
  std::vector<std::thread> readers;
  for (int t = 0; t < kReaders; ++t) {
    readers.emplace_back([&, t] {
      const auto i = static_cast<std::size_t>(t);
      std::uint64_t last_k = 0;
      while (!done.load(std::memory_order_acquire)) {
        Record r;
        std::uint64_t version = 0;
        if (!lv.try_read(r, &version)) continue;
        ++good[i];
        if (!consistent(r)) ++torn[i];
        if (r.k < last_k) ++backwards[i];
        if (version != r.k) ++version_mismatch[i];  // the writer writes k as its k-th write
        last_k = r.k;
      }
    });
  }
  for (std::uint64_t k = 1; k <= kWrites; ++k) lv.write(make_record(k));
  done.store(true, std::memory_order_release);
  for (auto& th : readers) th.join();
  for (int t = 0; t < kReaders; ++t) {
    const auto i = static_cast<std::size_t>(t);
    EXPECT_EQ(torn[i], 0U) << "reader " << t;
    EXPECT_EQ(backwards[i], 0U) << "reader " << t;
    EXPECT_EQ(version_mismatch[i], 0U) << "reader " << t;
    EXPECT_GT(good[i], 0U) << "reader " << t;
  }
  Record last;
  ASSERT_TRUE(lv.read(last));
  EXPECT_EQ(last.k, kWrites);
}

}  // namespace
}  // namespace proxguard
