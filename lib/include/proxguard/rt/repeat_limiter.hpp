// Rate limit for a log message that repeats (a link that keeps failing, a port that keeps
// refusing): the first occurrence is logged at once, later ones at most once per interval as
// one line that says how many occurrences it stands for and over how long ("repeated 57 times
// in 6 s"). Pure: time comes in as an argument (CLOCK_MONOTONIC nanoseconds in the daemon, a
// fake clock in tests). One limiter per message kind, used by one thread.
// Real-time safety: every member function is real-time safe (no allocation, no locks, O(1)).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

namespace proxguard {

class RepeatLimiter {
 public:
  /// What to do with one occurrence (or with the pending ones, see take_pending()).
  struct Decision {
    bool log = false;          ///< true: write the line now
    std::uint64_t count = 0;   ///< occurrences the line stands for (1 = just this one)
    std::int64_t span_ns = 0;  ///< from the first to the last of them (0 when count == 1)
  };

  /// `interval_ns` > 0: at most one line per interval after the first. Real-time safe.
  explicit RepeatLimiter(std::int64_t interval_ns) noexcept : interval_ns_(interval_ns) {}

  /// The event happened at `now_ns` (non-decreasing). The first occurrence, and the first one at
  /// least `interval_ns` after the last logged line, are logged; the latter with the count of
  /// the occurrences since that line (itself included) and the time they span. Real-time safe.
  Decision occurred(std::int64_t now_ns) noexcept {
    if (!logged_once_) {
      logged_once_ = true;
      last_log_ns_ = now_ns;
      return {true, 1, 0};
    }
    if (pending_ == 0) first_pending_ns_ = now_ns;
    ++pending_;
    last_pending_ns_ = now_ns;
    if (now_ns - last_log_ns_ < interval_ns_) return {false, pending_, last_pending_ns_ - first_pending_ns_};
    return take_at(now_ns);
  }

  /// The occurrences not logged yet (log == false when there are none), and forget them: for a
  /// summary line when the condition ends ("connected after 57 failed attempts"). Real-time safe.
  Decision take_pending() noexcept {
    if (pending_ == 0) return {};
    return take_at(last_pending_ns_);
  }

  /// The condition is over: report pending occurrences with take_pending() first; the next
  /// occurrence is logged at once again. Real-time safe.
  void reset() noexcept {
    logged_once_ = false;
    pending_ = 0;
  }

  /// Occurrences counted but not logged yet. Real-time safe.
  [[nodiscard]] std::uint64_t pending() const noexcept { return pending_; }

 private:
  Decision take_at(std::int64_t now_ns) noexcept {
    const Decision d{true, pending_, last_pending_ns_ - first_pending_ns_};
    pending_ = 0;
    last_log_ns_ = now_ns;
    return d;
  }

  std::int64_t interval_ns_;
  bool logged_once_ = false;
  std::int64_t last_log_ns_ = 0;
  std::uint64_t pending_ = 0;
  std::int64_t first_pending_ns_ = 0;
  std::int64_t last_pending_ns_ = 0;
};

/// The suffix a logged line gets: "" for a single occurrence, else " (repeated N times in T s)"
/// with T to 0.1 s. Not real-time safe (returns a string).
inline std::string repeat_suffix(const RepeatLimiter::Decision& d) {
  if (d.count <= 1) return {};
  char buf[96];
  std::snprintf(buf, sizeof buf, " (repeated %llu times in %.1f s)", static_cast<unsigned long long>(d.count),
                static_cast<double>(d.span_ns) * 1e-9);
  return buf;
}

}  // namespace proxguard
