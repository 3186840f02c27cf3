// What the daemon's `status` request reports: plain data, no JSON. The control socket's JSON
// form of it is in proxguard/protocol/control_protocol.hpp (to_json, status_from_json); the
// metrics endpoint renders it as Prometheus text (proxguard/protocol/metrics.hpp). Plain
// structs: filling one allocates (strings, vectors), so the daemon builds it outside the
// real-time threads.
#pragma once

#include <cstdint>
#include <map>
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

/// One configuration override in force (not yet in the configuration file).
struct OverrideStatus {
  std::string key;     ///< dotted configuration key
  std::string value;   ///< the value as given (YAML text)
  std::string origin;  ///< "command-line" (proxguardd --set) or "set" (proxguardctl set)
};

/// Everything `status` reports. The JSON form (to_json) is a stable contract: the keys are
/// exactly those of docs/control-protocol.md, no more, no fewer. The daemon fills it, the
/// client parses it back (status_from_json): both sides use the same serialiser.
struct StatusSnapshot {
  Mode mode = Mode::kStarting;
  /// Why the pipeline holds: hold_reason_name() of proxguard/rt/deadline.hpp ("none" while
  /// running). A string, so that a new reason needs no change here or in the client.
  std::string hold_reason = "starting";
  double uptime_s = 0.0;
  struct Frames {
    std::uint64_t received = 0, processed = 0, dropped = 0;
  } frames;
  struct Deadline {
    double budget_ms = 0.0;
    std::uint64_t misses = 0, consecutive_misses = 0;
    /// Misses by cause, every miss_cause_name() but "none" (proxguard/rt/deadline.hpp):
    /// "not-sent:<why the link dropped it>" or "late:<the longest hop>"; they sum to misses.
    std::map<std::string, std::uint64_t> causes;
  } deadline;
  struct Percentiles {
    double p50 = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0;
  };
  struct Latency {                                       ///< microseconds
    double p50 = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0;  ///< host receipt -> command written
    Percentiles receipt_classified, classified_controlled, controlled_sent;  ///< the hops
  } latency_us;
  struct Sensor {
    std::string source;      ///< "freenect", "replay", "sim"; several sensors: joined by "+"
    bool connected = false;  ///< every sensor connected
    double fps = 0.0;        ///< measured frame rate, Hz (several sensors: control cycles per second)
  } sensor;
  /// One configured sensor, in the configuration's order.
  struct SensorStatus {
    std::string name, source;
    bool connected = false;
    bool stalled = false;  ///< no frame for monitor.stall_frames of its frame periods
    bool fused = false;    ///< its summary entered the last control cycle
    double fps = 0.0;      ///< its measured frame rate, Hz
    std::uint64_t received = 0, dropped = 0, errors = 0;
    std::optional<double> latency_us;   ///< receipt -> classified of its newest frame; null before one
    std::uint64_t obstacle_points = 0;  ///< of its newest frame
  };
  std::vector<SensorStatus> sensors;
  /// How the sensors' summaries are combined (proxguard/perception/fusion.hpp).
  struct Fusion {
    int required = 1;                  ///< sensors that must deliver (monitor.min_sensors; 0 there = all)
    int live = 0;                      ///< sensors delivering
    int fused = 0;                     ///< summaries in the last control cycle
    std::vector<std::string> stalled;  ///< names of the stalled sensors
    struct Coverage {
      std::string name;       ///< cylinder
      double coverage = 0.0;  ///< fraction of its sensing volume the fused frames see, 0-1
    };
    std::vector<Coverage> cylinders;
  } fusion;
  struct Link {
    bool connected = false;
    std::string peer;  ///< "host:port"
    std::uint64_t reconnects = 0, errors = 0;
  } link;
  struct Params {
    double kshp = 0.0, sensing_range_m = 0.0;
  } params;
  std::uint64_t obstacle_points = 0;
  /// Of obstacle_points, those that push only through their hidden segment
  /// (perception.occlusion: conservative; 0 with ignore).
  std::uint64_t hidden_points = 0;
  std::optional<double> min_distance_m;  ///< null when no obstacle is in range
  struct Joints {
    std::vector<double> measured, commanded;  ///< radians
  } joints;
  std::vector<ThreadStatus> threads;

  std::uint64_t params_version = 0;  ///< run-time parameter set applied last
  std::uint64_t cap_entries = 0;
  std::uint64_t constraint_failures = 0;
  struct Tracking {              ///< tracking supervision (proxguard/control/tracking.hpp)
    double error_rad = 0.0;      ///< last max-over-joints |commanded - measured|
    double max_error_rad = 0.0;  ///< largest over the run
    std::uint64_t faults = 0;    ///< holds because the arm did not follow
    double control_period_ms = 0.0;
  } tracking;
  struct Recording {
    bool active = false;
    std::string dir;  ///< empty when not recording
    std::uint64_t written = 0, dropped = 0;
    std::string error;  ///< the first write error (a full disk ...), empty when none
  } recording;
  std::vector<OverrideStatus> overrides;  ///< in the order they were applied
  struct LinkDetail {
    std::uint64_t commands_sent = 0, dropped_ring_full = 0, dropped_disconnected = 0,
                  dropped_stale_session = 0, dropped_too_old = 0, dropped_invalid = 0, holds_sent = 0,
                  heartbeat_timeouts = 0, decode_errors = 0, states_replayed = 0,
                  states_wrong_joint_count = 0, flood_pauses = 0;
    bool flooded = false;
  } link_detail;
  struct SourceDetail {
    std::uint64_t errors = 0, reconnects = 0, reconnect_attempts = 0;
    std::int64_t backoff_ms = 0;
    std::uint64_t bad_frames = 0;  ///< unreadable frames (replay)
    bool ended = false;
  } source_detail;
  struct StateCheck {     ///< the joint-state check (proxguard/control/state_check.hpp)
    std::string check;    ///< the last verdict: "ok", "warming-up", "stale", "outside-limits", ...
    double age_ms = 0.0;  ///< age of the newest joint state
    std::uint64_t implausible = 0, stale = 0, joint_count = 0;  ///< cycles rejected for each
  } state;
  /// Speed and separation monitoring (proxguard/control/ssm.hpp) and the obstacles' motion.
  struct SsmCylinder {
    std::string name;
    std::optional<double> separation_m;       ///< null without an obstacle
    double closing_speed_m_s = 0.0;           ///< filtered; > 0 approaching
    std::optional<double> time_to_contact_s;  ///< null when not closing
    double protective_m = 0.0;                ///< S_p of the last command (0 without an obstacle)
    double stop_m = 0.0;                      ///< S_p at rest: the protective-stop distance
  };
  struct Ssm {
    bool enabled = false;
    bool stopped = false;                 ///< protective stop latched (hold reason "ssm" unless retreating)
    bool retreating = false;              ///< the last command went as a retreat from a latched stop
    double scale = 1.0;                   ///< speed scale of the last command (1 = unchanged)
    std::optional<std::string> limiting;  ///< the cylinder that set it, null when none
    double reaction_time_s = 0.0;         ///< T_r
    std::uint64_t stops = 0, scaled_cycles = 0, retreat_cycles = 0;
    std::vector<SsmCylinder> cylinders;
  } ssm;
};

}  // namespace proxguard::ctl
