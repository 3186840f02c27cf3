// libFuzzer: load_config (YAML parse + schema validation) on arbitrary bytes either returns a
// Config or throws ConfigError/InputError; any other exception, a crash or a sanitizer report is a
// bug. A loaded config must also survive dump_config and load_robot (the daemon's next steps).
#include <cstddef>
#include <cstdint>

#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "support/fuzz_files.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const proxguard::fuzz::InputFile input("proxguard.yaml");
  const auto& file = input.write(data, size);
  try {
    const proxguard::Config config = proxguard::load_config(file);
    (void)proxguard::dump_config(config);
    (void)proxguard::load_robot(config);
  } catch (const proxguard::Error&) {
    // rejected with a message: the expected outcome for bad input
  }
  return 0;
}
