// Internal: the guarded read of one YAML file, shared by the config, robot and scenario
// loaders. Not a public header.
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>

namespace proxguard::detail {

/// Parse `file` as YAML. `what` names the file in messages ("config file", "robot
/// description", "scenario file"); `syntax_label` prefixes the line and column of a syntax
/// error (the config loader shows the file name, the others the path). Only a regular file is
/// read: YAML::LoadFile opens whatever std::ifstream opens, so a directory "opens" and its first
/// read throws std::ios_base::failure straight through yaml-cpp (found by config_load_fuzz with
/// `robot: {description: /}`), and a FIFO blocks. Throws ConfigError:
///  - "<path>: cannot read <what> (<reason>)": missing, not a regular file, or the check itself
///    failed (ENAMETOOLONG, EACCES: the error_code overload reports instead of throwing);
///  - "<path>: cannot read <what>: <error>": the read failed;
///  - "<syntax_label>:<line>:<column>: YAML syntax error: <message>".
/// Not real-time safe (file I/O, allocates).
YAML::Node load_yaml_file(const std::filesystem::path& file, const std::string& what,
                          const std::string& syntax_label);

}  // namespace proxguard::detail
