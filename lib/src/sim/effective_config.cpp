#include "proxguard/sim/effective_config.hpp"

#include <sstream>

#include "proxguard/sim/scenario.hpp"

namespace proxguard {

namespace {
std::string yaml_list(const double* v, std::size_t n) {
  std::ostringstream os;
  os.precision(17);
  os << "[";
  for (std::size_t i = 0; i < n; ++i) os << (i ? ", " : "") << v[i];
  os << "]";
  return os.str();
}
}  // namespace

Config load_effective_config(const std::filesystem::path& file, const std::vector<Override>& overrides) {
  Config first = load_config(file, overrides);
  if (first.sensor.source != SensorSource::kSim) return first;
  const Scenario scenario = load_scenario(first.sensor.sim_scenario);
  std::vector<Override> all;
  if (!scenario.initial_joints.empty()) {
    all.push_back({"robot.home", yaml_list(scenario.initial_joints.data(), scenario.initial_joints.size())});
  }
  if (scenario.sensor_pose) {
    all.push_back({"sensor.pose.xyz", yaml_list(scenario.sensor_pose->xyz.data(), 3)});
    all.push_back({"sensor.pose.rpy", yaml_list(scenario.sensor_pose->rpy.data(), 3)});
  }
  if (scenario.task_constraint) {
    all.push_back({"controller.task_constraint", *scenario.task_constraint ? "true" : "false"});
  }
  if (!scenario.robot.empty()) all.push_back({"robot.description", scenario.robot.string()});
  for (const auto& o : scenario.overrides) all.push_back(o);
  for (const auto& o : overrides) all.push_back(o);  // the command line wins
  return load_config(file, all);
}

}  // namespace proxguard
