// proxguard simulate --config FILE --scenario FILE [--baseline none|repulsive|full] [--seed N]
//                    [--set KEY=VALUE ...] [--json] [--trace FILE]
// proxguard simulate --monte-carlo N --seed S [--config FILE] [--scenario BASE] [--fast] [--jobs J]
//                    [--ranges default|wide] [--json]   (J worker threads; the output does not
//                    depend on J; ranges: monte_carlo.hpp)
// proxguard simulate --monte-carlo N --seed S --trial K [--baseline B] [--trace FILE] [...]
//                    only trial K of that study, one baseline (diagnosis; one JSON record)
// The closed-loop simulator (lib/include/proxguard/sim/simulation.hpp): render -> classify ->
// control -> PXI trajectory generator, every frame period. Offline, single-threaded.
// JSON contract (stable; outside checks use it):
//   {"collisions","min_clearance_m","max_tilt_deg","return_error_deg","returned_s",
//    "vsj_alignment_deg_p50","cap_frames","ssm_stop_frames","ssm_scaled_frames","frames"}
//    (vsj_alignment_deg_p50 is null when no cap frame had a V_obs'; returned_s, the time from which every
//    joint stays within 1 deg of the initial pose, is null when the arm is not back at the end).
// Monte Carlo (the study: lib/include/proxguard/sim/monte_carlo_study.hpp; the randomised
// ranges: monte_carlo.hpp; this file only prints it): N trials drawn from seed S, each run for
// the baselines none, repulsive and full on the identical trial; prints
//   {"study":{"ranges","seed","trials","draws","rejected_unobservable","rejected_unescapable",
//             "rejected_fixed_contact","return_time_s"},
//    "trials":[{single-run keys + "trial","seed","baseline", randomised parameters, "redraw",
//               "observable","escapable","warning_s","required_m","reach_m",
//               "escape_speed_m_per_s"}, ...],
//    "aggregate":{"none":{...},"repulsive":{...},"full":{...}}}
// (default ranges: draws failing assess_avoidability() are redrawn, monte_carlo.hpp; the
// aggregate covers the kept trials; --ranges wide keeps every first draw).
// Aggregate per baseline: collisions = total collision frames over the trials; min_clearance_m
// = worst (smallest); max_tilt_deg = worst (largest); return_error_deg = largest;
// vsj_alignment_deg_p50 = median of the trials' medians (null when no trial had one);
// cap_frames, frames = sums; collision_rate = fraction of trials with >= 1 collision frame;
// collision_trials; trials; min_clearance_m_p5/p50/p95 = percentiles (nearest rank) of the
// trials' minimum clearance.
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/monte_carlo.hpp"
#include "proxguard/sim/monte_carlo_study.hpp"
#include "proxguard/sim/scenario.hpp"
#include "proxguard/sim/simulation.hpp"
#include "tool_support.hpp"

