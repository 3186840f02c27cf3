// Tests of SpscRing: capacity rules, FIFO order with wrap-around, element lifetimes, noexcept
// propagation, a two-thread checksum run and the frame-pool index pattern (run under TSan too).
#include "proxguard/rt/spsc_ring.hpp"

#include <gtest/gtest.h>

#include "support/sanitizer_detect.hpp"

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace proxguard {
namespace {

// Counts live objects and total constructions/destructions.
struct Counted {
  static inline int constructed = 0;
  static inline int destroyed = 0;
  int value = 0;
  Counted() noexcept { ++constructed; }
  explicit Counted(int v) noexcept : value(v) { ++constructed; }
  Counted(const Counted& o) noexcept : value(o.value) { ++constructed; }
  Counted(Counted&& o) noexcept : value(o.value) { ++constructed; }
  Counted& operator=(const Counted&) noexcept = default;
  Counted& operator=(Counted&&) noexcept = default;
  ~Counted() { ++destroyed; }
  static void reset() { constructed = destroyed = 0; }
  static int live() { return constructed - destroyed; }
};

struct ThrowingCopy {
  ThrowingCopy() = default;
  ThrowingCopy(const ThrowingCopy&) noexcept(false) {}
  ThrowingCopy& operator=(const ThrowingCopy&) noexcept(false) { return *this; }
  ThrowingCopy(ThrowingCopy&&) noexcept(false) {}
  ThrowingCopy& operator=(ThrowingCopy&&) noexcept(false) { return *this; }
};

// Compile-time: noexcept follows T; copying is deleted.
static_assert(noexcept(std::declval<SpscRing<int>&>().try_push(std::declval<const int&>())));
static_assert(noexcept(std::declval<SpscRing<int>&>().try_pop(std::declval<int&>())));
static_assert(noexcept(std::declval<SpscRing<Counted>&>().try_push(std::declval<const Counted&>())));
static_assert(
    !noexcept(std::declval<SpscRing<ThrowingCopy>&>().try_push(std::declval<const ThrowingCopy&>())));
static_assert(!noexcept(std::declval<SpscRing<ThrowingCopy>&>().try_pop(std::declval<ThrowingCopy&>())));
static_assert(!noexcept(std::declval<SpscRing<std::string>&>().try_push(std::declval<const std::string&>())));
static_assert(noexcept(std::declval<SpscRing<std::string>&>().try_pop(std::declval<std::string&>())));
static_assert(!std::is_copy_constructible_v<SpscRing<int>>);
static_assert(!std::is_copy_assignable_v<SpscRing<int>>);

TEST(SpscRing, CapacityMustBeAPowerOfTwo) {
  for (std::size_t bad :
       {std::size_t{0}, std::size_t{3}, std::size_t{6}, std::size_t{1000}, (std::size_t{1} << 31) + 2}) {
    EXPECT_THROW(SpscRing<int>{bad}, std::invalid_argument) << bad;
  }
  try {
    SpscRing<int> r(12);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("12"), std::string::npos) << e.what();
  }
  for (std::size_t good : {std::size_t{1}, std::size_t{2}, std::size_t{64}, std::size_t{1024}}) {
    SpscRing<int> r(good);
    EXPECT_EQ(r.capacity(), good);
  }
}

TEST(SpscRing, FillsEverySlotThenRejects) {
  SpscRing<int> r(4);
  int out = -1;
  EXPECT_FALSE(r.try_pop(out));
  EXPECT_EQ(out, -1);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(r.try_push(i));
  EXPECT_FALSE(r.try_push(99));
  EXPECT_EQ(r.size_approx(), 4U);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(r.try_pop(out));
    EXPECT_EQ(out, i);
  }
  EXPECT_FALSE(r.try_pop(out));
  EXPECT_TRUE(r.empty_approx());
}

TEST(SpscRing, FifoOrderAcrossManyWrapArounds) {
  SpscRing<std::uint64_t> r(8);
  std::uint64_t next_in = 0;
  std::uint64_t next_out = 0;
  // Uneven push/pop batches so the counters wrap the 8 slots at every phase.
  for (int round = 0; round < 1000; ++round) {
    const int pushes = 1 + round % 7;
    for (int i = 0; i < pushes; ++i) {
      if (r.try_push(next_in)) ++next_in;
    }
    const int pops = 1 + (round * 5) % 6;
    for (int i = 0; i < pops; ++i) {
      std::uint64_t v = 0;
      if (!r.try_pop(v)) break;
      ASSERT_EQ(v, next_out);
      ++next_out;
    }
    ASSERT_LE(next_in - next_out, 8U);
  }
  EXPECT_GT(next_out, 1000U);
}

