// proxguard bench [--case NAME] [--iterations N] [--repetitions R] --json
// Each case: setup (untimed), warm-up (iterations/10, at least 1), then R repetitions of N
// iterations, each timed with steady_clock; the BEST (fastest) repetition is reported (the
// machine is shared: the fastest run is the least disturbed one).
// --case takes a comma-separated list. --interleave sets up every selected case first, then
// times repetition 1 of each case, repetition 2 of each case, ... (for ratios measured under the
// same load; meant for cases whose idle state uses no CPU, e.g. spsc and boost-spsc).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench.hpp"
#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/perception/classify.hpp"

namespace proxguard::tool {

namespace {

using Provider = std::vector<BenchCase> (*)(const std::string& simd_target);
/// Add providers of other modules here (control-step, spsc, pipeline, ...).
constexpr Provider kBenchProviders[] = {classify_bench_cases, runtime_bench_cases};

struct BenchOptions {
  std::string only;
  long iterations = 200;
  long repetitions = 7;
  bool json = false;
  bool list = false;
  bool describe = false;
  bool interleave = false;
  std::string target;  // SIMD target of the classify cases, "" = the CPU's best
};

void print_describe() {
  for (const bool dec : {false, true}) {
    const auto f = classify_bench_fractions(dec);
    std::printf("classify cell %s: ignored %.3f manipulator %.3f obstacle %.3f invalid %.3f\n",
                dec ? "320x240" : "640x480", f[0], f[1], f[2], f[3]);
  }
  for (const double t : {2.0, 2.5, 3.0, 3.5, 4.0}) {
    const auto f = classify_demo_fractions(t);
    std::printf(
        "paper-demo frame 640x480 t=%.1f s: ignored %.3f manipulator %.3f obstacle %.3f invalid %.3f\n", t,
        f[0], f[1], f[2], f[3]);
  }
}

int run_bench(const BenchOptions& o) {
  if (o.describe) {
    print_describe();
    return 0;
  }
  const std::string& only = o.only;
  const long iterations = o.iterations;
  const long repetitions = o.repetitions;
  const bool json = o.json;
  const bool interleave = o.interleave;
  const std::string& target = o.target;
  std::vector<BenchCase> cases;
  for (const Provider p : kBenchProviders) {
    for (auto& c : p(target)) cases.push_back(std::move(c));
  }
  if (o.list) {
    for (const auto& c : cases) std::cout << c.name << "\n";
    return 0;
  }
  std::vector<std::string> selected;
  for (std::size_t pos = 0; !only.empty() && pos <= only.size();) {
    const std::size_t comma = std::min(only.find(',', pos), only.size());
    selected.push_back(only.substr(pos, comma - pos));
    pos = comma + 1;
  }
  for (const auto& name : selected) {
    if (std::none_of(cases.begin(), cases.end(), [&](const BenchCase& c) { return c.name == name; })) {
      std::string names;
      for (const auto& c : cases) names += " " + c.name;
      throw InputError("--case " + name + ": unknown case (known:" + names + ")");
    }
  }
  const auto wanted = [&](const BenchCase& c) {
    return selected.empty() || std::find(selected.begin(), selected.end(), c.name) != selected.end();
  };
  struct Running {
    const BenchCase* c;
    BenchBody hooks;
    std::vector<double> ns;
  };
  const auto start = [&](const BenchCase& c) {
    Running r{&c, {}, std::vector<double>(static_cast<std::size_t>(repetitions))};
    if (c.setup_reported) {
      r.hooks = c.setup_reported();
    } else {
      r.hooks.run = c.setup();
    }
    for (long i = 0; i < std::max(1L, iterations / 10); ++i) r.hooks.run();
    if (r.hooks.begin_timed) r.hooks.begin_timed();
    return r;
  };
  const auto time_one = [&](Running& r, std::size_t rep) {
    const std::function<void()>& body = r.hooks.run;
    const auto t0 = std::chrono::steady_clock::now();
    for (long i = 0; i < iterations; ++i) body();
    const auto t1 = std::chrono::steady_clock::now();
    r.ns[rep] = std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(iterations);
  };
  nlohmann::json out = nlohmann::json::array();
  const auto finish = [&](Running& r) {
    std::sort(r.ns.begin(), r.ns.end());
    const double best = r.ns.front();
    const BenchCase& c = *r.c;
    nlohmann::json row = {{"case", c.name}, {"iterations", iterations}, {"ns_per_iter", best}};
    row["ns_per_pixel"] = c.pixels > 0.0 ? nlohmann::json(best / c.pixels) : nlohmann::json(nullptr);
    if (interleave) row["interleaved"] = true;
    if (r.hooks.batch) r.hooks.batch(iterations);
    if (r.hooks.report) r.hooks.report(row);
    out.push_back(row);
    if (!json) {
      std::printf("%-24s %10.1f ns/iter", c.name.c_str(), best);
      if (c.pixels > 0.0) std::printf("  %8.4f ns/pixel", best / c.pixels);
      for (const auto& [key, value] : row.items()) {
        if (key != "case" && key != "iterations" && key != "ns_per_iter" && key != "ns_per_pixel")
          std::printf("  %s=%s", key.c_str(), value.dump().c_str());
      }
      std::printf("\n");
    }
  };
  if (interleave) {
    std::vector<Running> running;
    running.reserve(cases.size());
    for (const auto& c : cases) {
      if (wanted(c)) running.push_back(start(c));
    }
    for (std::size_t rep = 0; rep < static_cast<std::size_t>(repetitions); ++rep) {
      for (auto& r : running) time_one(r, rep);
    }
    for (auto& r : running) finish(r);
    while (!running.empty()) running.pop_back();  // tear down in reverse order of setup
  } else {
    for (const auto& c : cases) {
      if (!wanted(c)) continue;
      Running r = start(c);
      for (std::size_t rep = 0; rep < static_cast<std::size_t>(repetitions); ++rep) time_one(r, rep);
      finish(r);
    }
  }
  if (json) std::cout << out.dump() << "\n";
  if (!json) std::printf("SIMD target: %s\n", target.empty() ? simd_target_name() : target.c_str());
  return 0;
}

}  // namespace

Command add_bench_command(CLI::App& parent) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* app = parent.add_subcommand("bench", "hot-path benchmarks (docs/performance.md)");
  app->add_option("--case", o->only, "only these cases (comma-separated; --list names them)")
      ->type_name("A,B,...");
  app->add_option("--iterations", o->iterations, "iterations per timed run (default 200)")
      ->type_name("N")
      ->check(cli::integer(1, 100000000));
  app->add_option("--repetitions", o->repetitions, "timed runs; the best is reported (default 7)")
      ->type_name("R")
      ->check(cli::integer(1, 100000000));
  app->add_flag("--list", o->list, "print the case names");
  app->add_flag("--describe", o->describe, "print the label fractions of the classify benchmark frames");
  const CLI::Validator compiled(
      [](std::string& name) -> std::string {
        const auto names = simd_targets();
        if (std::find(names.begin(), names.end(), name) != names.end()) return {};
        std::string known;
        for (const auto& n : names) known += " " + n;
        return name + ": not compiled or not supported here (available:" + known + ")";
      },
      "NAME");
  app->add_option("--target", o->target, "SIMD target of the classify cases (default: the CPU's best)")
      ->check(compiled);
  app->add_flag("--interleave", o->interleave,
                "set up every selected case, then alternate their repetitions (ratios under the same load)");
  cli::add_json(*app, o->json);
  app->footer(
      "Each case: setup, warm-up (iterations/10), then R timed runs of N iterations; the fastest is "
      "reported.");
  return {app, [o] { return run_bench(*o); }};
}

}  // namespace proxguard::tool
