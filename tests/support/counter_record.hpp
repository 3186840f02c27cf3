// A joint-state-sized record whose fields are all derived from one counter, so that a torn
// read (fields from two writes) is detectable: the concurrency tests of LatestValue and
// LatestHistory write make_record(k) and check consistent() on every value they read.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace proxguard::test {

struct CounterRecord {
  std::uint64_t k = 0;
  std::array<double, 8> position{};
  std::array<double, 8> velocity{};
  std::uint32_t flags = 0;
  std::int32_t count = 0;
};

inline CounterRecord make_record(std::uint64_t k) {
  CounterRecord r;
  r.k = k;
  for (int i = 0; i < 8; ++i) {
    r.position[static_cast<std::size_t>(i)] = static_cast<double>(k) + 0.125 * i;
    r.velocity[static_cast<std::size_t>(i)] = -static_cast<double>(k) - 0.5 * i;
  }
  r.flags = static_cast<std::uint32_t>(k * 2654435761U);
  r.count = static_cast<std::int32_t>(k % 1000);
  return r;
}

/// True when every field is the one make_record(r.k) gives.
inline bool consistent(const CounterRecord& r) {
  const CounterRecord expect = make_record(r.k);
  return r.position == expect.position && r.velocity == expect.velocity && r.flags == expect.flags &&
         r.count == expect.count;
}

}  // namespace proxguard::test
