// Small input helpers shared by the proxguard subcommands (the command line itself:
// tools/common/cli.hpp). Not real-time code.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "cli.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/perception/depth_io.hpp"

namespace proxguard::tool {

/// Parse "a,b,c" into finite doubles; throws InputError naming the argument. Not real-time safe.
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
/// Not real-time safe.
inline Config load_config_or_defaults(const std::string& file, const std::vector<Override>& overrides,
                                      const std::string& default_dir) {
  if (file.empty()) return default_config(default_dir, overrides);
  return load_config(file, overrides);
}

/// Registers `--format auto|kinect11|mm|tum` (the depth file's sample interpretation) and
/// stores the parsed value in `format`. Not real-time safe.
inline CLI::Option* add_depth_format(CLI::App& app, DepthFileFormat& format) {
  const CLI::Validator known(
      [](std::string& text) -> std::string {
        try {
          (void)parse_depth_file_format(text, "--format");
          return {};
        } catch (const InputError& e) {
          return e.what();
        }
      },
      "auto|kinect11|mm|tum");
  return app
      .add_option_function<std::string>(
          "--format",
          [&format](const std::string& text) { format = parse_depth_file_format(text, "--format"); },
          "depth file format (default auto: from the file)")
      ->check(known);
}

}  // namespace proxguard::tool
