// The `sim` source: renders the scenario named by sensor.sim.scenario (obstacles on their
// paths, the robot's true link geometry at the MEASURED joint state from the PXI) into Kinect
// 11-bit raw depth as one sensor (its pose, camera, fps) sees it, so the demo is a closed loop
// through the PXI simulator. With several sim sensors each renders the same scenario on its
// own clock (started together, paced by its own fps). Scenario time
// advances by one frame period per frame (deterministic); frames are paced at
// sensor.fps * sensor.sim.rate in wall time (rate 0: as fast as possible). Loops by default.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>

#include "link/pxi_link.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/render.hpp"
#include "proxguard/sim/scenario.hpp"
#include "sources/frame_source.hpp"

namespace proxguard::daemon {

class SimSource final : public FrameSource {
 public:
  /// Loads nothing: the sensor, scenario and robot are given. Allocates the renderer. Not
  /// real-time safe.
  SimSource(const SensorConfig& sensor, const RobotModel& robot, Scenario scenario);

  void start() override;
  SourceStatus next(std::uint16_t* spare, std::uint16_t** filled, FrameMeta& meta, int timeout_ms) override;
  bool reconnect() override { return true; }
  void stop() override {}
  [[nodiscard]] const char* name() const noexcept override { return "sim"; }
  void attach_joint_state(const LatestValue<MeasuredJointState>* state) noexcept override { state_ = state; }

  /// Scenario time of the next frame, seconds (for tests and logs).
  [[nodiscard]] double scenario_time_s() const noexcept { return static_cast<double>(frame_) * period_s_; }

 private:
  RobotModel robot_;
  Scenario scenario_;
  Iso3 sensor_pose_;
  double period_s_;
  double rate_;
  bool loop_;
  DepthRenderer renderer_;
  Scene scene_;
  LinkFrames frames_;
  JointVec q_;
  std::vector<std::uint16_t> scratch_;
  const LatestValue<MeasuredJointState>* state_ = nullptr;
  std::uint64_t frame_ = 0;
  std::int64_t t0_ns_ = 0;
};

}  // namespace proxguard::daemon
