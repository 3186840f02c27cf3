// Prometheus metrics of proxguardd in the text exposition format (version 0.0.4), for the
// optional loopback HTTP endpoint or a node_exporter textfile (write_textfile).
//
// Names: proxguard_latency_seconds (histogram: host receipt of a depth frame -> command written
// to the PXI socket), proxguard_deadline_misses_total, proxguard_frames_{received,processed,
// dropped}_total, proxguard_mode{mode=...} (one-hot gauge), proxguard_link_connected,
// proxguard_link_reconnects_total, proxguard_link_errors_total, proxguard_uptime_seconds,
// proxguard_obstacle_points, proxguard_kshp, proxguard_sensing_range_meters.
// Real-time safety: only LatencyHistogram::observe() and its accessors are real-time safe;
// construction and every formatting function allocate (the metrics thread calls them).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "proxguard/core/mode.hpp"

namespace proxguard::metrics {

/// Fixed-bucket latency histogram. Construction allocates (set-up); observe() does not.
class LatencyHistogram {
 public:
  /// Default buckets, seconds: 1, 2, 5, 10, 15, 20, 25, 33, 50, 100 ms (+Inf implied); 33 ms is
  /// the frame budget (monitor.budget_ms).
  LatencyHistogram();
  /// `upper_bounds_s`: strictly increasing, finite, > 0 (+Inf is implied). Throws ConfigError.
  explicit LatencyHistogram(std::vector<double> upper_bounds_s);

  /// Count one latency. Real-time safe (no allocation; binary search over the bounds).
  /// Negative or NaN values count in the first bucket and add 0 to the sum.
  void observe(double seconds) noexcept;

  [[nodiscard]] const std::vector<double>& upper_bounds_s() const { return bounds_; }
  /// Non-cumulative counts, one per bound plus the +Inf bucket last.
  [[nodiscard]] const std::vector<std::uint64_t>& bucket_counts() const { return counts_; }
  [[nodiscard]] std::uint64_t count() const { return count_; }
  [[nodiscard]] double sum_s() const { return sum_s_; }

 private:
  std::vector<double> bounds_;
  std::vector<std::uint64_t> counts_;
  std::uint64_t count_ = 0;
  double sum_s_ = 0.0;
};

/// Everything exported; the daemon fills a copy from its monitor (counters are totals since start).
struct MetricsSnapshot {
  LatencyHistogram latency;
  std::uint64_t deadline_misses = 0;
  std::uint64_t frames_received = 0, frames_processed = 0, frames_dropped = 0;
  ctl::Mode mode = ctl::Mode::kStarting;
  bool link_connected = false;
  std::uint64_t link_reconnects = 0, link_errors = 0;
  double uptime_s = 0.0;
  std::uint64_t obstacle_points = 0;
  double kshp = 0.0, sensing_range_m = 0.0;
};

/// The exposition text (HELP/TYPE lines, one sample per line, '\n' at the end). Not real-time safe.
std::string format_prometheus(const MetricsSnapshot& m);

/// A sample value as Prometheus writes it: shortest round-trip decimal, "+Inf", "-Inf", "NaN".
std::string format_value(double v);

/// Write `text` to `file` atomically for node_exporter's textfile collector: a temporary file
/// in the same folder (`.<name>.tmp.<pid>`), fsync, rename. Throws InputError naming the file.
/// Not real-time safe.
void write_textfile(const std::filesystem::path& file, std::string_view text);

}  // namespace proxguard::metrics