namespace proxguard::tool {

namespace {

nlohmann::json result_json(const SimulationResult& r) {
  nlohmann::json j;
  j["collisions"] = r.collisions;
  j["min_clearance_m"] = r.min_clearance_m;
  j["max_tilt_deg"] = r.max_tilt_deg;
  j["return_error_deg"] = r.return_error_deg;
  if (std::isinf(r.returned_s)) {
    j["returned_s"] = nullptr;
  } else {
    j["returned_s"] = r.returned_s;
  }
  if (std::isnan(r.vsj_alignment_deg_p50)) {
    j["vsj_alignment_deg_p50"] = nullptr;
  } else {
    j["vsj_alignment_deg_p50"] = r.vsj_alignment_deg_p50;
  }
  j["cap_frames"] = r.cap_frames;
  j["ssm_stop_frames"] = r.ssm_stop_frames;
  j["ssm_scaled_frames"] = r.ssm_scaled_frames;
  j["frames"] = r.frames;
  return j;
}

nlohmann::json vec_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

int write_trace(const std::string& trace_file, const std::vector<SimulationFrame>& trace) {
  std::ofstream out(trace_file);
  if (!out) {
    std::fprintf(stderr, "proxguard simulate: --trace %s: cannot write\n", trace_file.c_str());
    return 1;
  }
  out << "t_s,mode,status,clearance_m,tilt_deg,obstacle_points,theta_deg,theta_valid,flags,limit_scale";
  if (!trace.empty()) {
    for (Eigen::Index j = 0; j < trace.front().q.size(); ++j) out << ",q" << (j + 1) << "_rad";
  }
  out << "\n";
  for (const auto& f : trace) {
    out << f.t_s << ',' << to_string(f.mode) << ',' << to_string(f.status) << ',' << f.clearance_m << ','
        << f.tilt_deg << ',' << f.obstacle_points << ',' << f.theta_deg << ',' << (f.theta_valid ? 1 : 0)
        << ',' << f.flags << ',' << f.limit_scale;
    for (Eigen::Index j = 0; j < f.q.size(); ++j) out << ',' << f.q[j];
    out << "\n";
  }
  return 0;
}

nlohmann::json nan_null(double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); }

/// J worker threads taking trial indices from a counter (J = 1: the calling thread only).
ParallelFor thread_pool(int jobs) {
  return [jobs](long n, const std::function<void(long)>& body) {
    std::atomic<long> next{0};
    auto worker = [&] {
      for (long i = next++; i < n; i = next++) body(i);
    };
    std::vector<std::thread> threads;
    for (int k = 1; k < jobs; ++k) threads.emplace_back(worker);
    worker();
    for (auto& th : threads) th.join();
  };
}

/// One trial's draw and one baseline's result as a JSON record. Not real-time safe.
nlohmann::json trial_record(const MonteCarloTrial& t, const SimulationResult& result, Baseline baseline) {
  nlohmann::json rec = result_json(result);
  rec["trial"] = t.trial;
  rec["seed"] = t.seed;
  rec["baseline"] = baseline_name(baseline);
  rec["shape"] = to_string(t.shape);
  rec["size_m"] = t.size_m;
  rec["target_link"] = t.target_link;
  rec["target_capsule"] = t.target_capsule;
  rec["target_m"] = vec_json(t.target_m);
  rec["start_m"] = vec_json(t.start_m);
  rec["approach_azimuth_deg"] = t.approach_azimuth_deg;
  rec["approach_elevation_deg"] = t.approach_elevation_deg;
  rec["start_distance_m"] = t.start_distance_m;
  rec["speed_m_per_s"] = t.speed_m_per_s;
  rec["wait_s"] = t.wait_s;
  rec["dwell_s"] = t.dwell_s;
  rec["noise_m"] = t.noise_m;
  rec["duration_s"] = t.scenario.duration_s;
  rec["redraw"] = t.redraw;
  return rec;
}

nlohmann::json trial_json(const MonteCarloTrialOutcome& o, std::size_t b) {
  nlohmann::json rec = trial_record(o.trial, o.results[b], kStudyBaselines[b]);
  const Avoidability& av = o.avoidability;
  rec["observable"] = av.observable;
  rec["escapable"] = av.escapable;
  rec["warning_s"] = av.warning_s;
  rec["required_m"] = av.required_m;
  rec["reach_m"] = av.reach_m;
  rec["escape_speed_m_per_s"] = av.escape_speed_m_s;
  return rec;
}

nlohmann::json aggregate_json(const MonteCarloAggregate& g) {
  nlohmann::json a;
  a["collisions"] = g.collisions;
  a["min_clearance_m"] = nan_null(g.min_clearance_m);
  a["max_tilt_deg"] = g.max_tilt_deg;
  a["return_error_deg"] = g.return_error_deg;
  a["vsj_alignment_deg_p50"] = nan_null(g.vsj_alignment_deg_p50);
  a["cap_frames"] = g.cap_frames;
  a["frames"] = g.frames;
  a["trials"] = g.trials;
  a["collision_trials"] = g.collision_trials;
  a["collision_rate"] = g.collision_rate;
  if (g.trials > 0) {
    a["min_clearance_m_p5"] = g.min_clearance_m_p5;
    a["min_clearance_m_p50"] = g.min_clearance_m_p50;
    a["min_clearance_m_p95"] = g.min_clearance_m_p95;
  }
  return a;
}

void print_study(const MonteCarloStudyResult& r, bool json) {
  if (json) {
    nlohmann::json trials = nlohmann::json::array();
    for (const auto& o : r.outcomes) {
      for (std::size_t b = 0; b < kStudyBaselines.size(); ++b) trials.push_back(trial_json(o, b));
    }
    nlohmann::json aggregate;
    for (std::size_t b = 0; b < kStudyBaselines.size(); ++b)
      aggregate[baseline_name(kStudyBaselines[b])] = aggregate_json(r.aggregate[b]);
    nlohmann::json study;
    study["ranges"] = r.reject_unavoidable ? "default" : "wide";
    study["seed"] = r.seed;
    study["trials"] = r.trials;
    study["draws"] = r.draws;
    study["rejected_unobservable"] = r.rejected_unobservable;
    study["rejected_unescapable"] = r.rejected_unescapable;
    study["rejected_fixed_contact"] = r.rejected_fixed_contact;
    study["return_time_s"] = r.return_time_s;
    nlohmann::json out;
    out["study"] = study;
    out["trials"] = trials;
    out["aggregate"] = aggregate;
    std::printf("%s\n", out.dump().c_str());
    return;
  }
  std::printf("%ld trials (%ld draws; rejected: %d unobservable, %d unescapable, %d fixed contact)\n",
              r.trials, r.draws, r.rejected_unobservable, r.rejected_unescapable, r.rejected_fixed_contact);
  std::printf("%-10s %8s %10s %14s %12s %12s\n", "baseline", "trials", "coll.rate", "min clear. m",
              "max tilt", "max return");
  for (std::size_t b = 0; b < kStudyBaselines.size(); ++b) {
    const MonteCarloAggregate& a = r.aggregate[b];
    std::printf("%-10s %8ld %10.3f %14.4f %12.3f %12.3f\n", baseline_name(kStudyBaselines[b]), a.trials,
                a.collision_rate, std::isnan(a.min_clearance_m) ? 0.0 : a.min_clearance_m, a.max_tilt_deg,
                a.return_error_deg);
  }
}

/// --monte-carlo N --trial K: one trial of the study, one baseline, one JSON record.
int print_single_trial(const MonteCarloStudyOptions& study, long trial, Baseline baseline,
                       const std::string& trace_file) {
  std::vector<SimulationFrame> trace;
  const MonteCarloSingleRun run =
      run_monte_carlo_single_trial(study, trial, baseline, trace_file.empty() ? nullptr : &trace);
  if (!trace_file.empty() && write_trace(trace_file, trace) != 0) return 1;
  const nlohmann::json rec = trial_record(run.trial, run.result, baseline);
  std::printf("%s\n", rec.dump().c_str());
  return 0;
}

struct SimulateOptions {
  std::string config_file, scenario_file, trace_file;
  Baseline baseline = Baseline::kFull;
  std::uint64_t seed = 1;
  bool json = false;
  bool fast = false;
  std::vector<Override> overrides;
  long monte_carlo = 0;
  long only_trial = -1;
  MonteCarloRanges ranges = kMonteCarloRanges;
  int jobs = 1;
};

int run_simulate(const SimulateOptions& o) {
  const std::string& config_file = o.config_file;
  const std::string& scenario_file = o.scenario_file;
  const std::string& trace_file = o.trace_file;
  const long monte_carlo = o.monte_carlo;
  const long only_trial = o.only_trial;
  if (monte_carlo > 0) {
    if (!trace_file.empty() && only_trial < 0) {
      throw cli::UsageError("--trace is for single runs (--monte-carlo with --trial K)");
    }
    if (only_trial >= monte_carlo) {
      throw cli::UsageError("--trial " + std::to_string(only_trial) + ": must be below --monte-carlo " +
                            std::to_string(monte_carlo));
    }
    MonteCarloStudyOptions study;
    study.trials = monte_carlo;
    study.seed = o.seed;
    if (!config_file.empty()) study.config_file = config_file;
    if (!scenario_file.empty()) study.scenario_file = scenario_file;
    study.overrides = o.overrides;
    study.fast = o.fast;
    study.ranges = o.ranges;
    study.parallel_for = thread_pool(o.jobs);
    try {
      if (only_trial >= 0) return print_single_trial(study, only_trial, o.baseline, trace_file);
      print_study(run_monte_carlo_study(study), o.json);
      return 0;
    } catch (const Error& e) {
      std::fprintf(stderr, "proxguard simulate: %s\n", e.what());
      return 1;
    }
  }
  if (config_file.empty() || scenario_file.empty()) {
    throw cli::UsageError("--config FILE and --scenario FILE are required (without --monte-carlo)");
  }
  std::vector<SimulationFrame> trace;
  SimulationResult r;
  try {
    r = simulate_files(config_file, scenario_file, o.baseline, o.seed, o.overrides,
                       trace_file.empty() ? nullptr : &trace, o.fast);
  } catch (const Error& e) {
    std::fprintf(stderr, "proxguard simulate: %s\n", e.what());
    return 1;
  }
  if (!trace_file.empty() && write_trace(trace_file, trace) != 0) return 1;
  if (o.json) {
    std::printf("%s\n", result_json(r).dump().c_str());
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

}  // namespace

Command add_simulate_command(CLI::App& parent) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* app =
      parent.add_subcommand("simulate", "the closed-loop simulator; --monte-carlo N: the randomised study");
  cli::add_config(*app, o->config_file, "configuration (with --monte-carlo default config/proxguard.yaml)");
  app->add_option("--scenario", o->scenario_file,
                  "scenario (with --monte-carlo the base scenario, default config/scenarios/paper-demo.yaml)")
      ->type_name("FILE");
  app->add_option_function<std::string>(
         "--baseline",
         [o](const std::string& b) {
           o->baseline = b == "none"        ? Baseline::kNone
                         : b == "repulsive" ? Baseline::kRepulsive
                         : b == "ssm"       ? Baseline::kSsm
                         : b == "full+ssm"  ? Baseline::kFullSsm
                                            : Baseline::kFull;
         },
         "none: no avoidance; repulsive: no preparatory term; full (default): both; ssm: the "
         "speed-and-separation supervisor alone; full+ssm: full with the supervisor")
      ->check(cli::one_of({"none", "repulsive", "full", "ssm", "full+ssm"}));
  app->add_option("--seed", o->seed, "random seed (sensor noise; the study's trials)")
      ->check(cli::integer(0, std::numeric_limits<long long>::max(), "a non-negative integer"));
  cli::add_set(*app, o->overrides);
  cli::add_json(*app, o->json);
  app->add_option("--trace", o->trace_file,
                  "write one CSV row per frame (t, mode, clearance, tilt, theta, flags, joints)")
      ->type_name("FILE.csv");
  app->add_flag("--fast", o->fast, "render at the decimated resolution (paper camera model only)");
  app->add_option("--monte-carlo", o->monte_carlo,
                  "run N randomised trials, each for the baselines none, repulsive and full")
      ->type_name("N")
      ->check(cli::integer(1, 1000000));
  app->add_option("--trial", o->only_trial, "with --monte-carlo: run only trial K of the study, one baseline")
      ->type_name("K")
      ->check(cli::integer(0, std::numeric_limits<long>::max(), "a non-negative integer"));
  app->add_option_function<std::string>(
         "--ranges",
         [o](const std::string& r) { o->ranges = r == "wide" ? kMonteCarloRangesWide : kMonteCarloRanges; },
         "the study's parameter ranges (lib/include/proxguard/sim/monte_carlo.hpp)")
      ->check(cli::one_of({"default", "wide"}));
  app->add_option("--jobs", o->jobs, "worker threads of the study (the output does not depend on J)")
      ->type_name("J")
      ->check(cli::integer(1, 64));
  app->footer("Monte Carlo ranges: lib/include/proxguard/sim/monte_carlo.hpp, docs/evaluation.md.");
  return {app, [o] { return run_simulate(*o); }};
}

}  // namespace proxguard::tool
