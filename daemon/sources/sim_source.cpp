#include "sources/sim_source.hpp"

#include <time.h>

#include "proxguard/core/error.hpp"

namespace proxguard::daemon {

namespace {
constexpr int kWidth = 640;
constexpr int kHeight = 480;

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

RenderOptions render_options(const SensorConfig& c) {
  RenderOptions o;
  o.noise_sigma_m = c.sim_noise_m;
  o.min_range_m = 0.4;
  o.max_range_m = 8.0;
  return o;
}
}  // namespace

SimSource::SimSource(const SensorConfig& sensor, const RobotModel& robot, Scenario scenario)
    : robot_(robot),
      scenario_(std::move(scenario)),
      sensor_pose_(sensor.pose.isometry()),
      period_s_(1.0 / sensor.fps),
      rate_(sensor.sim_rate),
      loop_(sensor.sim_loop),
      renderer_(sensor.camera, kWidth, kHeight, render_options(sensor)),
      q_(robot.home),
      scratch_(static_cast<std::size_t>(kWidth) * kHeight) {
  if (!scenario_.initial_joints.empty()) {
    for (int i = 0; i < robot_.num_joints; ++i) q_(i) = scenario_.initial_joints[static_cast<std::size_t>(i)];
  }
}

void SimSource::start() {
  frame_ = 0;
  t0_ns_ = now_ns();
}

SourceStatus SimSource::next(std::uint16_t* spare, std::uint16_t** filled, FrameMeta& meta, int timeout_ms) {
  double t = static_cast<double>(frame_) * period_s_;
  if (t > scenario_.duration_s) {
    if (!loop_) return SourceStatus::kEnd;
    frame_ = 0;
    t0_ns_ = now_ns();
    t = 0.0;
  }
  if (rate_ > 0.0) {
    const std::int64_t due = t0_ns_ + static_cast<std::int64_t>(t / rate_ * 1e9);
    if (due - now_ns() > static_cast<std::int64_t>(timeout_ms) * 1'000'000) return SourceStatus::kTimeout;
    timespec ts{static_cast<time_t>(due / 1'000'000'000), static_cast<long>(due % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }
  // The arm is drawn where the PXI says it is (closed loop); before the first state, at home.
  MeasuredJointState s;
  if (state_ != nullptr && state_->read(s) && s.joint_count == robot_.num_joints) {
    for (int i = 0; i < robot_.num_joints; ++i) q_(i) = s.position_rad[static_cast<std::size_t>(i)];
  }
  forward_kinematics(robot_, q_, frames_);
  scene_.clear();
  (void)add_robot(scene_, robot_, frames_);
  (void)add_obstacles(scenario_, t, scene_);
  std::uint16_t* out = spare != nullptr ? spare : scratch_.data();
  renderer_.render(scene_, sensor_pose_, out);
  meta.device_timestamp = static_cast<std::uint64_t>(frame_);
  ++frame_;
  if (spare == nullptr) return SourceStatus::kDropped;
  *filled = out;
  return SourceStatus::kFrame;
}

}  // namespace proxguard::daemon
