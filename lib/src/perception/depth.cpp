// Depth decoding, scalar reference (Section 2.1). The SIMD path (classify_simd.cpp) fuses the
// same operations into the classification pass and must produce identical metres.
#include "proxguard/perception/depth.hpp"

#include <algorithm>
#include <cmath>

namespace proxguard {

double kinect_raw_to_m(std::uint16_t raw) noexcept {
  if (raw >= kKinectNoReading) return std::numeric_limits<double>::infinity();
  // OpenKinect tan fit (OpenKinect wiki, "Imaging Information"; Magnenat's approximation).
  return 0.1236 * std::tan(static_cast<double>(raw) / 2842.5 + 1.1863);
}

KinectDepthLut::KinectDepthLut(const DepthGate& gate) {
  for (int raw = 0; raw < kSize; ++raw) {
    const double d = kinect_raw_to_m(static_cast<std::uint16_t>(raw));
    metres[static_cast<std::size_t>(raw)] =
        std::isfinite(d) ? gate.apply(static_cast<float>(d)) : kInvalidDepth;
  }
}

float depth_scale_m(DepthFormat format) noexcept {
  switch (format) {
    case DepthFormat::kMillimetre:
      return 0.001F;
    case DepthFormat::kTum:
      return 1.0F / 5000.0F;
    case DepthFormat::kKinect11:
      break;
  }
  return 0.0F;
}

ImageSize decoded_size(int width, int height, bool decimate) noexcept {
  return decimate ? ImageSize{width / 2, height / 2} : ImageSize{width, height};
}

namespace {

template <class Decode>
void decode_generic(int width, int height, bool decimate, float* out, const Decode& decode) {
  if (!decimate) {
    const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    for (std::size_t i = 0; i < n; ++i) out[i] = decode(i);
    return;
  }
  const int ow = width / 2;
  const int oh = height / 2;
  const auto w = static_cast<std::size_t>(width);
  for (int r = 0; r < oh; ++r) {
    const std::size_t row0 = static_cast<std::size_t>(2 * r) * w;
    const std::size_t row1 = row0 + w;
    for (int c = 0; c < ow; ++c) {
      const auto c0 = static_cast<std::size_t>(2 * c);
      // Nearest valid depth wins; kInvalidDepth (+inf) loses every comparison.
      const float a = std::min(decode(row0 + c0), decode(row0 + c0 + 1));
      const float b = std::min(decode(row1 + c0), decode(row1 + c0 + 1));
      out[static_cast<std::size_t>(r) * static_cast<std::size_t>(ow) + static_cast<std::size_t>(c)] =
          std::min(a, b);
    }
  }
}

}  // namespace

void decode_depth(const std::uint16_t* frame, int width, int height, DepthFormat format,
                  const KinectDepthLut& lut, const DepthGate& gate, bool decimate, float* out) noexcept {
  if (format == DepthFormat::kKinect11) {
    decode_generic(width, height, decimate, out, [&](std::size_t i) { return lut(frame[i]); });
    return;
  }
  const float scale = depth_scale_m(format);
  decode_generic(width, height, decimate, out,
                 [&](std::size_t i) { return gate.apply(static_cast<float>(frame[i]) * scale); });
}

void decode_depth_m(const float* frame_m, int width, int height, const DepthGate& gate, bool decimate,
                    float* out) noexcept {
  decode_generic(width, height, decimate, out, [&](std::size_t i) { return gate.apply(frame_m[i]); });
}

}  // namespace proxguard
