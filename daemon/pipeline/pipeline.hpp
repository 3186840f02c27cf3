// The real-time pipeline: per sensor a frame pool, its rings and a capture thread; one classify
// thread for every sensor, the control thread that fuses the sensors' summaries, and the link
// and monitor threads (docs/architecture.md). Construction and start()
// allocate everything; after start() the capture, classify, control and link paths allocate
// nothing, take no locks and block only while waiting for their input.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "link/pxi_link.hpp"
#include "ops/recorder.hpp"
#include "pipeline/doorbell.hpp"
#include "pipeline/realtime.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/control/controller.hpp"
#include "proxguard/control/ssm.hpp"
#include "proxguard/control/state_check.hpp"
#include "proxguard/control/tracking.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/perception/coverage_probe.hpp"
#include "proxguard/protocol/metrics.hpp"
#include "proxguard/rt/deadline.hpp"
#include "proxguard/rt/spsc_ring.hpp"
#include "sources/frame_source.hpp"

namespace proxguard::daemon {

/// The parameters that may change while the daemon runs; they travel to the classify and
/// control threads by value through SPSC rings and are applied between two frames. The
/// defaults are those of a default-constructed Config (no numbers of their own).
struct RuntimeParams {
  std::uint64_t version = 0;
  double kshp = PerceptionConfig{}.kshp;                        ///< perception.kshp
  double sensing_range_m = PerceptionConfig{}.sensing_range_m;  ///< perception.sensing_range_m, metres
  int min_obstacle_points = PerceptionConfig{}.min_obstacle_points;
  double min_obstacle_area_m2 = PerceptionConfig{}.min_obstacle_area_m2;
  ControlConfig control;  ///< controller.*

