// `proxguard bench`: a table of benchmark cases. A module adds its cases by writing a provider
// function returning BenchCase entries and listing it in kBenchProviders (cmd_bench.cpp).
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

namespace proxguard::tool {

struct BenchCase {
  std::string name;
  /// Pixels per iteration for ns_per_pixel (0: the case has no pixels; ns_per_pixel is null).
  double pixels = 0.0;
  /// Prepare the state (not timed) and return the body timed once per iteration.
  std::function<std::function<void()>()> setup;
};

/// classify-{scalar,simd}-{640,320}: decode + classify + force sums of a synthetic Kinect cell;
/// the SIMD cases run `simd_target` ("" = the CPU's best). Providers share this signature.
std::vector<BenchCase> classify_bench_cases(const std::string& simd_target);
/// Fractions of ignored, manipulator, obstacle, invalid pixels of the classify bench cell.
std::array<double, 4> classify_bench_fractions(bool decimate);

}  // namespace proxguard::tool
