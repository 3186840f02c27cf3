// Depth decoding (Section 2.1 of the paper, first step): sensor samples to metres, valid-range
// gating and the optional 640x480 -> 320x240 decimation. The decoded depth convention used by
// the whole perception path: float metres along the optical axis, +infinity = no valid reading
// (missing, or outside [min_depth_m, max_depth_m]); +infinity makes "nearest of a block" a
// plain minimum.
// Real-time safety: decoding, gating and table lookups are real-time safe (no allocation, no
// exceptions, caller-provided outputs); building a KinectDepthLut is set-up code.
// Formats and decimation: docs/perception.md, "Decoding (Section 2.1, first step)".
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "proxguard/config/config.hpp"

namespace proxguard {

/// Decoded depth of a pixel without a valid reading.
inline constexpr float kInvalidDepth = std::numeric_limits<float>::infinity();
/// Kinect v1 raw disparity value meaning "no reading".
inline constexpr std::uint16_t kKinectNoReading = 2047;

/// Kinect v1 11-bit raw disparity to metres, the OpenKinect tan fit (Stéphane Magnenat's fit
/// published on the OpenKinect wiki, "Imaging Information"):
///   depth_m = 0.1236 * tan(raw / 2842.5 + 1.1863).
/// The argument passes pi/2 at raw ~ 1093, so larger raw values give negative (invalid) depths;
/// raw = 2047 is "no reading" and returns +infinity. No range gating. Real-time safe.
[[nodiscard]] double kinect_raw_to_m(std::uint16_t raw) noexcept;

/// Valid-range gate: depths outside [min_m, max_m] (and NaN/0) become kInvalidDepth.
struct DepthGate {
  float min_m = 0.5F;
  float max_m = 4.0F;
  [[nodiscard]] float apply(float d_m) const noexcept {
    return (d_m >= min_m && d_m <= max_m) ? d_m : kInvalidDepth;
  }
  /// From perception.min_depth_m / max_depth_m.
  static DepthGate from(const PerceptionConfig& p) noexcept {
    return {static_cast<float>(p.min_depth_m), static_cast<float>(p.max_depth_m)};
  }
};

/// The 2048-entry lookup table raw disparity -> gated metres (kInvalidDepth outside the gate
/// and for 2047), built once. Building is cheap but not meant for the cycle; lookup is
/// real-time safe. Samples >= 2048 read entry 2047 (invalid).
struct KinectDepthLut {
  static constexpr int kSize = 2048;
  alignas(64) std::array<float, kSize> metres{};
  explicit KinectDepthLut(const DepthGate& gate = {});
  [[nodiscard]] float operator()(std::uint16_t raw) const noexcept {
    return metres[raw < kSize ? raw : kSize - 1];
  }
};

/// Metres per count of a 16-bit format: 0.001 (kMillimetre), 1/5000 (kTum); 0 for kKinect11.
[[nodiscard]] float depth_scale_m(DepthFormat format) noexcept;

/// Output size of decode_depth: (w/2, h/2) when decimating (w, h even), else (w, h).
struct ImageSize {
  int width = 0;
  int height = 0;
  [[nodiscard]] std::size_t pixels() const noexcept {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
};
[[nodiscard]] ImageSize decoded_size(int width, int height, bool decimate) noexcept;

/// Scalar reference decoder of one 16-bit frame (row-major, width x height) into gated metres
/// (`out`, decoded_size() pixels). kKinect11 goes through `lut`; kMillimetre/kTum multiply
/// by depth_scale_m (0 = missing). With `decimate`, output pixel (r, c) is the NEAREST valid
/// depth of input block rows 2r..2r+1, columns 2c..2c+1 (a near obstacle is never hidden).
/// Real-time safe (no allocation).
void decode_depth(const std::uint16_t* frame, int width, int height, DepthFormat format,
                  const KinectDepthLut& lut, const DepthGate& gate, bool decimate, float* out) noexcept;

/// Same for a frame already in metres (NaN or 0 = missing). Real-time safe.
void decode_depth_m(const float* frame_m, int width, int height, const DepthGate& gate, bool decimate,
                    float* out) noexcept;

}  // namespace proxguard