  /// The run-time keys of `config`, tagged with `version`. Real-time safe (copies scalars).
  static RuntimeParams from(const Config& config, std::uint64_t version = 0) noexcept;
};

/// What the classify thread hands to the control thread (by value).
struct ClassifiedFrame {
  std::uint32_t pool_index = 0;  ///< the raw frame (returned to its sensor's pool by the control thread)
  int sensor = 0;                ///< index into Config::sensors
  ProximitySummary summary;
  /// Per cylinder: the sensing-volume samples this frame sees (CoverageProbe bit masks).
  std::array<std::uint64_t, kMaxCylinders> seen{};
  CycleRecord record;
  std::uint32_t state_session = 0;
  std::uint32_t state_sequence = 0;
  bool have_state = false;
  JointVec q_measured;
};

/// A latest classified frame copied out for `proxguardctl snapshot` and the live view (written
/// by the classify thread on request into a buffer allocated at construction; read by the
/// control-socket or the view thread).
struct Snapshot {
  int width = 0, height = 0;
  std::vector<float> xyz;  ///< base frame, 3 per pixel, NaN when invalid
  std::vector<Label> labels;
  std::vector<std::uint8_t> cylinder;
  std::uint64_t frame = 0;
  std::int64_t receipt_ns = 0;  ///< when the capture thread got the frame (monotonic_ns())
  JointVec q;                   ///< the joint state the cylinders were posed at (latest measured, else home)
  bool have_state = false;      ///< q is a measured joint state
  ProximitySummary summary;     ///< the frame's proximity summary (forces, minimum distances)
};

/// One sensor's counters and latest values. Every field has one writer thread (named).
struct SensorStats {
  std::atomic<std::uint64_t> received{0};           ///< capture
  std::atomic<std::uint64_t> dropped{0};            ///< capture (no free frame, classify ring full)
  std::atomic<std::uint64_t> source_errors{0};      ///< capture
  std::atomic<std::uint64_t> source_bad_frames{0};  ///< capture: unreadable frames (SourceStatus::kBadFrame)
  std::atomic<bool> source_bad{false};              ///< capture: the last frame was unreadable
  std::atomic<std::uint64_t> source_reconnects{0};  ///< capture: reopened (reconnect() succeeded)
  std::atomic<std::uint64_t> source_reconnect_attempts{0};  ///< capture: reconnect() calls
  std::atomic<std::int64_t> source_backoff_ms{0};  ///< capture: wait before the next attempt (0: none)
  std::atomic<bool> source_connected{false};       ///< capture
  std::atomic<bool> source_ended{false};           ///< capture
  std::atomic<double> fps{0.0};                    ///< monitor
  std::atomic<bool> stalled{true};                 ///< monitor: no frame for monitor.stall_frames periods
  std::atomic<std::int64_t> latency_us{-1};        ///< classify: receipt -> classified, newest frame
  std::atomic<int> obstacle_points{0};             ///< control: of its newest summary
  std::atomic<bool> fused{false};                  ///< control: its summary entered the last cycle
};

/// Counters and the latest values, for the status client. Every field has one writer thread,
/// except the frame counters that every capture thread adds to.
struct PipelineStats {
  std::atomic<std::uint64_t> received{0};   ///< capture threads (sum over the sensors)
  std::atomic<std::uint64_t> dropped{0};    ///< capture threads (no free frame, classify ring full)
  std::atomic<std::uint64_t> processed{0};  ///< control: control cycles (one per fused frame set)
  std::atomic<std::uint64_t> classify_errors{0};
  std::array<SensorStats, kMaxSensors> sensors{};  ///< index: Config::sensors
  std::atomic<int> sensors_live{0};                ///< monitor: sensors delivering frames
  std::atomic<int> sensors_fused{0};               ///< control: summaries fused in the last cycle
  /// control: per cylinder, the fraction of its sensing-volume samples that the last cycle's
  /// fused frames see (CoverageProbe; 0-1)
  std::array<std::atomic<double>, kMaxCylinders> cylinder_coverage{};
  std::atomic<int> mode{0};  ///< ControllerMode, written by control
  std::atomic<int> obstacle_points{0};
  std::atomic<int> hidden_points{0};  ///< of obstacle_points, through their hidden segment only
  std::atomic<double> min_distance_m{0.0};
  std::atomic<double> min_distance_seen_m{std::numeric_limits<double>::infinity()};  ///< over the run
  std::atomic<bool> min_distance_seen_held{false};  ///< control: the controller held in that frame
  /// control: per cylinder, latest frame (+infinity: no obstacle); entries past the robot's unused
  std::array<std::atomic<double>, kMaxCylinders> cylinder_min_distance_m{};
  std::atomic<std::uint64_t> holds{0};  ///< monitor: times the pipeline entered hold after running
  std::atomic<double> kshp{0.0};        ///< as applied by classify
  std::atomic<double> sensing_range_m{0.0};
  std::atomic<std::uint64_t> params_version{0};
  std::atomic<std::uint64_t> cap_entries{0};
  std::atomic<std::uint64_t> constraint_failures{0};
  std::atomic<std::uint64_t> tracking_faults{0};    ///< control: tracking supervisor faults
  std::atomic<double> tracking_error_rad{0.0};      ///< control: last |commanded - measured|
  std::atomic<double> max_tracking_error_rad{0.0};  ///< control: largest, over the run
  std::atomic<double> control_period_s{0.0};        ///< control: step length of the last cycle
  std::atomic<int> state_verdict{static_cast<int>(StateVerdict::kNone)};  ///< control: last check
  std::atomic<std::uint64_t> states_implausible{0};  ///< control: states rejected as implausible
  std::atomic<std::uint64_t> states_stale{0};        ///< control: cycles with a stale / replayed state
  std::atomic<std::uint64_t> states_joint_count{0};  ///< control: cycles with a wrong joint count
  std::atomic<double> state_age_ms{0.0};             ///< control: age of the newest state, last cycle
  std::atomic<double> fps{0.0};                      ///< monitor: control cycles per second
  std::atomic<std::uint64_t> deadline_misses{0};
  std::atomic<int> consecutive_misses{0};
  std::atomic<int> hold_reason{static_cast<int>(HoldReason::kStarting)};
  std::atomic<bool> running{false};  ///< first command sent
  std::atomic<std::int64_t> p50_us{0}, p99_us{0}, p999_us{0}, max_us{0};
  std::atomic<std::int64_t> last_latency_us{-1};  ///< monitor: receipt -> sent of the newest sent cycle
  std::atomic<std::uint64_t> latency_count{0};
  /// Per hop (index: Hop): p50, p99, p99.9 and max in microseconds (monitor).
  struct HopLatency {
    std::atomic<std::int64_t> p50_us{0}, p99_us{0}, p999_us{0}, max_us{0};
    std::atomic<std::int64_t> last_latency_us{-1};  ///< monitor: receipt -> sent of the newest sent cycle
  };
  std::array<HopLatency, kHopCount> hop_latency{};
  /// Deadline misses per cause (index: MissCause; [0] stays 0) (monitor).
  std::array<std::atomic<std::uint64_t>, kMissCauseCount> misses_by_cause{};
  std::atomic<std::uint64_t> records_dropped{0};  ///< control: cycle records the monitor never saw
  // Speed and separation monitoring (control thread).
  std::atomic<bool> ssm_stopped{false};              ///< protective stop latched
  std::atomic<std::uint64_t> ssm_stops{0};           ///< protective stops entered
  std::atomic<std::uint64_t> ssm_scaled_cycles{0};   ///< commands slowed by the supervisor
  std::atomic<std::uint64_t> ssm_retreat_cycles{0};  ///< commands a latched stop let go as retreats
  std::atomic<bool> ssm_retreating{false};           ///< the last command went as a retreat
  std::atomic<double> ssm_scale{1.0};                ///< scale of the last command (1: unchanged)
  std::atomic<int> ssm_limiting{-1};                 ///< cylinder that set it (-1: none)
  std::atomic<double> ssm_reaction_time_s{0.0};      ///< T_r used
  /// Per cylinder: the obstacle's closing speed (m/s, filtered), time to contact (s, +inf when
  /// not closing), and the protective separation distance S_p and stop distance (m; 0 without an
  /// obstacle).
  std::array<std::atomic<double>, kMaxCylinders> cylinder_closing_speed_m_s{};
  std::array<std::atomic<double>, kMaxCylinders> cylinder_time_to_contact_s{};
  std::array<std::atomic<double>, kMaxCylinders> cylinder_protective_m{};
  std::array<std::atomic<double>, kMaxCylinders> cylinder_stop_m{};
};

class Pipeline {
 public:
  /// Allocates per sensor the pool, the rings and the classifier, then the controller.
  /// `sources` holds one source per Config::sensors entry, in order. Throws Error.
  Pipeline(const Config& config, const RobotModel& robot, std::vector<std::unique_ptr<FrameSource>> sources);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  /// Start the threads; each applies its CPU and priority. Throws RtError when a step fails
  /// under realtime.policy: enforce; under warn the messages are returned to be logged once.
  std::vector<std::string> start();

