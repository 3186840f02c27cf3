// Prometheus exposition: exact lines of a hand-filled snapshot, cumulative buckets, value
// formatting, bucket validation, label escaping, every hold reason, and `promtool check metrics`
// on the text (skipped when Debian's prometheus package is not installed).
#include "proxguard/protocol/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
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
  EXPECT_EQ(pm::LatencyHistogram().upper_bounds_s().size(), 11U);
}

TEST(Metrics, FormatsValuesLikePrometheus) {
  EXPECT_EQ(pm::format_value(0.005), "0.005");
  EXPECT_EQ(pm::format_value(33.0), "33");
  EXPECT_EQ(pm::format_value(1.2), "1.2");
  EXPECT_EQ(pm::format_value(0.0001), "0.0001");
  EXPECT_EQ(pm::format_value(1766180000.5), "1766180000.5");
  EXPECT_EQ(pm::format_value(1e-7), "1e-07");
  EXPECT_EQ(pm::format_value(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(pm::format_value(-std::numeric_limits<double>::infinity()), "-Inf");
  EXPECT_EQ(pm::format_value(std::nan("")), "NaN");
}

TEST(Metrics, ExpositionLinesAreExact) {
  pm::MetricsSnapshot m{pm::LatencyHistogram({0.005, 0.033})};
  m.latency.observe(0.004);
  m.latency.observe(0.010);
  m.latency.observe(0.050);
  for (auto& h : m.hop_latency) h = pm::LatencyHistogram({0.001});
  m.hop_latency[static_cast<std::size_t>(proxguard::Hop::kSend)].observe(0.0004);
  m.hop_latency[static_cast<std::size_t>(proxguard::Hop::kSend)].observe(0.040);
  m.deadline_misses = 1;
  m.misses_by_cause[static_cast<std::size_t>(proxguard::MissCause::kLateSend)] = 1;
  m.frames_received = 300;
  m.frames_processed = 298;
  m.frames_dropped = 2;
  m.mode = proxguard::ctl::Mode::kCap;
  m.link_connected = true;
  m.link_reconnects = 3;
  m.link_errors = 4;
  m.uptime_s = 10.5;
  m.obstacle_points = 812;
  m.hidden_points = 40;
  m.kshp = 1.2;
  m.sensing_range_m = 0.45;
  m.hold_reason = proxguard::HoldReason::kLinkDown;
  m.holds = 2;
  m.cap_entries = 5;
  m.min_obstacle_distance_m = 0.125;
  m.cylinders = {{"upper arm", 0.125, 0.8, 0.15625, 0.31, 0.75},
                 {"fore\"arm", std::numeric_limits<double>::infinity()}};
  m.sensors = {{"front", true, false, true, 29.5, 300, 2, 0.0015, 812},
               {"side", false, true, false, 0.0, 12, 0, -1.0, 0}};
  m.sensors_live = 1;
  m.ssm_enabled = true;
  m.ssm_scale = 0.5;
  m.ssm_stops = 2;
  m.ssm_scaled_cycles = 17;
  m.ssm_retreat_cycles = 5;
  m.version = "0.1.0";
  m.commit = "abc123-dirty";
  m.process_start_time_s = 1766180000.5;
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
      "# HELP proxguard_hop_latency_seconds One hop of a cycle: receipt -> classified, classified -> "
      "controlled, controlled -> written.\n"
      "# TYPE proxguard_hop_latency_seconds histogram\n"
      "proxguard_hop_latency_seconds_bucket{hop=\"receipt_classified\",le=\"0.001\"} 0\n"
      "proxguard_hop_latency_seconds_bucket{hop=\"receipt_classified\",le=\"+Inf\"} 0\n"
      "proxguard_hop_latency_seconds_sum{hop=\"receipt_classified\"} 0\n"
      "proxguard_hop_latency_seconds_count{hop=\"receipt_classified\"} 0\n"
      "proxguard_hop_latency_seconds_bucket{hop=\"classified_controlled\",le=\"0.001\"} 0\n"
      "proxguard_hop_latency_seconds_bucket{hop=\"classified_controlled\",le=\"+Inf\"} 0\n"
      "proxguard_hop_latency_seconds_sum{hop=\"classified_controlled\"} 0\n"
      "proxguard_hop_latency_seconds_count{hop=\"classified_controlled\"} 0\n"
      "proxguard_hop_latency_seconds_bucket{hop=\"controlled_sent\",le=\"0.001\"} 1\n"
      "proxguard_hop_latency_seconds_bucket{hop=\"controlled_sent\",le=\"+Inf\"} 2\n"
      "proxguard_hop_latency_seconds_sum{hop=\"controlled_sent\"} 0.0404\n"
      "proxguard_hop_latency_seconds_count{hop=\"controlled_sent\"} 2\n"
      "# HELP proxguard_deadline_misses_total Commands not written within monitor.budget_ms of the frame's "
      "receipt (late or never written).\n"
      "# TYPE proxguard_deadline_misses_total counter\n"
      "proxguard_deadline_misses_total 1\n"
      "# HELP proxguard_deadline_misses_by_cause_total Deadline misses by cause: not-sent:<why the link "
      "dropped it> or late:<the longest hop>.\n"
      "# TYPE proxguard_deadline_misses_by_cause_total counter\n"
      "proxguard_deadline_misses_by_cause_total{cause=\"not-sent:ring-full\"} 0\n"
      "proxguard_deadline_misses_by_cause_total{cause=\"not-sent:disconnected\"} 0\n"
      "proxguard_deadline_misses_by_cause_total{cause=\"not-sent:stale-session\"} 0\n"
      "proxguard_deadline_misses_by_cause_total{cause=\"not-sent:too-old\"} 0\n"
      "proxguard_deadline_misses_by_cause_total{cause=\"not-sent:invalid\"} 0\n"
      "proxguard_deadline_misses_by_cause_total{cause=\"not-sent:no-outcome\"} 0\n"
      "proxguard_deadline_misses_by_cause_total{cause=\"late:classify\"} 0\n"
      "proxguard_deadline_misses_by_cause_total{cause=\"late:control\"} 0\n"
      "proxguard_deadline_misses_by_cause_total{cause=\"late:send\"} 1\n"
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
      "# HELP proxguard_hold_reason Why the controller is held (1 for the current reason; none = running).\n"
      "# TYPE proxguard_hold_reason gauge\n"
      "proxguard_hold_reason{reason=\"none\"} 0\n"
      "proxguard_hold_reason{reason=\"starting\"} 0\n"
      "proxguard_hold_reason{reason=\"sensor-stall\"} 0\n"
      "proxguard_hold_reason{reason=\"deadline-misses\"} 0\n"
      "proxguard_hold_reason{reason=\"link-down\"} 1\n"
      "proxguard_hold_reason{reason=\"operator\"} 0\n"
      "proxguard_hold_reason{reason=\"tracking\"} 0\n"
      "proxguard_hold_reason{reason=\"state-implausible\"} 0\n"
      "proxguard_hold_reason{reason=\"state-stale\"} 0\n"
      "proxguard_hold_reason{reason=\"state-joint-count\"} 0\n"
      "proxguard_hold_reason{reason=\"link-flood\"} 0\n"
      "proxguard_hold_reason{reason=\"link-stale-session\"} 0\n"
      "proxguard_hold_reason{reason=\"sensor-error\"} 0\n"
      "proxguard_hold_reason{reason=\"ssm\"} 0\n"
      "# HELP proxguard_holds_total Times the pipeline entered hold after running.\n"
      "# TYPE proxguard_holds_total counter\n"
      "proxguard_holds_total 2\n"
      "# HELP proxguard_cap_entries_total Times the controller entered cap mode (collision avoidance).\n"
      "# TYPE proxguard_cap_entries_total counter\n"
      "proxguard_cap_entries_total 5\n"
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
      "# HELP proxguard_obstacle_points_hidden Of the latest frame's obstacle points, those that push only "
      "through the space hidden behind them (perception.occlusion: conservative).\n"
      "# TYPE proxguard_obstacle_points_hidden gauge\n"
      "proxguard_obstacle_points_hidden 40\n"
      "# HELP proxguard_obstacle_distance_meters Smallest obstacle distance to a cylinder surface in the "
      "latest "
      "frame, metres (+Inf: none within the sensing range).\n"
      "# TYPE proxguard_obstacle_distance_meters gauge\n"
      "proxguard_obstacle_distance_meters 0.125\n"
      "# HELP proxguard_cylinder_obstacle_distance_meters Smallest obstacle distance to this cylinder's "
      "surface "
      "in the latest frame, metres (+Inf: none).\n"
      "# TYPE proxguard_cylinder_obstacle_distance_meters gauge\n"
      "proxguard_cylinder_obstacle_distance_meters{cylinder=\"0\",name=\"upper arm\"} 0.125\n"
      "proxguard_cylinder_obstacle_distance_meters{cylinder=\"1\",name=\"fore\\\"arm\"} +Inf\n"
      "# HELP proxguard_cylinder_closing_speed_meters_per_second Filtered closing speed of this cylinder's "
      "closest obstacle, m/s (> 0 approaching).\n"
      "# TYPE proxguard_cylinder_closing_speed_meters_per_second gauge\n"
      "proxguard_cylinder_closing_speed_meters_per_second{cylinder=\"0\",name=\"upper arm\"} 0.8\n"
      "proxguard_cylinder_closing_speed_meters_per_second{cylinder=\"1\",name=\"fore\\\"arm\"} 0\n"
      "# HELP proxguard_cylinder_time_to_contact_seconds Time to contact of this cylinder's closest obstacle "
      "at its closing speed, s (+Inf: not closing).\n"
      "# TYPE proxguard_cylinder_time_to_contact_seconds gauge\n"
      "proxguard_cylinder_time_to_contact_seconds{cylinder=\"0\",name=\"upper arm\"} 0.15625\n"
      "proxguard_cylinder_time_to_contact_seconds{cylinder=\"1\",name=\"fore\\\"arm\"} +Inf\n"
      "# HELP proxguard_cylinder_protective_distance_meters Protective separation distance S_p (ISO/TS "
      "15066) of this cylinder for the last command, m.\n"
      "# TYPE proxguard_cylinder_protective_distance_meters gauge\n"
      "proxguard_cylinder_protective_distance_meters{cylinder=\"0\",name=\"upper arm\"} 0.31\n"
      "proxguard_cylinder_protective_distance_meters{cylinder=\"1\",name=\"fore\\\"arm\"} 0\n"
      "# HELP proxguard_cylinder_coverage_ratio Fraction of this cylinder's sensing volume that the last "
      "cycle's sensor frames see, 0-1.\n"
      "# TYPE proxguard_cylinder_coverage_ratio gauge\n"
      "proxguard_cylinder_coverage_ratio{cylinder=\"0\",name=\"upper arm\"} 0.75\n"
      "proxguard_cylinder_coverage_ratio{cylinder=\"1\",name=\"fore\\\"arm\"} 0\n"
      "# HELP proxguard_sensors_live Sensors delivering frames (not stalled).\n"
      "# TYPE proxguard_sensors_live gauge\n"
      "proxguard_sensors_live 1\n"
      "# HELP proxguard_sensor_connected 1 while the sensor's source is connected.\n"
      "# TYPE proxguard_sensor_connected gauge\n"
      "proxguard_sensor_connected{sensor=\"front\"} 1\n"
      "proxguard_sensor_connected{sensor=\"side\"} 0\n"
      "# HELP proxguard_sensor_stalled 1 while the sensor delivers no frames (monitor.stall_frames).\n"
      "# TYPE proxguard_sensor_stalled gauge\n"
      "proxguard_sensor_stalled{sensor=\"front\"} 0\n"
      "proxguard_sensor_stalled{sensor=\"side\"} 1\n"
      "# HELP proxguard_sensor_fused 1 when the sensor's summary entered the last control cycle.\n"
      "# TYPE proxguard_sensor_fused gauge\n"
      "proxguard_sensor_fused{sensor=\"front\"} 1\n"
      "proxguard_sensor_fused{sensor=\"side\"} 0\n"
      "# HELP proxguard_sensor_frames_per_second The sensor's measured frame rate, Hz.\n"
      "# TYPE proxguard_sensor_frames_per_second gauge\n"
      "proxguard_sensor_frames_per_second{sensor=\"front\"} 29.5\n"
      "proxguard_sensor_frames_per_second{sensor=\"side\"} 0\n"
      "# HELP proxguard_sensor_frames_received_total Depth frames received from the sensor.\n"
      "# TYPE proxguard_sensor_frames_received_total counter\n"
      "proxguard_sensor_frames_received_total{sensor=\"front\"} 300\n"
      "proxguard_sensor_frames_received_total{sensor=\"side\"} 12\n"
      "# HELP proxguard_sensor_frames_dropped_total The sensor's frames dropped (no free pool frame, "
      "classify "
      "ring full).\n"
      "# TYPE proxguard_sensor_frames_dropped_total counter\n"
      "proxguard_sensor_frames_dropped_total{sensor=\"front\"} 2\n"
      "proxguard_sensor_frames_dropped_total{sensor=\"side\"} 0\n"
      "# HELP proxguard_sensor_classify_latency_seconds Receipt -> classified of the sensor's newest frame, "
      "seconds.\n"
      "# TYPE proxguard_sensor_classify_latency_seconds gauge\n"
      "proxguard_sensor_classify_latency_seconds{sensor=\"front\"} 0.0015\n"
      "# HELP proxguard_sensor_obstacle_points Obstacle points in the sensor's newest frame.\n"
      "# TYPE proxguard_sensor_obstacle_points gauge\n"
      "proxguard_sensor_obstacle_points{sensor=\"front\"} 812\n"
      "proxguard_sensor_obstacle_points{sensor=\"side\"} 0\n"
      "# HELP proxguard_ssm_enabled 1 when the speed-and-separation supervisor is on.\n"
      "# TYPE proxguard_ssm_enabled gauge\n"
      "proxguard_ssm_enabled 1\n"
      "# HELP proxguard_ssm_protective_stop 1 while the supervisor's protective stop is latched.\n"
      "# TYPE proxguard_ssm_protective_stop gauge\n"
      "proxguard_ssm_protective_stop 0\n"
      "# HELP proxguard_ssm_speed_scale Speed scale the supervisor applied to the last command (1: none).\n"
      "# TYPE proxguard_ssm_speed_scale gauge\n"
      "proxguard_ssm_speed_scale 0.5\n"
      "# HELP proxguard_ssm_protective_stops_total Protective stops of the supervisor.\n"
      "# TYPE proxguard_ssm_protective_stops_total counter\n"
      "proxguard_ssm_protective_stops_total 2\n"
      "# HELP proxguard_ssm_scaled_commands_total Commands the supervisor slowed.\n"
      "# TYPE proxguard_ssm_scaled_commands_total counter\n"
      "proxguard_ssm_scaled_commands_total 17\n"
      "# HELP proxguard_ssm_retreat_commands_total Commands a latched protective stop let go because they "
      "retreat from the obstacle.\n"
      "# TYPE proxguard_ssm_retreat_commands_total counter\n"
      "proxguard_ssm_retreat_commands_total 5\n"
      "# HELP proxguard_kshp Sensing height parameter Kshp in effect.\n"
      "# TYPE proxguard_kshp gauge\n"
      "proxguard_kshp 1.2\n"
      "# HELP proxguard_sensing_range_meters Sensing range SR in effect, metres.\n"
      "# TYPE proxguard_sensing_range_meters gauge\n"
      "proxguard_sensing_range_meters 0.45\n"
      "# HELP proxguard_build_info Version and source commit of the running proxguardd (always 1).\n"
      "# TYPE proxguard_build_info gauge\n"
      "proxguard_build_info{version=\"0.1.0\",commit=\"abc123-dirty\"} 1\n"
      "# HELP process_start_time_seconds Start time of the process since unix epoch in seconds.\n"
      "# TYPE process_start_time_seconds gauge\n"
      "process_start_time_seconds 1766180000.5\n";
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
  EXPECT_EQ(les, (std::vector<std::string>{"0.0001", "0.0002", "0.0005", "0.001", "0.002", "0.005", "0.01",
                                           "0.02", "0.033", "0.05", "0.1", "+Inf"}));
  EXPECT_EQ(previous, 200U);
  // 0..33 ms inclusive: 34 samples at or below the 33 ms budget bucket (0.001 * 33 rounds to <= 0.033).
  EXPECT_NE(pm::format_prometheus(m).find("proxguard_latency_seconds_bucket{le=\"0.033\"} 34\n"),
            std::string::npos);
}

// The pipeline's latencies are a few hundred microseconds: the default buckets must resolve
// them (every sample in one bucket tells an operator nothing).
TEST(Metrics, SubMillisecondLatenciesSpreadOverBuckets) {
  pm::LatencyHistogram h;
  for (double v : {0.00008, 0.00015, 0.0003, 0.0004, 0.0007, 0.0015}) h.observe(v);
  // le: 0.1 ms | 0.2 ms | 0.5 ms (two samples) | 1 ms | 2 ms | others empty
  const std::vector<std::uint64_t> expected = {1, 1, 2, 1, 1, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(h.bucket_counts(), expected);
}

// Every name of the HoldReason enum appears once; the current one is 1, the others 0.
TEST(Metrics, HoldReasonGaugeCoversEveryReason) {
  const auto reasons = pm::all_hold_reasons();
  ASSERT_EQ(reasons.size(), static_cast<std::size_t>(proxguard::kNumHoldReasons));  // deadline.hpp
  EXPECT_EQ(reasons.front(), proxguard::HoldReason::kNone);
  EXPECT_EQ(reasons.back(), proxguard::HoldReason::kSsm);
  for (const auto current : reasons) {
    pm::MetricsSnapshot m;
    m.hold_reason = current;
    const std::string text = pm::format_prometheus(m);
    for (const auto r : reasons) {
      const std::string line = "proxguard_hold_reason{reason=\"" +
                               std::string(proxguard::hold_reason_name(r)) + "\"} " +
                               (r == current ? "1" : "0") + "\n";
      EXPECT_NE(text.find(line), std::string::npos) << line;
    }
  }
}

TEST(Metrics, LabelValuesAreEscaped) {
  EXPECT_EQ(pm::escape_label_value("plain"), "plain");
  EXPECT_EQ(pm::escape_label_value("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
}

namespace {
/// Path of promtool on PATH, or empty.
std::string find_promtool() {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin");
  for (std::string d; std::getline(dirs, d, ':');) {
    const auto p = std::filesystem::path(d) / "promtool";
    if (std::filesystem::exists(p)) return p.string();
  }
  return {};
}
}  // namespace

// `promtool check metrics` (Prometheus' own linter) accepts the exposition of a filled snapshot.
TEST(Metrics, PromtoolAcceptsTheExposition) {
  const std::string promtool = find_promtool();
  if (promtool.empty())
    GTEST_SKIP() << "promtool not installed (Debian package prometheus, tools/install-deps)";
  pm::MetricsSnapshot m;
  for (int i = 0; i < 50; ++i) m.latency.observe(0.0001 * i);
  m.cylinders = {{"link 1", 0.2}, {"link 2", std::numeric_limits<double>::infinity()}};
  m.min_obstacle_distance_m = 0.2;
  m.version = "0.1.0";
  m.commit = "0123456789ab";
  m.process_start_time_s = 1766180000.0;
  proxguard::test::TempDir dir;
  const auto file = dir.path() / "metrics.txt";
  const auto out = dir.path() / "promtool.out";
  std::ofstream(file) << pm::format_prometheus(m);
  const std::string cmd = promtool + " check metrics < " + file.string() + " > " + out.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(out);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(rc, 0) << ss.str();
  EXPECT_EQ(ss.str(), "") << "promtool reported lint problems";
}
