// What the daemon's `status` request reports: plain data, no JSON. The control socket's JSON
// form of it is in proxguard/protocol/control_protocol.hpp (to_json, status_from_json); the
// metrics endpoint renders it as Prometheus text (proxguard/protocol/metrics.hpp). Plain
// structs: filling one allocates (strings, vectors), so the daemon builds it outside the
// real-time threads.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "proxguard/core/mode.hpp"

namespace proxguard::ctl {

struct ThreadStatus {
  std::string name;
  int cpu = -1;        ///< -1 = no affinity
  std::string policy;  ///< "fifo", "rr", "other"
  int priority = 0;
};

/// Everything `status` reports. The JSON form (to_json) is a stable contract: the keys are
/// exactly those of docs/control-protocol.md, no more, no fewer.
struct StatusSnapshot {
  Mode mode = Mode::kStarting;
  double uptime_s = 0.0;
  struct Frames {
    std::uint64_t received = 0, processed = 0, dropped = 0;
  } frames;
  struct Deadline {
    double budget_ms = 0.0;
    std::uint64_t misses = 0, consecutive_misses = 0;
  } deadline;
  struct Latency {  ///< host receipt -> command written, microseconds
    double p50 = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0;
  } latency_us;
  struct Sensor {
    std::string source;  ///< "freenect", "replay", "sim"
    bool connected = false;
    double fps = 0.0;  ///< measured frame rate, Hz
  } sensor;
  struct Link {
    bool connected = false;
    std::string peer;  ///< "host:port"
    std::uint64_t reconnects = 0, errors = 0;
  } link;
  struct Params {
    double kshp = 0.0, sensing_range_m = 0.0;
  } params;
  std::uint64_t obstacle_points = 0;
  std::optional<double> min_distance_m;  ///< null when no obstacle is in range
  struct Joints {
    std::vector<double> measured, commanded;  ///< radians
  } joints;
  std::vector<ThreadStatus> threads;
};

}  // namespace proxguard::ctl