  /// Command hold, let the link send it, then stop and join every thread. Not real-time safe.
  void stop();

  /// Hand new run-time parameters to the classify and control threads (control-socket thread).
  /// Returns false when the rings are full (try again). Real-time safe.
  bool submit_params(const RuntimeParams& params) noexcept;

  /// Operator hold / resume (control-socket thread).
  void set_operator_hold(bool hold) noexcept { operator_hold_.store(hold, std::memory_order_release); }

  /// Ask the classify thread for a snapshot of the next classified frame; waits up to timeout.
  /// Callers on several threads (control socket, view) take turns (a mutex the classify thread
  /// never sees). Not real-time safe.
  bool take_snapshot(Snapshot& out, int timeout_ms);
  /// The robot model and configuration the pipeline runs with (immutable after construction).
  [[nodiscard]] const RobotModel& robot() const noexcept { return robot_; }
  [[nodiscard]] const Config& config() const noexcept { return config_; }

  [[nodiscard]] const PipelineStats& stats() const noexcept { return stats_; }
  [[nodiscard]] PxiLinkCounters link_counters() const { return link_->counters(); }
  [[nodiscard]] bool link_connected() const noexcept { return link_->connected(); }
  /// The source kind of sensor `i` ("freenect", "replay", "sim").
  [[nodiscard]] const char* source_name(int i = 0) const noexcept {
    return sensors_[static_cast<std::size_t>(i)]->source->name();
  }
  [[nodiscard]] int num_sensors() const noexcept { return static_cast<int>(sensors_.size()); }
  [[nodiscard]] std::vector<ThreadReport> threads() const;
  [[nodiscard]] int num_joints() const noexcept { return robot_.num_joints; }
  /// Latest measured joint state and commanded target (for status). Not real-time safe.
  void joints(std::vector<double>& measured, std::vector<double>& commanded) const;
  /// The black box: the last n cycle records (monitor thread owns the ring; copied under the
  /// monitor's snapshot lock). Not real-time safe.
  std::vector<CycleRecord> history(std::size_t n) const;
  /// Seconds since start().
  [[nodiscard]] double uptime_s() const noexcept;

