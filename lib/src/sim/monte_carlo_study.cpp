#include "proxguard/sim/monte_carlo_study.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/scenario.hpp"

namespace proxguard {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// What every trial shares: the base scenario, the effective config and its robot, the ranges.
struct StudySetup {
  Scenario base;
  Config config;
  RobotModel robot;
  MonteCarloRanges ranges;
  std::vector<Baseline> baselines;
};

StudySetup load_setup(const MonteCarloStudyOptions& o) {
  StudySetup s;
  s.base = load_scenario(o.scenario_file);
  std::vector<Override> overrides = s.base.overrides;
  overrides.insert(overrides.end(), o.overrides.begin(), o.overrides.end());
  s.config = load_config(o.config_file, overrides);
  s.robot = s.base.robot.empty() ? load_robot(s.config) : load_robot(s.base.robot);
  s.ranges = o.ranges;
  s.ranges.sensing_range_m = s.config.perception.sensing_range_m;
  s.ranges.kshp = s.config.perception.kshp;
  // The first sensor (the scenario's sensor_pose when it has one) for from_behind.
  const Vec3 sensor = s.base.sensor_pose ? s.base.sensor_pose->xyz : s.config.sensor().pose.xyz;
  s.ranges.sensor_m = {sensor.x(), sensor.y(), sensor.z()};
  s.baselines = o.baselines;
  if (s.baselines.empty() || s.baselines.front() != Baseline::kNone)
    throw InputError("Monte Carlo: baselines: must start with none (the avoidability criterion needs it)");
  for (std::size_t i = 0; i < s.baselines.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (s.baselines[i] == s.baselines[j])
        throw InputError(std::string("Monte Carlo: baselines: ") + baseline_name(s.baselines[i]) +
                         " given twice");
  return s;
}

/// Trial i: draws a = 0, 1, ... until one passes assess_avoidability() (or the first draw,
/// without reject_unavoidable); `none` runs first, since the criterion needs it.
MonteCarloTrialOutcome run_trial(const StudySetup& s, std::uint64_t seed, long i, bool fast) {
  MonteCarloTrialOutcome out;
  out.results.resize(s.baselines.size());
  for (int a = 0;; ++a) {
    if (a > s.ranges.max_redraws) {
      throw ConfigError("Monte Carlo: trial " + std::to_string(i) + ": no avoidable draw in " +
                        std::to_string(s.ranges.max_redraws + 1) + " draws");
    }
    out.trial = make_monte_carlo_trial(s.base, s.robot, seed, static_cast<int>(i), s.ranges, a);
    const MonteCarloTrial& t = out.trial;
    Config trial_config = s.config;
    for (auto& sc : trial_config.sensors) sc.sim_noise_m = t.noise_m;  // every sensor's noise
    out.results[0] = Simulation(trial_config, s.robot, t.scenario, Baseline::kNone, t.seed, fast).run();
    out.avoidability =
        assess_avoidability(t, s.robot, out.results[0].first_cap_s, out.results[0].first_collision_s);
    const Avoidability& av = out.avoidability;
    if (s.ranges.reject_unavoidable && !av.avoidable()) {
      ++(!av.observable  ? out.rejected_unobservable
         : !av.escapable ? out.rejected_unescapable
                         : out.rejected_fixed_contact);
      continue;
    }
    for (std::size_t b = 1; b < s.baselines.size(); ++b) {
      out.results[b] = Simulation(trial_config, s.robot, t.scenario, s.baselines[b], t.seed, fast).run();
    }
    return out;
  }
}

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

MonteCarloAggregate aggregate(const std::vector<MonteCarloTrialOutcome>& outcomes, std::size_t b) {
  MonteCarloAggregate a;
  std::vector<double> clearance, alignment, energy, speed, mass, vsj;
  for (const auto& o : outcomes) {
    const SimulationResult& r = o.results[b];
    if (r.contact.valid) {
      const ContactMetrics& c = r.contact;
      ++a.contacts;
      a.contacts_with_energy += c.energy_known ? 1 : 0;
      a.contacts_within_limit += c.within_limit ? 1 : 0;
      if (!std::isnan(c.energy_j)) energy.push_back(c.energy_j);
      speed.push_back(c.normal_speed_m_s);
      if (!std::isnan(c.robot_mass_kg)) mass.push_back(c.robot_mass_kg);
      if (!std::isnan(c.vsj_alignment)) vsj.push_back(c.vsj_alignment);
    }
    a.collisions += r.collisions;
    a.collision_trials += r.collisions > 0 ? 1 : 0;
    a.cap_frames += r.cap_frames;
    a.frames += r.frames;
    a.max_tilt_deg = std::max(a.max_tilt_deg, r.max_tilt_deg);
    a.return_error_deg = std::max(a.return_error_deg, r.return_error_deg);
    clearance.push_back(r.min_clearance_m);
    if (!std::isnan(r.vsj_alignment_deg_p50)) alignment.push_back(r.vsj_alignment_deg_p50);
  }
  a.trials = static_cast<long>(outcomes.size());
  a.collision_rate =
      outcomes.empty() ? 0.0 : static_cast<double>(a.collision_trials) / static_cast<double>(a.trials);
  std::sort(clearance.begin(), clearance.end());
  a.min_clearance_m = clearance.empty() ? kNaN : clearance.front();
  a.vsj_alignment_deg_p50 = alignment.empty() ? kNaN : median(alignment);
  a.min_clearance_m_p5 = clearance.empty() ? kNaN : percentile(clearance, 5);
  a.min_clearance_m_p50 = clearance.empty() ? kNaN : percentile(clearance, 50);
  a.min_clearance_m_p95 = clearance.empty() ? kNaN : percentile(clearance, 95);
  for (auto* v : {&energy, &speed, &mass, &vsj}) std::sort(v->begin(), v->end());
  a.energy_j_p50 = energy.empty() ? kNaN : percentile(energy, 50);
  a.energy_j_p95 = energy.empty() ? kNaN : percentile(energy, 95);
  a.energy_j_max = energy.empty() ? kNaN : energy.back();
  a.normal_speed_m_s_p50 = speed.empty() ? kNaN : percentile(speed, 50);
  a.normal_speed_m_s_p95 = speed.empty() ? kNaN : percentile(speed, 95);
  a.robot_mass_kg_p50 = mass.empty() ? kNaN : percentile(mass, 50);
  a.vsj_alignment_p50 = vsj.empty() ? kNaN : percentile(vsj, 50);
  return a;
}

}  // namespace

const char* baseline_name(Baseline baseline) {
  switch (baseline) {
    case Baseline::kNone:
      return "none";
    case Baseline::kRepulsive:
      return "repulsive";
    case Baseline::kFull:
      return "full";
    case Baseline::kSsm:
      return "ssm";
    case Baseline::kFullSsm:
      return "full+ssm";
  }
  return "unknown";
}

std::optional<Baseline> parse_baseline(std::string_view name) {
  for (const Baseline b : kStudyBaselines)
    if (name == baseline_name(b)) return b;
  return std::nullopt;
}

MonteCarloStudyResult run_monte_carlo_study(const MonteCarloStudyOptions& options) {
  if (options.trials < 1)
    throw InputError("Monte Carlo: trials " + std::to_string(options.trials) + ": must be >= 1");
  if (options.shard_count < 1 || options.shard_index < 0 || options.shard_index >= options.shard_count) {
    throw InputError("Monte Carlo: shard " + std::to_string(options.shard_index) + "/" +
                     std::to_string(options.shard_count) + ": must be I/K with 0 <= I < K");
  }
  const StudySetup setup = load_setup(options);
  MonteCarloStudyResult result;
  result.seed = options.seed;
  result.ranges = setup.ranges.name;
  result.baselines = setup.baselines;
  result.reject_unavoidable = setup.ranges.reject_unavoidable;
  result.return_time_s = setup.ranges.return_time_s;
  result.trials = options.trials;
  result.shard_index = options.shard_index;
  result.shard_count = options.shard_count;
  // This shard's trials: i = I, I + K, I + 2K, ... < N.
  const long first = options.shard_index, step = options.shard_count;
  const long count = first < options.trials ? (options.trials - 1 - first) / step + 1 : 0;
  const auto n = static_cast<std::size_t>(count);
  result.outcomes.resize(n);
  // Each body writes only its own slot; the first error by trial index is reported, so the
  // outcome does not depend on the order either.
  std::vector<std::optional<std::string>> errors(n);
  const std::function<void(long)> body = [&](long j) {
    const auto uj = static_cast<std::size_t>(j);
    const long i = first + j * step;
    try {
      result.outcomes[uj] = run_trial(setup, options.seed, i, options.fast);
    } catch (const std::exception& e) {
      errors[uj] = "trial " + std::to_string(i) + ": " + e.what();
    }
  };
  if (options.parallel_for) {
    options.parallel_for(count, body);
  } else {
    for (long j = 0; j < count; ++j) body(j);
  }
  for (const auto& e : errors) {
    if (e) throw InputError(*e);
  }
  finish_monte_carlo_study(result);
  return result;
}

void finish_monte_carlo_study(MonteCarloStudyResult& r) {
  r.rejected_unobservable = r.rejected_unescapable = r.rejected_fixed_contact = 0;
  for (const auto& o : r.outcomes) {
    r.rejected_unobservable += o.rejected_unobservable;
    r.rejected_unescapable += o.rejected_unescapable;
    r.rejected_fixed_contact += o.rejected_fixed_contact;
  }
  r.draws = static_cast<long>(r.outcomes.size()) + r.rejected_unobservable + r.rejected_unescapable +
            r.rejected_fixed_contact;
  r.aggregate.resize(r.baselines.size());
  for (std::size_t b = 0; b < r.baselines.size(); ++b) r.aggregate[b] = aggregate(r.outcomes, b);
}

MonteCarloStudyResult merge_monte_carlo_shards(std::vector<MonteCarloStudyResult> shards) {
  if (shards.empty()) throw InputError("no shard");
  const MonteCarloStudyResult& ref = shards.front();
  const long k = ref.shard_count;
  if (static_cast<long>(shards.size()) != k) {
    throw InputError(std::to_string(shards.size()) + " shards given, the study has " + std::to_string(k));
  }
  std::vector<bool> seen_shard(static_cast<std::size_t>(k), false);
  for (const auto& s : shards) {
    const std::string name = "shard " + std::to_string(s.shard_index) + "/" + std::to_string(s.shard_count);
    if (s.seed != ref.seed || s.trials != ref.trials || s.ranges != ref.ranges ||
        s.reject_unavoidable != ref.reject_unavoidable || s.return_time_s != ref.return_time_s ||
        s.baselines != ref.baselines || s.shard_count != k) {
      throw InputError(name + " is of another study (seed, trials, ranges, baselines or shard count differ)");
    }
    for (const auto& o : s.outcomes) {
      if (o.results.size() != s.baselines.size())
        throw InputError(name + ": trial " + std::to_string(o.trial.trial) + " holds " +
                         std::to_string(o.results.size()) + " results, the study " +
                         std::to_string(s.baselines.size()) + " baselines");
    }
    if (s.shard_index < 0 || s.shard_index >= k || seen_shard[static_cast<std::size_t>(s.shard_index)])
      throw InputError(name + " given twice or out of range");
    seen_shard[static_cast<std::size_t>(s.shard_index)] = true;
  }
  MonteCarloStudyResult out;
  out.seed = ref.seed;
  out.trials = ref.trials;
  out.ranges = ref.ranges;
  out.baselines = ref.baselines;
  out.reject_unavoidable = ref.reject_unavoidable;
  out.return_time_s = ref.return_time_s;
  for (auto& s : shards) {
    for (auto& o : s.outcomes) out.outcomes.push_back(std::move(o));
  }
  std::sort(out.outcomes.begin(), out.outcomes.end(),
            [](const MonteCarloTrialOutcome& a, const MonteCarloTrialOutcome& b) {
              return a.trial.trial < b.trial.trial;
            });
  if (static_cast<long>(out.outcomes.size()) != out.trials) {
    throw InputError("the shards hold " + std::to_string(out.outcomes.size()) + " trials, the study " +
                     std::to_string(out.trials));
  }
  for (std::size_t i = 0; i < out.outcomes.size(); ++i) {
    if (out.outcomes[i].trial.trial != static_cast<int>(i))
      throw InputError("trial " + std::to_string(i) + " is missing or given twice");
  }
  finish_monte_carlo_study(out);
  return out;
}

MonteCarloSingleRun run_monte_carlo_single_trial(const MonteCarloStudyOptions& options, long trial,
                                                 Baseline baseline, std::vector<SimulationFrame>* trace) {
  if (trial < 0) throw InputError("Monte Carlo: trial " + std::to_string(trial) + ": must be >= 0");
  const StudySetup s = load_setup(options);
  MonteCarloSingleRun out;
  Config trial_config = s.config;
  for (int a = 0; a <= s.ranges.max_redraws; ++a) {  // the same draw the study keeps
    out.trial = make_monte_carlo_trial(s.base, s.robot, options.seed, static_cast<int>(trial), s.ranges, a);
    for (auto& sc : trial_config.sensors) sc.sim_noise_m = out.trial.noise_m;
    if (!s.ranges.reject_unavoidable) break;
    const SimulationResult rn =
        Simulation(trial_config, s.robot, out.trial.scenario, Baseline::kNone, out.trial.seed, options.fast)
            .run();
    if (assess_avoidability(out.trial, s.robot, rn.first_cap_s, rn.first_collision_s).avoidable()) break;
  }
  out.result = Simulation(trial_config, s.robot, out.trial.scenario, baseline, out.trial.seed, options.fast)
                   .run(trace);
  return out;
}

}  // namespace proxguard
