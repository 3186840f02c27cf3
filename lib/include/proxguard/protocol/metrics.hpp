// Prometheus metrics of proxguardd in the text exposition format (version 0.0.4), for the
// optional loopback HTTP endpoint (daemon/ops/metrics_server.hpp).
//
// Names (docs/operations.md, "Metrics"): proxguard_latency_seconds (histogram: host receipt
// of a depth frame -> command written to the PXI socket, buckets 100 us .. 100 ms),
// proxguard_hop_latency_seconds{hop=receipt_classified|classified_controlled|controlled_sent}
// (histogram per hop, same buckets), proxguard_deadline_misses_total,
// proxguard_deadline_misses_by_cause_total{cause=...} (every MissCause name but "none"),
// proxguard_frames_{received,processed,dropped}_total, proxguard_mode{mode=...} (one-hot gauge),
// proxguard_hold_reason{reason=...} (one-hot gauge over every HoldReason name), proxguard_holds_total,
// proxguard_cap_entries_total, proxguard_link_connected, proxguard_link_reconnects_total,
// proxguard_link_errors_total, proxguard_uptime_seconds, proxguard_obstacle_points,
// proxguard_obstacle_points_hidden,
// proxguard_obstacle_distance_meters, proxguard_cylinder_obstacle_distance_meters{cylinder,name},
// proxguard_kshp, proxguard_sensing_range_meters, proxguard_build_info{version,commit},
// process_start_time_seconds. Real-time safety: only LatencyHistogram::observe() and its accessors are
// real-time safe; construction and every formatting function allocate (the metrics thread calls them).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "proxguard/core/mode.hpp"
#include "proxguard/rt/deadline.hpp"

namespace proxguard::metrics {

/// Fixed-bucket latency histogram. Construction allocates (set-up); observe() does not.
class LatencyHistogram {
 public:
  /// Default buckets, seconds: 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 33, 50, 100 ms (+Inf implied):
  /// 1-2-5 steps over the range the pipeline runs in (p50 is a few hundred microseconds) plus
  /// the 33 ms frame budget (monitor.budget_ms) as a bound of its own.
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

/// Nearest obstacle point of one cylinder in the latest frame.
struct CylinderDistance {
  std::string name;  ///< the robot file's cylinder name (label `name`; label `cylinder` is the index)
  double min_distance_m = std::numeric_limits<double>::infinity();  ///< +Inf: none in range
  double closing_speed_m_s = 0.0;  ///< the obstacle's filtered closing speed (ssm.hpp), m/s
  /// Time to contact at that speed, s; +Inf when not closing.
  double time_to_contact_s = std::numeric_limits<double>::infinity();
  double protective_m = 0.0;  ///< S_p of the last command, m (0: no obstacle or ssm off)
  double coverage = 0.0;      ///< fraction of its sensing volume the last cycle's frames see, 0-1
};

/// One configured sensor (label `sensor` is its name).
struct SensorMetrics {
  std::string name;
  bool connected = false;
  bool stalled = false;
  bool fused = false;  ///< its summary entered the last control cycle
  double fps = 0.0;
  std::uint64_t received = 0, dropped = 0;
  double latency_s = -1.0;  ///< receipt -> classified of its newest frame (< 0: none yet, not exported)
  std::uint64_t obstacle_points = 0;
};

/// Everything exported; the daemon fills a copy from its monitor (counters are totals since start).
struct MetricsSnapshot {
  LatencyHistogram latency;
  std::array<LatencyHistogram, kHopCount> hop_latency{};  ///< index: Hop
  std::uint64_t deadline_misses = 0;
  std::array<std::uint64_t, kMissCauseCount> misses_by_cause{};  ///< index: MissCause
  std::uint64_t frames_received = 0, frames_processed = 0, frames_dropped = 0;
  ctl::Mode mode = ctl::Mode::kStarting;
  HoldReason hold_reason = HoldReason::kStarting;
  std::uint64_t holds = 0;        ///< times the pipeline entered hold after running
  std::uint64_t cap_entries = 0;  ///< times the controller entered cap mode
  bool link_connected = false;
  std::uint64_t link_reconnects = 0, link_errors = 0;
  double uptime_s = 0.0;
  std::uint64_t obstacle_points = 0;
  std::uint64_t hidden_points = 0;  ///< of obstacle_points, obstacles through their hidden segment only
  /// Smallest obstacle distance to any cylinder surface in the latest frame; +Inf: none in range.
  double min_obstacle_distance_m = std::numeric_limits<double>::infinity();
  std::vector<CylinderDistance> cylinders{};  ///< per cylinder, robot order
  std::vector<SensorMetrics> sensors{};       ///< per sensor, configuration order
  int sensors_live = 0;                       ///< sensors delivering frames
  double kshp = 0.0, sensing_range_m = 0.0;
  bool ssm_enabled = false;
  bool ssm_stopped = false;  ///< protective stop in effect
  double ssm_scale = 1.0;    ///< speed scale of the last command
  std::uint64_t ssm_stops = 0, ssm_scaled_cycles = 0, ssm_retreat_cycles = 0;
  std::string version = "unknown", commit = "unknown";  ///< proxguard_build_info labels
  double process_start_time_s = 0.0;                    ///< Unix time the process started, seconds
};

/// Every HoldReason from kNone upward, as far as hold_reason_name() knows a name: a reason
/// added to the enum (with its name) appears in the metrics without a change here. Not
/// real-time safe (returns a vector).
std::vector<HoldReason> all_hold_reasons();

/// A label value with Prometheus' escapes: backslash, double quote and line feed.
std::string escape_label_value(std::string_view v);

/// The exposition text (HELP/TYPE lines, one sample per line, '\n' at the end). Not real-time safe.
std::string format_prometheus(const MetricsSnapshot& m);

/// A sample value as Prometheus writes it: shortest round-trip decimal, "+Inf", "-Inf", "NaN".
std::string format_value(double v);

}  // namespace proxguard::metrics
