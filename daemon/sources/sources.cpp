#include "sources/sources.hpp"

#include "sources/freenect_source.hpp"
#include "sources/replay_source.hpp"
#include "sources/sim_source.hpp"

namespace proxguard::daemon {

std::unique_ptr<FrameSource> make_source(const Config& config, const RobotModel& robot) {
  switch (config.sensor().source) {
    case SensorSource::kFreenect:
      return std::make_unique<FreenectSource>(config.sensor().freenect_device);
    case SensorSource::kReplay:
      return std::make_unique<ReplaySource>(config.sensor().replay_path, config.sensor().replay_rate,
                                            config.sensor().replay_loop);
    case SensorSource::kSim:
      return std::make_unique<SimSource>(config, robot, load_scenario(config.sensor().sim_scenario));
  }
  return nullptr;
}

}  // namespace proxguard::daemon
