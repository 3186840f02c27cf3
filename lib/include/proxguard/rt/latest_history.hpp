// LatestHistory<T, N>: the last N values one writer published, for readers that need more than
// the newest one (the classify thread interpolates the joint state to a depth frame's time).
// N LatestValue<T> slots written in turn plus a count of completed writes. ONE writer thread;
// any number of readers. Every value a reader gets is exactly one written value, never a mix
// of two writes; a slot the writer overwrote while it was read is skipped, or read with its
// newer value, so readers that need an order carry it in T (a timestamp).
// Real-time safety: every member is real-time safe (no allocation, no system call, no
// exception); push() and newest() are wait-free.
// Protocol and memory orders: docs/realtime-rings.md, "LatestHistory<T, N>".
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>

#include "proxguard/rt/latest_value.hpp"

namespace proxguard {

template <typename T, std::size_t N>
class LatestHistory {
  static_assert(N >= 2, "LatestHistory<T, N> needs N >= 2");

 public:
  LatestHistory() noexcept = default;
  LatestHistory(const LatestHistory&) = delete;
  LatestHistory& operator=(const LatestHistory&) = delete;

  /// Writer only. Publishes `value` into the oldest slot. Wait-free, real-time safe.
  void push(const T& value) noexcept {
    // relaxed: count_ is written only by this thread.
    const std::uint64_t c = count_.load(std::memory_order_relaxed);
    slots_[c % N].write(value);
    // release: a reader that sees c + 1 also sees the slot's write (its own seqlock orders
    // the payload; this orders "which slot is newest").
    count_.store(c + 1, std::memory_order_release);
  }

  /// Any thread. Copies up to out.size() (at most N) of the newest values into `out`, newest
  /// first (as of the count read at the start), and returns how many it copied. A slot being
  /// overwritten during the call is skipped. Wait-free, real-time safe.
  std::size_t newest(std::span<T> out) const noexcept {
    // acquire: pairs with push()'s release store of count_.
    const std::uint64_t c = count_.load(std::memory_order_acquire);
    const std::uint64_t available = std::min<std::uint64_t>(c, N);
    std::size_t n = 0;
    for (std::uint64_t i = 0; i < available && n < out.size(); ++i) {
      if (slots_[(c - 1 - i) % N].try_read(out[n])) ++n;
    }
    return n;
  }

  /// Number of completed pushes (any thread).
  [[nodiscard]] std::uint64_t count() const noexcept { return count_.load(std::memory_order_acquire); }

 private:
  std::array<LatestValue<T>, N> slots_;  // each starts at T{}, "never written"
  alignas(64) std::atomic<std::uint64_t> count_{0};
};

}  // namespace proxguard
