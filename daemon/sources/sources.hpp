// Builds the source named by sensor.source. Not real-time safe; throws Error naming the key.
#pragma once

#include <memory>

#include "proxguard/model/robot.hpp"
#include "sources/frame_source.hpp"

namespace proxguard::daemon {

std::unique_ptr<FrameSource> make_source(const Config& config, const RobotModel& robot);

}  // namespace proxguard::daemon
