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
//   {"collisions","min_clearance_m","max_tilt_deg","return_error_deg","vsj_alignment_deg_p50",
//    "cap_frames","frames"}  (vsj_alignment_deg_p50 is null when no cap frame had a V_obs').
// Monte Carlo (monte_carlo.hpp: the randomised ranges): N trials drawn from seed S, each run for
// the baselines none, repulsive and full on the identical trial; prints
//   {"study":{"ranges","seed","trials","draws","rejected_unobservable","rejected_unescapable",
//             "rejected_fixed_contact"},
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
#include <limits>
#include <memory>
#include <mutex>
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
  if (std::isnan(r.vsj_alignment_deg_p50)) {
    j["vsj_alignment_deg_p50"] = nullptr;
  } else {
    j["vsj_alignment_deg_p50"] = r.vsj_alignment_deg_p50;
  }
  j["cap_frames"] = r.cap_frames;
  j["frames"] = r.frames;
  return j;
}

nlohmann::json vec_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

/// Nearest-rank percentile of a sorted, non-empty vector.
double percentile(const std::vector<double>& sorted, double p) {
  const auto n = sorted.size();
  auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(n)));
  rank = std::clamp<std::size_t>(rank, 1, n);
  return sorted[rank - 1];
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const auto n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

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

int run_monte_carlo(long n_trials, std::uint64_t seed, const std::string& config_file,
                    const std::string& scenario_file, const std::vector<Override>& extra, bool fast,
                    bool json, int jobs, const MonteCarloRanges& ranges_in, long only_trial,
                    Baseline only_baseline, const std::string& trace_file) {
  const Scenario base = load_scenario(scenario_file);
  std::vector<Override> overrides = base.overrides;
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  const Config config = load_config(config_file, overrides);
  const RobotModel robot = base.robot.empty() ? load_robot(config) : load_robot(base.robot);
  MonteCarloRanges ranges = ranges_in;
  ranges.sensing_range_m = config.perception.sensing_range_m;
  ranges.kshp = config.perception.kshp;
  struct Named {
    Baseline baseline;
    const char* name;
  };
  const Named baselines[] = {
      {Baseline::kNone, "none"}, {Baseline::kRepulsive, "repulsive"}, {Baseline::kFull, "full"}};
  struct Acc {
    std::vector<SimulationResult> results;
  };
  Acc acc[3];
  // Trials are independent: `jobs` worker threads take trial indices from a counter and store
  // results by index, so the output does not depend on the number of jobs.
  if (only_trial >= 0) {
    // One trial, one baseline (diagnosis: --trial K [--baseline B] [--trace FILE]).
    MonteCarloTrial t;
    Config trial_config = config;
    Avoidability av;
    for (int a = 0; a <= ranges.max_redraws; ++a) {  // the same draw the study keeps
      t = make_monte_carlo_trial(base, robot, seed, static_cast<int>(only_trial), ranges, a);
      trial_config.sensor.sim_noise_m = t.noise_m;
      if (!ranges.reject_unavoidable) break;
      const SimulationResult rn =
          Simulation(trial_config, robot, t.scenario, Baseline::kNone, t.seed, fast).run();
      av = assess_avoidability(t, robot, rn.first_cap_s, rn.first_collision_s);
      if (av.avoidable()) break;
    }
    Simulation sim(trial_config, robot, t.scenario, only_baseline, t.seed, fast);
    std::vector<SimulationFrame> trace;
    const SimulationResult r = sim.run(trace_file.empty() ? nullptr : &trace);
    if (!trace_file.empty() && write_trace(trace_file, trace) != 0) return 1;
    nlohmann::json rec = result_json(r);
    rec["trial"] = t.trial;
    rec["target_link"] = t.target_link;
    rec["shape"] = to_string(t.shape);
    rec["size_m"] = t.size_m;
    rec["target_m"] = vec_json(t.target_m);
    rec["start_m"] = vec_json(t.start_m);
    rec["speed_m_per_s"] = t.speed_m_per_s;
    rec["wait_s"] = t.wait_s;
    rec["dwell_s"] = t.dwell_s;
    rec["duration_s"] = t.scenario.duration_s;
    rec["redraw"] = t.redraw;
    std::printf("%s\n", rec.dump().c_str());
    return 0;
  }
  // Trial i: draws a = 0, 1, ... until one passes assess_avoidability() (or the first draw,
  // without reject_unavoidable); `none` runs first, since the criterion needs it.
  std::vector<MonteCarloTrial> specs(static_cast<std::size_t>(n_trials));
  std::vector<Avoidability> avoid(static_cast<std::size_t>(n_trials));
  std::vector<std::array<int, 3>> rejected(static_cast<std::size_t>(n_trials), {0, 0, 0});
  std::vector<std::array<SimulationResult, 3>> results(static_cast<std::size_t>(n_trials));
  std::atomic<long> next{0};
  std::mutex error_mutex;
  std::string error;
  auto worker = [&]() {
    for (long i = next++; i < n_trials; i = next++) {
      const auto ui = static_cast<std::size_t>(i);
      try {
        for (int a = 0;; ++a) {
          if (a > ranges.max_redraws) {
            throw ConfigError("Monte Carlo: trial " + std::to_string(i) + ": no avoidable draw in " +
                              std::to_string(ranges.max_redraws + 1) + " draws");
          }
          specs[ui] = make_monte_carlo_trial(base, robot, seed, static_cast<int>(i), ranges, a);
          const MonteCarloTrial& t = specs[ui];
          Config trial_config = config;
          trial_config.sensor.sim_noise_m = t.noise_m;
          Simulation none(trial_config, robot, t.scenario, Baseline::kNone, t.seed, fast);
          results[ui][0] = none.run();
          avoid[ui] =
              assess_avoidability(t, robot, results[ui][0].first_cap_s, results[ui][0].first_collision_s);
          if (ranges.reject_unavoidable && !avoid[ui].avoidable()) {
            ++rejected[ui][!avoid[ui].observable ? 0 : !avoid[ui].escapable ? 1 : 2];
            continue;
          }
          for (int b = 1; b < 3; ++b) {
            Simulation sim(trial_config, robot, t.scenario, baselines[b].baseline, t.seed, fast);
            results[ui][static_cast<std::size_t>(b)] = sim.run();
          }
          break;
        }
      } catch (const Error& e) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (error.empty()) error = "trial " + std::to_string(i) + ": " + e.what();
      }
    }
  };
  std::vector<std::thread> threads;
  for (int k = 1; k < jobs; ++k) threads.emplace_back(worker);
  worker();
  for (auto& th : threads) th.join();
  if (!error.empty()) throw InputError(error);
  nlohmann::json trials = nlohmann::json::array();
  for (long i = 0; i < n_trials; ++i) {
    const MonteCarloTrial& t = specs[static_cast<std::size_t>(i)];
    for (int b = 0; b < 3; ++b) {
      const SimulationResult& r = results[static_cast<std::size_t>(i)][static_cast<std::size_t>(b)];
      acc[b].results.push_back(r);
      nlohmann::json rec = result_json(r);
      rec["trial"] = t.trial;
      rec["seed"] = t.seed;
      rec["baseline"] = baselines[b].name;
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
      const Avoidability& av = avoid[static_cast<std::size_t>(i)];
      rec["observable"] = av.observable;
      rec["escapable"] = av.escapable;
      rec["warning_s"] = av.warning_s;
      rec["required_m"] = av.required_m;
      rec["reach_m"] = av.reach_m;
      rec["escape_speed_m_per_s"] = av.escape_speed_m_s;
      trials.push_back(rec);
    }
  }
  nlohmann::json aggregate;
  for (int b = 0; b < 3; ++b) {
    const auto& rs = acc[b].results;
    int collisions = 0, collision_trials = 0, cap_frames = 0, frames = 0;
    double max_tilt = 0.0, max_return = 0.0;
    std::vector<double> clearance, alignment;
    for (const auto& r : rs) {
      collisions += r.collisions;
      collision_trials += r.collisions > 0 ? 1 : 0;
      cap_frames += r.cap_frames;
      frames += r.frames;
      max_tilt = std::max(max_tilt, r.max_tilt_deg);
      max_return = std::max(max_return, r.return_error_deg);
      clearance.push_back(r.min_clearance_m);
      if (!std::isnan(r.vsj_alignment_deg_p50)) alignment.push_back(r.vsj_alignment_deg_p50);
    }
    std::sort(clearance.begin(), clearance.end());
    nlohmann::json a;
    a["collisions"] = collisions;
    a["min_clearance_m"] = clearance.empty() ? nlohmann::json(nullptr) : nlohmann::json(clearance.front());
    a["max_tilt_deg"] = max_tilt;
    a["return_error_deg"] = max_return;
    a["vsj_alignment_deg_p50"] =
        alignment.empty() ? nlohmann::json(nullptr) : nlohmann::json(median(alignment));
    a["cap_frames"] = cap_frames;
    a["frames"] = frames;
    a["trials"] = rs.size();
    a["collision_trials"] = collision_trials;
    a["collision_rate"] =
        rs.empty() ? 0.0 : static_cast<double>(collision_trials) / static_cast<double>(rs.size());
    if (!clearance.empty()) {
      a["min_clearance_m_p5"] = percentile(clearance, 5);
      a["min_clearance_m_p50"] = percentile(clearance, 50);
      a["min_clearance_m_p95"] = percentile(clearance, 95);
    }
    aggregate[baselines[b].name] = a;
  }
  nlohmann::json study;
  int unobservable = 0, unescapable = 0, fixed_contact = 0;
  for (const auto& r : rejected) {
    unobservable += r[0];
    unescapable += r[1];
    fixed_contact += r[2];
  }
  study["ranges"] = ranges.reject_unavoidable ? "default" : "wide";
  study["seed"] = seed;
  study["trials"] = n_trials;
  study["draws"] = n_trials + unobservable + unescapable + fixed_contact;
  study["rejected_unobservable"] = unobservable;
  study["rejected_unescapable"] = unescapable;
  study["rejected_fixed_contact"] = fixed_contact;
  if (json) {
    nlohmann::json out;
    out["study"] = study;
    out["trials"] = trials;
    out["aggregate"] = aggregate;
    std::printf("%s\n", out.dump().c_str());
  } else {
    std::printf("%ld trials (%d draws; rejected: %d unobservable, %d unescapable, %d fixed contact)\n",
                n_trials, study["draws"].get<int>(), unobservable, unescapable, fixed_contact);
    std::printf("%-10s %8s %10s %14s %12s %12s\n", "baseline", "trials", "coll.rate", "min clear. m",
                "max tilt", "max return");
    for (const auto& nb : baselines) {
      const auto& a = aggregate[nb.name];
      std::printf("%-10s %8d %10.3f %14.4f %12.3f %12.3f\n", nb.name, a["trials"].get<int>(),
                  a["collision_rate"].get<double>(),
                  a["min_clearance_m"].is_null() ? 0.0 : a["min_clearance_m"].get<double>(),
                  a["max_tilt_deg"].get<double>(), a["return_error_deg"].get<double>());
    }
  }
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
    try {
      return run_monte_carlo(monte_carlo, o.seed, config_file.empty() ? "config/proxguard.yaml" : config_file,
                             scenario_file.empty() ? "config/scenarios/paper-demo.yaml" : scenario_file,
                             o.overrides, o.fast, o.json, o.jobs, o.ranges, only_trial, o.baseline,
                             trace_file);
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
                                            : Baseline::kFull;
         },
         "none: no avoidance; repulsive: no preparatory term; full (default): both")
      ->check(cli::one_of({"none", "repulsive", "full"}));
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
