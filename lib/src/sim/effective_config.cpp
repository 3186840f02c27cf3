#include "proxguard/sim/effective_config.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "proxguard/config/yaml_reader.hpp"
#include "proxguard/core/error.hpp"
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

std::string where_in(const Scenario& s, const std::string& key) {
  const auto it = s.where.find(key);
  return it != s.where.end() ? it->second : s.source.string() + " (scenario " + key + ")";
}

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void fail_all(const std::vector<std::string>& errors) {
  if (errors.empty()) return;
  std::string all;
  for (const auto& e : errors) all += (all.empty() ? "" : "\n") + e;
  throw ConfigError(all);
}

/// True when `key` is given by the config file or the command line (a scenario's value that
/// replaced the config file's counts: the file named it).
bool given_by_operator(const Config& c, const std::string& key) {
  const auto it = c.sources.find(key);
  if (it == c.sources.end()) return false;
  const ValueOrigin o = it->second.origin;
  return o == ValueOrigin::kConfigFile || o == ValueOrigin::kCommandLine || !it->second.replaced.empty();
}

}  // namespace

Config load_effective_config(const std::filesystem::path& file, const std::vector<Override>& overrides,
                             const std::optional<std::filesystem::path>& overrides_file) {
  const ConfigLayer cli{ValueOrigin::kCommandLine, {}, overrides};
  // The overrides file's path and the source come from the config file and --set.
  const Config paths = load_config_layers(file, {cli});
  const ConfigLayer persisted{ValueOrigin::kOverridesFile,
                              overrides_file ? *overrides_file : paths.control_socket.overrides_file,
                              {}};
  Config first = load_config_layers(file, {persisted, cli});
  // A sim source only by default (sensor.source not given) loads no scenario: validate_for_start()
  // refuses such a configuration for the missing key (an empty file says "empty configuration").
  // With several sensors the first one's scenario is the simulated world, and its sensor_pose
  // is the first sensor's pose.
  const std::string k0 = first.sensor_key(0);
  if (first.sensor().source != SensorSource::kSim || first.sources.count(k0 + ".source") == 0) return first;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(first.sensor().sim_scenario, ec)) {
    throw ConfigError(yaml::message(first.where(k0 + ".sim.scenario"), k0 + ".sim.scenario",
                                    "must name an existing scenario file (" + k0 + ".source is sim)",
                                    first.sensor().sim_scenario.string()));
  }
  const Scenario scenario = load_scenario(first.sensor().sim_scenario);
  ConfigLayer sc{ValueOrigin::kScenario, {}, {}};
  if (!scenario.robot.empty())
    sc.values.push_back({"robot.description", scenario.robot.string(), where_in(scenario, "robot")});
  if (!scenario.initial_joints.empty()) {
    sc.values.push_back({"robot.home",
                         yaml_list(scenario.initial_joints.data(), scenario.initial_joints.size()),
                         where_in(scenario, "initial_joints")});
  }
  if (scenario.sensor_pose) {
    sc.values.push_back({k0 + ".pose.xyz", yaml_list(scenario.sensor_pose->xyz.data(), 3),
                         where_in(scenario, "sensor_pose")});
    sc.values.push_back({k0 + ".pose.rpy", yaml_list(scenario.sensor_pose->rpy.data(), 3),
                         where_in(scenario, "sensor_pose")});
  }
  if (scenario.task_constraint) {
    sc.values.push_back({"controller.task_constraint", *scenario.task_constraint ? "true" : "false",
                         where_in(scenario, "task_constraint")});
  }
  for (const auto& o : scenario.overrides) sc.values.push_back(o);
  return load_config_layers(file, {sc, persisted, cli});
}

void validate_with_robot(const Config& c, const RobotModel& robot) {
  std::vector<std::string> errors;
  double largest = 0.0;
  for (int i = 0; i < robot.num_cylinders; ++i)
    largest = std::max(largest, robot.cylinders[static_cast<std::size_t>(i)].radius_m);
  if (!(c.perception.sensing_range_m > largest)) {
    errors.push_back(yaml::message(c.where("perception.sensing_range_m"), "perception.sensing_range_m",
                                   "must be larger than the largest cylinder radius (" + fmt(largest) +
                                       " m, " + robot.source.filename().string() + ")",
                                   fmt(c.perception.sensing_range_m)));
  }
  const std::string home_where = c.where("robot.home");
  if (!c.robot.home.empty() && static_cast<int>(c.robot.home.size()) != robot.num_joints) {
    errors.push_back(yaml::message(home_where, "robot.home",
                                   "must have one angle per joint (" + std::to_string(robot.num_joints) +
                                       ", " + robot.source.filename().string() + ")",
                                   "a list of " + std::to_string(c.robot.home.size())));
  } else {
    for (std::size_t i = 0; i < c.robot.home.size(); ++i) {
      const auto& l = robot.limits[i];
      if (c.robot.home[i] < l.position_min_rad || c.robot.home[i] > l.position_max_rad) {
        errors.push_back(yaml::message(home_where, "robot.home[" + std::to_string(i) + "]",
                                       "must be within the joint limits [" + fmt(l.position_min_rad) + ", " +
                                           fmt(l.position_max_rad) + "] (" +
                                           robot.source.filename().string() + ")",
                                       fmt(c.robot.home[i])));
      }
    }
  }
  fail_all(errors);
}

