// libFuzzer: read_depth_file (raw 16-bit PGM parser and libpng 16-bit greyscale reader, chosen
// by content) on arbitrary bytes either returns an image whose sample count equals
// width * height or throws proxguard::Error (InputError); anything else is a bug. The first
// byte of the input picks the requested format (auto, kinect11, mm, tum) so each path is hit.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "proxguard/core/error.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "support/fuzz_files.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static constexpr proxguard::DepthFileFormat kFormats[] = {
      proxguard::DepthFileFormat::kAuto, proxguard::DepthFileFormat::kKinect11,
      proxguard::DepthFileFormat::kMillimetre, proxguard::DepthFileFormat::kTum};
  const auto format = kFormats[data[0] % 4];
  static const proxguard::fuzz::InputFile input("depth/input.img");
  const auto& file = input.write(data + 1, size - 1);
  try {
    const proxguard::DepthImage image = proxguard::read_depth_file(file, format);
    if (image.width <= 0 || image.height <= 0) std::abort();
    if (image.samples.size() !=
        static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
      std::abort();
  } catch (const proxguard::Error&) {
  }
  return 0;
}
