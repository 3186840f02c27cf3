#include "app/daemon_app.hpp"

#include <signal.h>
#include <time.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <mutex>
#include <sstream>

#include "ops/control_server.hpp"
#include "ops/logging.hpp"
#include "ops/metrics_server.hpp"
#include "ops/notify.hpp"
#include "ops/recorder.hpp"
#include "pipeline/pipeline.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "proxguard/protocol/control_protocol.hpp"
#include "proxguard/sim/effective_config.hpp"
#include "sources/sources.hpp"

namespace proxguard::daemon {

namespace {

ctl::Mode status_mode(const PipelineStats& s) {
  if (!s.running.load()) return ctl::Mode::kStarting;
  if (s.hold_reason.load() != static_cast<int>(HoldReason::kNone)) return ctl::Mode::kHold;
  return s.mode.load() == static_cast<int>(ControllerMode::kCap) ? ctl::Mode::kCap : ctl::Mode::kNormal;
}

class App {
 public:
  explicit App(const AppOptions& options) : options_(options), overrides_(options.overrides) {
    config_ = load_effective_config(options.config_file, overrides_);
    init_logging("proxguardd", options.log_level.empty() ? config_.logging.level : options.log_level);
    robot_ = validate_for_start(config_);  // the rules `proxguard config check` applies
    for (const auto& [key, src] : scenario_overrides(config_)) {
      spdlog::info("scenario sets {} = {} ({}{})", key, src.value, src.where,
                   src.replaced.empty() ? "" : "; replaces " + src.replaced);
    }
  }

  int run() {
    spdlog::info("proxguardd starting: config {}, robot {} ({} joints, {} cylinders), source {}",
                 config_.source.string(), robot_.name, robot_.num_joints, robot_.num_cylinders,
                 static_cast<int>(config_.sensor.source));
    if (config_.realtime.lock_memory) {
      const RtResult r = lock_memory();
      if (!r.ok) {
        if (config_.realtime.policy == RealtimePolicy::kEnforce)
          throw RtError(r.message + " (realtime.policy: enforce)");
        spdlog::warn("{} (realtime.policy: warn, continuing)", r.message);
      }
    }
    pipeline_ = std::make_unique<Pipeline>(config_, robot_, make_source(config_, robot_));
    for (const auto& w : pipeline_->start()) spdlog::warn("{} (realtime.policy: warn, continuing)", w);
    ControlServerOptions so;
    so.socket_path = config_.control_socket.socket;
    so.group = config_.control_socket.group;
    so.max_request_bytes = static_cast<std::size_t>(config_.control_socket.max_request_bytes);
    server_ = std::make_unique<ControlServer>(
        so, [this](const ctl::Request& r, const PeerCred& p) { return handle(r, p); });
    server_->start();
    spdlog::info("control socket {}", so.socket_path.string());
    if (config_.metrics.enabled) {
      // Loopback only (MetricsServer binds 127.0.0.1): by default the daemon listens on no TCP port.
      metrics_ = std::make_unique<MetricsServer>(static_cast<std::uint16_t>(config_.metrics.port),
                                                 [this] { return metrics_text(); });
      metrics_->start();
      spdlog::info("metrics on http://127.0.0.1:{}/metrics", config_.metrics.port);
    }
    return loop();
  }