RobotModel validate_for_start(const Config& c) {
  const std::string file = c.source.empty() ? std::string("<defaults>") : c.source.string();
  std::vector<std::string> errors;
  if (!c.source.empty()) {
    std::ifstream in(c.source, std::ios::binary | std::ios::ate);
    char last = '\n';
    if (in && in.tellg() > 0) {
      in.seekg(-1, std::ios::end);
      in.get(last);
    }
    if (last != '\n') {
      errors.push_back(file +
                       ": the last line has no newline at its end: the file may be truncated (a "
                       "configuration file must end with a newline)");
    }
  }
  const bool any_file_key = std::any_of(c.sources.begin(), c.sources.end(), [](const auto& kv) {
    return kv.second.origin == ValueOrigin::kConfigFile || !kv.second.replaced.empty();
  });
  std::vector<std::string> missing;
  if (!given_by_operator(c, "robot.description")) missing.emplace_back("robot.description");
  for (std::size_t i = 0; i < c.sensors.size(); ++i) {
    const std::string key = c.sensor_key(i) + ".source";
    if (!given_by_operator(c, key)) missing.emplace_back(key);
  }
  if (!missing.empty() && !any_file_key && !c.source.empty()) {
    errors.push_back(file +
                     ": empty configuration (no keys): a configuration must name at least robot.description "
                     "and sensor.source");
  } else {
    for (const auto& key : missing) {
      errors.push_back(yaml::message(
          file, key,
          "required key is missing (a configuration must name robot.description and sensor.source)"));
    }
  }
  fail_all(errors);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(c.robot.description, ec)) {
    errors.push_back(yaml::message(c.where("robot.description"), "robot.description",
                                   "must name an existing robot description file",
                                   c.robot.description.string()));
  }
  for (std::size_t i = 0; i < c.sensors.size(); ++i) {
    const SensorConfig& sc = c.sensors[i];
    const std::string k = c.sensor_key(i);
    if (sc.source == SensorSource::kReplay && !std::filesystem::is_directory(sc.replay_path, ec)) {
      errors.push_back(yaml::message(c.where(k + ".replay.path"), k + ".replay.path",
                                     "must name an existing folder (" + k + ".source is replay)",
                                     sc.replay_path.string()));
    }
  }
  const auto socket_dir = c.control_socket.socket.parent_path();
  if (!std::filesystem::is_directory(socket_dir.empty() ? std::filesystem::path(".") : socket_dir, ec)) {
    errors.push_back(yaml::message(c.where("control.socket"), "control.socket",
                                   "its folder must exist (" + socket_dir.string() + ")",
                                   c.control_socket.socket.string()));
  }
  fail_all(errors);
  RobotModel robot = load_robot(c);
  validate_with_robot(c, robot);
  return robot;
}

std::vector<std::pair<std::string, ValueSource>> scenario_overrides(const Config& config) {
  std::vector<std::pair<std::string, ValueSource>> out;
  // In schema order; a named sensor's keys (sensors.<name>.*) at their sensor: rows.
  for (const auto& e : config_schema()) {
    const std::string sub = e.key.compare(0, 7, "sensor.") == 0 ? e.key.substr(6) : std::string();
    for (std::size_t i = 0; i < config.sensors.size(); ++i) {
      const std::string key = sub.empty() ? e.key : config.sensor_key(i) + sub;
      const auto it = config.sources.find(key);
      if (it != config.sources.end() && it->second.origin == ValueOrigin::kScenario) out.emplace_back(*it);
      if (sub.empty()) break;
    }
  }
  return out;
}

std::filesystem::path persist_override(const std::filesystem::path& config_file,
                                       const std::vector<Override>& command_line, const std::string& key,
                                       const std::string& value,
                                       const std::function<void(const Config&)>& check) {
  const Config current = load_effective_config(config_file, command_line);
  const std::filesystem::path file = current.control_socket.overrides_file;
  std::vector<Override> values = read_overrides_file(file);
  const auto it = std::find_if(values.begin(), values.end(), [&](const Override& o) { return o.key == key; });
  if (it != values.end()) {
    it->value = value;
    values.erase(std::remove_if(std::next(it), values.end(), [&](const Override& o) { return o.key == key; }),
                 values.end());
  } else {
    values.push_back({key, value, {}});
  }
  write_overrides_file(file, values, [&](const std::filesystem::path& temporary) {
    const Config next = load_effective_config(config_file, command_line, temporary);
    (void)validate_for_start(next);
    if (check) check(next);
  });
  return file;
}

}  // namespace proxguard
