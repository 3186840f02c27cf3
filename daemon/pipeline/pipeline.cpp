#include "pipeline/pipeline.hpp"

#include <time.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "proxguard/core/error.hpp"
#include "proxguard/core/mode.hpp"
#include "proxguard/model/joint_interpolation.hpp"
#include "proxguard/perception/fusion.hpp"

namespace proxguard::daemon {

namespace {

constexpr int kSensorWidth = 640;
constexpr int kSensorHeight = 480;
/// Shortest control step, as a fraction of the frame period (frames that arrive in a burst).
constexpr double kMinStepFraction = 0.1;

std::size_t pow2_at_least(std::size_t n) {
  std::size_t c = 2;
  while (c < n) c <<= 1U;
  return c;
}

JointVec to_joint_vec(const MeasuredJointState& s) {
  JointVec q(s.joint_count);
  for (int i = 0; i < s.joint_count; ++i) q(i) = s.position_rad[static_cast<std::size_t>(i)];
  return q;
}

void sleep_until_ns(std::int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000), static_cast<long>(t_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

Pipeline::Sensor::Sensor(const SensorConfig& sc, std::unique_ptr<FrameSource> src, std::size_t pool_size,
                         const Config& all, int num_cylinders)
    : config(sc),
      source(std::move(src)),
      free_ring(pow2_at_least(pool_size + 1)),
      frame_ring(pow2_at_least(pool_size + 1)),
      receipt_ring(256),
      probe(sc.camera, kSensorWidth, kSensorHeight, sc.format, DepthGate::from(all.perception)),
      base_from_sensor(sc.pose.isometry()),
      period_ns(static_cast<std::int64_t>(1e9 / sc.fps)) {
  if (!source) throw Error("pipeline: no source for sensor " + sc.name);
  pool.resize(pool_size, nullptr);
  pool_records.resize(pool_size);
  for (std::size_t i = 0; i < pool_size; ++i) {
    pool[i] = static_cast<std::uint16_t*>(
        std::aligned_alloc(64, kSensorWidth * kSensorHeight * sizeof(std::uint16_t)));
    if (pool[i] == nullptr) throw Error("pipeline: cannot allocate the frame pool of sensor " + sc.name);
    std::memset(pool[i], 0, kSensorWidth * kSensorHeight * sizeof(std::uint16_t));  // prefault
    if (!free_ring.try_push(static_cast<std::uint32_t>(i))) throw Error("pipeline: free ring too small");
  }
  const Camera camera(sc.camera, kSensorWidth, kSensorHeight, all.perception.decimate);
  classifier = std::make_unique<Classifier>(camera, kSensorWidth, kSensorHeight, all.perception.decimate,
                                            sc.format, DepthGate::from(all.perception), num_cylinders);
}

Pipeline::Sensor::~Sensor() {
  for (auto* f : pool) std::free(f);
}

Pipeline::Pipeline(const Config& config, const RobotModel& robot,
                   std::vector<std::unique_ptr<FrameSource>> sources)
    : config_(config),
      robot_(robot),
      classified_ring_(pow2_at_least(static_cast<std::size_t>(config.realtime.frame_pool_size) *
                                         std::max<std::size_t>(1, config.sensors.size()) +
                                     1)),
      record_ring_(256),
      params_to_classify_(4),
      params_to_control_(4),
      monitor_([&] {
        DeadlineParams p;
        p.budget_ns = static_cast<std::int64_t>(config.monitor.budget_ms * 1e6);
        p.frame_period_ns = static_cast<std::int64_t>(1e9 / config.sensor().fps);
        p.sensors = static_cast<int>(config.sensors.size());
        for (std::size_t i = 0; i < config.sensors.size() && i < p.sensor_period_ns.size(); ++i)
          p.sensor_period_ns[i] = static_cast<std::int64_t>(1e9 / config.sensors[i].fps);
        p.min_sensors = config.monitor.min_sensors;
        p.stall_frames = config.monitor.stall_frames;
        p.hold_after_consecutive_misses = config.monitor.hold_after_consecutive_misses;
        p.history = config.monitor.history;
        return p;
      }()),
      joiner_(64, 2 * static_cast<std::int64_t>(config.monitor.budget_ms * 1e6)) {
  if (sources.size() != config.sensors.size() || sources.empty() ||
      sources.size() > static_cast<std::size_t>(kMaxSensors)) {
    throw Error("pipeline: " + std::to_string(sources.size()) + " sources for " +
                std::to_string(config.sensors.size()) + " configured sensors");
  }
  const auto n = static_cast<std::size_t>(config.realtime.frame_pool_size);
  link_ = std::make_unique<PxiLink>(config.link, robot.num_joints);
  for (std::size_t i = 0; i < sources.size(); ++i) {
    sources[i]->attach_joint_state(&link_->joint_state());
    sensors_.push_back(
        std::make_unique<Sensor>(config.sensors[i], std::move(sources[i]), n, config, robot.num_cylinders));
  }
  classify_params_ = ClassifyParams::from(config.perception);
  force_table_.build(SigmoidForceLaw{1.0, config.perception.sensing_range_m, 6.0},
                     config.perception.sensing_range_m);
  controller_ = std::make_unique<Controller>(robot_, config.control);
  ssm_ = std::make_unique<SsmSupervisor>(robot_, config.ssm);
  motion_ = std::make_unique<ObstacleMotionFilter>(config.ssm.motion_alpha, config.ssm.motion_beta);
  history_copy_.reserve(static_cast<std::size_t>(config.monitor.history));
  std::array<double, kMaxJoints> home{};
  for (int i = 0; i < robot.num_joints; ++i) home[static_cast<std::size_t>(i)] = robot.home(i);
  commanded_.write(home);
  for (auto& d : stats_.cylinder_min_distance_m) d.store(std::numeric_limits<double>::infinity());
  stats_.kshp.store(config.perception.kshp);
  stats_.sensing_range_m.store(config.perception.sensing_range_m);
  const Classifier& first = *sensors_.front()->classifier;
  snapshot_.width = first.width();
  snapshot_.height = first.height();
  snapshot_.xyz.resize(first.pixels() * 3);
  snapshot_.labels.resize(first.pixels());
  snapshot_.cylinder.resize(first.pixels());
}

Pipeline::~Pipeline() { stop(); }

void Pipeline::thread_setup(const std::string& name, const ThreadConfig& tc) {
  prefault_stack();
  const RtResult r = configure_current_thread(name, tc);
  const ThreadReport report = describe_current_thread(name);
  const std::lock_guard<std::mutex> lock(setup_mutex_);  // start-up only
  if (!r.ok) setup_errors_.push_back(r.message);
  reports_.push_back(report);
}

std::vector<std::string> Pipeline::start() {
  start_ns_ = monotonic_ns();
  for (std::size_t i = 0; i < sensors_.size(); ++i) {
    sensors_[i]->source->start();
    stats_.sensors[i].source_connected.store(true);
  }
  link_thread_ = std::thread([this] {
    thread_setup("link", config_.realtime.link);
    link_->run();
  });
  for (std::size_t i = 0; i < sensors_.size(); ++i) {
    threads_.emplace_back([this, i] { capture_loop(*sensors_[i], stats_.sensors[i]); });
  }
  threads_.emplace_back([this] { classify_loop(); });
  threads_.emplace_back([this] { control_loop(); });
  threads_.emplace_back([this] { monitor_loop(); });
  // Wait until every thread has reported its set-up (start-up only; bounded).
  const std::size_t expected = sensors_.size() + 4;
  for (int i = 0; i < 500; ++i) {
    {
      const std::lock_guard<std::mutex> lock(setup_mutex_);
      if (reports_.size() == expected) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::vector<std::string> errors;
  {
    const std::lock_guard<std::mutex> lock(setup_mutex_);
    errors = setup_errors_;
  }
  if (!errors.empty() && config_.realtime.policy == RealtimePolicy::kEnforce) {
    stop();
    std::string all;
    for (const auto& e : errors) all += (all.empty() ? "" : "; ") + e;
    throw RtError("real-time set-up failed (realtime.policy: enforce): " + all);
  }
  return errors;
}

void Pipeline::stop() {
  if (threads_.empty() && !link_thread_.joinable()) return;
  // Safe state first: the controller stops commanding motion at once (hold_), then the stages
  // stop. The explicit hold to the PXI is requested only after the control thread has been
  // joined: the link's command ring has one producer, the control thread, and the join hands
  // that role to this thread (found by ThreadSanitizer: requesting it earlier made two
  // producers race on the ring).
  hold_.store(true, std::memory_order_release);
  stop_.store(true, std::memory_order_release);
  frame_bell_.ring();
  classified_bell_.ring();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
  const std::uint64_t holds_before = link_->counters().holds_sent;
  (void)link_->request_hold(PxiHoldReason::kShutdown);
  for (int i = 0; i < 100 && link_->connected() && link_->counters().holds_sent == holds_before; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  link_->stop();
  if (link_thread_.joinable()) link_thread_.join();
}

RuntimeParams RuntimeParams::from(const Config& config, std::uint64_t version) noexcept {
  RuntimeParams p;
  p.version = version;
  p.kshp = config.perception.kshp;
  p.sensing_range_m = config.perception.sensing_range_m;
  p.min_obstacle_points = config.perception.min_obstacle_points;
  p.min_obstacle_area_m2 = config.perception.min_obstacle_area_m2;
  p.control = config.control;
  return p;
}

bool Pipeline::submit_params(const RuntimeParams& params) noexcept {
  if (!params_to_classify_.try_push(params)) return false;
  // The control ring has the same capacity and the same producer, so it has room too.
  (void)params_to_control_.try_push(params);
  return true;
}

// --- capture: the source fills pool frames; indices go to classify --------------------------
void Pipeline::capture_loop(Sensor& sensor, SensorStats& ss) {
  // One capture thread per sensor, all with realtime.capture's CPU and priority; the name
  // carries the sensor's when there are several ("capture-side").
  thread_setup(sensors_.size() == 1 ? std::string("capture") : "capture-" + sensor.config.name,
               config_.realtime.capture);
  FrameSource* const source = sensor.source.get();
  auto& pool = sensor.pool;
  const int period_ms = static_cast<int>(1000.0 / sensor.config.fps);
  std::uint32_t spare = 0;
  bool have_spare = sensor.free_ring.try_pop(spare);
  std::uint64_t seq = 0;
  constexpr std::int64_t kFirstBackoffNs = 100'000'000;  // 0.1 s, doubling up to 2 s
  constexpr std::int64_t kMaxBackoffNs = 2'000'000'000;
  std::int64_t backoff_ns = kFirstBackoffNs;
  int timeouts = 0;  // consecutive kTimeout results
  const int lost_after = source->lost_after_timeouts();
  while (!stop_.load(std::memory_order_acquire)) {
    if (!have_spare) have_spare = sensor.free_ring.try_pop(spare);
    std::uint16_t* filled = nullptr;
    FrameMeta meta;
    SourceStatus st = source->next(have_spare ? pool[spare] : nullptr, &filled, meta, 2 * period_ms);
    const std::int64_t now = monotonic_ns();
    if (st == SourceStatus::kFrame || st == SourceStatus::kDropped) {
      stats_.received.fetch_add(1, std::memory_order_relaxed);
      ss.received.fetch_add(1, std::memory_order_relaxed);
      (void)sensor.receipt_ring.try_push(now);
      backoff_ns = kFirstBackoffNs;
      timeouts = 0;
      ss.source_backoff_ms.store(0, std::memory_order_relaxed);
      if (ss.source_bad.load(std::memory_order_relaxed)) {
        ss.source_bad.store(false, std::memory_order_release);
        ss.source_connected.store(true, std::memory_order_release);
      }
    } else if (st == SourceStatus::kTimeout) {
      // A device that stays silent is treated as lost (the monitor holds after 2 periods anyway).
      if (lost_after > 0 && ++timeouts >= lost_after) st = SourceStatus::kError;
    }
    if (st == SourceStatus::kFrame) {
      // The spare (if any) now belongs to the source; `filled` is the frame to classify.
      have_spare = false;
      std::uint32_t idx = 0;
      for (std::uint32_t i = 0; i < pool.size(); ++i) {
        if (pool[i] == filled) idx = i;
      }
      CycleRecord& r = sensor.pool_records[idx];
      r = CycleRecord{};
      r.frame = ++seq;
      r.device_timestamp = meta.device_timestamp;
      r.receipt_ns = now;
      if (sensor.frame_ring.try_push(idx)) {
        frame_bell_.ring();
      } else {
        stats_.dropped.fetch_add(1, std::memory_order_relaxed);
        ss.dropped.fetch_add(1, std::memory_order_relaxed);
        // The frame is free again: it becomes the spare (this thread is the free ring's
        // consumer, never its producer; the spare was handed to the source above).
        spare = idx;
        have_spare = true;
      }
    } else if (st == SourceStatus::kDropped) {
      if (have_spare) have_spare = false;  // taken by the source as its next buffer
      stats_.dropped.fetch_add(1, std::memory_order_relaxed);
      ss.dropped.fetch_add(1, std::memory_order_relaxed);
    } else if (st == SourceStatus::kBadFrame) {
      // An unreadable frame (a FIFO, an empty or corrupt file): counted, reported as a source
      // error, and the next attempt waits (back-off 0.1 s doubling to 2 s, reset by a good
      // frame), so capture neither blocks nor spins.
      ss.source_bad_frames.fetch_add(1, std::memory_order_relaxed);
      ss.source_errors.fetch_add(1, std::memory_order_relaxed);
      ss.source_bad.store(true, std::memory_order_release);
      ss.source_connected.store(false, std::memory_order_release);
      ss.source_backoff_ms.store(backoff_ns / 1'000'000, std::memory_order_relaxed);
      const std::int64_t until = now + backoff_ns;
      while (!stop_.load(std::memory_order_acquire) && monotonic_ns() < until) {
        sleep_until_ns(std::min(until, monotonic_ns() + 50'000'000));
      }
      backoff_ns = std::min(backoff_ns * 2, kMaxBackoffNs);
    } else if (st == SourceStatus::kEnd) {
      ss.source_ended.store(true, std::memory_order_release);
      ss.source_connected.store(false, std::memory_order_release);
      // A finished recording is a stalled sensor: the monitor holds; try again slowly.
      sleep_until_ns(now + 200'000'000);
    } else if (st == SourceStatus::kError) {
      // Device lost: reconnect with exponential back-off (0.1 s, 0.2 s, ... 2 s), reset by the
      // next frame. The wait is cut into slices so that stop() is not delayed by it.
      ss.source_errors.fetch_add(1, std::memory_order_relaxed);
      ss.source_connected.store(false, std::memory_order_release);
      ss.source_backoff_ms.store(backoff_ns / 1'000'000, std::memory_order_relaxed);
      const std::int64_t until = now + backoff_ns;
      while (!stop_.load(std::memory_order_acquire) && monotonic_ns() < until) {
        sleep_until_ns(std::min(until, monotonic_ns() + 50'000'000));
      }
      if (stop_.load(std::memory_order_acquire)) break;
      backoff_ns = std::min(backoff_ns * 2, kMaxBackoffNs);
      timeouts = 0;
      ss.source_reconnect_attempts.fetch_add(1, std::memory_order_relaxed);
      if (source->reconnect()) {
        ss.source_reconnects.fetch_add(1, std::memory_order_relaxed);
        ss.source_connected.store(true, std::memory_order_release);
        if (!have_spare) have_spare = sensor.free_ring.try_pop(spare);  // never overwrite a held spare
      }
    }
  }
  source->stop();
}

// --- classify: labels + proximity summary per frame -------------------------------------------
namespace {
/// Longest interval the body model is moved or padded over (a stale joint state or frame does
/// not grow the self-filter without bound): 100 ms, three frames at 30 Hz.
constexpr std::int64_t kMaxBodyShiftNs = 100'000'000;
}  // namespace

/// The classify thread's own state across frames (allocated before the loop).
struct Pipeline::ClassifyState {
  explicit ClassifyState(const RobotModel& robot)
      : q_body(robot.home), qdot_body(JointVec::Zero(robot.num_joints)), q(robot.home) {}
  std::array<CylinderPose, kMaxCylinders> cylinders{};
  std::array<BodyCapsulePose, kMaxBodyCapsules> bodies{};  // the self-filter (perception.self_filter)
  LinkFrames body_frames;                                  // the body model at the frame's time
  JointVec q_body;                                         // the joint state at the frame's time
  JointVec qdot_body;                                      // and the joint velocities then
  std::array<MeasuredJointState, PxiLink::kJointStateHistory> recent{};  // the link's history
  std::array<TimedJointState, PxiLink::kJointStateHistory + 1> timed{};  // it + the latest state
  JointVec q;
  ClassifiedFrame out;
};

void Pipeline::classify_loop() {
  thread_setup("classify", config_.realtime.classify);
  ClassifyState cs(robot_);
  const int n = static_cast<int>(sensors_.size());
  int next = 0;  // round robin: no sensor's frames wait behind another's burst
  while (!stop_.load(std::memory_order_acquire)) {
    const std::uint32_t token = frame_bell_.token();
    std::uint32_t idx = 0;
    int from = -1;
    for (int k = 0; k < n && from < 0; ++k) {
      const int s = (next + k) % n;
      if (sensors_[static_cast<std::size_t>(s)]->frame_ring.try_pop(idx)) from = s;
    }
    if (from < 0) {
      (void)frame_bell_.wait(token, 100'000'000);
      continue;
    }
    next = (from + 1) % n;
    // Parameters change between frames, never inside one.
    RuntimeParams p;
    while (params_to_classify_.try_pop(p)) {
      classify_params_.kshp = p.kshp;
      classify_params_.sensing_range_m = p.sensing_range_m;
      classify_params_.min_obstacle_points = p.min_obstacle_points;
      classify_params_.min_obstacle_area_m2 = p.min_obstacle_area_m2;
      force_table_.build(SigmoidForceLaw{1.0, p.sensing_range_m, 6.0}, p.sensing_range_m);
      stats_.kshp.store(p.kshp, std::memory_order_relaxed);
      stats_.sensing_range_m.store(p.sensing_range_m, std::memory_order_relaxed);
      stats_.params_version.store(p.version, std::memory_order_release);
    }
    classify_frame(from, idx, cs);
  }
}

void Pipeline::classify_frame(int s, std::uint32_t idx, ClassifyState& cs) noexcept {
  Sensor& sensor = *sensors_[static_cast<std::size_t>(s)];
  const Iso3& base_from_sensor = sensor.base_from_sensor;
  const Iso3 sensor_from_base = base_from_sensor.inverse();
  ClassifiedFrame& out = cs.out;
  MeasuredJointState state;
  out.have_state = link_->joint_state().read(state) && state.joint_count == robot_.num_joints;
  if (out.have_state) {
    cs.q = to_joint_vec(state);
    out.state_session = state.session_id;
    out.state_sequence = state.sequence;
  }
  forward_kinematics(robot_, cs.q, frames_);
  for (int c = 0; c < robot_.num_cylinders; ++c) {
    const auto& spec = robot_.cylinders[static_cast<std::size_t>(c)];
    auto& cp = cs.cylinders[static_cast<std::size_t>(c)];
    cp.cylinder_from_sensor = cylinder_frame(robot_, frames_, c).inverse() * base_from_sensor;
    cp.radius_m = spec.radius_m;
    cp.length_m = spec.length_m;
  }
  int num_bodies = 0;
  if (config_.perception.self_filter) {
    // Latency compensation of the body model (docs/perception.md, "Self-filter"): the joint
    // state at the frame's receipt time, interpolated between the link's recent joint states
    // of this session (first order from the nearest one outside them, at most
    // kMaxBodyShiftNs), then every capsule padded by its link's speed times the frame's age
    // (receipt -> now, at most kMaxBodyShiftNs). Without a joint state, the last pose (or
    // home) at rest.
    const std::int64_t frame_ns = sensor.pool_records[idx].receipt_ns;
    const std::int64_t age_ns = std::clamp(monotonic_ns() - frame_ns, std::int64_t{0}, kMaxBodyShiftNs);
    bool have_body_state = false;
    if (out.have_state) {
      std::size_t m = 0;
      auto add = [&](const MeasuredJointState& js) {
        if (js.session_id != state.session_id || js.joint_count != robot_.num_joints) return;
        cs.timed[m].t_ns = static_cast<std::int64_t>(js.received_ns);
        cs.timed[m].position_rad = js.position_rad;
        cs.timed[m].velocity_rad_s = js.velocity_rad_s;
        ++m;
      };
      add(state);
      const std::size_t n = link_->joint_state_history().newest(cs.recent);
      for (std::size_t k = 0; k < n; ++k) add(cs.recent[k]);
      have_body_state = joint_state_at(std::span<const TimedJointState>(cs.timed.data(), m), frame_ns,
                                       kMaxBodyShiftNs, robot_.num_joints, cs.q_body, cs.qdot_body);
    }
    if (!have_body_state) cs.q_body = cs.q;
    forward_kinematics(robot_, cs.q_body, cs.body_frames);
    num_bodies = pose_body_capsules(robot_, cs.body_frames, sensor_from_base, cs.bodies);
    if (have_body_state) {
      pad_body_capsules_for_motion(
          robot_, cs.body_frames, cs.qdot_body, static_cast<double>(age_ns) * 1e-9,
          std::span<BodyCapsulePose>(cs.bodies.data(), static_cast<std::size_t>(num_bodies)));
    }
  }
  // Per-pixel outputs only for a pending snapshot (of the first sensor); every other frame
  // needs the summary only.
  const bool take_snapshot = s == 0 && snapshot_requested_.load(std::memory_order_acquire) &&
                             !snapshot_ready_.load(std::memory_order_acquire);
  const std::span<const std::uint16_t> raw(sensor.pool[idx],
                                           static_cast<std::size_t>(kSensorWidth * kSensorHeight));
  const std::span<const CylinderPose> cylinders(cs.cylinders.data(),
                                                static_cast<std::size_t>(robot_.num_cylinders));
  const auto status = sensor.classifier->classify(
      raw, base_from_sensor, cylinders,
      std::span<const BodyCapsulePose>(cs.bodies.data(), static_cast<std::size_t>(num_bodies)), force_table_,
      classify_params_, out.summary, ClassifyImpl::kSimd,
      take_snapshot ? PixelOutputs::kStore : PixelOutputs::kSummaryOnly);
  if (status != ClassifyStatus::kOk) stats_.classify_errors.fetch_add(1, std::memory_order_relaxed);
  // What of each sensing volume this frame sees (status and metrics: coverage).
  for (int c = 0; c < robot_.num_cylinders; ++c) {
    out.seen[static_cast<std::size_t>(c)] = sensor.probe.seen(
        raw, cylinders[static_cast<std::size_t>(c)], classify_params_.kshp, classify_params_.sensing_range_m);
  }
  out.record = sensor.pool_records[idx];
  out.record.classified_ns = monotonic_ns();
  out.record.sensor = static_cast<std::uint8_t>(s);
  out.q_measured = cs.q;
  out.sensor = s;
  stats_.sensors[static_cast<std::size_t>(s)].latency_us.store(
      (out.record.classified_ns - out.record.receipt_ns) / 1000, std::memory_order_relaxed);
  if (take_snapshot) {
    sensor.classifier->base_points(base_from_sensor, std::span<float>(snapshot_.xyz));
    const auto labels = sensor.classifier->labels();
    const auto deciding = sensor.classifier->deciding_cylinder();
    std::copy(labels.begin(), labels.end(), snapshot_.labels.begin());
    std::copy(deciding.begin(), deciding.end(), snapshot_.cylinder.begin());
    snapshot_.frame = out.record.frame;
    snapshot_.receipt_ns = out.record.receipt_ns;
    snapshot_.q = cs.q;
    snapshot_.have_state = out.have_state;
    snapshot_.summary = out.summary;
    snapshot_ready_.store(true, std::memory_order_release);
  }
  out.pool_index = idx;
  // Cannot fail: the ring holds more entries than the pools have frames, and every entry
  // carries a pool frame. The control thread returns the frame to its pool.
  (void)classified_ring_.try_push(out);
  classified_bell_.ring();
}

// --- control: modes, repulsive + preparatory terms, projection, limits -------------------------
/// The control thread's state across frames (its own; no other thread reads it).
struct Pipeline::ControlState {
  ControlState(const TrackingParams& tp, const RobotModel& robot, const StateCheckParams& sp)
      : last_command(robot.home), q_state(robot.home), tracking(tp), checker(robot, sp) {}
  bool was_holding = true;
  bool synchronised = false;  ///< the controller was reset from a checked state of `session`
  std::uint32_t session = 0;  ///< PXI session the controller is synchronised with
  std::array<double, kMaxJoints> commanded{};
  JointVec last_command;  ///< what the PXI was last told to do
  JointVec q_state;       ///< the last joint state that passed the check
  TrackingSupervisor tracking;
  StateChecker checker;
  HoldReason state_fault = HoldReason::kNone;  ///< latched until a run of checked states
  std::int64_t last_step_ns = 0;               ///< when the previous step ran (0: none yet)
  // Fusion: each sensor's newest classified frame and the summaries of the cycle's fusion.
  std::array<ClassifiedFrame, kMaxSensors> latest{};
  std::array<bool, kMaxSensors> have{};
  std::array<ProximitySummary, kMaxSensors> fuse_in{};
  ctl::Mode last_mode = ctl::Mode::kHold;  ///< of the last cycle (recorded with the other sensors' frames)
  double last_tilt_rad = 0.0;
};

namespace {
/// The check's bound on |measured - last command|: the tracking bound, plus the braking distance
/// of the fastest joint (the PXI brakes at a_max when told to hold) and one step at v_max (of
/// the slowest sensor's frame period: any sensor may lead the cycles).
StateCheckParams state_check_params(const Config& config, const RobotModel& robot) {
  StateCheckParams p;
  p.max_age_ns = static_cast<std::int64_t>(config.monitor.max_state_age_ms * 1e6);
  double braking = 0.0;
  double step = 0.0;
  for (int j = 0; j < robot.num_joints; ++j) {
    const auto& l = robot.limits[static_cast<std::size_t>(j)];
    braking =
        std::max(braking, l.velocity_max_rad_s * l.velocity_max_rad_s / (2.0 * l.acceleration_max_rad_s2));
    for (const SensorConfig& sc : config.sensors) step = std::max(step, l.velocity_max_rad_s / sc.fps);
  }
  p.max_command_error_rad = config.monitor.max_tracking_error_rad + braking + step;
  return p;
}

JointStateSample to_sample(const MeasuredJointState& m) {
  JointStateSample s;
  s.session_id = m.session_id;
  s.sequence = m.sequence;
  s.pxi_timestamp_ns = m.pxi_timestamp_ns;
  s.received_ns = static_cast<std::int64_t>(m.received_ns);
  s.joint_count = m.joint_count;
  s.position_rad = m.position_rad;
  s.velocity_rad_s = m.velocity_rad_s;
  return s;
}
}  // namespace

void Pipeline::control_loop() {
  thread_setup("control", config_.realtime.control);
  const double dt = 1.0 / config_.sensor().fps;
  ClassifiedFrame in;
  ControllerOutput out;
  TrackingParams tp;
  tp.max_error_rad = config_.monitor.max_tracking_error_rad;
  ControlState st(tp, robot_, state_check_params(config_, robot_));
  JointVec q_before = robot_.home, v_before = JointVec::Zero(robot_.num_joints);
  while (!stop_.load(std::memory_order_acquire)) {
    const std::uint32_t token = classified_bell_.token();
    if (!classified_ring_.try_pop(in)) {
      control_idle(token, dt, st);
      continue;
    }
    // The request's epoch first, then the request (set_recorder stores them the other way round).
    const std::uint64_t epoch = recorder_epoch_.load(std::memory_order_acquire);
    const RecorderSet* rec = recorder_request_.load(std::memory_order_acquire);
    Sensor& sensor = *sensors_[static_cast<std::size_t>(in.sensor)];
    if (!control_collect(in, st)) {
      // A frame of a sensor that does not lead the cycles: kept for the next cycle's fusion,
      // recorded with the last cycle's controller state, returned to its pool.
      control_record(rec, in, st.last_mode, st.last_tilt_rad, st.commanded);
      (void)sensor.free_ring.try_push(in.pool_index);  // cannot fail: one slot per pool frame
      recorder_epoch_done_.store(epoch, std::memory_order_release);
      continue;
    }
    // The command period is the leading sensor's frame period.
    const double period_s = 1.0 / sensor.config.fps;
    control_fuse(in, st);
    RuntimeParams p;
    while (params_to_control_.try_pop(p)) (void)controller_->set_params(p.control);
    const double step_s = control_step_length(period_s, st);
    control_ssm_stop(in, step_s, period_s);
    // A fault holds before the step; a latched protective stop after it, unless the command
    // retreats (control_ssm_scale; ssm.hpp).
    bool hold = control_supervise(in, st);
    controller_->set_hold(hold);
    q_before = controller_->last_command();  // fixed-capacity vectors: no allocation
    v_before = controller_->last_velocity();
    const auto status = controller_->step(in.summary, in.q_measured, step_s, out);
    bool ssm_hold = false;
    if (!hold) ssm_hold = control_ssm_scale(in, step_s, period_s, q_before, v_before, out);
    ssm_stop_.store(ssm_hold, std::memory_order_release);
    hold = hold || ssm_hold;
    in.record.controlled_ns = monotonic_ns();
    in.record.mode = static_cast<std::uint8_t>(out.mode);
    in.record.status = static_cast<std::uint8_t>(status);
    (void)publish_control_stats(in, out);
    control_send(in, out, hold, period_s, st);
    st.last_mode = hold                               ? ctl::Mode::kHold
                   : out.mode == ControllerMode::kCap ? ctl::Mode::kCap
                                                      : ctl::Mode::kNormal;
    st.last_tilt_rad = out.tilt_rad;
    // The recording keeps the leading sensor's own frame figures (the fused ones are in the
    // status and the metrics).
    ClassifiedFrame& own = st.latest[static_cast<std::size_t>(in.sensor)];
    own.record = in.record;
    own.q_measured = in.q_measured;
    control_record(rec, own, st.last_mode, st.last_tilt_rad, st.commanded);
    (void)sensor.free_ring.try_push(in.pool_index);  // cannot fail: one slot per pool frame
    recorder_epoch_done_.store(epoch, std::memory_order_release);
    stats_.processed.fetch_add(1, std::memory_order_relaxed);
    if (!record_ring_.try_push(in.record)) stats_.records_dropped.fetch_add(1, std::memory_order_relaxed);
  }
}

bool Pipeline::control_collect(const ClassifiedFrame& in, ControlState& st) noexcept {
  const auto s = static_cast<std::size_t>(in.sensor);
  st.latest[s] = in;  // fixed-size copy (no allocation)
  st.have[s] = true;
  stats_.sensors[s].obstacle_points.store(in.summary.obstacle_points, std::memory_order_relaxed);
  // The first sensor, in configuration order, whose newest frame is at most 1.5 of its frame
  // periods older than this one leads: its frames start the cycles. When it stalls, the next
  // one takes over at its next frame.
  for (std::size_t k = 0; k < s; ++k) {
    if (st.have[k] && in.record.receipt_ns - st.latest[k].record.receipt_ns <= sensors_[k]->period_ns * 3 / 2)
      return false;
  }
  return true;
}

void Pipeline::control_fuse(ClassifiedFrame& in, ControlState& st) noexcept {
  // Every sensor's newest summary received within 1.5 of its frame periods of the leading
  // frame (the leading one itself included) is fused (fusion.hpp): a healthy sensor whose frames
  // arrive just after the leader's, with some jitter, stays in; a summary older than that
  // belongs to a stalled or lagging sensor and is left out, and the coverage drops with it.
  // The oldest fused summary's age (before the leading frame) is added to the supervisor's
  // reaction time (ssm_reaction_time).
  std::size_t m = 0;
  std::array<std::uint64_t, kMaxCylinders> seen{};
  std::int64_t oldest_ns = 0;
  for (std::size_t k = 0; k < sensors_.size(); ++k) {
    const ClassifiedFrame& f = st.latest[k];
    const std::int64_t gap = in.record.receipt_ns - f.record.receipt_ns;
    const bool use = st.have[k] && std::abs(gap) <= sensors_[k]->period_ns * 3 / 2;
    stats_.sensors[k].fused.store(use, std::memory_order_relaxed);
    if (!use) continue;
    oldest_ns = std::max(oldest_ns, gap);
    st.fuse_in[m++] = f.summary;
    for (std::size_t c = 0; c < seen.size(); ++c) seen[c] |= f.seen[c];
  }
  fused_age_s_ = static_cast<double>(oldest_ns) * 1e-9;
  if (m > 1) fuse_proximity(std::span<const ProximitySummary>(st.fuse_in.data(), m), in.summary);
  in.seen = seen;
  in.record.fused = static_cast<std::uint8_t>(m);
  stats_.sensors_fused.store(static_cast<int>(m), std::memory_order_relaxed);
  for (int c = 0; c < robot_.num_cylinders && c < kMaxCylinders; ++c) {
    const auto cu = static_cast<std::size_t>(c);
    stats_.cylinder_coverage[cu].store(CoverageProbe::fraction(seen[cu]), std::memory_order_relaxed);
  }
}

void Pipeline::control_idle(std::uint32_t token, double dt, ControlState& st) noexcept {
  // Idle: not using any recorder now, so acknowledge the requested one.
  recorder_epoch_done_.store(recorder_epoch_.load(std::memory_order_acquire), std::memory_order_release);
  // No frame: while the monitor holds (stall, link down), make sure the PXI holds too.
  if (!classified_bell_.wait(token, static_cast<std::int64_t>(dt * 1e9)) &&
      hold_.load(std::memory_order_acquire) && !st.was_holding) {
    (void)link_->request_hold(PxiHoldReason::kFault);
    st.was_holding = true;
  }
}

void Pipeline::control_state_fault(StateVerdict verdict, std::uint32_t link_session,
                                   ControlState& st) noexcept {
  stats_.state_verdict.store(static_cast<int>(verdict), std::memory_order_relaxed);
  if (is_implausible(verdict)) {
    st.state_fault = HoldReason::kStateImplausible;
    stats_.states_implausible.fetch_add(1, std::memory_order_relaxed);
  } else if (verdict == StateVerdict::kJointCount) {
    st.state_fault = HoldReason::kStateJointCount;
    stats_.states_joint_count.fetch_add(1, std::memory_order_relaxed);
  } else if (verdict == StateVerdict::kStale || verdict == StateVerdict::kNotAdvancing ||
             (verdict == StateVerdict::kNone && link_session != 0 && st.synchronised)) {
    // kNone with the link up after a first synchronisation: a session that streams no state.
    st.state_fault = HoldReason::kStateStale;
    stats_.states_stale.fetch_add(1, std::memory_order_relaxed);
  } else if (verdict == StateVerdict::kOk) {
    st.state_fault = HoldReason::kNone;  // a run of restart_after checked states
  }
  state_fault_.store(static_cast<int>(st.state_fault), std::memory_order_release);
}

bool Pipeline::control_supervise(ClassifiedFrame& in, ControlState& st) noexcept {
  // The newest joint state, checked (state_check.hpp): fresh, of the link's current session,
  // advancing, plausible. Only a checked state reaches the controller and the tracking
  // supervision; otherwise this cycle holds and the controller sees the last checked state.
  MeasuredJointState raw;
  const JointStateSample sample = link_->joint_state().read(raw) ? to_sample(raw) : JointStateSample{};
  const std::uint32_t link_session = link_->session_id();
  const bool same_session = st.synchronised && sample.session_id == st.session;
  const auto now = static_cast<std::int64_t>(PxiLink::now_ns());
  const StateVerdict verdict =
      st.checker.check(sample, now, link_session, same_session ? &st.last_command : nullptr);
  control_state_fault(verdict, link_session, st);
  stats_.state_age_ms.store(
      sample.session_id != 0 ? static_cast<double>(now - sample.received_ns) * 1e-6 : 0.0,
      std::memory_order_relaxed);
  const bool usable = verdict == StateVerdict::kOk;
  if (usable) {
    for (int i = 0; i < robot_.num_joints; ++i)
      st.q_state(i) = sample.position_rad[static_cast<std::size_t>(i)];
  }
  in.q_measured = st.q_state;
  in.have_state = usable;
  in.state_session = sample.session_id;
  in.state_sequence = sample.sequence;
  if (!usable) return true;
  // A new PXI session (first connection or a reconnect), after a run of checked states:
  // resynchronise from the measured state (the nominal pose stays); nothing computed for the
  // old session is ever sent.
  bool resynchronised = false;
  if (!same_session) {
    (void)controller_->reset(st.q_state);
    st.tracking.reset();
    st.session = sample.session_id;
    st.synchronised = true;
    st.last_command = controller_->last_command();
    resynchronised = true;
  }
  // Tracking supervision (tracking.hpp): the measured pose must follow the last command; a
  // fault holds at once (this cycle sends nothing) and tells the monitor (reason tracking).
  // When the held arm is at rest the controller restarts from where the arm is.
  const bool was_faulted = st.tracking.faulted();
  const bool faulted = st.tracking.update(st.last_command, st.q_state, !st.was_holding && !resynchronised);
  if (faulted != was_faulted) {
    if (faulted) {
      stats_.tracking_faults.fetch_add(1, std::memory_order_relaxed);
    } else {
      (void)controller_->reset(st.q_state);
      st.last_command = controller_->last_command();
    }
    tracking_fault_.store(faulted, std::memory_order_release);
  }
  stats_.tracking_error_rad.store(st.tracking.error_rad(), std::memory_order_relaxed);
  stats_.max_tracking_error_rad.store(st.tracking.max_error_rad(), std::memory_order_relaxed);
  return hold_.load(std::memory_order_acquire) || st.tracking.faulted();
}

double Pipeline::ssm_reaction_time(double dt) const noexcept {
  const double processing = static_cast<double>(stats_.p999_us.load(std::memory_order_relaxed)) * 1e-6;
  return config_.ssm.sensor_latency_s + fused_age_s_ + std::max(config_.ssm.min_processing_s, processing) +
         dt;
}

void Pipeline::control_ssm_stop(const ClassifiedFrame& in, double step_s, double period_s) noexcept {
  motion_->update(in.summary, step_s);
  std::array<double, kMaxCylinders> closing{};
  for (int c = 0; c < robot_.num_cylinders && c < kMaxCylinders; ++c) {
    const ObstacleMotion& m = motion_->cylinder(c);
    const auto cu = static_cast<std::size_t>(c);
    closing[cu] = m.closing_speed_m_s;
    stats_.cylinder_closing_speed_m_s[cu].store(m.closing_speed_m_s, std::memory_order_relaxed);
    stats_.cylinder_time_to_contact_s[cu].store(m.time_to_contact_s, std::memory_order_relaxed);
  }
  // For controller.repulsion velocity (the SR the classify thread applies).
  controller_->set_closing_speeds(closing, stats_.sensing_range_m.load(std::memory_order_relaxed));
  if (!config_.ssm.enabled) return;
  const double t_r = ssm_reaction_time(period_s);
  SsmAssessment a;
  const bool was = ssm_->stopped();
  const bool stop = ssm_->update_stop(in.summary, *motion_, controller_->last_command(),
                                      controller_->last_velocity(), t_r, a);
  if (stop && !was) stats_.ssm_stops.fetch_add(1, std::memory_order_relaxed);
  stats_.ssm_stopped.store(stop, std::memory_order_relaxed);
  stats_.ssm_reaction_time_s.store(t_r, std::memory_order_relaxed);
  for (int c = 0; c < a.num_cylinders; ++c) {
    const auto cu = static_cast<std::size_t>(c);
    stats_.cylinder_stop_m[cu].store(a.cylinders[cu].active ? a.cylinders[cu].stop_distance_m : 0.0,
                                     std::memory_order_relaxed);
  }
}

bool Pipeline::control_ssm_scale(const ClassifiedFrame& in, double step_s, double dt,
                                 const JointVec& q_before, const JointVec& v_before,
                                 ControllerOutput& out) noexcept {
  if (!config_.ssm.enabled) return false;
  SsmAssessment a;
  const double scale = ssm_->scale_for(in.summary, *motion_, q_before, v_before, out.q_command, step_s,
                                       ssm_reaction_time(dt), a);
  if (a.hold) {
    // Held: nothing is sent and the PXI holds; the controller's own state brakes to rest at the
    // joints' limits, so that its next command starts next to where the PXI holds the arm.
    controller_->scale_command(0.0, step_s, out);
  } else if (scale < 1.0) {
    controller_->scale_command(scale, step_s, out);
    stats_.ssm_scaled_cycles.fetch_add(1, std::memory_order_relaxed);
  }
  if (a.retreat) stats_.ssm_retreat_cycles.fetch_add(1, std::memory_order_relaxed);
  stats_.ssm_retreating.store(a.retreat, std::memory_order_relaxed);
  stats_.ssm_scale.store(scale, std::memory_order_relaxed);
  stats_.ssm_limiting.store(a.limiting, std::memory_order_relaxed);
  for (int c = 0; c < a.num_cylinders; ++c) {
    const auto cu = static_cast<std::size_t>(c);
    stats_.cylinder_protective_m[cu].store(a.cylinders[cu].active ? a.cylinders[cu].protective_m : 0.0,
                                           std::memory_order_relaxed);
  }
  return a.hold;
}

double Pipeline::control_step_length(double dt, ControlState& st) noexcept {
  // Step length: the time since the previous step, at most the frame period. A frame that
  // comes late does not get a longer step (the PXI's segment is one period long), and frames
  // that come in a burst (a stage catching up after being starved) get short ones, so the
  // commanded path never runs faster than the joint limits allow in wall-clock time; before,
  // every frame of a burst advanced the command by a whole period and the arm fell behind.
  const std::int64_t step_ns = monotonic_ns();
  double step_s = dt;
  if (st.last_step_ns != 0) {
    step_s = std::clamp(static_cast<double>(step_ns - st.last_step_ns) * 1e-9, kMinStepFraction * dt, dt);
  }
  st.last_step_ns = step_ns;
  stats_.control_period_s.store(step_s, std::memory_order_relaxed);
  return step_s;
}

int Pipeline::publish_control_stats(ClassifiedFrame& in, const ControllerOutput& out) noexcept {
  if (out.projection != ProjectionStatus::kConverged)
    stats_.constraint_failures.fetch_add(1, std::memory_order_relaxed);
  // Distinct obstacle pixels (a pixel in the bands of two cylinders counts in both cylinders'
  // obstacle_points but once here).
  const int obstacle_points = in.summary.obstacle_points;
  double min_d = std::numeric_limits<double>::infinity();
  for (int c = 0; c < in.summary.num_cylinders; ++c) {
    const auto& cp = in.summary.cylinders[static_cast<std::size_t>(c)];
    if (cp.min_distance_m < min_d) min_d = cp.min_distance_m;
    stats_.cylinder_min_distance_m[static_cast<std::size_t>(c)].store(cp.min_distance_m,
                                                                      std::memory_order_relaxed);
  }
  in.record.obstacle_points = obstacle_points;
  in.record.min_distance_m = static_cast<float>(min_d);
  stats_.obstacle_points.store(obstacle_points, std::memory_order_relaxed);
  stats_.hidden_points.store(in.summary.hidden_points, std::memory_order_relaxed);
  stats_.min_distance_m.store(min_d, std::memory_order_relaxed);
  if (min_d < stats_.min_distance_seen_m.load(std::memory_order_relaxed)) {
    stats_.min_distance_seen_m.store(min_d, std::memory_order_relaxed);
    stats_.min_distance_seen_held.store(out.mode == ControllerMode::kHold, std::memory_order_relaxed);
  }
  const int previous_mode = stats_.mode.exchange(static_cast<int>(out.mode), std::memory_order_relaxed);
  if (out.mode == ControllerMode::kCap && previous_mode != static_cast<int>(ControllerMode::kCap)) {
    stats_.cap_entries.fetch_add(1, std::memory_order_relaxed);
  }
  return obstacle_points;
}

void Pipeline::control_send(ClassifiedFrame& in, const ControllerOutput& out, bool hold, double dt,
                            ControlState& st) noexcept {
  if (hold) {
    if (!st.was_holding) (void)link_->request_hold(PxiHoldReason::kFault);
    st.was_holding = true;
    in.record.expect_send = false;
    return;
  }
  st.was_holding = false;
  PxiLinkCommand cmd;
  cmd.kind = PxiLinkRequest::kCommand;
  cmd.mode = PxiMode::kTrack;
  cmd.joint_count = robot_.num_joints;
  cmd.session_id = in.state_session;
  cmd.state_sequence = in.state_sequence;
  cmd.segment_duration_s = dt;
  cmd.created_ns = static_cast<std::uint64_t>(in.record.controlled_ns);
  cmd.source_timestamp_ns = static_cast<std::uint64_t>(in.record.receipt_ns);
  for (int i = 0; i < robot_.num_joints; ++i) {
    cmd.position_rad[static_cast<std::size_t>(i)] = out.q_command(i);
    cmd.velocity_rad_s[static_cast<std::size_t>(i)] = out.v_command(i);
    st.commanded[static_cast<std::size_t>(i)] = out.q_command(i);
  }
  st.last_command = out.q_command;
  commanded_.write(st.commanded);
  // The link thread writes it at once (eventfd wake-up) and reports the write time through
  // PxiLink::pop_sent(); the monitor completes the record with it.
  in.record.expect_send = true;
  if (!link_->submit(cmd)) in.record.not_sent = MissCause::kNotSentRingFull;
  stats_.running.store(true, std::memory_order_relaxed);
}

void Pipeline::control_record(const RecorderSet* set, const ClassifiedFrame& in, ctl::Mode mode,
                              double tilt_rad, const std::array<double, kMaxJoints>& commanded) noexcept {
  // Recording (proxguardctl record): copy into the sensor's recorder slot, never wait. Each
  // sensor's frames.csv carries its own frame's obstacle figures and the controller's state.
  if (set == nullptr) return;
  Recorder* rec = set->by_sensor[static_cast<std::size_t>(in.sensor)];
  if (rec == nullptr) return;
  RecordedFrame meta;
  meta.frame = in.record.frame;
  meta.wall_time_s = static_cast<double>(in.record.receipt_ns) * 1e-9;  // one clock for every sensor
  meta.device_timestamp = static_cast<std::uint32_t>(in.record.device_timestamp);
  meta.mode = mode;
  for (int i = 0; i < robot_.num_joints; ++i)
    meta.measured_rad[static_cast<std::size_t>(i)] = in.q_measured(i);
  meta.commanded_rad = commanded;
  meta.perception_us = static_cast<double>(in.record.classified_ns - in.record.receipt_ns) * 1e-3;
  const std::int64_t controlled =
      in.record.controlled_ns != 0 ? in.record.controlled_ns : in.record.classified_ns;
  meta.control_us = static_cast<double>(controlled - in.record.classified_ns) * 1e-3;
  meta.latency_us = static_cast<double>(controlled - in.record.receipt_ns) * 1e-3;
  meta.obstacle_points = static_cast<std::uint64_t>(std::max(0, in.summary.obstacle_points));
  double min_d = std::numeric_limits<double>::infinity();
  for (int c = 0; c < in.summary.num_cylinders; ++c)
    min_d = std::min(min_d, in.summary.cylinders[static_cast<std::size_t>(c)].min_distance_m);
  meta.min_distance_m = min_d;
  meta.tilt_rad = tilt_rad;
  // The closest cylinder's obstacle motion and the supervisor's scale (this thread's stores).
  double closest = std::numeric_limits<double>::infinity();
  meta.closing_speed_m_s = 0.0;
  for (int c = 0; c < robot_.num_cylinders && c < kMaxCylinders; ++c) {
    const auto cu = static_cast<std::size_t>(c);
    const double d = stats_.cylinder_min_distance_m[cu].load(std::memory_order_relaxed);
    if (d < closest) {
      closest = d;
      meta.closing_speed_m_s = stats_.cylinder_closing_speed_m_s[cu].load(std::memory_order_relaxed);
    }
  }
  meta.ssm_scale = stats_.ssm_scale.load(std::memory_order_relaxed);
  (void)rec->submit(
      std::span<const std::uint16_t>(sensors_[static_cast<std::size_t>(in.sensor)]->pool[in.pool_index],
                                     static_cast<std::size_t>(kSensorWidth * kSensorHeight)),
      meta);
}

bool Pipeline::set_recorder(const RecorderSet* set, int timeout_ms) {
  // The request, then a new epoch; the control thread acknowledges the epoch it read before a
  // frame once that frame is done (or while idle). Once the new epoch is acknowledged, no frame
  // started before the switch is still using the old set, whatever pointers the sets have.
  recorder_request_.store(set, std::memory_order_release);
  const std::uint64_t epoch = recorder_epoch_.fetch_add(1, std::memory_order_acq_rel) + 1;
  for (int i = 0; i < timeout_ms; ++i) {
    if (recorder_epoch_done_.load(std::memory_order_acquire) >= epoch) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

// --- monitor: deadline accounting, hold escalation ---------------------------------------------
void Pipeline::monitor_loop() {
  thread_setup("monitor", config_.realtime.monitor);
  constexpr std::int64_t kPeriod = 10'000'000;  // 10 ms
  std::int64_t next = monotonic_ns() + kPeriod;
  std::int64_t fps_window_start = monotonic_ns();
  std::uint64_t fps_window_cycles = 0;
  std::uint64_t last_processed = 0;
  std::array<std::uint64_t, kMaxSensors> fps_window_frames{};
  std::uint64_t last_stale_drops = 0;
  std::int64_t stale_session_until = 0;
  while (!stop_.load(std::memory_order_acquire)) {
    sleep_until_ns(next);
    const std::int64_t now = monotonic_ns();
    monitor_.on_wakeup(now - next);
    next += kPeriod;
    if (now > next) next = now + kPeriod;  // skip missed periods rather than bursting
    for (std::size_t i = 0; i < sensors_.size(); ++i) {
      std::int64_t receipt = 0;
      while (sensors_[i]->receipt_ring.try_pop(receipt)) {
        monitor_.on_frame_received(receipt, static_cast<int>(i));
        ++fps_window_frames[i];
      }
    }
    // Join the control thread's records with the link's write times (keyed by receipt time).
    const auto account = [this](const CycleRecord& rec) {
      monitor_.on_cycle(rec);
      if (rec.expect_send && rec.sent_ns != 0) {
        prom_latency_.observe(static_cast<double>(rec.sent_ns - rec.receipt_ns) * 1e-9);
        stats_.last_latency_us.store((rec.sent_ns - rec.receipt_ns) / 1000, std::memory_order_relaxed);
      }
      const auto hop = [this](Hop h, std::int64_t from_ns, std::int64_t to_ns) {
        if (from_ns != 0 && to_ns != 0)
          prom_hops_[static_cast<std::size_t>(h)].observe(static_cast<double>(to_ns - from_ns) * 1e-9);
      };
      hop(Hop::kClassify, rec.receipt_ns, rec.classified_ns);
      hop(Hop::kControl, rec.classified_ns, rec.controlled_ns);
      if (rec.expect_send) hop(Hop::kSend, rec.controlled_ns, rec.sent_ns);
    };
    // The link's outcome of a command can be popped before the control thread's record of the
    // same cycle (the link thread may run between submit and the record push): CycleJoiner
    // pairs them in either order.
    CycleRecord r;
    while (record_ring_.try_pop(r)) {
      if (!r.expect_send) {
        account(r);
        continue;
      }
      joiner_.add_record(r, account);
    }
    PxiSentRecord sent;
    while (link_->pop_sent(sent)) {
      SendOutcome o;
      o.source_timestamp_ns = sent.source_timestamp_ns;
      o.sent_ns = static_cast<std::int64_t>(sent.sent_ns);
      o.not_sent = sent.not_sent;
      joiner_.add_outcome(o);
    }
    // Complete records in order: known outcomes now, unknown ones once older than two budgets.
    joiner_.flush(now, account);
    if (prom_requested_.load(std::memory_order_acquire) && !prom_ready_.load(std::memory_order_acquire)) {
      prom_latency_copy_ = prom_latency_;  // same bucket count: reuses the copy's storage
      prom_hops_copy_ = prom_hops_;
      prom_ready_.store(true, std::memory_order_release);
    }
    if (history_requested_.load(std::memory_order_acquire) &&
        !history_ready_.load(std::memory_order_acquire)) {
      monitor_.copy_history(history_copy_, history_copy_.capacity());
      history_ready_.store(true, std::memory_order_release);
    }
    monitor_.set_operator_hold(operator_hold_.load(std::memory_order_acquire));
    monitor_.set_tracking_fault(tracking_fault_.load(std::memory_order_acquire));
    monitor_.set_state_fault(static_cast<HoldReason>(state_fault_.load(std::memory_order_acquire)));
    // Link faults while connected: a sustained flood, or commands dropped as of another session
    // (held for 0.5 s after the last such drop).
    const std::uint64_t stale_drops = link_->stale_session_drops();
    if (stale_drops != last_stale_drops) {
      last_stale_drops = stale_drops;
      stale_session_until = now + 500'000'000;
    }
    monitor_.set_link_fault(link_->flooded()            ? HoldReason::kLinkFlood
                            : now < stale_session_until ? HoldReason::kLinkStaleSession
                                                        : HoldReason::kNone);
    // A sensor whose frames are unreadable names the stall (sensor-error) when it is one of the
    // stalled sensors of this tick.
    std::uint32_t sensor_errors = 0;
    for (std::size_t i = 0; i < sensors_.size(); ++i) {
      if (stats_.sensors[i].source_bad.load(std::memory_order_acquire)) sensor_errors |= 1U << i;
    }
    monitor_.set_sensor_errors(sensor_errors);
    monitor_.set_ssm_stop(ssm_stop_.load(std::memory_order_acquire));
    const HoldReason reason = monitor_.on_tick(now, link_->connected());
    for (std::size_t i = 0; i < sensors_.size(); ++i) {
      stats_.sensors[i].stalled.store((monitor_.stalled_sensors() >> i & 1U) != 0U,
                                      std::memory_order_relaxed);
    }
    stats_.sensors_live.store(monitor_.live_sensors(), std::memory_order_relaxed);
    // The protective stop is the control thread's own decision, made after its step (it may let
    // a retreat go): not a hold the monitor imposes.
    hold_.store(reason != HoldReason::kNone && reason != HoldReason::kSsm, std::memory_order_release);
    stats_.hold_reason.store(static_cast<int>(reason), std::memory_order_relaxed);
    stats_.holds.store(monitor_.holds(), std::memory_order_relaxed);
    if (now - fps_window_start >= 1'000'000'000) {
      const double window = static_cast<double>(now - fps_window_start);
      const std::uint64_t processed = stats_.processed.load(std::memory_order_relaxed);
      fps_window_cycles = processed - last_processed;
      last_processed = processed;
      // One sensor: its frame rate, as before; several: the control cycles' rate, and each
      // sensor's own.
      stats_.fps.store(
          static_cast<double>(sensors_.size() == 1 ? fps_window_frames[0] : fps_window_cycles) * 1e9 / window,
          std::memory_order_relaxed);
      for (std::size_t i = 0; i < sensors_.size(); ++i) {
        stats_.sensors[i].fps.store(static_cast<double>(fps_window_frames[i]) * 1e9 / window,
                                    std::memory_order_relaxed);
        fps_window_frames[i] = 0;
      }
      fps_window_start = now;
    }
    publish_monitor();
  }
}

void Pipeline::publish_monitor() {
  stats_.deadline_misses.store(monitor_.misses(), std::memory_order_relaxed);
  stats_.consecutive_misses.store(monitor_.consecutive_misses(), std::memory_order_relaxed);
  stats_.holds.store(monitor_.holds(), std::memory_order_relaxed);
  const auto& h = monitor_.latency();
  stats_.p50_us.store(h.percentile(0.5), std::memory_order_relaxed);
  stats_.p99_us.store(h.percentile(0.99), std::memory_order_relaxed);
  stats_.p999_us.store(h.percentile(0.999), std::memory_order_relaxed);
  stats_.max_us.store(h.max_us(), std::memory_order_relaxed);
  stats_.latency_count.store(h.count(), std::memory_order_relaxed);
  for (int i = 0; i < kHopCount; ++i) {
    const auto& hh = monitor_.hop_latency(static_cast<Hop>(i));
    auto& out = stats_.hop_latency[static_cast<std::size_t>(i)];
    out.p50_us.store(hh.percentile(0.5), std::memory_order_relaxed);
    out.p99_us.store(hh.percentile(0.99), std::memory_order_relaxed);
    out.p999_us.store(hh.percentile(0.999), std::memory_order_relaxed);
    out.max_us.store(hh.max_us(), std::memory_order_relaxed);
  }
  for (int c = 1; c < kMissCauseCount; ++c) {
    stats_.misses_by_cause[static_cast<std::size_t>(c)].store(
        monitor_.misses_by_cause(static_cast<MissCause>(c)), std::memory_order_relaxed);
  }
}

std::vector<CycleRecord> Pipeline::history(std::size_t n) const {
  // The monitor thread copies its ring into history_copy_ (preallocated) on request.
  auto* self = const_cast<Pipeline*>(this);
  self->history_ready_.store(false, std::memory_order_release);
  self->history_requested_.store(true, std::memory_order_release);
  std::vector<CycleRecord> out;
  for (int i = 0; i < 200; ++i) {
    if (self->history_ready_.load(std::memory_order_acquire)) {
      const std::size_t k = std::min(n, history_copy_.size());
      out.assign(history_copy_.end() - static_cast<std::ptrdiff_t>(k), history_copy_.end());
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  self->history_requested_.store(false, std::memory_order_release);
  return out;
}

bool Pipeline::take_snapshot(Snapshot& out, int timeout_ms) {
  const std::lock_guard<std::mutex> lock(snapshot_mutex_);
  snapshot_ready_.store(false, std::memory_order_release);
  snapshot_requested_.store(true, std::memory_order_release);
  for (int i = 0; i < timeout_ms; ++i) {
    if (snapshot_ready_.load(std::memory_order_acquire)) {
      out = snapshot_;
      snapshot_requested_.store(false, std::memory_order_release);
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  snapshot_requested_.store(false, std::memory_order_release);
  return false;
}

std::vector<ThreadReport> Pipeline::threads() const {
  const std::lock_guard<std::mutex> lock(setup_mutex_);
  return reports_;
}

void Pipeline::joints(std::vector<double>& measured, std::vector<double>& commanded) const {
  measured.clear();
  commanded.clear();
  MeasuredJointState s;
  if (link_->joint_state().read(s)) {
    for (int i = 0; i < s.joint_count; ++i) measured.push_back(s.position_rad[static_cast<std::size_t>(i)]);
  }
  std::array<double, kMaxJoints> c{};
  if (commanded_.read(c)) {
    for (int i = 0; i < robot_.num_joints; ++i) commanded.push_back(c[static_cast<std::size_t>(i)]);
  }
}

bool Pipeline::latency_histogram(metrics::LatencyHistogram& out, int timeout_ms,
                                 std::array<metrics::LatencyHistogram, kHopCount>* hops) const {
  prom_ready_.store(false, std::memory_order_release);
  prom_requested_.store(true, std::memory_order_release);
  bool ok = false;
  for (int i = 0; i < timeout_ms && !ok; ++i) {
    ok = prom_ready_.load(std::memory_order_acquire);
    if (!ok) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (ok) {
    out = prom_latency_copy_;
    if (hops != nullptr) *hops = prom_hops_copy_;
  }
  prom_requested_.store(false, std::memory_order_release);
  return ok;
}

double Pipeline::uptime_s() const noexcept { return static_cast<double>(monotonic_ns() - start_ns_) * 1e-9; }

}  // namespace proxguard::daemon
