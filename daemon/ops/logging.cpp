#include "ops/logging.hpp"

#include <spdlog/async.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>

#include <cmath>
#include <cstdlib>

#include "proxguard/control/controller.hpp"
#include "proxguard/core/error.hpp"

namespace proxguard::daemon {

namespace {
spdlog::level::level_enum parse_level(const std::string& level) {
  const auto l = spdlog::level::from_str(level);
  // from_str returns off for unknown names; accept "off" only when asked for.
  if (l == spdlog::level::off && level != "off") {
    throw Error("--log-level " + level + ": must be one of trace, debug, info, warn, error, critical, off");
  }
  return l;
}
}  // namespace

bool running_under_systemd() {
  return std::getenv("JOURNAL_STREAM") != nullptr || std::getenv("INVOCATION_ID") != nullptr;
}

void init_logging(const std::string& program, const std::string& level) {
  const auto lvl = parse_level(level);
  spdlog::init_thread_pool(8192, 1);
  std::shared_ptr<spdlog::sinks::sink> sink;
  if (running_under_systemd()) {
    sink = std::make_shared<spdlog::sinks::systemd_sink_mt>(program);
  } else {
    sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  }
  auto logger = std::make_shared<spdlog::async_logger>(program, sink, spdlog::thread_pool(),
                                                       spdlog::async_overflow_policy::overrun_oldest);
  if (!running_under_systemd()) logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");
  logger->set_level(lvl);
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(logger);
}

void set_log_level(const std::string& level) { spdlog::default_logger()->set_level(parse_level(level)); }

void shutdown_logging() {
  spdlog::default_logger()->flush();
  spdlog::shutdown();
}

const char* source_name(SensorSource source) noexcept {
  switch (source) {
    case SensorSource::kFreenect:
      return "freenect";
    case SensorSource::kReplay:
      return "replay";
    case SensorSource::kSim:
      return "sim";
  }
  return "unknown";
}

namespace {
std::string stage(const char* what, std::int64_t at_ns, std::int64_t receipt_ns) {
  if (at_ns == 0) return std::string("not ") + what;
  return fmt::format("{} +{} us", what, (at_ns - receipt_ns) / 1000);
}
}  // namespace

std::string format_cycle_record(const CycleRecord& r) {
  std::string sent;
  if (r.sent_ns != 0) {
    sent = stage("sent", r.sent_ns, r.receipt_ns);
  } else if (!r.expect_send) {
    sent = "not sent (held)";
  } else if (r.not_sent != MissCause::kNone) {
    // "not-sent:stale-session" -> "not sent (stale-session)"
    std::string why = miss_cause_name(r.not_sent);
    if (const auto colon = why.find(':'); colon != std::string::npos) why = why.substr(colon + 1);
    sent = "not sent (" + why + ")";
  } else {
    sent = "not sent (never written to the socket)";
  }
  const char* mode = r.mode < kNumControllerModes ? kControllerModeNames[r.mode] : "unknown";
  return fmt::format(
      "frame {}: {}, {}, {} after receipt, mode {}{}", r.frame,
      stage("classified", r.classified_ns, r.receipt_ns), stage("controlled", r.controlled_ns, r.receipt_ns),
      sent, mode,
      r.miss != MissCause::kNone ? fmt::format(", deadline miss: {}", miss_cause_name(r.miss)) : "");
}

std::string format_closest_obstacle(double closest_m, bool while_held, double sensing_range_m) {
  if (std::isfinite(closest_m)) {
    return fmt::format("closest obstacle {:.3f} m from the cylinder surfaces{}", closest_m,
                       while_held ? " (while held: the arm was not being moved away)" : "");
  }
  return fmt::format("no obstacle within the sensing range ({:.2f} m)", sensing_range_m);
}

}  // namespace proxguard::daemon