  /// Recorders by sensor index (nullptr: that sensor is not recorded).
  struct RecorderSet {
    std::array<Recorder*, kMaxSensors> by_sensor{};
  };
  /// Start feeding each sensor's frames to its recorder of `set` (nullptr: stop). Returns once
  /// the control thread has switched (bounded wait), so stopped recorders may be destroyed
  /// afterwards. `set` must outlive its use. Control-socket thread only; not real-time safe.
  bool set_recorder(const RecorderSet* set, int timeout_ms);

  /// A copy of the Prometheus latency histogram (receipt -> written to the socket) and, when
  /// `hops` is given, of the per-hop histograms (index: Hop), taken by the monitor thread on
  /// request; false when it did not answer within timeout_ms. Not real-time safe (metrics
  /// server thread).
  bool latency_histogram(metrics::LatencyHistogram& out, int timeout_ms,
                         std::array<metrics::LatencyHistogram, kHopCount>* hops = nullptr) const;

 private:
  struct Sensor;
  void capture_loop(Sensor& sensor, SensorStats& stats);
  void classify_loop();
  struct ClassifyState;
  /// Classify thread: classify pool frame `idx` of sensor `s` and hand it to the control thread.
  void classify_frame(int s, std::uint32_t idx, ClassifyState& cs) noexcept;
  void control_loop();
  struct ControlState;
  /// Control thread without a frame: acknowledge the recorder request, wait, pass a monitor hold on.
  void control_idle(std::uint32_t token, double dt, ControlState& st) noexcept;
  /// Control thread: the newest joint state's freshness and plausibility check, PXI session
  /// resynchronisation and tracking supervision; puts the state used into `in`; returns whether
  /// to hold.
  bool control_supervise(ClassifiedFrame& in, ControlState& st) noexcept;
  /// Control thread: the state check's verdict -> the latched state fault and the stats.
  void control_state_fault(StateVerdict verdict, std::uint32_t link_session, ControlState& st) noexcept;
  /// Control thread: the obstacles' motion and the supervisor's protective stop of this frame
  /// (before the controller's step); `period_s` is the command period.
  void control_ssm_stop(const ClassifiedFrame& in, double step_s, double period_s) noexcept;
  /// Control thread: the supervisor's speed scaling of the step's command (after the step).
  bool control_ssm_scale(const ClassifiedFrame& in, double step_s, double dt, const JointVec& q_before,
                         const JointVec& v_before, ControllerOutput& out) noexcept;
  /// T_r of the supervisor: sensor latency + the age of the oldest fused summary + measured
  /// receipt -> sent p99.9 (at least ssm.min_processing_s) + one PXI segment. Control thread.
  double ssm_reaction_time(double dt) const noexcept;
  /// Control thread: this step's length (time since the previous step, within [0.1, 1] frame periods).
  double control_step_length(double dt, ControlState& st) noexcept;
  /// Control thread: the frame's obstacle figures into its record and the stats; returns its obstacle points.
  int publish_control_stats(ClassifiedFrame& in, const ControllerOutput& out) noexcept;
  /// Control thread: hand the command to the link (or request hold) and note whether it is sent.
  void control_send(ClassifiedFrame& in, const ControllerOutput& out, bool hold, double dt,
                    ControlState& st) noexcept;
  /// Control thread: copy the frame into its sensor's recorder slot of `set` (never waits).
  void control_record(const RecorderSet* set, const ClassifiedFrame& in, ctl::Mode mode, double tilt_rad,
                      const std::array<double, kMaxJoints>& commanded) noexcept;
  /// Control thread: keep a frame as its sensor's newest; returns whether it starts a cycle (its
  /// sensor is the first, in configuration order, that is delivering frames).
  bool control_collect(const ClassifiedFrame& in, ControlState& st) noexcept;
  /// Control thread: fuse the newest summaries that arrived within one frame period of `in`'s
  /// into `in.summary`, with the coverage and the per-sensor figures.
  void control_fuse(ClassifiedFrame& in, ControlState& st) noexcept;
  void monitor_loop();
  void thread_setup(const std::string& name, const ThreadConfig& tc);
  void publish_monitor();

  Config config_;
  RobotModel robot_;
  std::unique_ptr<PxiLink> link_;

