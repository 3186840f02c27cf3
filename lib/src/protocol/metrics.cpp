// Prometheus text exposition of proxguardd's metrics.
#include "proxguard/protocol/metrics.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

#include "proxguard/core/error.hpp"

namespace proxguard::metrics {

LatencyHistogram::LatencyHistogram()
    : LatencyHistogram({0.001, 0.002, 0.005, 0.010, 0.015, 0.020, 0.025, 0.033, 0.050, 0.100}) {}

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

std::string format_value(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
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

std::string format_prometheus(const MetricsSnapshot& m) {
  std::string out;
  out.reserve(2048);
  const auto& h = m.latency;
  header(out, "proxguard_latency_seconds", "histogram",
         "Host receipt of a depth frame to the joint command written to the PXI socket.");
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < h.bucket_counts().size(); ++i) {
    cumulative += h.bucket_counts()[i];
    const std::string le = i < h.upper_bounds_s().size() ? format_value(h.upper_bounds_s()[i]) : "+Inf";
    sample(out, "proxguard_latency_seconds_bucket", "le=\"" + le + "\"", std::to_string(cumulative));
  }
  sample(out, "proxguard_latency_seconds_sum", {}, format_value(h.sum_s()));
  sample(out, "proxguard_latency_seconds_count", {}, std::to_string(h.count()));

  counter(out, "proxguard_deadline_misses_total", "Frames whose latency exceeded monitor.budget_ms.",
          m.deadline_misses);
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
  gauge(out, "proxguard_link_connected", "1 while the TCP link to the PXI is up.",
        m.link_connected ? 1.0 : 0.0);
  counter(out, "proxguard_link_reconnects_total", "Reconnections of the PXI link.", m.link_reconnects);
  counter(out, "proxguard_link_errors_total", "Errors on the PXI link.", m.link_errors);
  gauge(out, "proxguard_uptime_seconds", "Seconds since the daemon started.", m.uptime_s);
  gauge(out, "proxguard_obstacle_points", "Obstacle points in the latest frame.",
        static_cast<double>(m.obstacle_points));
  gauge(out, "proxguard_kshp", "Sensing height parameter Kshp in effect.", m.kshp);
  gauge(out, "proxguard_sensing_range_meters", "Sensing range SR in effect, metres.", m.sensing_range_m);
  return out;
}

void write_textfile(const std::filesystem::path& file, std::string_view text) {
  // Hidden temporary beside the target: ".<name>.tmp.<pid>". Appended to one string rather than
  // `"." + std::string`, whose inlined insert() GCC 12 misreads as an overlapping copy
  // (-Wrestrict at -O3).
  std::string tmp_name = ".";
  tmp_name.append(file.filename().string()).append(".tmp.").append(std::to_string(::getpid()));
  const std::filesystem::path tmp = file.parent_path() / tmp_name;
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    throw InputError(file.string() + ": cannot create " + tmp.string() + ": " + std::strerror(errno));
  std::size_t off = 0;
  while (off < text.size()) {
    const ssize_t n = ::write(fd, text.data() + off, text.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      throw InputError(file.string() + ": write failed: " + why);
    }
    off += static_cast<std::size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  const int sync_errno = errno;
  const bool closed = ::close(fd) == 0;
  if (!synced || !closed) {
    const std::string why = std::strerror(synced ? errno : sync_errno);
    ::unlink(tmp.c_str());
    throw InputError(file.string() + ": flush failed: " + why);
  }
  if (::rename(tmp.c_str(), file.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw InputError(file.string() + ": rename failed: " + why);
  }
}

}  // namespace proxguard::metrics