 private:
  int loop() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGHUP);
    const SystemdNotifier notifier = SystemdNotifier::from_environment();
    bool ready = false;
    std::int64_t last_status = 0;
    const auto wd = notifier.watchdog_period();
    const std::int64_t watchdog_ns = wd ? static_cast<std::int64_t>(wd->count()) * 1000 : 0;
    std::int64_t last_watchdog = 0;
    for (;;) {
      timespec timeout{0, 50'000'000};
      const int sig = sigtimedwait(&set, nullptr, &timeout);
      if (sig == SIGTERM || sig == SIGINT) {
        spdlog::info("{}: commanding hold and stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
        notifier.stopping();
        break;
      }
      if (sig == SIGHUP) {
        notifier.reloading();
        nlohmann::json reply;
        {
          const std::lock_guard<std::mutex> lock(app_mutex_);  // vs the control socket's thread
          reply = reload();
        }
        spdlog::info("SIGHUP: {}", reply.dump());
        notifier.ready();
      }
      const auto& s = pipeline_->stats();
      const std::int64_t now = monotonic_ns();
      if (!ready && s.running.load()) {
        ready = true;
        notifier.ready();
        spdlog::info("pipeline running: first command sent");
      }
      const bool healthy = ready && s.hold_reason.load() == static_cast<int>(HoldReason::kNone);
      // The watchdog is fed only while the pipeline is healthy: a stalled pipeline gets restarted.
      if (watchdog_ns > 0 && healthy && now - last_watchdog >= watchdog_ns) {
        notifier.watchdog();
        last_watchdog = now;
      }
      if (now - last_status >= 1'000'000'000) {
        last_status = now;
        char line[160];
        std::snprintf(line, sizeof line, "mode %s, %.1f fps, %llu misses, link %s",
                      std::string(ctl::mode_name(status_mode(s))).c_str(), s.fps.load(),
                      static_cast<unsigned long long>(s.deadline_misses.load()),
                      pipeline_->link_connected() ? "up" : "down");
        notifier.status(line);
        log_transitions();
      }
    }
    server_->stop();
    if (metrics_) metrics_->stop();
    if (recording_) (void)stop_recording();
    pipeline_->stop();
    const auto& s = pipeline_->stats();
    const double closest = s.min_distance_seen_m.load();
    spdlog::info(
        "summary: {} frames received, {} processed, {} dropped; modes entered: cap {} times, hold {} times; "
        "latency receipt->sent p50 {} us, p99 {} us, p99.9 {} us, max {} us; {} deadline misses; "
        "closest obstacle {}",
        s.received.load(), s.processed.load(), s.dropped.load(), s.cap_entries.load(), s.holds.load(),
        s.p50_us.load(), s.p99_us.load(), s.p999_us.load(), s.max_us.load(), s.deadline_misses.load(),
        std::isfinite(closest) ? fmt::format("{:.3f} m from the cylinder surfaces", closest)
                               : std::string("none seen"));
    shutdown_logging();
    return 0;
  }

  /// Log mode and hold changes (the monitor thread never logs itself), and the black box on a fault.
  void log_transitions() {
    const auto& s = pipeline_->stats();
    const int reason = s.hold_reason.load();
    if (reason != last_reason_) {
      if (reason == static_cast<int>(HoldReason::kNone)) {
        spdlog::info("resumed: pipeline healthy");
      } else {
        spdlog::warn("hold: {}", hold_reason_name(static_cast<HoldReason>(reason)));
        if (reason == static_cast<int>(HoldReason::kDeadlineMisses) ||
            reason == static_cast<int>(HoldReason::kSensorStall)) {
          for (const auto& r : pipeline_->history(16)) {
            spdlog::warn("  frame {} receipt {} classified +{} us controlled +{} us sent +{} us mode {}",
                         r.frame, r.receipt_ns, (r.classified_ns - r.receipt_ns) / 1000,
                         (r.controlled_ns - r.receipt_ns) / 1000,
                         r.sent_ns ? (r.sent_ns - r.receipt_ns) / 1000 : -1, r.mode);
          }
        }
      }
      last_reason_ = reason;
    }
    const int mode = s.mode.load();
    if (mode != last_mode_) {
      spdlog::info("mode {}", to_string(static_cast<ControllerMode>(mode)));
      last_mode_ = mode;
    }
  }

  std::string metrics_text() {
    const auto& s = pipeline_->stats();
    metrics::MetricsSnapshot m;
    (void)pipeline_->latency_histogram(m.latency, 200);
    m.deadline_misses = s.deadline_misses.load();
    m.frames_received = s.received.load();
    m.frames_processed = s.processed.load();
    m.frames_dropped = s.dropped.load();
    m.mode = status_mode(s);
    const auto lc = pipeline_->link_counters();
    m.link_connected = lc.connected;
    m.link_reconnects = lc.reconnects;
    std::uint64_t decode_errors = 0;
    for (auto e : lc.decode_errors) decode_errors += e;
    m.link_errors = lc.io_errors + lc.handshake_failures + lc.heartbeat_timeouts + decode_errors;
    m.uptime_s = pipeline_->uptime_s();
    m.obstacle_points = static_cast<std::uint64_t>(s.obstacle_points.load());
    m.kshp = s.kshp.load();
    m.sensing_range_m = s.sensing_range_m.load();
    return metrics::format_prometheus(m);
  }

