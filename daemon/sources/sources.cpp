#include "sources/sources.hpp"

#include "sources/freenect_source.hpp"
#include "sources/replay_source.hpp"
#include "sources/sim_source.hpp"

namespace proxguard::daemon {

std::unique_ptr<FrameSource> make_source(const SensorConfig& sensor, const RobotModel& robot) {
  switch (sensor.source) {
    case SensorSource::kFreenect:
      return std::make_unique<FreenectSource>(sensor.freenect_device);
    case SensorSource::kReplay:
      return std::make_unique<ReplaySource>(sensor.replay_path, sensor.replay_rate, sensor.replay_loop);
    case SensorSource::kSim:
      return std::make_unique<SimSource>(sensor, robot, load_scenario(sensor.sim_scenario));
  }
  return nullptr;
}

std::vector<std::unique_ptr<FrameSource>> make_sources(const Config& config, const RobotModel& robot) {
  std::vector<std::unique_ptr<FrameSource>> out;
  for (const SensorConfig& s : config.sensors) out.push_back(make_source(s, robot));
  return out;
}

}  // namespace proxguard::daemon
