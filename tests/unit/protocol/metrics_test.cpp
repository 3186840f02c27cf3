// Prometheus exposition: exact lines of a hand-filled snapshot, cumulative buckets, value
// formatting, bucket validation and the atomic textfile writer.
#include "proxguard/protocol/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace pm = proxguard::metrics;

TEST(Metrics, HistogramCountsLessOrEqualBuckets) {
  pm::LatencyHistogram h({0.01, 0.02, 0.05});
  for (double v : {0.004, 0.01, 0.011, 0.02, 0.03, 0.2, -1.0}) h.observe(v);
  h.observe(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(h.bucket_counts(), (std::vector<std::uint64_t>{4, 2, 1, 1}));  // -1 and NaN count as 0
  EXPECT_EQ(h.count(), 8U);
  EXPECT_DOUBLE_EQ(h.sum_s(), 0.004 + 0.01 + 0.011 + 0.02 + 0.03 + 0.2);
  EXPECT_THROW(pm::LatencyHistogram({0.02, 0.01}), proxguard::ConfigError);
  EXPECT_THROW(pm::LatencyHistogram({0.0}), proxguard::ConfigError);
  EXPECT_THROW(pm::LatencyHistogram({std::numeric_limits<double>::infinity()}), proxguard::ConfigError);
  EXPECT_EQ(pm::LatencyHistogram().upper_bounds_s().size(), 10U);
}

TEST(Metrics, FormatsValuesLikePrometheus) {
  EXPECT_EQ(pm::format_value(0.005), "0.005");
  EXPECT_EQ(pm::format_value(33.0), "33");
  EXPECT_EQ(pm::format_value(1.2), "1.2");
  EXPECT_EQ(pm::format_value(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(pm::format_value(-std::numeric_limits<double>::infinity()), "-Inf");
  EXPECT_EQ(pm::format_value(std::nan("")), "NaN");
}

TEST(Metrics, ExpositionLinesAreExact) {
  pm::MetricsSnapshot m{pm::LatencyHistogram({0.005, 0.033})};
  m.latency.observe(0.004);
  m.latency.observe(0.010);
  m.latency.observe(0.050);
  m.deadline_misses = 1;
  m.frames_received = 300;
  m.frames_processed = 298;
  m.frames_dropped = 2;
  m.mode = proxguard::ctl::Mode::kCap;
  m.link_connected = true;
  m.link_reconnects = 3;
  m.link_errors = 4;
  m.uptime_s = 10.5;
  m.obstacle_points = 812;
  m.kshp = 1.2;
  m.sensing_range_m = 0.45;
  const std::string text = pm::format_prometheus(m);
  const std::string expected =
      "# HELP proxguard_latency_seconds Host receipt of a depth frame to the joint command written to the "
      "PXI "
      "socket.\n"
      "# TYPE proxguard_latency_seconds histogram\n"
      "proxguard_latency_seconds_bucket{le=\"0.005\"} 1\n"
      "proxguard_latency_seconds_bucket{le=\"0.033\"} 2\n"
      "proxguard_latency_seconds_bucket{le=\"+Inf\"} 3\n"
      "proxguard_latency_seconds_sum 0.064\n"
      "proxguard_latency_seconds_count 3\n"
      "# HELP proxguard_deadline_misses_total Frames whose latency exceeded monitor.budget_ms.\n"
      "# TYPE proxguard_deadline_misses_total counter\n"
      "proxguard_deadline_misses_total 1\n"
      "# HELP proxguard_frames_received_total Depth frames received from the sensor.\n"
      "# TYPE proxguard_frames_received_total counter\n"
      "proxguard_frames_received_total 300\n"
      "# HELP proxguard_frames_processed_total Depth frames that produced a joint command.\n"
      "# TYPE proxguard_frames_processed_total counter\n"
      "proxguard_frames_processed_total 298\n"
      "# HELP proxguard_frames_dropped_total Depth frames dropped before processing.\n"
      "# TYPE proxguard_frames_dropped_total counter\n"
      "proxguard_frames_dropped_total 2\n"
      "# HELP proxguard_mode Current mode (1 for the active one).\n"
      "# TYPE proxguard_mode gauge\n"
      "proxguard_mode{mode=\"starting\"} 0\n"
      "proxguard_mode{mode=\"normal\"} 0\n"
      "proxguard_mode{mode=\"cap\"} 1\n"
      "proxguard_mode{mode=\"hold\"} 0\n"
      "# HELP proxguard_link_connected 1 while the TCP link to the PXI is up.\n"
      "# TYPE proxguard_link_connected gauge\n"
      "proxguard_link_connected 1\n"
      "# HELP proxguard_link_reconnects_total Reconnections of the PXI link.\n"
      "# TYPE proxguard_link_reconnects_total counter\n"
      "proxguard_link_reconnects_total 3\n"
      "# HELP proxguard_link_errors_total Errors on the PXI link.\n"
      "# TYPE proxguard_link_errors_total counter\n"
      "proxguard_link_errors_total 4\n"
      "# HELP proxguard_uptime_seconds Seconds since the daemon started.\n"
      "# TYPE proxguard_uptime_seconds gauge\n"
      "proxguard_uptime_seconds 10.5\n"
      "# HELP proxguard_obstacle_points Obstacle points in the latest frame.\n"
      "# TYPE proxguard_obstacle_points gauge\n"
      "proxguard_obstacle_points 812\n"
      "# HELP proxguard_kshp Sensing height parameter Kshp in effect.\n"
      "# TYPE proxguard_kshp gauge\n"
      "proxguard_kshp 1.2\n"
      "# HELP proxguard_sensing_range_meters Sensing range SR in effect, metres.\n"
      "# TYPE proxguard_sensing_range_meters gauge\n"
      "proxguard_sensing_range_meters 0.45\n";
  EXPECT_EQ(text, expected);
}

TEST(Metrics, EveryDefaultBucketIsCumulativeAndEndsWithInf) {
  pm::MetricsSnapshot m;
  for (int i = 0; i < 200; ++i) m.latency.observe(0.001 * i);  // 0 .. 199 ms
  std::istringstream in(pm::format_prometheus(m));
  std::string line;
  std::uint64_t previous = 0;
  std::vector<std::string> les;
  while (std::getline(in, line)) {
    if (line.rfind("proxguard_latency_seconds_bucket", 0) != 0) continue;
    const auto q1 = line.find('"'), q2 = line.find('"', q1 + 1);
    les.push_back(line.substr(q1 + 1, q2 - q1 - 1));
    const std::uint64_t v = std::stoull(line.substr(line.rfind(' ') + 1));
    EXPECT_GE(v, previous) << line;
    previous = v;
  }
  EXPECT_EQ(les, (std::vector<std::string>{"0.001", "0.002", "0.005", "0.01", "0.015", "0.02", "0.025",
                                           "0.033", "0.05", "0.1", "+Inf"}));
  EXPECT_EQ(previous, 200U);
  // 0..33 ms inclusive: 34 samples at or below the 33 ms budget bucket (0.001 * 33 rounds to <= 0.033).
  EXPECT_NE(pm::format_prometheus(m).find("proxguard_latency_seconds_bucket{le=\"0.033\"} 34\n"),
            std::string::npos);
}

TEST(Metrics, TextfileIsReplacedAtomically) {
  proxguard::test::TempDir dir;
  const auto file = dir.path() / "proxguard.prom";
  pm::write_textfile(file, "a 1\n");
  pm::write_textfile(file, "b 2\n");
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), "b 2\n");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1);  // no temporary left behind
  try {
    pm::write_textfile(dir.path() / "missing" / "x.prom", "x");
    FAIL() << "no throw";
  } catch (const proxguard::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.prom: cannot create"), std::string::npos) << e.what();
  }
}
