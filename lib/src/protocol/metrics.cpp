// Prometheus text exposition of proxguardd's metrics.
#include "proxguard/protocol/metrics.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "proxguard/core/error.hpp"

namespace proxguard::metrics {

LatencyHistogram::LatencyHistogram()
    : LatencyHistogram({0.0001, 0.0002, 0.0005, 0.001, 0.002, 0.005, 0.010, 0.020, 0.033, 0.050, 0.100}) {}

LatencyHistogram::LatencyHistogram(std::vector<double> upper_bounds_s) : bounds_(std::move(upper_bounds_s)) {
  for (std::size_t i = 0; i < bounds_.size(); ++i) {
    if (!std::isfinite(bounds_[i]) || bounds_[i] <= 0.0 || (i > 0 && bounds_[i] <= bounds_[i - 1])) {
      throw ConfigError("latency histogram bucket " + std::to_string(i) + " = " + format_value(bounds_[i]) +
                        ": bounds must be finite, > 0 and strictly increasing");
    }
  }
  counts_.assign(bounds_.size() + 1, 0);
}

void LatencyHistogram::observe(double seconds) noexcept {
  const double v = std::isnan(seconds) || seconds < 0.0 ? 0.0 : seconds;
  // First bound >= v (Prometheus buckets are "less than or equal").
  const auto it = std::lower_bound(bounds_.begin(), bounds_.end(), v);
  ++counts_[static_cast<std::size_t>(it - bounds_.begin())];
  ++count_;
  sum_s_ += v;
}

std::vector<HoldReason> all_hold_reasons() {
  std::vector<HoldReason> out;
  for (int i = 0; i <= 255; ++i) {
    const auto r = static_cast<HoldReason>(i);
    if (std::strcmp(hold_reason_name(r), "unknown") == 0) break;
    out.push_back(r);
  }
  return out;
}

std::string escape_label_value(std::string_view v) {
  std::string out;
  out.reserve(v.size());
  for (const char c : v) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

std::string format_value(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  std::array<char, 32> buf{};
  // Shortest round-trip digits; a value whose shortest form is scientific but whose exponent is
  // in [-4, 21) is written in fixed notation, as Prometheus' own clients do ("0.0001", not
  // "1e-04"; "1766180000.5", not "1.7661800005e+09").
  auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  const std::string_view shortest(buf.data(), static_cast<std::size_t>(r.ptr - buf.data()));
  if (const auto e = shortest.find('e'); e != std::string_view::npos) {
    const int exponent = std::atoi(std::string(shortest.substr(e + 1)).c_str());
    if (exponent >= -4 && exponent < 21)
      r = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed);
  }
  return std::string(buf.data(), r.ptr);
}

namespace {

void header(std::string& out, std::string_view name, std::string_view type, std::string_view help) {
  out.append("# HELP ").append(name).append(" ").append(help).append("\n");
  out.append("# TYPE ").append(name).append(" ").append(type).append("\n");
}

void sample(std::string& out, std::string_view name, std::string_view labels, const std::string& value) {
  out.append(name);
  if (!labels.empty()) out.append("{").append(labels).append("}");
  out.append(" ").append(value).append("\n");
}

void counter(std::string& out, std::string_view name, std::string_view help, std::uint64_t v) {
  header(out, name, "counter", help);
  sample(out, name, {}, std::to_string(v));
}

void gauge(std::string& out, std::string_view name, std::string_view help, double v) {
  header(out, name, "gauge", help);
  sample(out, name, {}, format_value(v));
}

}  // namespace

namespace {
// The samples of one histogram; `labels` (may be empty) precede the le label.
void histogram_samples(std::string& out, std::string_view name, const std::string& labels,
                       const LatencyHistogram& h) {
  const std::string prefix = labels.empty() ? std::string() : labels + ",";
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < h.bucket_counts().size(); ++i) {
    cumulative += h.bucket_counts()[i];
    const std::string le = i < h.upper_bounds_s().size() ? format_value(h.upper_bounds_s()[i]) : "+Inf";
    sample(out, std::string(name) + "_bucket", prefix + "le=\"" + le + "\"", std::to_string(cumulative));
  }
  sample(out, std::string(name) + "_sum", labels, format_value(h.sum_s()));
  sample(out, std::string(name) + "_count", labels, std::to_string(h.count()));
}
}  // namespace