  nlohmann::json status_json() {
    const auto& s = pipeline_->stats();
    ctl::StatusSnapshot st;
    st.mode = status_mode(s);
    st.uptime_s = pipeline_->uptime_s();
    st.frames.received = s.received.load();
    st.frames.processed = s.processed.load();
    st.frames.dropped = s.dropped.load();
    st.deadline.budget_ms = config_.monitor.budget_ms;
    st.deadline.misses = s.deadline_misses.load();
    st.deadline.consecutive_misses = static_cast<std::uint64_t>(s.consecutive_misses.load());
    st.latency_us.p50 = static_cast<double>(s.p50_us.load());
    st.latency_us.p99 = static_cast<double>(s.p99_us.load());
    st.latency_us.p999 = static_cast<double>(s.p999_us.load());
    st.latency_us.max = static_cast<double>(s.max_us.load());
    st.sensor.source = pipeline_->source_name();
    st.sensor.connected = s.source_connected.load();
    st.sensor.fps = s.fps.load();
    const auto lc = pipeline_->link_counters();
    st.link.connected = lc.connected;
    st.link.peer = config_.link.pxi_host + ":" + std::to_string(config_.link.pxi_port);
    st.link.reconnects = lc.reconnects;
    std::uint64_t decode_errors = 0;
    for (auto e : lc.decode_errors) decode_errors += e;
    st.link.errors = lc.io_errors + lc.handshake_failures + lc.heartbeat_timeouts + decode_errors;
    st.params.kshp = s.kshp.load();
    st.params.sensing_range_m = s.sensing_range_m.load();
    st.obstacle_points = static_cast<std::uint64_t>(s.obstacle_points.load());
    const double md = s.min_distance_m.load();
    if (std::isfinite(md)) st.min_distance_m = md;
    pipeline_->joints(st.joints.measured, st.joints.commanded);
    for (const auto& t : pipeline_->threads()) {
      st.threads.push_back({t.name, t.cpu,
                            t.policy == "SCHED_FIFO" ? "fifo"
                            : t.policy == "SCHED_RR" ? "rr"
                                                     : "other",
                            t.priority});
    }
    nlohmann::json j = ctl::to_json(st);
    j["hold_reason"] = hold_reason_name(static_cast<HoldReason>(s.hold_reason.load()));
    j["params_version"] = s.params_version.load();
    j["link_detail"] = {{"commands_sent", lc.commands_sent},
                        {"dropped_ring_full", lc.commands_dropped_ring_full},
                        {"dropped_disconnected", lc.commands_dropped_disconnected},
                        {"dropped_stale_session", lc.commands_dropped_stale_session},
                        {"dropped_too_old", lc.commands_dropped_too_old},
                        {"holds_sent", lc.holds_sent},
                        {"heartbeat_timeouts", lc.heartbeat_timeouts},
                        {"decode_errors", decode_errors}};
    j["source_detail"] = {{"errors", s.source_errors.load()},
                          {"reconnects", s.source_reconnects.load()},
                          {"reconnect_attempts", s.source_reconnect_attempts.load()},
                          {"backoff_ms", s.source_backoff_ms.load()},
                          {"ended", s.source_ended.load()}};
    j["cap_entries"] = s.cap_entries.load();
    j["constraint_failures"] = s.constraint_failures.load();
    j["tracking"] = {{"error_rad", s.tracking_error_rad.load()},
                     {"max_error_rad", s.max_tracking_error_rad.load()},
                     {"faults", s.tracking_faults.load()},
                     {"control_period_ms", s.control_period_s.load() * 1e3}};
    nlohmann::json rec;
    rec["active"] = recording_ != nullptr;
    if (recording_) {
      rec["dir"] = recording_->dir().string();
      rec["written"] = recording_->written();
      rec["dropped"] = recording_->dropped();
    }
    j["recording"] = rec;
    return j;
  }

  /// Apply a validated config: run-time keys go to the pipeline; others are reported.
  nlohmann::json apply(const Config& next) {
    std::vector<std::string> restart;
    const std::string before = dump_config(config_);
    const std::string after = dump_config(next);
    std::stringstream a(before), b(after);
    for (std::string la, lb; std::getline(a, la) && std::getline(b, lb);) {
      if (la == lb || la.empty() || la[0] == '#') continue;
      const std::string key = la.substr(0, la.find(':'));
      if (!is_runtime_key(key)) restart.push_back(key);
    }
    const std::uint64_t version = ++params_version_;
    if (!pipeline_->submit_params(RuntimeParams::from(next, version)))
      return ctl::error_reply("pipeline busy: try again");
    if (next.logging.level != config_.logging.level && options_.log_level.empty())
      set_log_level(next.logging.level);
    // Keep the non-run-time part as it runs; only run-time keys changed.
    Config applied = config_;
    applied.perception.kshp = next.perception.kshp;
    applied.perception.sensing_range_m = next.perception.sensing_range_m;
    applied.perception.min_obstacle_points = next.perception.min_obstacle_points;
    applied.perception.min_obstacle_area_m2 = next.perception.min_obstacle_area_m2;
    applied.control = next.control;
    applied.logging = next.logging;
    config_ = applied;
    nlohmann::json extra;
    extra["params_version"] = version;
    extra["restart_required"] = restart;
    return ctl::ok_reply(extra);
  }

