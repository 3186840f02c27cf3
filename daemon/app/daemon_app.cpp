#include "app/daemon_app.hpp"

#include <signal.h>
#include <time.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>
#include <vector>

#include "ops/build_info.hpp"
#include "ops/control_server.hpp"
#include "ops/logging.hpp"
#include "ops/metrics_server.hpp"
#include "ops/notify.hpp"
#include "ops/recorder.hpp"
#include "ops/safe_file.hpp"
#include "ops/view_frame.hpp"
#include "ops/view_server.hpp"
#include "pipeline/latency_report.hpp"
#include "pipeline/pipeline.hpp"
#include "pipeline/view_feed.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "proxguard/protocol/control_protocol.hpp"
#include "proxguard/rt/repeat_limiter.hpp"
#include "proxguard/sim/effective_config.hpp"
#include "sources/sources.hpp"

namespace proxguard::daemon {

namespace {

/// Every key of the effective configuration with its value as dump_config shows it.
/// `proxguardctl record start DIR`: one Recorder per sensor. One sensor records into DIR
/// itself; several record into DIR/<sensor name>, each a fakenect-format folder with its own
/// frames.csv, all on the host's monotonic clock (the common time base).
class RecordingGroup {
 public:
  RecordingGroup(const std::filesystem::path& dir, const Config& config, int joints) : dir_(dir) {
    for (std::size_t i = 0; i < config.sensors.size(); ++i) {
      RecorderOptions o;
      o.joints = joints;
      const auto part = config.sensors.size() == 1 ? dir : dir / config.sensors[i].name;
      parts_.push_back(std::make_unique<Recorder>(part, o));
      set_.by_sensor[i] = parts_.back().get();
    }
    for (auto& r : parts_) r->start();
  }
  [[nodiscard]] const Pipeline::RecorderSet* set() const noexcept { return &set_; }
  [[nodiscard]] const std::filesystem::path& dir() const noexcept { return dir_; }
  [[nodiscard]] std::uint64_t written() const {
    std::uint64_t n = 0;
    for (const auto& r : parts_) n += r->written();
    return n;
  }
  [[nodiscard]] std::uint64_t dropped() const {
    std::uint64_t n = 0;
    for (const auto& r : parts_) n += r->dropped();
    return n;
  }
  [[nodiscard]] bool failed() const {
    return std::any_of(parts_.begin(), parts_.end(), [](const auto& r) { return r->failed(); });
  }
  /// The first sensor's write error, prefixed with its folder when there are several.
  [[nodiscard]] std::string error() const {
    for (const auto& r : parts_) {
      if (r->failed()) return parts_.size() == 1 ? r->error() : r->dir().string() + ": " + r->error();
    }
    return {};
  }
  /// Stop every recorder (the pipeline has released them); the sums and the first error.
  Recorder::Stats stop() {
    Recorder::Stats all;
    for (auto& r : parts_) {
      const auto st = r->stop();
      all.written += st.written;
      all.dropped += st.dropped;
      if (all.error.empty() && !st.error.empty())
        all.error = parts_.size() == 1 ? st.error : r->dir().string() + ": " + st.error;
    }
    return all;
  }

