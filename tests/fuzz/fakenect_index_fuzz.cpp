// libFuzzer: the INDEX.txt parser either accepts or throws InputError, nothing else.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "proxguard/core/error.hpp"
#include "proxguard/perception/recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const auto entries = proxguard::recording::parse_index(in, "fuzz/INDEX.txt");
    for (const auto& e : entries) {
      if (e.file.find('/') != std::string::npos || e.line < 1) std::abort();
    }
  } catch (const proxguard::InputError&) {
  }
  return 0;
}