  /// The scenario's values (sim source), for the reload reply: a file edit of one of these
  /// keys has no effect while the scenario sets it.
  static nlohmann::json scenario_overrides_json(const Config& c) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& [key, src] : scenario_overrides(c)) {
      nlohmann::json e{{"key", key}, {"value", src.value}, {"where", src.where}};
      if (!src.replaced.empty()) e["replaces"] = src.replaced;
      list.push_back(e);
    }
    return list;
  }

  nlohmann::json reload() {
    try {
      Config next = load_effective_config(options_.config_file, overrides_);
      (void)validate_for_start(next);     // the file must still be one the daemon starts with
      validate_with_robot(next, robot_);  // and fit the running robot
      auto reply = apply(next);
      if (reply.value("ok", false)) reply["scenario_overrides"] = scenario_overrides_json(next);
      return reply;
    } catch (const ConfigError& e) {
      return ctl::error_reply(std::string("reload rejected, nothing changed: ") + e.what());
    }
  }

  nlohmann::json set(const ctl::Request& r) {
    const std::string key = ctl::canonical_key(r.key);
    if (find_schema(key) == nullptr) return ctl::error_reply(key + ": unknown key");
    if (!is_runtime_key(key)) return ctl::error_reply(key + ": needs a restart (not a run-time key)");
    const std::string value = r.value.is_string() ? r.value.get<std::string>() : r.value.dump();
    std::vector<Override> o = overrides_;
    for (auto& existing : o) {
      if (existing.key == key) existing.value = value;
    }
    o.push_back({key, value});
    try {
      Config next = load_effective_config(options_.config_file, o);
      (void)validate_for_start(next);
      validate_with_robot(next, robot_);
      if (r.persist) {
        // The overrides file first (validated as at start, then renamed into place): a value
        // that cannot be persisted is not applied either.
        const auto file = persist_override(options_.config_file, options_.overrides, key, value,
                                           [this](const Config& c) { validate_with_robot(c, robot_); });
        auto reply = apply(next);
        if (!reply.value("ok", false)) return reply;
        // The file has it now; a --set of the key on the command line would win over the file at
        // reload, so the running value stays in the run-time layer then.
        const bool on_command_line = std::any_of(options_.overrides.begin(), options_.overrides.end(),
                                                 [&](const Override& x) { return x.key == key; });
        overrides_ = o;
        if (!on_command_line) std::erase_if(overrides_, [&](const Override& x) { return x.key == key; });
        reply["key"] = key;
        reply["value"] = r.value;
        reply["persisted"] = true;
        reply["overrides_file"] = file.string();
        if (on_command_line)
          reply["warning"] =
              "--set " + key + " on proxguardd's command line wins over the overrides file at start";
        return reply;
      }
      auto reply = apply(next);
      if (!reply.value("ok", false)) return reply;
      overrides_ = o;  // later reloads keep the value
      reply["key"] = key;
      reply["value"] = r.value;
      return reply;
    } catch (const ConfigError& e) {
      return ctl::error_reply(e.what());
    } catch (const std::exception& e) {
      return ctl::error_reply(std::string("persist failed: ") + e.what());
    }
  }

  static const SchemaEntry* find_schema(const std::string& key) {
    static const auto schema = config_schema();
    for (const auto& e : schema) {
      if (e.key == key) return &e;
    }
    return nullptr;
  }

  nlohmann::json get(const ctl::Request& r) {
    const std::string key = ctl::canonical_key(r.key);
    if (find_schema(key) == nullptr) return ctl::error_reply(key + ": unknown key");
    std::stringstream ss(dump_config(config_));
    for (std::string line; std::getline(ss, line);) {
      if (line.rfind(key + ": ", 0) == 0) {
        std::string v = line.substr(key.size() + 2);
        v = v.substr(0, v.find("  #"));
        nlohmann::json extra;
        extra["key"] = key;
        extra["value"] =
            YAML::Load(v).IsScalar() ? nlohmann::json::parse(v, nullptr, false) : nlohmann::json(v);
        if (extra["value"].is_discarded()) extra["value"] = v;
        extra["runtime"] = is_runtime_key(key);
        return ctl::ok_reply(extra);
      }
    }
    return ctl::error_reply(key + ": unknown key");
  }

  nlohmann::json snapshot(const ctl::Request& r) {
    Snapshot snap;
    if (!pipeline_->take_snapshot(snap, 1000)) return ctl::error_reply("no classified frame within 1 s");
    try {
      if (!r.png.empty()) {
        std::vector<std::uint8_t> rgb(static_cast<std::size_t>(snap.width) *
                                      static_cast<std::size_t>(snap.height) * 3);
        colour_labels(snap.labels, snap.cylinder, rgb);
        write_png_rgb8(r.png, snap.width, snap.height, rgb);
      }
      if (!r.ply.empty())
        write_classification_ply(r.ply, snap.width, snap.height, snap.xyz, snap.labels, snap.cylinder);
    } catch (const std::exception& e) {
      return ctl::error_reply(e.what());
    }
    nlohmann::json extra;
    extra["frame"] = snap.frame;
    if (!r.png.empty()) extra["png"] = r.png;
    if (!r.ply.empty()) extra["ply"] = r.ply;
    extra["width"] = snap.width;
    extra["height"] = snap.height;
    return ctl::ok_reply(extra);
  }

  nlohmann::json start_recording(const std::string& dir) {
    if (recording_) return ctl::error_reply("already recording to " + recording_->dir().string());
    try {
      RecorderOptions o;
      o.joints = robot_.num_joints;
      recording_ = std::make_unique<Recorder>(dir, o);
      recording_->start();
    } catch (const std::exception& e) {
      recording_.reset();
      return ctl::error_reply(std::string("record start: ") + e.what());
    }
    if (!pipeline_->set_recorder(recording_.get(), 1000))
      spdlog::warn("recorder switch not acknowledged yet");
    spdlog::info("recording to {}", dir);
    return ctl::ok_reply(nlohmann::json{{"dir", dir}});
  }

  nlohmann::json stop_recording() {
    if (!recording_) return ctl::error_reply("not recording");
    if (!pipeline_->set_recorder(nullptr, 1000)) {
      return ctl::error_reply("the control thread did not release the recorder; try again");
    }
    const auto st = recording_->stop();
    nlohmann::json extra{{"dir", recording_->dir().string()},
                         {"frames", st.written},
                         {"written", st.written},
                         {"dropped", st.dropped}};
    if (!st.error.empty()) extra["error"] = st.error;
    spdlog::info("recording stopped: {} frames written, {} dropped", st.written, st.dropped);
    recording_.reset();
    return ctl::ok_reply(extra);
  }

  nlohmann::json handle(const ctl::Request& r, const PeerCred&) {
    // The control socket's thread and the main thread (SIGHUP reload) both read and write
    // config_, overrides_, params_version_ and recording_, and both feed the pipeline's
    // parameter ring (one producer at a time): one request at a time (found by ThreadSanitizer).
    const std::lock_guard<std::mutex> lock(app_mutex_);
    switch (r.cmd) {
      case ctl::Command::kStatus:
        return ctl::ok_reply(nlohmann::json{{"status", status_json()}});
      case ctl::Command::kGet:
        return get(r);
      case ctl::Command::kSet:
        return set(r);
      case ctl::Command::kReload:
        return reload();
      case ctl::Command::kHold:
        pipeline_->set_operator_hold(true);
        spdlog::info("operator hold");
        return ctl::ok_reply();
      case ctl::Command::kResume:
        pipeline_->set_operator_hold(false);
        spdlog::info("operator resume");
        return ctl::ok_reply();
      case ctl::Command::kRecordStart:
        return start_recording(r.dir);
      case ctl::Command::kRecordStop:
        return stop_recording();
      case ctl::Command::kSnapshot:
        return snapshot(r);
    }
    return ctl::error_reply("unknown command");
  }

  AppOptions options_;
  std::mutex app_mutex_;  ///< serialises handle() (control socket thread) and SIGHUP reload (main)
  std::vector<Override> overrides_;
  Config config_;
  RobotModel robot_;
  std::unique_ptr<Pipeline> pipeline_;
  std::unique_ptr<Recorder> recording_;
  std::unique_ptr<ControlServer> server_;
  std::unique_ptr<MetricsServer> metrics_;
  std::uint64_t params_version_ = 0;
  int last_reason_ = -1;
  int last_mode_ = -1;
};

}  // namespace

int run_daemon(const AppOptions& options) {
  App app(options);
  return app.run();
}

}  // namespace proxguard::daemon
