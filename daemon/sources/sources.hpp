// Builds the source named by a sensor's `source` key. Not real-time safe; throws Error naming
// the key.
#pragma once

#include <memory>
#include <vector>

#include "proxguard/model/robot.hpp"
#include "sources/frame_source.hpp"

namespace proxguard::daemon {

/// The source of one configured sensor.
std::unique_ptr<FrameSource> make_source(const SensorConfig& sensor, const RobotModel& robot);
/// One source per configured sensor, in the configuration's order; every sim sensor renders the
/// first sensor's scenario (one simulated world).
std::vector<std::unique_ptr<FrameSource>> make_sources(const Config& config, const RobotModel& robot);

}  // namespace proxguard::daemon