  /// One configured sensor: its source, frame pool (raw frames, 640x480, 64-byte aligned,
  /// allocated once), rings and classifier.
  struct Sensor {
    Sensor(const SensorConfig& config, std::unique_ptr<FrameSource> source, std::size_t pool_size,
           const Config& all, int num_cylinders);
    ~Sensor();
    Sensor(const Sensor&) = delete;
    Sensor& operator=(const Sensor&) = delete;
    SensorConfig config;
    std::unique_ptr<FrameSource> source;
    std::vector<std::uint16_t*> pool;
    std::vector<CycleRecord> pool_records;
    SpscRing<std::uint32_t> free_ring;       ///< control -> capture (return ring)
    SpscRing<std::uint32_t> frame_ring;      ///< capture -> classify
    SpscRing<std::int64_t> receipt_ring;     ///< capture -> monitor (host receipt times)
    std::unique_ptr<Classifier> classifier;  ///< classify thread
    CoverageProbe probe;                     ///< classify thread
    Iso3 base_from_sensor = Iso3::Identity();
    std::int64_t period_ns = 0;  ///< 1 / fps
  };
  std::vector<std::unique_ptr<Sensor>> sensors_;
  Doorbell frame_bell_;                        ///< every capture thread rings it; the classify thread waits
  SpscRing<ClassifiedFrame> classified_ring_;  ///< classify -> control
  Doorbell classified_bell_;
  SpscRing<CycleRecord> record_ring_;  ///< control -> monitor (completed cycle records)
  SpscRing<RuntimeParams> params_to_classify_;
  SpscRing<RuntimeParams> params_to_control_;

  // Classify-thread state.
  ForceTable force_table_;
  ClassifyParams classify_params_;
  LinkFrames frames_;
  std::atomic<bool> snapshot_requested_{false};
  std::atomic<bool> snapshot_ready_{false};
  Snapshot snapshot_;  ///< written by classify while requested && !ready, then read by the socket thread
  std::mutex snapshot_mutex_;  ///< take_snapshot() callers (non-real-time threads) one at a time

  // Control-thread state.
  std::unique_ptr<Controller> controller_;
  std::unique_ptr<SsmSupervisor> ssm_;  ///< speed and separation monitoring (config ssm)
  std::unique_ptr<ObstacleMotionFilter> motion_;
  double fused_age_s_ = 0.0;  ///< control thread: the oldest fused summary's age before the leading frame
  LatestValue<std::array<double, kMaxJoints>> commanded_;

  // Recording: the control thread copies frames into the recorders' slots (never waits).
  std::atomic<const RecorderSet*> recorder_request_{nullptr};  ///< written by the socket thread
  std::atomic<std::uint64_t> recorder_epoch_{0};               ///< socket thread: one per set_recorder()
  std::atomic<std::uint64_t> recorder_epoch_done_{0};  ///< control thread: epoch of the last frame done

  // Monitor.
  DeadlineMonitor monitor_;
  /// The black box copied out by the monitor thread on request (monitor thread writes while
  /// history_requested_ && !history_ready_; the socket thread reads after history_ready_).
  std::atomic<bool> history_requested_{false};
  std::atomic<bool> history_ready_{false};
  std::vector<CycleRecord> history_copy_;
  metrics::LatencyHistogram prom_latency_;                             ///< monitor thread
  metrics::LatencyHistogram prom_latency_copy_;                        ///< written by monitor on request
  std::array<metrics::LatencyHistogram, kHopCount> prom_hops_{};       ///< monitor thread, per Hop
  std::array<metrics::LatencyHistogram, kHopCount> prom_hops_copy_{};  ///< written by monitor on request
  mutable std::atomic<bool> prom_requested_{false};
  mutable std::atomic<bool> prom_ready_{false};
  CycleJoiner joiner_;  ///< monitor: records waiting for the link's outcome (written / dropped)
  std::atomic<bool> operator_hold_{false};
  std::atomic<bool> tracking_fault_{false};  ///< control -> monitor (hold reason tracking)
  std::atomic<int> state_fault_{0};          ///< control -> monitor: HoldReason of the state check
  std::atomic<bool> ssm_stop_{false};        ///< control -> monitor (hold reason ssm)
  std::atomic<bool> hold_{true};             ///< monitor -> control: command hold

  PipelineStats stats_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> link_stop_{false};
  std::int64_t start_ns_ = 0;
  std::vector<std::thread> threads_;
  std::thread link_thread_;
  mutable std::mutex setup_mutex_;  ///< start-up only
  std::vector<ThreadReport> reports_;
  std::vector<std::string> setup_errors_;
};

/// CLOCK_MONOTONIC in nanoseconds (the same clock as PxiLink::now_ns()).
std::int64_t monotonic_ns() noexcept;

}  // namespace proxguard::daemon