std::string format_prometheus(const MetricsSnapshot& m) {
  std::string out;
  out.reserve(8192);
  header(out, "proxguard_latency_seconds", "histogram",
         "Host receipt of a depth frame to the joint command written to the PXI socket.");
  histogram_samples(out, "proxguard_latency_seconds", {}, m.latency);
  header(out, "proxguard_hop_latency_seconds", "histogram",
         "One hop of a cycle: receipt -> classified, classified -> controlled, controlled -> written.");
  for (int i = 0; i < kHopCount; ++i) {
    histogram_samples(out, "proxguard_hop_latency_seconds",
                      "hop=\"" + std::string(hop_name(static_cast<Hop>(i))) + "\"",
                      m.hop_latency[static_cast<std::size_t>(i)]);
  }

  counter(out, "proxguard_deadline_misses_total",
          "Commands not written within monitor.budget_ms of the frame's receipt (late or never written).",
          m.deadline_misses);
  header(out, "proxguard_deadline_misses_by_cause_total", "counter",
         "Deadline misses by cause: not-sent:<why the link dropped it> or late:<the longest hop>.");
  for (int c = 1; c < kMissCauseCount; ++c) {
    sample(out, "proxguard_deadline_misses_by_cause_total",
           "cause=\"" + escape_label_value(miss_cause_name(static_cast<MissCause>(c))) + "\"",
           std::to_string(m.misses_by_cause[static_cast<std::size_t>(c)]));
  }
  counter(out, "proxguard_frames_received_total", "Depth frames received from the sensor.",
          m.frames_received);
  counter(out, "proxguard_frames_processed_total", "Depth frames that produced a joint command.",
          m.frames_processed);
  counter(out, "proxguard_frames_dropped_total", "Depth frames dropped before processing.", m.frames_dropped);

  header(out, "proxguard_mode", "gauge", "Current mode (1 for the active one).");
  for (ctl::Mode mode : {ctl::Mode::kStarting, ctl::Mode::kNormal, ctl::Mode::kCap, ctl::Mode::kHold}) {
    sample(out, "proxguard_mode", "mode=\"" + std::string(ctl::mode_name(mode)) + "\"",
           m.mode == mode ? "1" : "0");
  }
  header(out, "proxguard_hold_reason", "gauge",
         "Why the controller is held (1 for the current reason; none = running).");
  for (const HoldReason r : all_hold_reasons()) {
    sample(out, "proxguard_hold_reason", "reason=\"" + std::string(hold_reason_name(r)) + "\"",
           m.hold_reason == r ? "1" : "0");
  }
  counter(out, "proxguard_holds_total", "Times the pipeline entered hold after running.", m.holds);
  counter(out, "proxguard_cap_entries_total", "Times the controller entered cap mode (collision avoidance).",
          m.cap_entries);
  gauge(out, "proxguard_link_connected", "1 while the TCP link to the PXI is up.",
        m.link_connected ? 1.0 : 0.0);
  counter(out, "proxguard_link_reconnects_total", "Reconnections of the PXI link.", m.link_reconnects);
  counter(out, "proxguard_link_errors_total", "Errors on the PXI link.", m.link_errors);
  gauge(out, "proxguard_uptime_seconds", "Seconds since the daemon started.", m.uptime_s);
  gauge(out, "proxguard_obstacle_points", "Obstacle points in the latest frame.",
        static_cast<double>(m.obstacle_points));
  gauge(out, "proxguard_obstacle_points_hidden",
        "Of the latest frame's obstacle points, those that push only through the space hidden behind "
        "them (perception.occlusion: conservative).",
        static_cast<double>(m.hidden_points));
  gauge(out, "proxguard_obstacle_distance_meters",
        "Smallest obstacle distance to a cylinder surface in the latest frame, metres (+Inf: none within "
        "the sensing range).",
        m.min_obstacle_distance_m);
  if (!m.cylinders.empty()) {
    header(out, "proxguard_cylinder_obstacle_distance_meters", "gauge",
           "Smallest obstacle distance to this cylinder's surface in the latest frame, metres (+Inf: none).");
    for (std::size_t i = 0; i < m.cylinders.size(); ++i) {
      sample(
          out, "proxguard_cylinder_obstacle_distance_meters",
          "cylinder=\"" + std::to_string(i) + "\",name=\"" + escape_label_value(m.cylinders[i].name) + "\"",
          format_value(m.cylinders[i].min_distance_m));
    }
    const auto per_cylinder = [&](const char* name, const char* help, auto value) {
      header(out, name, "gauge", help);
      for (std::size_t i = 0; i < m.cylinders.size(); ++i) {
        sample(
            out, name,
            "cylinder=\"" + std::to_string(i) + "\",name=\"" + escape_label_value(m.cylinders[i].name) + "\"",
            format_value(value(m.cylinders[i])));
      }
    };
    per_cylinder("proxguard_cylinder_closing_speed_meters_per_second",
                 "Filtered closing speed of this cylinder's closest obstacle, m/s (> 0 approaching).",
                 [](const CylinderDistance& c) { return c.closing_speed_m_s; });
    per_cylinder(
        "proxguard_cylinder_time_to_contact_seconds",
        "Time to contact of this cylinder's closest obstacle at its closing speed, s (+Inf: not closing).",
        [](const CylinderDistance& c) { return c.time_to_contact_s; });
    per_cylinder(
        "proxguard_cylinder_protective_distance_meters",
        "Protective separation distance S_p (ISO/TS 15066) of this cylinder for the last command, m.",
        [](const CylinderDistance& c) { return c.protective_m; });
    per_cylinder("proxguard_cylinder_coverage_ratio",
                 "Fraction of this cylinder's sensing volume that the last cycle's sensor frames see, 0-1.",
                 [](const CylinderDistance& c) { return c.coverage; });
  }
  if (!m.sensors.empty()) {
    gauge(out, "proxguard_sensors_live", "Sensors delivering frames (not stalled).",
          static_cast<double>(m.sensors_live));
    const auto per_sensor = [&](const char* name, const char* type, const char* help, auto value) {
      header(out, name, type, help);
      for (const auto& x : m.sensors) {
        if (const auto v = value(x); v >= 0.0)
          sample(out, name, "sensor=\"" + escape_label_value(x.name) + "\"", format_value(v));
      }
    };
    per_sensor("proxguard_sensor_connected", "gauge", "1 while the sensor's source is connected.",
               [](const SensorMetrics& x) { return x.connected ? 1.0 : 0.0; });
    per_sensor("proxguard_sensor_stalled", "gauge",
               "1 while the sensor delivers no frames (monitor.stall_frames).",
               [](const SensorMetrics& x) { return x.stalled ? 1.0 : 0.0; });
    per_sensor("proxguard_sensor_fused", "gauge",
               "1 when the sensor's summary entered the last control cycle.",
               [](const SensorMetrics& x) { return x.fused ? 1.0 : 0.0; });
    per_sensor("proxguard_sensor_frames_per_second", "gauge", "The sensor's measured frame rate, Hz.",
               [](const SensorMetrics& x) { return x.fps; });
    per_sensor("proxguard_sensor_frames_received_total", "counter", "Depth frames received from the sensor.",
               [](const SensorMetrics& x) { return static_cast<double>(x.received); });
    per_sensor("proxguard_sensor_frames_dropped_total", "counter",
               "The sensor's frames dropped (no free pool frame, classify ring full).",
               [](const SensorMetrics& x) { return static_cast<double>(x.dropped); });
    per_sensor("proxguard_sensor_classify_latency_seconds", "gauge",
               "Receipt -> classified of the sensor's newest frame, seconds.",
               [](const SensorMetrics& x) { return x.latency_s; });
    per_sensor("proxguard_sensor_obstacle_points", "gauge", "Obstacle points in the sensor's newest frame.",
               [](const SensorMetrics& x) { return static_cast<double>(x.obstacle_points); });
  }
  gauge(out, "proxguard_ssm_enabled", "1 when the speed-and-separation supervisor is on.",
        m.ssm_enabled ? 1.0 : 0.0);
  gauge(out, "proxguard_ssm_protective_stop", "1 while the supervisor's protective stop is latched.",
        m.ssm_stopped ? 1.0 : 0.0);
  gauge(out, "proxguard_ssm_speed_scale", "Speed scale the supervisor applied to the last command (1: none).",
        m.ssm_scale);
  counter(out, "proxguard_ssm_protective_stops_total", "Protective stops of the supervisor.", m.ssm_stops);
  counter(out, "proxguard_ssm_scaled_commands_total", "Commands the supervisor slowed.", m.ssm_scaled_cycles);
  counter(out, "proxguard_ssm_retreat_commands_total",
          "Commands a latched protective stop let go because they retreat from the obstacle.",
          m.ssm_retreat_cycles);
  gauge(out, "proxguard_kshp", "Sensing height parameter Kshp in effect.", m.kshp);
  gauge(out, "proxguard_sensing_range_meters", "Sensing range SR in effect, metres.", m.sensing_range_m);
  header(out, "proxguard_build_info", "gauge",
         "Version and source commit of the running proxguardd (always 1).");
  sample(out, "proxguard_build_info",
         "version=\"" + escape_label_value(m.version) + "\",commit=\"" + escape_label_value(m.commit) + "\"",
         "1");
  gauge(out, "process_start_time_seconds", "Start time of the process since unix epoch in seconds.",
        m.process_start_time_s);
  return out;
}

}  // namespace proxguard::metrics
