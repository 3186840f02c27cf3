// proxguard bench [--case NAME] [--iterations N] [--repetitions R] --json
// Each case: setup (untimed), warm-up (iterations/10, at least 1), then R repetitions of N
// iterations, each timed with steady_clock; the BEST (fastest) repetition is reported (the
// machine is shared: the fastest run is the least disturbed one).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench.hpp"
#include "commands.hpp"
#include "proxguard/classify.hpp"
#include "proxguard/error.hpp"

namespace proxguard::tool {

namespace {

using Provider = std::vector<BenchCase> (*)(const std::string& simd_target);
/// Add providers of other modules here (control-step, spsc, pipeline, ...).
constexpr Provider kBenchProviders[] = {classify_bench_cases};

int usage() {
  std::fprintf(stderr,
               "usage: proxguard bench [--case NAME] [--iterations N] [--repetitions R] [--list] "
               "[--describe] [--target NAME] --json\n"
               "  best of R (default 7) timed runs of N iterations (default 200) after a warm-up\n");
  return 2;
}

long parse_positive(const std::string& arg, const std::string& text) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v <= 0 || v > 100000000) {
    throw InputError(arg + " " + text + ": must be an integer in 1..100000000");
  }
  return v;
}

}  // namespace

int cmd_bench(int argc, char** argv) {
  std::string only;
  long iterations = 200;
  long repetitions = 7;
  bool json = false;
  bool list = false;
  std::string target;  // SIMD target of the classify cases, "" = the CPU's best
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--case" && i + 1 < argc) {
      only = argv[++i];
    } else if (a == "--iterations" && i + 1 < argc) {
      iterations = parse_positive(a, argv[++i]);
    } else if (a == "--repetitions" && i + 1 < argc) {
      repetitions = parse_positive(a, argv[++i]);
    } else if (a == "--target" && i + 1 < argc) {
      target = argv[++i];
      const auto names = simd_targets();
      if (std::find(names.begin(), names.end(), target) == names.end()) {
        std::string known;
        for (const auto& n : names) known += " " + n;
        throw InputError("--target " + target + ": not compiled or not supported here (available:" + known +
                         ")");
      }
    } else if (a == "--json") {
      json = true;
    } else if (a == "--describe") {
      for (const bool dec : {false, true}) {
        const auto f = classify_bench_fractions(dec);
        std::printf("classify cell %s: ignored %.3f manipulator %.3f obstacle %.3f invalid %.3f\n",
                    dec ? "320x240" : "640x480", f[0], f[1], f[2], f[3]);
      }
      return 0;
    } else if (a == "--list") {
      list = true;
    } else {
      return usage();
    }
  }
  std::vector<BenchCase> cases;
  for (const Provider p : kBenchProviders) {
    for (auto& c : p(target)) cases.push_back(std::move(c));
  }
  if (list) {
    for (const auto& c : cases) std::cout << c.name << "\n";
    return 0;
  }
  if (!only.empty() &&
      std::none_of(cases.begin(), cases.end(), [&](const BenchCase& c) { return c.name == only; })) {
    std::string names;
    for (const auto& c : cases) names += " " + c.name;
    throw InputError("--case " + only + ": unknown case (known:" + names + ")");
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& c : cases) {
    if (!only.empty() && c.name != only) continue;
    const std::function<void()> body = c.setup();
    for (long i = 0; i < std::max(1L, iterations / 10); ++i) body();
    std::vector<double> ns(static_cast<std::size_t>(repetitions));
    for (auto& t : ns) {
      const auto t0 = std::chrono::steady_clock::now();
      for (long i = 0; i < iterations; ++i) body();
      const auto t1 = std::chrono::steady_clock::now();
      t = std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(iterations);
    }
    std::sort(ns.begin(), ns.end());
    const double best = ns.front();
    nlohmann::json row = {{"case", c.name}, {"iterations", iterations}, {"ns_per_iter", best}};
    row["ns_per_pixel"] = c.pixels > 0.0 ? nlohmann::json(best / c.pixels) : nlohmann::json(nullptr);
    out.push_back(row);
    if (!json) {
      std::printf("%-24s %10.1f ns/iter", c.name.c_str(), best);
      if (c.pixels > 0.0) std::printf("  %8.4f ns/pixel", best / c.pixels);
      std::printf("\n");
    }
  }
  if (json) std::cout << out.dump() << "\n";
  if (!json) std::printf("SIMD target: %s\n", target.empty() ? simd_target_name() : target.c_str());
  return 0;
}

}  // namespace proxguard::tool
