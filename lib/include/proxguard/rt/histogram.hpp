// Latency histogram with fixed log-linear buckets (no allocation after construction) and the
// percentiles the status client and Prometheus show. Single writer; readers copy it.
// Real-time safety: add() and the accessors are real-time safe; the buckets are a fixed array.
#pragma once

#include <array>
#include <cstdint>

namespace proxguard {

/// Buckets: 1 us wide up to 64 us, then 16 sub-buckets per power of two up to ~67 s, so the
/// relative resolution is <= 1/16 (6%). add() is real-time safe (no allocation, O(1)).
class LatencyHistogram {
 public:
  static constexpr int kLinear = 64;
  static constexpr int kSubBuckets = 16;
  static constexpr int kOctaves = 20;  // 64 us * 2^20 = 67 s
  static constexpr int kBuckets = kLinear + kOctaves * kSubBuckets;

  /// Record one latency in microseconds (negative values count as 0). Real-time safe.
  void add(std::int64_t us) noexcept {
    if (us < 0) us = 0;
    ++counts_[static_cast<std::size_t>(bucket_of(us))];
    ++count_;
    sum_us_ += us;
    if (us > max_us_) max_us_ = us;
  }

  /// Smallest bucket upper bound below which a fraction q (0..1) of the samples lie; 0 when empty.
  /// Real-time safe (O(kBuckets)).
  [[nodiscard]] std::int64_t percentile(double q) const noexcept {
    if (count_ == 0) return 0;
    const auto rank = static_cast<std::uint64_t>(q * static_cast<double>(count_ - 1)) + 1;
    std::uint64_t seen = 0;
    for (int b = 0; b < kBuckets; ++b) {
      seen += counts_[static_cast<std::size_t>(b)];
      if (seen >= rank) {
        const std::int64_t upper = upper_bound_us(b);
        return upper < max_us_ ? upper : max_us_;
      }
    }
    return max_us_;
  }

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::int64_t max_us() const noexcept { return max_us_; }
  [[nodiscard]] std::int64_t sum_us() const noexcept { return sum_us_; }
  [[nodiscard]] std::uint64_t bucket_count(int b) const noexcept {
    return counts_[static_cast<std::size_t>(b)];
  }

  /// Inclusive upper bound of bucket b in microseconds.
  static constexpr std::int64_t upper_bound_us(int b) noexcept {
    if (b < kLinear) return b;
    const int octave = (b - kLinear) / kSubBuckets;
    const int sub = (b - kLinear) % kSubBuckets;
    const std::int64_t base = std::int64_t{kLinear} << octave;
    return base + (base / kSubBuckets) * (sub + 1) - 1;
  }

  static constexpr int bucket_of(std::int64_t us) noexcept {
    if (us < kLinear) return static_cast<int>(us);
    int octave = 0;
    while (octave < kOctaves - 1 && us >= (std::int64_t{kLinear} << (octave + 1))) ++octave;
    const std::int64_t base = std::int64_t{kLinear} << octave;
    std::int64_t sub = (us - base) / (base / kSubBuckets);
    if (sub >= kSubBuckets) sub = kSubBuckets - 1;
    return kLinear + octave * kSubBuckets + static_cast<int>(sub);
  }

 private:
  std::array<std::uint64_t, kBuckets> counts_{};
  std::uint64_t count_ = 0;
  std::int64_t sum_us_ = 0;
  std::int64_t max_us_ = 0;
};

}  // namespace proxguard
