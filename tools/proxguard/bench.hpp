// `proxguard bench`: a table of benchmark cases. A module adds its cases by writing a provider
// function returning BenchCase entries and listing it in kBenchProviders (cmd_bench.cpp).
#pragma once

#include <array>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace proxguard::tool {

/// A case body with optional hooks (cases with extra JSON keys).
struct BenchBody {
  std::function<void()> run;                    ///< timed once per iteration
  std::function<void()> begin_timed;            ///< optional: after the warm-up, before timing
  std::function<void(long iterations)> batch;   ///< optional: one untimed batch after timing
  std::function<void(nlohmann::json&)> report;  ///< optional: add keys to the case's row
};

struct BenchCase {
  std::string name;
  /// Pixels per iteration for ns_per_pixel (0: the case has no pixels; ns_per_pixel is null).
  double pixels = 0.0;
  /// Prepare the state (not timed) and return the body timed once per iteration.
  std::function<std::function<void()>()> setup;
  /// Alternative to `setup` for cases with hooks (used when set).
  std::function<BenchBody()> setup_reported;
};

/// classify-{scalar,simd}-{640,320}: decode + classify + force sums of a synthetic Kinect cell;
/// the SIMD cases run `simd_target` ("" = the CPU's best). Providers share this signature.
std::vector<BenchCase> classify_bench_cases(const std::string& simd_target);
/// control-step, spsc, boost-spsc, pipeline (bench_runtime.cpp).
std::vector<BenchCase> runtime_bench_cases(const std::string& simd_target);
/// Fractions of ignored, manipulator, obstacle, invalid pixels of the classify bench cell.
std::array<double, 4> classify_bench_fractions(bool decimate);
/// The same for the paper-demo frame of the classify-*-640-demo cases.
std::array<double, 4> classify_demo_fractions(double t_s);

}  // namespace proxguard::tool
