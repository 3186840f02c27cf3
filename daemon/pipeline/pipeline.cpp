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

Pipeline::Pipeline(const Config& config, const RobotModel& robot, std::unique_ptr<FrameSource> source)
    : config_(config),
      robot_(robot),
      source_(std::move(source)),
      free_ring_(pow2_at_least(static_cast<std::size_t>(config.realtime.frame_pool_size) + 1)),
      frame_ring_(pow2_at_least(static_cast<std::size_t>(config.realtime.frame_pool_size) + 1)),
      classified_ring_(pow2_at_least(static_cast<std::size_t>(config.realtime.frame_pool_size) + 1)),
      record_ring_(256),
      receipt_ring_(256),
      params_to_classify_(4),
      params_to_control_(4),
      monitor_([&] {
        DeadlineParams p;
        p.budget_ns = static_cast<std::int64_t>(config.monitor.budget_ms * 1e6);
        p.frame_period_ns = static_cast<std::int64_t>(1e9 / config.sensor().fps);
        p.stall_frames = config.monitor.stall_frames;
        p.hold_after_consecutive_misses = config.monitor.hold_after_consecutive_misses;
        p.history = config.monitor.history;
        return p;
      }()),
      joiner_(64, 2 * static_cast<std::int64_t>(config.monitor.budget_ms * 1e6)) {
  const auto n = static_cast<std::size_t>(config.realtime.frame_pool_size);
  pool_.resize(n, nullptr);
  pool_records_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    pool_[i] = static_cast<std::uint16_t*>(
        std::aligned_alloc(64, kSensorWidth * kSensorHeight * sizeof(std::uint16_t)));
    if (pool_[i] == nullptr) throw Error("pipeline: cannot allocate the frame pool");
    std::memset(pool_[i], 0, kSensorWidth * kSensorHeight * sizeof(std::uint16_t));  // prefault
    if (!free_ring_.try_push(static_cast<std::uint32_t>(i))) throw Error("pipeline: free ring too small");
  }
  const Camera camera(config.sensor().camera, kSensorWidth, kSensorHeight, config.perception.decimate);
  classifier_ = std::make_unique<Classifier>(camera, kSensorWidth, kSensorHeight, config.perception.decimate,
                                             config.sensor().format, DepthGate::from(config.perception),
                                             robot.num_cylinders);
  classify_params_ = ClassifyParams::from(config.perception);
  force_table_.build(SigmoidForceLaw{1.0, config.perception.sensing_range_m, 6.0},
                     config.perception.sensing_range_m);
  controller_ = std::make_unique<Controller>(robot_, config.control);
  ssm_ = std::make_unique<SsmSupervisor>(robot_, config.ssm);
  motion_ = std::make_unique<ObstacleMotionFilter>(config.ssm.motion_alpha, config.ssm.motion_beta);
  link_ = std::make_unique<PxiLink>(config.link, robot.num_joints);
  source_->attach_joint_state(&link_->joint_state());
  history_copy_.reserve(static_cast<std::size_t>(config.monitor.history));
  std::array<double, kMaxJoints> home{};
  for (int i = 0; i < robot.num_joints; ++i) home[static_cast<std::size_t>(i)] = robot.home(i);
  commanded_.write(home);
  for (auto& d : stats_.cylinder_min_distance_m) d.store(std::numeric_limits<double>::infinity());
  stats_.kshp.store(config.perception.kshp);
  stats_.sensing_range_m.store(config.perception.sensing_range_m);
  snapshot_.width = classifier_->width();
  snapshot_.height = classifier_->height();
  snapshot_.xyz.resize(classifier_->pixels() * 3);
  snapshot_.labels.resize(classifier_->pixels());
  snapshot_.cylinder.resize(classifier_->pixels());
}

