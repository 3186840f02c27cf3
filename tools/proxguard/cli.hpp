// Small command-line helpers shared by the proxguard tools. Not real-time code.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"

namespace proxguard::tool {

/// Thrown for command-line misuse (exit code 2).
class UsageError : public Error {
 public:
  using Error::Error;
};

/// Parse "a,b,c" into finite doubles; throws InputError naming the argument.
inline std::vector<double> parse_number_list(const std::string& arg_name, const std::string& text) {
  std::vector<double> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const auto comma = text.find(',', start);
    const std::string item =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end == nullptr || *end != '\0' || !std::isfinite(v)) {
      throw InputError(arg_name + " " + text + ": '" + item + "' is not a finite number");
    }
    out.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

/// Load the config named by --config (or built-in defaults rooted at `default_dir` when empty).
inline Config load_config_or_defaults(const std::string& file, const std::vector<Override>& overrides,
                                      const std::string& default_dir) {
  if (file.empty()) return default_config(default_dir, overrides);
  return load_config(file, overrides);
}

}  // namespace proxguard::tool
