// libFuzzer: load_config (YAML parse + schema validation) on arbitrary bytes either returns a
// Config or throws ConfigError/InputError; any other exception, a crash or a sanitizer report is a
// bug. A loaded config must also round-trip through the effective-config writer: dump_config
// (what `proxguard config check` prints) written to a file loads again without an error and
// dumps to the same text (every schema key, as dump_config shows it), and the reloaded config
// still loads its robot exactly when the first one did (load_robot, the daemon's next step).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <string>

#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "support/fuzz_files.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

// The dump without its first line ("# effective proxguard configuration (from <file>)").
std::string body(const std::string& dump) {
  const auto nl = dump.find('\n');
  return nl == std::string::npos ? std::string() : dump.substr(nl + 1);
}

bool robot_loads(const proxguard::Config& config) {
  try {
    (void)proxguard::load_robot(config);
    return true;
  } catch (const proxguard::Error&) {
    return false;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const proxguard::fuzz::InputFile input("proxguard.yaml");
  static const proxguard::fuzz::InputFile dumped("proxguard-dump.yaml");
  const auto& file = input.write(data, size);
  std::optional<proxguard::Config> config;
  try {
    config = proxguard::load_config(file);
  } catch (const proxguard::Error&) {
    return 0;  // rejected with a message: the expected outcome for bad input
  }
  const std::string text = proxguard::dump_config(*config);
  const auto& again_file = dumped.write(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
  std::optional<proxguard::Config> again;
  try {
    again = proxguard::load_config(again_file);
  } catch (const proxguard::Error&) {
    check(false);  // the writer's output of a valid config must load
  }
  check(body(proxguard::dump_config(*again)) == body(text));
  check(robot_loads(*config) == robot_loads(*again));
  return 0;
}
