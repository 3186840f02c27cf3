// The configuration a running cell uses and the rules it must meet to start, shared by
// proxguardd (start, reload, set --persist), proxguard-pxi-sim and `proxguard config check`, so
// the check accepts exactly what the daemon accepts. Layers, lowest first (a later one wins):
//  1. the config file;
//  2. when sensor.source is sim: what the scenario fixes about the cell — its robot as
//     robot.description, initial joints as robot.home, its sensor pose, its task constraint
//     and its config overrides (each recorded as ValueOrigin::kScenario with its position);
//  3. the overrides file (control.overrides_file), when it exists: `set --persist` values;
//  4. the command line's --set overrides.
// Nothing here is real-time safe; failures throw ConfigError naming where the value came from.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard {

/// The layers above. `overrides_file`, when given, is read in place of control.overrides_file
/// (set --persist validates its temporary file this way).
Config load_effective_config(const std::filesystem::path& file, const std::vector<Override>& overrides,
                             const std::optional<std::filesystem::path>& overrides_file = std::nullopt);

/// What proxguardd checks before it starts (and before a reload or a persist is accepted),
/// beyond the schema: the config file ends with a newline (a file cut mid-line is refused); it
/// is not empty; robot.description and sensor.source are given (by the config file or --set);
/// the robot description loads; the replay folder (replay source) and the control socket's
/// folder exist; validate_with_robot(). Returns the robot (load_robot(config)).
RobotModel validate_for_start(const Config& config);

/// The rules that need the robot: perception.sensing_range_m larger than every cylinder radius,
/// robot.home one angle per joint within the limits.
void validate_with_robot(const Config& config, const RobotModel& robot);

/// The keys whose effective value the sim scenario set, in schema order, with their source
/// (where, value and the position of the config file's value it replaced, if any).
std::vector<std::pair<std::string, ValueSource>> scenario_overrides(const Config& config);

/// `proxguardctl set KEY VALUE --persist`: KEY=VALUE into the overrides file of the effective
/// configuration (replacing an earlier value of KEY), written by write_overrides_file() after
/// the temporary file passed, loaded as at start (config file + scenario + it + `command_line`):
/// load_effective_config(), validate_for_start() and `check` (the daemon: the running robot).
/// The config file is never written. Returns the overrides file's path.
std::filesystem::path persist_override(const std::filesystem::path& config_file,
                                       const std::vector<Override>& command_line, const std::string& key,
                                       const std::string& value,
                                       const std::function<void(const Config&)>& check = {});

}  // namespace proxguard
