// Eq. 1 of the paper: the per-point repulsive force as a function of the surface distance.
// The law is pluggable; the classification pass never calls it directly but reads a
// ForceTable sampled from it, so any law costs the same in the hot loop.
// Real-time safety: evaluating a law and ForceTable::lookup() are real-time safe; build() does
// not allocate (fixed array) but is set-up code. A ForceTable is a plain value.
// How the classification pass sums the forces: docs/perception.md, "Proximity summary (eq. 1)".
#pragma once

#include <array>
#include <cmath>
#include <functional>

namespace proxguard {

/// Bounded sigmoid (the law Flacco et al. 2012 use for repulsive velocities):
///   f(d) = f_max / (1 + exp((2 d / rho - 1) * alpha)),
/// d = surface distance (m), rho = the sensing range (m). Not allocating; real-time safe.
struct SigmoidForceLaw {
  double f_max = 1.0;  ///< force at contact (virtual newtons per m^2 of obstacle surface)
  double rho_m = 0.5;  ///< distance scale, normally the sensing range SR
  double alpha = 6.0;  ///< steepness

  [[nodiscard]] double operator()(double d_m) const noexcept {
    return f_max / (1.0 + std::exp((2.0 * d_m / rho_m - 1.0) * alpha));
  }
};

/// A force law sampled on [0, range_m] with linear interpolation; 0 beyond range_m.
/// build() allocates nothing (fixed array) but is not meant for the cycle; lookup() is
/// real-time safe and branch-light.
struct ForceTable {
  static constexpr int kSamples = 256;
  float range_m = 0.0F;
  float inv_step = 0.0F;                    ///< (kSamples - 1) / range_m
  std::array<float, kSamples + 1> value{};  ///< value[kSamples] = 0 (sentinel past the range)

  /// Sample `law` over [0, range_m]. Not real-time safe only in that `law` may be arbitrary.
  template <class Law>
  void build(const Law& law, double range) {
    range_m = static_cast<float>(range);
    inv_step = static_cast<float>((kSamples - 1) / range);
    for (int i = 0; i < kSamples; ++i) {
      value[static_cast<std::size_t>(i)] = static_cast<float>(law(range * i / (kSamples - 1)));
    }
    value[kSamples] = 0.0F;
  }

  /// Interpolated force at surface distance d_m (clamped to 0 below, 0 past the range).
  [[nodiscard]] float lookup(float d_m) const noexcept {
    float x = d_m * inv_step;
    x = x < 0.0F ? 0.0F : x;
    if (!(x < static_cast<float>(kSamples - 1))) return 0.0F;
    const int i = static_cast<int>(x);
    const float t = x - static_cast<float>(i);
    return value[static_cast<std::size_t>(i)] * (1.0F - t) + value[static_cast<std::size_t>(i) + 1] * t;
  }
};

}  // namespace proxguard
