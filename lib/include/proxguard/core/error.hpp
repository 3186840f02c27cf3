// The one exception family of proxguard. Set-up code (loading files, validating config,
// parsing command lines) throws these with a message that names the file, line, key or field
// and the rule. Real-time code never throws; it returns status codes.
#pragma once

#include <stdexcept>
#include <string>

namespace proxguard {

/// Base of all proxguard exceptions.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad configuration: a YAML file, a --set override or a robot/scenario description.
/// what() reads like `proxguard.yaml:14:9: perception.kshp: must be >= 1.0 (got 0.8)`.
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// Bad input data: a depth file, a command-line argument, a protocol frame.
class InputError : public Error {
 public:
  using Error::Error;
};

}  // namespace proxguard