 private:
  std::filesystem::path dir_;
  std::vector<std::unique_ptr<Recorder>> parts_;
  Pipeline::RecorderSet set_;
};

std::map<std::string, std::string> config_values(const Config& c) {
  std::map<std::string, std::string> values;
  std::stringstream ss(dump_config(c));
  for (std::string line; std::getline(ss, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto colon = line.find(": ");
    if (colon == std::string::npos) continue;
    std::string v = line.substr(colon + 2);
    values[line.substr(0, colon)] = v.substr(0, v.find("  #"));
  }
  return values;
}

/// A dump_config value as JSON: a number, boolean or list when it parses as one, else a string.
nlohmann::json value_json(const std::string& v) {
  nlohmann::json j = YAML::Load(v).IsScalar() ? nlohmann::json::parse(v, nullptr, false) : nlohmann::json(v);
  if (j.is_discarded()) j = v;
  return j;
}

/// Who asked, for the audit lines: "uid=1000 pid=4242".
std::string peer_text(const PeerCred& p) { return fmt::format("uid={} pid={}", p.uid, p.pid); }

/// The episodes of a counter for the log: one starts at a check that finds the counter moved
/// since the previous check, and ends at a check that finds it still; every transition passes a
/// RepeatLimiter (at most one line per 5 s after the first).
struct CounterEpisodes {
  RepeatLimiter limiter{5'000'000'000};
  bool active = false;
  std::uint64_t last = 0;
  /// Whether this check starts or ends an episode (`active` tells which); `d` is the limiter's
  /// decision for that line.
  bool changed(std::uint64_t count, std::int64_t now_ns, RepeatLimiter::Decision& d) {
    const bool moving = count != last;
    last = count;
    if (moving == active) return false;
    active = moving;
    d = limiter.occurred(now_ns);
    return true;
  }
};

class App {
 public:
  explicit App(const AppOptions& options) : options_(options), overrides_(options.overrides) {
    config_ = load_effective_config(options.config_file, overrides_);
    start_config_ = config_;
    init_logging("proxguardd", options.log_level.empty() ? config_.logging.level : options.log_level);
    robot_ = validate_for_start(config_);  // the rules `proxguard config check` applies
    for (const auto& [key, src] : scenario_overrides(config_)) {
      spdlog::info("scenario sets {} = {} ({}{})", key, src.value, src.where,
                   src.replaced.empty() ? "" : "; replaces " + src.replaced);
    }
  }

  int run() {
    std::string sources;
    for (const auto& sc : config_.sensors) {
      sources += (sources.empty() ? "" : ", ") + (config_.sensors.size() == 1
                                                      ? std::string(source_name(sc.source))
                                                      : sc.name + " (" + source_name(sc.source) + ")");
    }
    spdlog::info("proxguardd starting: config {}, robot {} ({} joints, {} cylinders), {} {}",
                 config_.source.string(), robot_.name, robot_.num_joints, robot_.num_cylinders,
                 config_.sensors.size() == 1 ? "source" : "sensors", sources);
    if (config_.realtime.lock_memory) {
      const RtResult r = lock_memory();
      if (!r.ok) {
        if (config_.realtime.policy == RealtimePolicy::kEnforce)
          throw RtError(r.message + " (realtime.policy: enforce)");
        spdlog::warn("{} (realtime.policy: warn, continuing)", r.message);
      }
    }
    // The metrics port is bound before the pipeline starts (a required port that is taken fails
    // the start before the link comes up); it serves once the pipeline exists.
    if (config_.metrics.enabled) bind_metrics();
    if (config_.view.enabled) bind_view();
    pipeline_ = std::make_unique<Pipeline>(config_, robot_, make_sources(config_, robot_));
    for (const auto& w : pipeline_->start()) spdlog::warn("{} (realtime.policy: warn, continuing)", w);
    for (const auto& n : kernel_realtime_notes(config_.realtime)) spdlog::info("real-time: {}", n);
    for (const auto& w : ssm_sensing_shortfalls(robot_, config_.ssm, config_.perception.sensing_range_m,
                                                config_.sensor().fps))
      spdlog::warn("{}", w);
    ControlServerOptions so;
    so.socket_path = config_.control_socket.socket;
    so.group = config_.control_socket.group;
    so.max_request_bytes = static_cast<std::size_t>(config_.control_socket.max_request_bytes);
    so.max_clients = config_.control_socket.max_clients;
    so.idle_timeout_s = config_.control_socket.idle_timeout_s;
    server_ = std::make_unique<ControlServer>(
        so, [this](const ctl::Request& r, const PeerCred& p) { return handle(r, p); });
    // From here the control socket's thread may replace config_ (set, reload): this thread
    // reads it only under app_mutex_, or reads start_config_.
    server_->start();
    spdlog::info("control socket {}", so.socket_path.string());
    if (metrics_) {
      metrics_->start();
      spdlog::info("metrics on http://127.0.0.1:{}/metrics", start_config_.metrics.port);
    }
    if (view_) {
      view_->start();
      spdlog::info("live view on {}", view_->url());
    }
    return loop();
  }

 private:
  /// Loopback only (MetricsServer binds 127.0.0.1): by default the daemon listens on no TCP port.
  /// A port that cannot be bound (another process listens there) is a warning and no metrics,
  /// unless metrics.required: the robot's safety does not depend on the metrics.
  void bind_metrics() {
    MetricsServerOptions mo;
    mo.port = static_cast<std::uint16_t>(config_.metrics.port);
    mo.max_connections = config_.metrics.max_connections;
    mo.idle_timeout =
        std::chrono::milliseconds(static_cast<std::int64_t>(config_.metrics.idle_timeout_s * 1e3));
    try {
      metrics_ = std::make_unique<MetricsServer>(mo, [this] { return metrics_text(); });
    } catch (const std::system_error& e) {
      if (config_.metrics.required) {
        throw Error(std::string(e.what()) + ": cannot serve metrics (metrics.required: true)");
      }
      spdlog::warn("{}: cannot serve metrics; running without them (metrics.required: false)", e.what());
    }
  }

  /// The live view (loopback unless view.address says otherwise). As the metrics: a port that
  /// cannot be bound is a warning and no view, unless view.required.
  void bind_view() {
    ViewServerOptions vo;
    vo.address = config_.view.address;
    vo.port = static_cast<std::uint16_t>(config_.view.port);
    vo.rate_hz = std::min(config_.view.rate_hz, config_.sensor().fps);
    vo.max_points = config_.view.max_points;
    vo.max_connections = config_.view.max_connections;
    vo.max_message_bytes = static_cast<std::size_t>(config_.view.max_message_bytes);
    vo.idle_timeout = std::chrono::milliseconds(static_cast<std::int64_t>(config_.view.idle_timeout_s * 1e3));
    vo.three_dir = config_.view.three_dir;
    try {
      view_ = std::make_unique<ViewServer>(
          vo, [this](ViewFrame& f) { return fill_view_frame(*pipeline_, view_snapshot_, f); });
    } catch (const std::system_error& e) {
      if (config_.view.required)
        throw Error(std::string(e.what()) + ": cannot serve the view (view.required: true)");
      spdlog::warn("{}: cannot serve the view; running without it (view.required: false)", e.what());
      return;
    }
    if (!view_->missing_files().empty()) {
      spdlog::warn("view: cannot read {} (view.three_dir; Debian package libjs-three): the page cannot draw",
                   view_->missing_files());
    }
  }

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
      siginfo_t info{};
      const int sig = sigtimedwait(&set, &info, &timeout);
      if (sig == SIGTERM || sig == SIGINT) {
        spdlog::info("{}: commanding hold and stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
        notifier.stopping();
        break;
      }
      if (sig == SIGHUP) {
        notifier.reloading();
        {
          const std::lock_guard<std::mutex> lock(app_mutex_);  // vs the control socket's thread
          PeerCred sender;
          sender.pid = info.si_pid;
          sender.uid = info.si_uid;
          (void)reload(sender, "SIGHUP");
        }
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
      log_hold_and_mode();
    }
    // The safe state comes first: the pipeline commands hold, waits until the PXI link has
    // written it and closes the link. Only then do the control socket, the metrics endpoint and
    // the recorder stop, so a busy or stuck client can never delay the hold.
    pipeline_->stop();
    spdlog::info("shutdown: hold commanded to the PXI ({} holds sent); stopping the control socket",
                 pipeline_->link_counters().holds_sent);
    {
      const std::lock_guard<std::mutex> lock(app_mutex_);  // waits for a request in progress
      stopping_ = true;
    }
    server_->stop();
    spdlog::info("control socket closed");
    if (metrics_) metrics_->stop();
    if (view_) {
      view_->stop();
      const auto c = view_->counters();
      spdlog::info(
          "view: {} pages and scripts served, {} WebSocket clients, {} frames produced ({:.1f}/s), {} sent, "
          "{} "
          "dropped for slow clients; {} not found, {} bad requests, {} oversized messages",
          c.pages, c.websockets, c.feeds,
          c.feed_seconds > 0.0 ? static_cast<double>(c.feeds) / c.feed_seconds : 0.0, c.frames_sent,
          c.frames_dropped, c.not_found, c.bad_requests, c.oversized_messages);
    }
    if (recording_) {
      // The control thread is joined: nothing feeds the recorder any more.
      const auto st = recording_->stop();
      spdlog::info("recording stopped: {} frames written, {} dropped", st.written, st.dropped);
      recording_.reset();
    }
    const auto& s = pipeline_->stats();
    spdlog::info(
        "summary: {} frames received, {} processed, {} dropped; modes entered: cap {} times, hold {} times; "
        "latency receipt->sent p50 {} us, p99 {} us, p99.9 {} us, max {} us; per hop: {}; deadline misses: "
        "{}; {}",
        s.received.load(), s.processed.load(), s.dropped.load(), s.cap_entries.load(), s.holds.load(),
        s.p50_us.load(), s.p99_us.load(), s.p999_us.load(), s.max_us.load(), describe_hop_latency(s),
        describe_misses(s),
        format_closest_obstacle(s.min_distance_seen_m.load(), s.min_distance_seen_held.load(),
                                s.sensing_range_m.load()));
    shutdown_logging();
    return 0;
  }

  /// Once per second: the sensors' stalls and recoveries and the supervisor's scaling and retreat
  /// lines (the monitor thread never logs itself). Not real-time safe (the main thread only).
  void log_transitions() {
    const auto& s = pipeline_->stats();
    if (pipeline_->num_sensors() > 1) {
      // Each sensor's stall and recovery, named, also when monitor.min_sensors lets the others go on.
      for (int i = 0; i < pipeline_->num_sensors(); ++i) {
        const auto iu = static_cast<std::size_t>(i);
        const bool stalled = s.sensors[iu].stalled.load(std::memory_order_acquire);
        const bool ever = s.sensors[iu].received.load(std::memory_order_relaxed) > 0;
        if (!ever) {
          // A sensor that has delivered nothing after the start-up allowance is named once.
          if (!sensor_silent_logged_[iu] && pipeline_->uptime_s() > kSilentSensorS) {
            sensor_silent_logged_[iu] = true;
            spdlog::warn("sensor {} ({}) has delivered no frame {:.0f} s after the start",
                         start_config_.sensors[iu].name, pipeline_->source_name(i), kSilentSensorS);
          }
          continue;
        }
        if (stalled == sensor_stalled_[iu]) continue;
        sensor_stalled_[iu] = stalled;
        if (stalled) {
          spdlog::warn(
              "sensor {} ({}) stalled: no frame for {} frame periods; {} of {} sensors delivering, {} "
              "required",
              start_config_.sensors[iu].name, pipeline_->source_name(i), start_config_.monitor.stall_frames,
              s.sensors_live.load(), pipeline_->num_sensors(),
              start_config_.monitor.min_sensors == 0 ? pipeline_->num_sensors()
                                                     : start_config_.monitor.min_sensors);
        } else {
          spdlog::info("sensor {} ({}) delivering again", start_config_.sensors[iu].name,
                       pipeline_->source_name(i));
        }
      }
    }
    // Speed scaling of the speed-and-separation supervisor, and retreats from its latched stop:
    // a line when commands start being slowed (let go) and when a check finds none since the
    // previous one (from the counters, so one cycle between two checks is not missed).
    RepeatLimiter::Decision d;
    if (ssm_scaling_log_.changed(s.ssm_scaled_cycles.load(), monotonic_ns(), d) && d.log) {
      if (ssm_scaling_log_.active) {
        const int k = s.ssm_limiting.load();
        const std::string cyl =
            k >= 0 && k < robot_.num_cylinders ? robot_.cylinders[static_cast<std::size_t>(k)].name : "-";
        spdlog::warn(
            "ssm: speed scaling (cylinder {}: separation below the protective separation distance, "
            "scale {:.2f}){}",
            cyl, s.ssm_scale.load(), repeat_suffix(d));
      } else {
        spdlog::info("ssm: speed scaling ended{}", repeat_suffix(d));
      }
    }
    if (ssm_retreat_log_.changed(s.ssm_retreat_cycles.load(), monotonic_ns(), d) && d.log) {
      if (ssm_retreat_log_.active) {
        spdlog::warn("ssm: protective stop: the command retreats from the obstacle, let go{}",
                     repeat_suffix(d));
      } else {
        spdlog::info("ssm: retreat ended{}", repeat_suffix(d));
      }
    }
  }

  /// The hold reason's and the mode's changes, one line each (rate-limited). Called on every
  /// pass of the main loop (at least every 50 ms), so a hold shorter than the 1 s status
  /// interval is logged too. Not real-time safe (logs; the main thread only).
  void log_hold_and_mode() {
    const auto& s = pipeline_->stats();
    const int reason = s.hold_reason.load();
    if (reason != last_reason_) {
      // A flapping cause (a link that keeps dropping) gives one line per interval, with a count.
      // One limiter per reason for the hold lines and one per reason left for the resume lines:
      // a hold for a new reason, and the end of it, are logged at once; repeats of one reason at
      // most once per interval (slot 0, kNone's, serves the start and values outside the
      // enumeration).
      const auto slot_of = [](int r) {
        return r > 0 && r < kNumHoldReasons ? static_cast<std::size_t>(r) : std::size_t{0};
      };
      const std::int64_t now = monotonic_ns();
      if (reason == static_cast<int>(HoldReason::kNone)) {
        const auto d = resume_log_[slot_of(last_reason_)].occurred(now);
        if (d.log) spdlog::info("resumed: pipeline healthy{}", repeat_suffix(d));
      } else {
        const auto d = hold_log_[slot_of(reason)].occurred(now);
        // A recording or a scenario that has ended (sensor.replay.loop / sensor.sim.loop false)
        // stalls the sensor on purpose: one info line, no black box. With several sensors the
        // line names the stalled ones.
        std::string stalled;
        bool stalled_ended = true;
        for (int i = 0; i < pipeline_->num_sensors(); ++i) {
          const auto& ss = s.sensors[static_cast<std::size_t>(i)];
          if (!ss.stalled.load(std::memory_order_acquire)) continue;
          stalled += (stalled.empty() ? "" : ", ") + start_config_.sensors[static_cast<std::size_t>(i)].name;
          stalled_ended = stalled_ended && ss.source_ended.load(std::memory_order_acquire);
        }
        const bool stall = reason == static_cast<int>(HoldReason::kSensorStall) ||
                           reason == static_cast<int>(HoldReason::kSensorError) ||
                           reason == static_cast<int>(HoldReason::kStarting);
        const bool ended =
            reason == static_cast<int>(HoldReason::kSensorStall) && !stalled.empty() && stalled_ended;
        const std::string which = pipeline_->num_sensors() > 1 && stall && !stalled.empty()
                                      ? " (not delivering: " + stalled + ")"
                                      : std::string();
        if (d.log && ended) {
          spdlog::info("hold: {}: the {} source ended{}{}", hold_reason_name(static_cast<HoldReason>(reason)),
                       pipeline_->num_sensors() == 1 ? std::string(pipeline_->source_name()) : stalled, which,
                       repeat_suffix(d));
        } else if (d.log) {
          spdlog::warn("hold: {}{}{}", hold_reason_name(static_cast<HoldReason>(reason)), which,
                       repeat_suffix(d));
        }
        if (d.log && !ended &&
            (reason == static_cast<int>(HoldReason::kDeadlineMisses) ||
             reason == static_cast<int>(HoldReason::kSensorStall))) {
          for (const auto& r : pipeline_->history(16)) spdlog::warn("  {}", format_cycle_record(r));
        }
      }
      last_reason_ = reason;
    }
    const int mode = s.mode.load();
    if (mode != last_mode_) {
      const auto d = mode_log_.occurred(monotonic_ns());
      if (d.log) spdlog::info("mode {}{}", to_string(static_cast<ControllerMode>(mode)), repeat_suffix(d));
      last_mode_ = mode;
    }
  }

  std::string metrics_text() {
    const auto& s = pipeline_->stats();
    metrics::MetricsSnapshot m;
    (void)pipeline_->latency_histogram(m.latency, 200, &m.hop_latency);
    m.deadline_misses = s.deadline_misses.load();
    for (int c = 1; c < kMissCauseCount; ++c) {
      m.misses_by_cause[static_cast<std::size_t>(c)] = s.misses_by_cause[static_cast<std::size_t>(c)].load();
    }
    m.frames_received = s.received.load();
    m.frames_processed = s.processed.load();
    m.frames_dropped = s.dropped.load();
    m.mode = status_mode(s);
    m.hold_reason = static_cast<HoldReason>(s.hold_reason.load());
    m.holds = s.holds.load();
    m.cap_entries = s.cap_entries.load();
    const auto lc = pipeline_->link_counters();
    m.link_connected = lc.connected;
    m.link_reconnects = lc.reconnects;
    std::uint64_t decode_errors = 0;
    for (auto e : lc.decode_errors) decode_errors += e;
    m.link_errors = lc.io_errors + lc.handshake_failures + lc.heartbeat_timeouts + decode_errors;
    m.uptime_s = pipeline_->uptime_s();
    m.obstacle_points = static_cast<std::uint64_t>(s.obstacle_points.load());
    m.hidden_points = static_cast<std::uint64_t>(s.hidden_points.load());
    m.min_obstacle_distance_m = s.min_distance_m.load();
    for (int c = 0; c < robot_.num_cylinders; ++c) {
      const auto cu = static_cast<std::size_t>(c);
      m.cylinders.push_back({robot_.cylinders[cu].name, s.cylinder_min_distance_m[cu].load(),
                             s.cylinder_closing_speed_m_s[cu].load(), s.cylinder_time_to_contact_s[cu].load(),
                             s.cylinder_protective_m[cu].load(), s.cylinder_coverage[cu].load()});
    }
    for (int i = 0; i < pipeline_->num_sensors(); ++i) {
      const auto x = sensor_status(i);
      m.sensors.push_back({x.name, x.connected, x.stalled, x.fused, x.fps, x.received, x.dropped,
                           x.latency_us ? *x.latency_us * 1e-6 : -1.0, x.obstacle_points});
    }
    m.sensors_live = s.sensors_live.load();
    m.ssm_enabled = start_config_.ssm.enabled;
    m.ssm_stopped = s.ssm_stopped.load();
    m.ssm_scale = s.ssm_scale.load();
    m.ssm_stops = s.ssm_stops.load();
    m.ssm_scaled_cycles = s.ssm_scaled_cycles.load();
    m.ssm_retreat_cycles = s.ssm_retreat_cycles.load();
    m.kshp = s.kshp.load();
    m.sensing_range_m = s.sensing_range_m.load();
    m.version = build_version();
    m.commit = build_commit();
    m.process_start_time_s = process_start_time_s();
    return metrics::format_prometheus(m);
  }

  /// Sensor i's figures as the status reports them (the metrics take theirs from here too).
  ctl::StatusSnapshot::SensorStatus sensor_status(int i) const {
    const auto& ss = pipeline_->stats().sensors[static_cast<std::size_t>(i)];
    ctl::StatusSnapshot::SensorStatus x;
    x.name = start_config_.sensors[static_cast<std::size_t>(i)].name;
    x.source = pipeline_->source_name(i);
    x.connected = ss.source_connected.load();
    x.stalled = ss.stalled.load();
    x.fused = ss.fused.load();
    x.fps = ss.fps.load();
    x.received = ss.received.load();
    x.dropped = ss.dropped.load();
    x.errors = ss.source_errors.load();
    const auto lat = ss.latency_us.load();
    if (lat >= 0) x.latency_us = static_cast<double>(lat);
    x.obstacle_points = static_cast<std::uint64_t>(std::max(0, ss.obstacle_points.load()));
    return x;
  }

  nlohmann::json status_json() {
    const auto& s = pipeline_->stats();
    ctl::StatusSnapshot st;
    st.mode = status_mode(s);
    st.hold_reason = hold_reason_name(static_cast<HoldReason>(s.hold_reason.load()));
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
    const auto hop = [&](Hop h) {
      const auto& x = s.hop_latency[static_cast<std::size_t>(h)];
      return ctl::StatusSnapshot::Percentiles{
          static_cast<double>(x.p50_us.load()), static_cast<double>(x.p99_us.load()),
          static_cast<double>(x.p999_us.load()), static_cast<double>(x.max_us.load())};
    };
    st.latency_us.receipt_classified = hop(Hop::kClassify);
    st.latency_us.classified_controlled = hop(Hop::kControl);
    st.latency_us.controlled_sent = hop(Hop::kSend);
    for (int c = 1; c < kMissCauseCount; ++c) {
      st.deadline.causes[miss_cause_name(static_cast<MissCause>(c))] =
          s.misses_by_cause[static_cast<std::size_t>(c)].load();
    }
    st.sensor.fps = s.fps.load();
    st.sensor.connected = true;
    ctl::StatusSnapshot::SourceDetail detail;
    for (int i = 0; i < pipeline_->num_sensors(); ++i) {
      const auto& ss = s.sensors[static_cast<std::size_t>(i)];
      auto x = sensor_status(i);
      st.sensor.source += (i == 0 ? "" : "+") + x.source;
      st.sensor.connected = st.sensor.connected && x.connected;
      if (x.stalled) st.fusion.stalled.push_back(x.name);
      detail.errors += x.errors;
      detail.reconnects += ss.source_reconnects.load();
      detail.reconnect_attempts += ss.source_reconnect_attempts.load();
      detail.backoff_ms = std::max(detail.backoff_ms, ss.source_backoff_ms.load());
      detail.bad_frames += ss.source_bad_frames.load();
      detail.ended = detail.ended || ss.source_ended.load();
      st.sensors.push_back(std::move(x));
    }
    st.fusion.required =
        config_.monitor.min_sensors == 0 ? pipeline_->num_sensors() : config_.monitor.min_sensors;
    st.fusion.live = s.sensors_live.load();
    st.fusion.fused = s.sensors_fused.load();
    for (int c = 0; c < robot_.num_cylinders && c < kMaxCylinders; ++c) {
      st.fusion.cylinders.push_back({robot_.cylinders[static_cast<std::size_t>(c)].name,
                                     s.cylinder_coverage[static_cast<std::size_t>(c)].load()});
    }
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
    st.hidden_points = static_cast<std::uint64_t>(s.hidden_points.load());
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
    st.params_version = s.params_version.load();
    st.link_detail = {lc.commands_sent,
                      lc.commands_dropped_ring_full,
                      lc.commands_dropped_disconnected,
                      lc.commands_dropped_stale_session,
                      lc.commands_dropped_too_old,
                      lc.commands_dropped_invalid,
                      lc.holds_sent,
                      lc.heartbeat_timeouts,
                      decode_errors,
                      lc.states_replayed,
                      lc.states_wrong_joint_count,
                      lc.flood_pauses,
                      lc.flooded};
    st.source_detail = detail;  // summed over the sensors (ended: any; backoff: the longest)
    st.state = {to_string(static_cast<StateVerdict>(s.state_verdict.load())), s.state_age_ms.load(),
                s.states_implausible.load(), s.states_stale.load(), s.states_joint_count.load()};
    st.ssm.enabled = config_.ssm.enabled;
    st.ssm.stopped = s.ssm_stopped.load();
    st.ssm.scale = s.ssm_scale.load();
    const int limiting = s.ssm_limiting.load();
    if (limiting >= 0 && limiting < robot_.num_cylinders)
      st.ssm.limiting = robot_.cylinders[static_cast<std::size_t>(limiting)].name;
    st.ssm.reaction_time_s = s.ssm_reaction_time_s.load();
    st.ssm.stops = s.ssm_stops.load();
    st.ssm.scaled_cycles = s.ssm_scaled_cycles.load();
    st.ssm.retreat_cycles = s.ssm_retreat_cycles.load();
    st.ssm.retreating = s.ssm_retreating.load();
    for (int c = 0; c < robot_.num_cylinders && c < kMaxCylinders; ++c) {
      const auto cu = static_cast<std::size_t>(c);
      ctl::StatusSnapshot::SsmCylinder x;
      x.name = robot_.cylinders[cu].name;
      const double d = s.cylinder_min_distance_m[cu].load();
      if (std::isfinite(d)) x.separation_m = d;
      x.closing_speed_m_s = s.cylinder_closing_speed_m_s[cu].load();
      const double ttc = s.cylinder_time_to_contact_s[cu].load();
      if (std::isfinite(ttc)) x.time_to_contact_s = ttc;
      x.protective_m = s.cylinder_protective_m[cu].load();
      x.stop_m = s.cylinder_stop_m[cu].load();
      st.ssm.cylinders.push_back(std::move(x));
    }
    st.cap_entries = s.cap_entries.load();
    st.constraint_failures = s.constraint_failures.load();
    st.tracking = {s.tracking_error_rad.load(), s.max_tracking_error_rad.load(), s.tracking_faults.load(),
                   s.control_period_s.load() * 1e3};
    st.recording.active = recording_ != nullptr;
    if (recording_) {
      st.recording.dir = recording_->dir().string();
      st.recording.written = recording_->written();
      st.recording.dropped = recording_->dropped();
      if (recording_->failed()) st.recording.error = recording_->error();
    }
    for (const auto& o : overrides_) {
      st.overrides.push_back({o.key, o.value, set_keys_.count(o.key) != 0 ? "set" : "command-line"});
    }
    return ctl::to_json(st);
  }

  /// One key's value before and after a change, for the audit log.
  struct Change {
    std::string key, before, after;
  };

  /// Apply a validated config: run-time keys go to the pipeline (`reply.changed`); changed keys
  /// that need a restart are reported (`reply.restart_required`) and not applied. Returns an
  /// error message, empty on success.
  std::string apply(const Config& next, ctl::ReloadReply& reply, std::vector<Change>& changes) {
    const auto before = config_values(config_);
    const auto after = config_values(next);
    for (const auto& [key, value] : after) {
      const auto it = before.find(key);
      if (it == before.end()) {
        // A key the running configuration does not have (a renamed sensor, sensor: turned into
        // a sensors: list): a structural change, never a run-time one.
        reply.restart_required.push_back(key);
        continue;
      }
      if (it->second == value) continue;
      (is_runtime_key(key) ? reply.changed : reply.restart_required).push_back(key);
      if (is_runtime_key(key)) changes.push_back({key, it->second, value});
    }
    for (const auto& [key, value] : before) {
      if (after.count(key) == 0) reply.restart_required.push_back(key);  // gone from the file
    }
    const std::uint64_t version = ++params_version_;
    if (!pipeline_->submit_params(RuntimeParams::from(next, version))) return "pipeline busy: try again";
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
    reply.params_version = version;
    reply.applied = wait_params_taken(version);
    return {};
  }

  /// Bounded wait (100 ms, three frames at 30 FPS) until the classify thread has taken the
  /// parameters of `version`, so that a status after the reply shows them. False when no frame
  /// took them in time (a stalled sensor): they apply from the next frame.
  bool wait_params_taken(std::uint64_t version) const {
    const auto& s = pipeline_->stats();
    for (int i = 0; i < 50; ++i) {
      if (s.params_version.load(std::memory_order_acquire) >= version) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return s.params_version.load(std::memory_order_acquire) >= version;
  }

  /// The scenario's values (sim source), for the reload reply: a file edit of one of these
  /// keys has no effect while the scenario sets it.
  static std::vector<ctl::ScenarioOverride> scenario_values(const Config& c) {
    std::vector<ctl::ScenarioOverride> list;
    for (const auto& [key, src] : scenario_overrides(c))
      list.push_back({key, src.value, src.where, src.replaced});
    return list;
  }

  /// Re-read the file (proxguardctl reload, SIGHUP from `via`). Accepted changes are audited;
  /// a rejected reload logs its reason at warning level and changes nothing.
  nlohmann::json reload(const PeerCred& peer, const std::string& via) {
    const std::string who = peer_text(peer) + " (" + via + ")";
    std::string error;
    ctl::ReloadReply reply;
    std::vector<Change> changes;
    try {
      Config next = load_effective_config(options_.config_file, overrides_);
      (void)validate_for_start(next);     // the file must still be one the daemon starts with
      validate_with_robot(next, robot_);  // and fit the running robot
      error = apply(next, reply, changes);
      if (error.empty()) reply.scenario_overrides = scenario_values(next);
    } catch (const ConfigError& e) {
      error = e.what();
    }
    if (!error.empty()) {
      spdlog::warn("reload rejected ({}), nothing changed: {}", who, error);
      return ctl::error_reply("reload rejected, nothing changed: " + error);
    }
    for (const auto& c : changes) {
      spdlog::warn("audit: {} reload: {}: {} -> {}", who, c.key, c.before, c.after);
    }
    if (changes.empty()) spdlog::warn("audit: {} reload: no run-time key changed", who);
    for (const auto& k : reply.restart_required) {
      spdlog::warn("reload ({}): {} changed in the file but needs a restart: not applied", who, k);
    }
    return ctl::to_json(reply);
  }

  nlohmann::json set(const ctl::Request& r, const PeerCred& peer) {
    const std::string key = ctl::canonical_key(r.key);
    if (find_schema(key) == nullptr) return ctl::error_reply(key + ": unknown key");
    if (!is_runtime_key(key)) return ctl::error_reply(key + ": needs a restart (not a run-time key)");
    const std::string value = r.value.is_string() ? r.value.get<std::string>() : r.value.dump();
    std::vector<Override> o = overrides_;
    std::erase_if(o, [&](const Override& x) { return x.key == key; });  // the new value replaces it
    o.push_back({key, value});
    try {
      Config next = load_effective_config(options_.config_file, o);
      (void)validate_for_start(next);
      validate_with_robot(next, robot_);
      ctl::ReloadReply applied;
      std::vector<Change> changes;
      const std::string old_value = config_values(config_)[key];
      std::filesystem::path file;
      if (r.persist) {
        // The overrides file first (validated as at start, then renamed into place): a value
        // that cannot be persisted is not applied either.
        file = persist_override(options_.config_file, options_.overrides, key, value,
                                [this](const Config& c) { validate_with_robot(c, robot_); });
      }
      if (const std::string error = apply(next, applied, changes); !error.empty())
        return ctl::error_reply(error);
      ctl::SetReply reply;
      reply.key = key;
      reply.params_version = applied.params_version;
      reply.applied = applied.applied;
      const std::string new_value = config_values(config_)[key];
      reply.value = value_json(new_value);
      overrides_ = o;  // later reloads keep the value
      set_keys_.insert(key);
      if (r.persist) {
        // The file has it now; a --set of the key on the command line would win over the file at
        // reload, so the running value stays in the run-time layer then.
        const bool on_command_line = std::any_of(options_.overrides.begin(), options_.overrides.end(),
                                                 [&](const Override& x) { return x.key == key; });
        if (!on_command_line) std::erase_if(overrides_, [&](const Override& x) { return x.key == key; });
        reply.persisted = true;
        reply.overrides_file = file.string();
        if (on_command_line)
          reply.warning =
              "--set " + key + " on proxguardd's command line wins over the overrides file at start";
      }
      spdlog::warn("audit: {} set {}: {} -> {}{}", peer_text(peer), key, old_value, new_value,
                   r.persist ? " (persisted to " + file.string() + ")" : std::string());
      return ctl::to_json(reply);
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
    const auto values = config_values(config_);
    const auto it = values.find(key);
    if (it == values.end()) return ctl::error_reply(key + ": unknown key");
    return ctl::to_json(ctl::GetReply{key, value_json(it->second), is_runtime_key(key)});
  }

  /// hold / resume: hand the request to the monitor and report the mode once it has taken it
  /// (bounded wait, the monitor ticks every 10 ms); another reason may still hold the arm.
  nlohmann::json operator_hold(bool hold, const PeerCred& peer) {
    const auto& s = pipeline_->stats();
    const bool was = operator_hold_;
    const std::string mode_before(ctl::mode_name(status_mode(s)));
    pipeline_->set_operator_hold(hold);
    operator_hold_ = hold;
    const int op = static_cast<int>(HoldReason::kOperator);
    for (int i = 0; i < 50; ++i) {
      const int reason = s.hold_reason.load();
      if (hold ? reason != static_cast<int>(HoldReason::kNone) : reason != op) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ctl::ModeReply reply{status_mode(s), hold_reason_name(static_cast<HoldReason>(s.hold_reason.load()))};
    spdlog::warn("audit: {} {}: operator_hold {} -> {} (mode {} -> {}, hold reason {})", peer_text(peer),
                 hold ? "hold" : "resume", was, hold, mode_before, ctl::mode_name(reply.mode),
                 reply.hold_reason);
    return ctl::to_json(reply);
  }

  nlohmann::json snapshot(const ctl::Request& r, const PeerCred& peer) {
    ctl::SnapshotReply reply;
    try {
      // The targets first: new regular files only, opened without blocking (a FIFO, a symbolic
      // link or an existing file is refused here, before any waiting).
      std::unique_ptr<NewFile> png, ply;
      if (!r.png.empty()) png = std::make_unique<NewFile>(r.png, "snapshot --png");
      if (!r.ply.empty()) ply = std::make_unique<NewFile>(r.ply, "snapshot --ply");
      Snapshot snap;
      if (!pipeline_->take_snapshot(snap, 1000)) return ctl::error_reply("no classified frame within 1 s");
      if (png) {
        std::vector<std::uint8_t> rgb(static_cast<std::size_t>(snap.width) *
                                      static_cast<std::size_t>(snap.height) * 3);
        colour_labels(snap.labels, snap.cylinder, rgb);
        write_png_rgb8(png->write_path(), snap.width, snap.height, rgb);
      }
      if (ply) {
        write_classification_ply(ply->write_path(), snap.width, snap.height, snap.xyz, snap.labels,
                                 snap.cylinder);
      }
      if (png) png->commit();
      if (ply) ply->commit();
      reply.frame = snap.frame;
      reply.width = snap.width;
      reply.height = snap.height;
      reply.png = r.png;
      reply.ply = r.ply;
    } catch (const std::exception& e) {
      return ctl::error_reply(e.what());
    }
    spdlog::warn("audit: {} snapshot: frame {} written to{}{}", peer_text(peer), reply.frame,
                 reply.png.empty() ? "" : " " + reply.png, reply.ply.empty() ? "" : " " + reply.ply);
    return ctl::to_json(reply);
  }

  nlohmann::json start_recording(const std::string& dir, const PeerCred& peer) {
    if (recording_) return ctl::error_reply("already recording to " + recording_->dir().string());
    try {
      create_new_directory(dir, "record start");  // a new folder only: nothing is overwritten
      try {
        recording_ = std::make_unique<RecordingGroup>(dir, config_, robot_.num_joints);
      } catch (...) {
        recording_.reset();
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);  // the folder created just now
        throw;
      }
    } catch (const std::exception& e) {
      return ctl::error_reply(std::string("record start: ") + e.what());
    }
    if (!pipeline_->set_recorder(recording_->set(), 1000))
      spdlog::warn("recorder switch not acknowledged yet");
    spdlog::warn("audit: {} record start: recording off -> {}", peer_text(peer), dir);
    return ctl::to_json(ctl::RecordStartReply{dir});
  }

  nlohmann::json stop_recording(const PeerCred& peer) {
    if (!recording_) return ctl::error_reply("not recording");
    if (!pipeline_->set_recorder(nullptr, 1000)) {
      return ctl::error_reply("the control thread did not release the recorder; try again");
    }
    const auto st = recording_->stop();
    ctl::RecordStopReply reply{recording_->dir().string(), st.written, st.dropped, st.error};
    spdlog::warn("audit: {} record stop: {} -> recording off ({} frames written, {} dropped{})",
                 peer_text(peer), reply.dir, st.written, st.dropped,
                 st.error.empty() ? "" : ", error: " + st.error);
    recording_.reset();
    if (!st.error.empty()) {
      // A failed write (full disk, I/O error) loses frames: an error, not a normal stop.
      spdlog::error("recording {} stopped after a write failure: {}; {} frames written, {} dropped",
                    reply.dir, st.error, st.written, st.dropped);
      return ctl::error_reply("record stop: recording " + reply.dir + " is incomplete: " + st.error + " (" +
                              std::to_string(st.written) + " frames written, " + std::to_string(st.dropped) +
                              " dropped)");
    }
    return ctl::to_json(reply);
  }

  nlohmann::json handle(const ctl::Request& r, const PeerCred& peer) {
    // The control socket's thread and the main thread (SIGHUP reload) both read and write
    // config_, overrides_, params_version_ and recording_, and both feed the pipeline's
    // parameter ring (one producer at a time): one request at a time (found by ThreadSanitizer).
    const std::lock_guard<std::mutex> lock(app_mutex_);
    if (stopping_) return ctl::error_reply("proxguardd is stopping");
    nlohmann::json reply = dispatch(r, peer);
    if (ctl::is_changing(r.cmd) && !reply.value("ok", false) && r.cmd != ctl::Command::kReload) {
      spdlog::warn("rejected: {} {}: {}", peer_text(peer), ctl::command_name(r.cmd),
                   reply.value("error", ""));
    }
    return reply;
  }

  nlohmann::json dispatch(const ctl::Request& r, const PeerCred& peer) {
    switch (r.cmd) {
      case ctl::Command::kStatus:
        return ctl::ok_reply(nlohmann::json{{"status", status_json()}});
      case ctl::Command::kGet:
        return get(r);
      case ctl::Command::kSet:
        return set(r, peer);
      case ctl::Command::kReload:
        return reload(peer, "proxguardctl reload");
      case ctl::Command::kHold:
        return operator_hold(true, peer);
      case ctl::Command::kResume:
        return operator_hold(false, peer);
      case ctl::Command::kRecordStart:
        return start_recording(r.dir, peer);
      case ctl::Command::kRecordStop:
        return stop_recording(peer);
      case ctl::Command::kSnapshot:
        return snapshot(r, peer);
    }
    return ctl::error_reply("unknown command");
  }

  AppOptions options_;
  std::mutex app_mutex_;  ///< serialises handle() (control socket thread) and SIGHUP reload (main)
  std::vector<Override> overrides_;
  Config config_;  ///< the effective configuration: written under app_mutex_ (set, reload)
  /// The configuration as the daemon started: never written after the constructor, so any
  /// thread (metrics, main-loop logging) reads its start-time keys (sensor names, monitor,
  /// ssm.enabled) without app_mutex_. config_ is for the lock holders only.
  Config start_config_;
  RobotModel robot_;
  std::unique_ptr<Pipeline> pipeline_;
  std::unique_ptr<RecordingGroup> recording_;
  std::unique_ptr<ControlServer> server_;
  std::unique_ptr<MetricsServer> metrics_;
  std::unique_ptr<ViewServer> view_;  ///< after pipeline_: destroyed (stopped) before it
  Snapshot view_snapshot_;            ///< view-feed thread only
  std::uint64_t params_version_ = 0;
  std::set<std::string> set_keys_;  ///< overrides that came from proxguardctl set (status origin)
  bool operator_hold_ = false;
  bool stopping_ = false;  ///< shutting down: requests are refused (under app_mutex_)
  int last_reason_ = -1;
  std::array<bool, kMaxSensors> sensor_stalled_{};        ///< as last logged (log_transitions)
  std::array<bool, kMaxSensors> sensor_silent_logged_{};  ///< "delivered no frame" logged
  static constexpr double kSilentSensorS = 3.0;  ///< start-up allowance before a silent sensor is named
  int last_mode_ = -1;
  /// "hold: <reason>" lines, one limiter per reason.
  std::vector<RepeatLimiter> hold_log_ =
      std::vector<RepeatLimiter>(static_cast<std::size_t>(kNumHoldReasons), RepeatLimiter{5'000'000'000});
  /// "resumed" lines, one limiter per reason the pipeline resumes from.
  std::vector<RepeatLimiter> resume_log_ =
      std::vector<RepeatLimiter>(static_cast<std::size_t>(kNumHoldReasons), RepeatLimiter{5'000'000'000});
  RepeatLimiter mode_log_{5'000'000'000};  ///< "mode <name>" lines
  CounterEpisodes ssm_scaling_log_;        ///< "ssm: speed scaling" lines
  CounterEpisodes ssm_retreat_log_;        ///< "ssm: protective stop: ... retreats" lines
};

}  // namespace

int run_daemon(const AppOptions& options) {
  App app(options);
  return app.run();
}

}  // namespace proxguard::daemon