TEST(SpscRing, ConstructsAndDestroysEachElementExactlyOnce) {
  Counted::reset();
  {
    SpscRing<Counted> r(8);
    EXPECT_EQ(Counted::live(), 0) << "the constructor must not construct elements";
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(r.try_push(Counted(i)));
    EXPECT_EQ(Counted::live(), 5);
    Counted out;
    ASSERT_TRUE(r.try_pop(out));
    EXPECT_EQ(out.value, 0);
    EXPECT_EQ(Counted::live(), 5);  // 4 queued + out
    ASSERT_TRUE(r.try_emplace(42));
    EXPECT_EQ(Counted::live(), 6);
    // Destroying the ring destroys the 5 queued elements.
  }
  EXPECT_EQ(Counted::live(), 0);
  EXPECT_EQ(Counted::constructed, Counted::destroyed);
}

TEST(SpscRing, FailedPushConstructsNothing) {
  Counted::reset();
  SpscRing<Counted> r(1);
  ASSERT_TRUE(r.try_emplace(1));
  const int before = Counted::constructed;
  EXPECT_FALSE(r.try_emplace(2));
  EXPECT_EQ(Counted::constructed, before);
}

TEST(SpscRing, TwoThreadsTransferMillionsInOrder) {
#if PROXGUARD_TEST_TSAN
  constexpr std::uint64_t kItems = 1'000'000;
#else
  constexpr std::uint64_t kItems = 4'000'000;
#endif
  SpscRing<std::uint64_t> r(1024);
  std::uint64_t producer_sum = 0;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kItems; ++i) {
      const std::uint64_t v = i * 0x9E3779B97F4A7C15ULL;
      producer_sum += v;
      while (!r.try_push(v)) std::this_thread::yield();
    }
  });
  std::uint64_t consumer_sum = 0;
  std::uint64_t received = 0;
  bool in_order = true;
  while (received < kItems) {
    std::uint64_t v = 0;
    if (!r.try_pop(v)) {
      std::this_thread::yield();
      continue;
    }
    in_order = in_order && v == received * 0x9E3779B97F4A7C15ULL;
    consumer_sum += v;
    ++received;
  }
  producer.join();
  EXPECT_TRUE(in_order);
  EXPECT_EQ(consumer_sum, producer_sum);
  std::uint64_t extra = 0;
  EXPECT_FALSE(r.try_pop(extra));
}

// The frame-pool pattern: frames stay in a preallocated pool; only indices travel, through a
// "ready" ring (producer -> consumer) and a "free" ring (consumer -> producer).
TEST(SpscRing, FramePoolIndicesPublishFrameContents) {
  constexpr std::uint32_t kPool = 8;
  constexpr int kFrames = 20000;
  constexpr std::size_t kPixels = 256;
  struct Frame {
    std::uint64_t sequence = 0;
    std::array<std::uint16_t, kPixels> depth{};
  };
  std::vector<Frame> pool(kPool);  // preallocated once
  SpscRing<std::uint32_t> ready(kPool);
  SpscRing<std::uint32_t> free_ring(kPool);
  for (std::uint32_t i = 0; i < kPool; ++i) ASSERT_TRUE(free_ring.try_push(i));

  std::thread producer([&] {
    for (int f = 0; f < kFrames; ++f) {
      std::uint32_t idx = 0;
      while (!free_ring.try_pop(idx)) std::this_thread::yield();
      Frame& frame = pool[idx];  // plain (non-atomic) writes, published by the ready push
      frame.sequence = static_cast<std::uint64_t>(f);
      for (std::size_t p = 0; p < kPixels; ++p) frame.depth[p] = static_cast<std::uint16_t>(f + p);
      while (!ready.try_push(idx)) std::this_thread::yield();
    }
  });
  int bad = 0;
  for (int f = 0; f < kFrames; ++f) {
    std::uint32_t idx = 0;
    while (!ready.try_pop(idx)) std::this_thread::yield();
    const Frame& frame = pool[idx];
    if (frame.sequence != static_cast<std::uint64_t>(f)) ++bad;
    for (std::size_t p = 0; p < kPixels; ++p) {
      if (frame.depth[p] != static_cast<std::uint16_t>(f + p)) ++bad;
    }
    while (!free_ring.try_push(idx)) std::this_thread::yield();
  }
  producer.join();
  EXPECT_EQ(bad, 0);
}

}  // namespace
}  // namespace proxguard