Pipeline::~Pipeline() {
  stop();
  for (auto* p : pool_) std::free(p);
}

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
  source_->start();
  stats_.source_connected.store(true);
  link_thread_ = std::thread([this] {
    thread_setup("link", config_.realtime.link);
    link_->run();
  });
  threads_.emplace_back([this] { capture_loop(); });
  threads_.emplace_back([this] { classify_loop(); });
  threads_.emplace_back([this] { control_loop(); });
  threads_.emplace_back([this] { monitor_loop(); });
  // Wait until every thread has reported its set-up (start-up only; bounded).
  for (int i = 0; i < 500; ++i) {
    {
      const std::lock_guard<std::mutex> lock(setup_mutex_);
      if (reports_.size() == 5) break;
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
void Pipeline::capture_loop() {
  thread_setup("capture", config_.realtime.capture);
  const int period_ms = static_cast<int>(1000.0 / config_.sensor().fps);
  std::uint32_t spare = 0;
  bool have_spare = free_ring_.try_pop(spare);
  std::uint64_t seq = 0;
  constexpr std::int64_t kFirstBackoffNs = 100'000'000;  // 0.1 s, doubling up to 2 s
  constexpr std::int64_t kMaxBackoffNs = 2'000'000'000;
  std::int64_t backoff_ns = kFirstBackoffNs;
  int timeouts = 0;  // consecutive kTimeout results
  const int lost_after = source_->lost_after_timeouts();
  while (!stop_.load(std::memory_order_acquire)) {
    if (!have_spare) have_spare = free_ring_.try_pop(spare);
    std::uint16_t* filled = nullptr;
    FrameMeta meta;
    SourceStatus st = source_->next(have_spare ? pool_[spare] : nullptr, &filled, meta, 2 * period_ms);
    const std::int64_t now = monotonic_ns();
    if (st == SourceStatus::kFrame || st == SourceStatus::kDropped) {
      stats_.received.fetch_add(1, std::memory_order_relaxed);
      (void)receipt_ring_.try_push(now);
      backoff_ns = kFirstBackoffNs;
      timeouts = 0;
      stats_.source_backoff_ms.store(0, std::memory_order_relaxed);
      if (stats_.source_bad.load(std::memory_order_relaxed)) {
        stats_.source_bad.store(false, std::memory_order_release);
        stats_.source_connected.store(true, std::memory_order_release);
      }
    } else if (st == SourceStatus::kTimeout) {
      // A device that stays silent is treated as lost (the monitor holds after 2 periods anyway).
      if (lost_after > 0 && ++timeouts >= lost_after) st = SourceStatus::kError;
    }
    if (st == SourceStatus::kFrame) {
      // The spare (if any) now belongs to the source; `filled` is the frame to classify.
      have_spare = false;
      std::uint32_t idx = 0;
      for (std::uint32_t i = 0; i < pool_.size(); ++i) {
        if (pool_[i] == filled) idx = i;
      }
      CycleRecord& r = pool_records_[idx];
      r = CycleRecord{};
      r.frame = ++seq;
      r.device_timestamp = meta.device_timestamp;
      r.receipt_ns = now;
      if (frame_ring_.try_push(idx)) {
        frame_bell_.ring();
      } else {
        stats_.dropped.fetch_add(1, std::memory_order_relaxed);
        (void)free_ring_.try_push(idx);  // cannot fail: the pool fits the ring
      }
    } else if (st == SourceStatus::kDropped) {
      if (have_spare) have_spare = false;  // taken by the source as its next buffer
      stats_.dropped.fetch_add(1, std::memory_order_relaxed);
    } else if (st == SourceStatus::kBadFrame) {
      // An unreadable frame (a FIFO, an empty or corrupt file): counted, reported as a source
      // error, and the next attempt waits (back-off 0.1 s doubling to 2 s, reset by a good
      // frame), so capture neither blocks nor spins.
      stats_.source_bad_frames.fetch_add(1, std::memory_order_relaxed);
      stats_.source_errors.fetch_add(1, std::memory_order_relaxed);
      stats_.source_bad.store(true, std::memory_order_release);
      stats_.source_connected.store(false, std::memory_order_release);
      stats_.source_backoff_ms.store(backoff_ns / 1'000'000, std::memory_order_relaxed);
      const std::int64_t until = now + backoff_ns;
      while (!stop_.load(std::memory_order_acquire) && monotonic_ns() < until) {
        sleep_until_ns(std::min(until, monotonic_ns() + 50'000'000));
      }
      backoff_ns = std::min(backoff_ns * 2, kMaxBackoffNs);
    } else if (st == SourceStatus::kEnd) {
      stats_.source_ended.store(true, std::memory_order_release);
      stats_.source_connected.store(false, std::memory_order_release);
      // A finished recording is a stalled sensor: the monitor holds; try again slowly.
      sleep_until_ns(now + 200'000'000);
    } else if (st == SourceStatus::kError) {
      // Device lost: reconnect with exponential back-off (0.1 s, 0.2 s, ... 2 s), reset by the
      // next frame. The wait is cut into slices so that stop() is not delayed by it.
      stats_.source_errors.fetch_add(1, std::memory_order_relaxed);
      stats_.source_connected.store(false, std::memory_order_release);
      stats_.source_backoff_ms.store(backoff_ns / 1'000'000, std::memory_order_relaxed);
      const std::int64_t until = now + backoff_ns;
      while (!stop_.load(std::memory_order_acquire) && monotonic_ns() < until) {
        sleep_until_ns(std::min(until, monotonic_ns() + 50'000'000));
      }
      if (stop_.load(std::memory_order_acquire)) break;
      backoff_ns = std::min(backoff_ns * 2, kMaxBackoffNs);
      timeouts = 0;
      stats_.source_reconnect_attempts.fetch_add(1, std::memory_order_relaxed);
      if (source_->reconnect()) {
        stats_.source_reconnects.fetch_add(1, std::memory_order_relaxed);
        stats_.source_connected.store(true, std::memory_order_release);
        if (!have_spare) have_spare = free_ring_.try_pop(spare);  // never overwrite a held spare
      }
    }
  }
  source_->stop();
}

// --- classify: labels + proximity summary per frame -------------------------------------------
namespace {
/// Longest interval the body model is moved or padded over (a stale joint state or frame does
/// not grow the self-filter without bound): 100 ms, three frames at 30 Hz.
constexpr std::int64_t kMaxBodyShiftNs = 100'000'000;
}  // namespace

void Pipeline::classify_loop() {
  thread_setup("classify", config_.realtime.classify);
  const Iso3 base_from_sensor = config_.sensor().pose.isometry();
  const Iso3 sensor_from_base = base_from_sensor.inverse();
  std::array<CylinderPose, kMaxCylinders> cylinders{};
  std::array<BodyCapsulePose, kMaxBodyCapsules> bodies{};  // the self-filter (perception.self_filter)
  const bool self_filter = config_.perception.self_filter;
  LinkFrames body_frames;                                  // the body model at the frame's time
  JointVec q_body = robot_.home;                           // the joint state at the frame's time
  JointVec qdot_body = JointVec::Zero(robot_.num_joints);  // and the joint velocities then
  std::array<MeasuredJointState, PxiLink::kJointStateHistory> recent{};  // the link's history
  std::array<TimedJointState, PxiLink::kJointStateHistory + 1> timed{};  // it + the latest state
  JointVec q = robot_.home;
  ClassifiedFrame out;
  while (!stop_.load(std::memory_order_acquire)) {
    const std::uint32_t token = frame_bell_.token();
    std::uint32_t idx = 0;
    if (!frame_ring_.try_pop(idx)) {
      (void)frame_bell_.wait(token, 100'000'000);
      continue;
    }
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
    MeasuredJointState state;
    out.have_state = link_->joint_state().read(state) && state.joint_count == robot_.num_joints;
    if (out.have_state) {
      q = to_joint_vec(state);
      out.state_session = state.session_id;
      out.state_sequence = state.sequence;
    }
    forward_kinematics(robot_, q, frames_);
    for (int c = 0; c < robot_.num_cylinders; ++c) {
      const auto& spec = robot_.cylinders[static_cast<std::size_t>(c)];
      auto& cp = cylinders[static_cast<std::size_t>(c)];
      cp.cylinder_from_sensor = cylinder_frame(robot_, frames_, c).inverse() * base_from_sensor;
      cp.radius_m = spec.radius_m;
      cp.length_m = spec.length_m;
    }
    int num_bodies = 0;
    if (self_filter) {
      // Latency compensation of the body model (docs/perception.md, "Self-filter"): the joint
      // state at the frame's receipt time, interpolated between the link's recent joint states
      // of this session (first order from the nearest one outside them, at most
      // kMaxBodyShiftNs), then every capsule padded by its link's speed times the frame's age
      // (receipt -> now, at most kMaxBodyShiftNs). Without a joint state, the last pose (or
      // home) at rest.
      const std::int64_t frame_ns = pool_records_[idx].receipt_ns;
      const std::int64_t age_ns = std::clamp(monotonic_ns() - frame_ns, std::int64_t{0}, kMaxBodyShiftNs);
      bool have_body_state = false;
      if (out.have_state) {
        std::size_t m = 0;
        auto add = [&](const MeasuredJointState& s) {
          if (s.session_id != state.session_id || s.joint_count != robot_.num_joints) return;
          timed[m].t_ns = static_cast<std::int64_t>(s.received_ns);
          timed[m].position_rad = s.position_rad;
          timed[m].velocity_rad_s = s.velocity_rad_s;
          ++m;
        };
        add(state);
        const std::size_t n = link_->joint_state_history().newest(recent);
        for (std::size_t k = 0; k < n; ++k) add(recent[k]);
        have_body_state = joint_state_at(std::span<const TimedJointState>(timed.data(), m), frame_ns,
                                         kMaxBodyShiftNs, robot_.num_joints, q_body, qdot_body);
      }
      if (!have_body_state) q_body = q;
      forward_kinematics(robot_, q_body, body_frames);
      num_bodies = pose_body_capsules(robot_, body_frames, sensor_from_base, bodies);
      if (have_body_state) {
        pad_body_capsules_for_motion(
            robot_, body_frames, qdot_body, static_cast<double>(age_ns) * 1e-9,
            std::span<BodyCapsulePose>(bodies.data(), static_cast<std::size_t>(num_bodies)));
      }
    }
    // Per-pixel outputs only for a pending snapshot; every other frame needs the summary only.
    const bool take_snapshot = snapshot_requested_.load(std::memory_order_acquire) &&
                               !snapshot_ready_.load(std::memory_order_acquire);
    const auto status = classifier_->classify(
        std::span<const std::uint16_t>(pool_[idx], static_cast<std::size_t>(kSensorWidth * kSensorHeight)),
        base_from_sensor,
        std::span<const CylinderPose>(cylinders.data(), static_cast<std::size_t>(robot_.num_cylinders)),
        std::span<const BodyCapsulePose>(bodies.data(), static_cast<std::size_t>(num_bodies)), force_table_,
        classify_params_, out.summary, ClassifyImpl::kSimd,
        take_snapshot ? PixelOutputs::kStore : PixelOutputs::kSummaryOnly);
    if (status != ClassifyStatus::kOk) stats_.classify_errors.fetch_add(1, std::memory_order_relaxed);
    out.record = pool_records_[idx];
    out.record.classified_ns = monotonic_ns();
    out.q_measured = q;
    if (take_snapshot) {
      classifier_->base_points(base_from_sensor, std::span<float>(snapshot_.xyz));
      const auto labels = classifier_->labels();
      const auto deciding = classifier_->deciding_cylinder();
      std::copy(labels.begin(), labels.end(), snapshot_.labels.begin());
      std::copy(deciding.begin(), deciding.end(), snapshot_.cylinder.begin());
      snapshot_.frame = out.record.frame;
      snapshot_.receipt_ns = out.record.receipt_ns;
      snapshot_.q = q;
      snapshot_.have_state = out.have_state;
      snapshot_.summary = out.summary;
      snapshot_ready_.store(true, std::memory_order_release);
    }
    out.pool_index = idx;
    // Cannot fail: the ring holds more entries than the pool has frames, and every entry
    // carries a pool frame. The control thread returns the frame to the pool.
    (void)classified_ring_.try_push(out);
    classified_bell_.ring();
  }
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
};

namespace {
/// The check's bound on |measured - last command|: the tracking bound, plus the braking distance
/// of the fastest joint (the PXI brakes at a_max when told to hold) and one step at v_max.
StateCheckParams state_check_params(const Config& config, const RobotModel& robot) {
  StateCheckParams p;
  p.max_age_ns = static_cast<std::int64_t>(config.monitor.max_state_age_ms * 1e6);
  double braking = 0.0;
  double step = 0.0;
  for (int j = 0; j < robot.num_joints; ++j) {
    const auto& l = robot.limits[static_cast<std::size_t>(j)];
    braking =
        std::max(braking, l.velocity_max_rad_s * l.velocity_max_rad_s / (2.0 * l.acceleration_max_rad_s2));
    step = std::max(step, l.velocity_max_rad_s / config.sensor().fps);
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
    RuntimeParams p;
    while (params_to_control_.try_pop(p)) (void)controller_->set_params(p.control);
    const double step_s = control_step_length(dt, st);
    control_ssm_stop(in, step_s);
    // A fault holds before the step; a latched protective stop after it, unless the command
    // retreats (control_ssm_scale; ssm.hpp).
    bool hold = control_supervise(in, st);
    controller_->set_hold(hold);
    q_before = controller_->last_command();  // fixed-capacity vectors: no allocation
    v_before = controller_->last_velocity();
    const auto status = controller_->step(in.summary, in.q_measured, step_s, out);
    bool ssm_hold = false;
    if (!hold) ssm_hold = control_ssm_scale(in, step_s, dt, q_before, v_before, out);
    ssm_stop_.store(ssm_hold, std::memory_order_release);
    hold = hold || ssm_hold;
    in.record.controlled_ns = monotonic_ns();
    in.record.mode = static_cast<std::uint8_t>(out.mode);
    in.record.status = static_cast<std::uint8_t>(status);
    const int obstacle_points = publish_control_stats(in, out);
    control_send(in, out, hold, dt, st);
    control_record(in, out, hold, obstacle_points, st.commanded);
    (void)free_ring_.try_push(in.pool_index);  // cannot fail: one slot per pool frame
    stats_.processed.fetch_add(1, std::memory_order_relaxed);
    if (!record_ring_.try_push(in.record)) stats_.records_dropped.fetch_add(1, std::memory_order_relaxed);
  }
}

void Pipeline::control_idle(std::uint32_t token, double dt, ControlState& st) noexcept {
  // Idle: not using any recorder now, so acknowledge the requested one.
  recorder_in_use_.store(recorder_request_.load(std::memory_order_acquire), std::memory_order_release);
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
  return config_.ssm.sensor_latency_s + std::max(config_.ssm.min_processing_s, processing) + dt;
}

void Pipeline::control_ssm_stop(const ClassifiedFrame& in, double step_s) noexcept {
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
  const double t_r = ssm_reaction_time(1.0 / config_.sensor().fps);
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

void Pipeline::control_record(const ClassifiedFrame& in, const ControllerOutput& out, bool hold,
                              int obstacle_points, const std::array<double, kMaxJoints>& commanded) noexcept {
  // Recording (proxguardctl record): copy into the recorder's slot, never wait.
  Recorder* rec = recorder_request_.load(std::memory_order_acquire);
  if (rec != nullptr) {
    RecordedFrame meta;
    meta.frame = in.record.frame;
    meta.wall_time_s = static_cast<double>(in.record.receipt_ns) * 1e-9;
    meta.device_timestamp = static_cast<std::uint32_t>(in.record.device_timestamp);
    meta.mode = hold                               ? ctl::Mode::kHold
                : out.mode == ControllerMode::kCap ? ctl::Mode::kCap
                                                   : ctl::Mode::kNormal;
    for (int i = 0; i < robot_.num_joints; ++i)
      meta.measured_rad[static_cast<std::size_t>(i)] = in.q_measured(i);
    meta.commanded_rad = commanded;
    meta.perception_us = static_cast<double>(in.record.classified_ns - in.record.receipt_ns) * 1e-3;
    meta.control_us = static_cast<double>(in.record.controlled_ns - in.record.classified_ns) * 1e-3;
    meta.latency_us = static_cast<double>(in.record.controlled_ns - in.record.receipt_ns) * 1e-3;
    meta.obstacle_points = static_cast<std::uint64_t>(obstacle_points);
    meta.min_distance_m = stats_.min_distance_m.load(std::memory_order_relaxed);  // this thread's own store
    meta.tilt_rad = out.tilt_rad;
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
    (void)rec->submit(std::span<const std::uint16_t>(pool_[in.pool_index],
                                                     static_cast<std::size_t>(kSensorWidth * kSensorHeight)),
                      meta);
  }
  recorder_in_use_.store(rec, std::memory_order_release);
}

bool Pipeline::set_recorder(Recorder* recorder, int timeout_ms) {
  recorder_request_.store(recorder, std::memory_order_release);
  for (int i = 0; i < timeout_ms; ++i) {
    // Switched once the control thread has finished a frame with the new pointer, or when no
    // frames flow at all (then it cannot be using the old one after this store... except
    // mid-frame, which the in-use pointer covers).
    if (recorder_in_use_.load(std::memory_order_acquire) == recorder) return true;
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
  std::uint64_t fps_window_frames = 0;
  std::uint64_t last_stale_drops = 0;
  std::int64_t stale_session_until = 0;
  while (!stop_.load(std::memory_order_acquire)) {
    sleep_until_ns(next);
    const std::int64_t now = monotonic_ns();
    monitor_.on_wakeup(now - next);
    next += kPeriod;
    if (now > next) next = now + kPeriod;  // skip missed periods rather than bursting
    std::int64_t receipt = 0;
    while (receipt_ring_.try_pop(receipt)) {
      monitor_.on_frame_received(receipt);
      ++fps_window_frames;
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
    monitor_.set_sensor_error(stats_.source_bad.load(std::memory_order_acquire));
    monitor_.set_ssm_stop(ssm_stop_.load(std::memory_order_acquire));
    const HoldReason reason = monitor_.on_tick(now, link_->connected());
    // The protective stop is the control thread's own decision, made after its step (it may let
    // a retreat go): not a hold the monitor imposes.
    hold_.store(reason != HoldReason::kNone && reason != HoldReason::kSsm, std::memory_order_release);
    stats_.hold_reason.store(static_cast<int>(reason), std::memory_order_relaxed);
    stats_.holds.store(monitor_.holds(), std::memory_order_relaxed);
    if (now - fps_window_start >= 1'000'000'000) {
      stats_.fps.store(
          static_cast<double>(fps_window_frames) * 1e9 / static_cast<double>(now - fps_window_start),
          std::memory_order_relaxed);
      fps_window_start = now;
      fps_window_frames = 0;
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
