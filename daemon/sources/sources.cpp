#include "sources/sources.hpp"

#include <algorithm>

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
  // One simulated world: every sim sensor renders the scenario of the first sim sensor (with a
  // sim first sensor, the one whose overrides the configuration applies, docs/configuration.md),
  // each from its own pose.
  const auto first_sim = std::find_if(config.sensors.begin(), config.sensors.end(),
                                      [](const SensorConfig& c) { return c.source == SensorSource::kSim; });
  for (const SensorConfig& s : config.sensors) {
    SensorConfig one = s;
    if (one.source == SensorSource::kSim) one.sim_scenario = first_sim->sim_scenario;
    out.push_back(make_source(one, robot));
  }
  return out;
}

}  // namespace proxguard::daemon
