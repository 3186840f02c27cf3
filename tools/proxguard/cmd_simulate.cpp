// proxguard simulate --config FILE --scenario FILE [--baseline none|repulsive|full] [--seed N]
//                    [--set KEY=VALUE ...] [--json] [--trace FILE]
// The closed-loop simulator (lib/include/proxguard/simulation.hpp): render -> classify ->
// control -> PXI trajectory generator, every frame period. Offline, single-threaded.
// JSON contract (stable; outside checks use it):
//   {"collisions","min_clearance_m","max_tilt_deg","return_error_deg","vsj_alignment_deg_p50",
//    "cap_frames","frames"}  (vsj_alignment_deg_p50 is null when no cap frame had a V_obs').
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config.hpp"
#include "proxguard/error.hpp"
#include "proxguard/simulation.hpp"

namespace proxguard::tool {

namespace {

int usage() {
  std::fprintf(
      stderr,
      "usage: proxguard simulate --config FILE --scenario FILE [--baseline none|repulsive|full]\n"
      "                          [--seed N] [--set KEY=VALUE ...] [--json] [--trace FILE.csv] [--fast]\n"
      "  baseline none: no avoidance; repulsive: no preparatory term; full (default): both.\n"
      "  --trace writes one CSV row per frame (t, mode, clearance, tilt, theta, joints).\n"
      "  --fast renders at the decimated resolution (paper camera model only).\n");
  return 2;
}

}  // namespace

int cmd_simulate(int argc, char** argv) {
  std::string config_file, scenario_file, trace_file;
  Baseline baseline = Baseline::kFull;
  std::uint64_t seed = 1;
  bool json = false;
  bool fast = false;
  std::vector<Override> overrides;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--config" && has_value) {
      config_file = argv[++i];
    } else if (a == "--scenario" && has_value) {
      scenario_file = argv[++i];
    } else if (a == "--baseline" && has_value) {
      const std::string b = argv[++i];
      if (b == "none") {
        baseline = Baseline::kNone;
      } else if (b == "repulsive") {
        baseline = Baseline::kRepulsive;
      } else if (b == "full") {
        baseline = Baseline::kFull;
      } else {
        std::fprintf(stderr, "proxguard simulate: --baseline %s: must be none, repulsive or full\n",
                     b.c_str());
        return usage();
      }
    } else if (a == "--seed" && has_value) {
      const std::string s = argv[++i];
      char* end = nullptr;
      const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
      if (s.empty() || end == nullptr || *end != '\0') {
        std::fprintf(stderr, "proxguard simulate: --seed %s: must be a non-negative integer\n", s.c_str());
        return usage();
      }
      seed = v;
    } else if (a == "--set" && has_value) {
      overrides.push_back(parse_override(argv[++i]));
    } else if (a == "--trace" && has_value) {
      trace_file = argv[++i];
    } else if (a == "--fast") {
      fast = true;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "proxguard simulate: unexpected argument '%s'\n", a.c_str());
      return usage();
    }
  }
  if (config_file.empty() || scenario_file.empty()) {
    std::fprintf(stderr, "proxguard simulate: --config FILE and --scenario FILE are required\n");
    return usage();
  }
  std::vector<SimulationFrame> trace;
  SimulationResult r;
  try {
    r = simulate_files(config_file, scenario_file, baseline, seed, overrides,
                       trace_file.empty() ? nullptr : &trace, fast);
  } catch (const Error& e) {
    std::fprintf(stderr, "proxguard simulate: %s\n", e.what());
    return 1;
  }
  if (!trace_file.empty()) {
    std::ofstream out(trace_file);
    if (!out) {
      std::fprintf(stderr, "proxguard simulate: --trace %s: cannot write\n", trace_file.c_str());
      return 1;
    }
    out << "t_s,mode,status,clearance_m,tilt_deg,obstacle_points,theta_deg,theta_valid";
    if (!trace.empty()) {
      for (Eigen::Index j = 0; j < trace.front().q.size(); ++j) out << ",q" << (j + 1) << "_rad";
    }
    out << "\n";
    for (const auto& f : trace) {
      out << f.t_s << ',' << to_string(f.mode) << ',' << to_string(f.status) << ',' << f.clearance_m << ','
          << f.tilt_deg << ',' << f.obstacle_points << ',' << f.theta_deg << ',' << (f.theta_valid ? 1 : 0);
      for (Eigen::Index j = 0; j < f.q.size(); ++j) out << ',' << f.q[j];
      out << "\n";
    }
  }
  if (json) {
    nlohmann::json j;
    j["collisions"] = r.collisions;
    j["min_clearance_m"] = r.min_clearance_m;
    j["max_tilt_deg"] = r.max_tilt_deg;
    j["return_error_deg"] = r.return_error_deg;
    if (std::isnan(r.vsj_alignment_deg_p50)) {
      j["vsj_alignment_deg_p50"] = nullptr;
    } else {
      j["vsj_alignment_deg_p50"] = r.vsj_alignment_deg_p50;
    }
    j["cap_frames"] = r.cap_frames;
    j["frames"] = r.frames;
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("collisions            %d frames\n", r.collisions);
    std::printf("min clearance         %.4f m\n", r.min_clearance_m);
    std::printf("max glass tilt        %.4f deg\n", r.max_tilt_deg);
    std::printf("return error          %.4f deg\n", r.return_error_deg);
    std::printf("VSJ alignment (p50)   %.2f deg\n", r.vsj_alignment_deg_p50);
    std::printf("cap frames            %d of %d\n", r.cap_frames, r.frames);
  }
  return 0;
}

}  // namespace proxguard::tool
