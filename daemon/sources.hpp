// Builds the source named by sensor.source. Not real-time safe; throws Error naming the key.
#pragma once

#include <memory>

#include "frame_source.hpp"
#include "proxguard/robot.hpp"

namespace proxguard::daemon {

std::unique_ptr<FrameSource> make_source(const Config& config, const RobotModel& robot);

}  // namespace proxguard::daemon
