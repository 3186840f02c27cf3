// The Monte Carlo study of the collision avoidance (docs/evaluation.md): N trials drawn from one
// seed (monte_carlo.hpp: the ranges and the avoidability redraws), each run for the chosen
// baselines (default none, repulsive, full, ssm, full+ssm) on the identical trial, and the
// per-baseline aggregate, including how hard the contacts were (contact.hpp). `proxguard
// simulate --monte-carlo N` prints the result.
//
// Trials are independent, and each trial's result depends only on (seed, trial index): the
// study stores results by index, so the result does not depend on the order in which trials run.
// This library starts no threads: the caller passes a ParallelFor (proxguard simulate --jobs J
// passes a pool of J threads); without one, the trials run one after the other on the calling
// thread. Nothing here is real-time safe.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/sim/monte_carlo.hpp"
#include "proxguard/sim/simulation.hpp"

namespace proxguard {

/// Runs body(i) once for every i in [0, n), in any order and on any threads, and returns when all
/// have finished. body is safe to call concurrently for different i and does not throw.
using ParallelFor = std::function<void(long n, const std::function<void(long i)>& body)>;

/// Every baseline, in the study's default order (none first: the avoidability criterion needs it).
inline constexpr std::array<Baseline, 5> kStudyBaselines = {
    Baseline::kNone, Baseline::kRepulsive, Baseline::kFull, Baseline::kSsm, Baseline::kFullSsm};

/// "none", "repulsive", "full", "ssm", "full+ssm".
const char* baseline_name(Baseline baseline);
/// The baseline named `name` (baseline_name's names); nullopt otherwise. Real-time safe.
std::optional<Baseline> parse_baseline(std::string_view name);

struct MonteCarloStudyOptions {
  long trials = 1;         ///< N, >= 1
  std::uint64_t seed = 1;  ///< trial i uses monte_carlo_stream(seed, i, a) (monte_carlo.hpp)
  std::filesystem::path config_file = "config/proxguard.yaml";
  std::filesystem::path scenario_file = "config/scenarios/paper-demo.yaml";  ///< the base scenario
  std::vector<Override> overrides;  ///< applied after the scenario's own overrides
  bool fast = false;                ///< render at the decimated resolution (Simulation)
  /// The ranges; sensing_range_m and kshp are replaced by the configuration's.
  MonteCarloRanges ranges = kMonteCarloRanges;
  ParallelFor parallel_for;  ///< empty: the trials run sequentially on the calling thread
  /// Shard I of K (0 <= I < K): only the trials i with i % K == I. Each trial's result depends
  /// only on (seed, i), so K shards run anywhere and merged (merge_monte_carlo_shards) give the
  /// study of a single run.
  long shard_index = 0;
  long shard_count = 1;
  /// The baselines every trial runs, in this order: none first, each at most once (the study
  /// throws InputError otherwise).
  std::vector<Baseline> baselines{kStudyBaselines.begin(), kStudyBaselines.end()};
};

/// One kept trial: its draw, the avoidability of that draw, and the runs of the study's baselines.
struct MonteCarloTrialOutcome {
  MonteCarloTrial trial;
  Avoidability avoidability;
  std::vector<SimulationResult> results;  ///< by MonteCarloStudyResult::baselines
  int rejected_unobservable = 0;          ///< draws of this trial redrawn: not observable
  int rejected_unescapable = 0;           ///< observable but not escapable
  int rejected_fixed_contact = 0;         ///< escapable but touching a capsule no joint moves
};

/// Aggregate of one baseline over the kept trials. NaN where there is nothing to aggregate.
struct MonteCarloAggregate {
  int collisions = 0;        ///< total collision frames
  int collision_trials = 0;  ///< trials with >= 1 collision frame
  double collision_rate = 0.0;
  int cap_frames = 0;
  int frames = 0;
  long trials = 0;
  double min_clearance_m = 0.0;        ///< worst (smallest); NaN without trials
  double max_tilt_deg = 0.0;           ///< worst (largest)
  double return_error_deg = 0.0;       ///< largest
  double vsj_alignment_deg_p50 = 0.0;  ///< median of the trials' medians; NaN when none had one
  /// Nearest-rank percentiles of the trials' minimum clearance; NaN without trials.
  double min_clearance_m_p5 = 0.0, min_clearance_m_p50 = 0.0, min_clearance_m_p95 = 0.0;
  /// How hard the contacts were, over the trials with a contact (SimulationResult::contact).
  /// Nearest-rank percentiles; NaN without a contact (or, for the energy, without inertias).
  int contacts = 0;               ///< trials with a contact (= collision_trials)
  int contacts_with_energy = 0;   ///< of them, with a known energy (the robot has inertias)
  int contacts_within_limit = 0;  ///< of those, energy within the body region's transient limit
  double energy_j_p50 = 0.0, energy_j_p95 = 0.0, energy_j_max = 0.0;
  double normal_speed_m_s_p50 = 0.0, normal_speed_m_s_p95 = 0.0;
  double robot_mass_kg_p50 = 0.0;
  double vsj_alignment_p50 = 0.0;  ///< median over contacts the VSJ can yield to
};

struct MonteCarloStudyResult {
  std::uint64_t seed = 0;
  std::string ranges = "default";  ///< MonteCarloRanges::name
  bool reject_unavoidable = true;  ///< the ranges' (true: default ranges, false: wide, human)
  double return_time_s = 0.0;      ///< the ranges': each trial's run after the obstacle is back
  long trials = 0;
  long draws = 0;  ///< trials + every rejected draw
  int rejected_unobservable = 0, rejected_unescapable = 0, rejected_fixed_contact = 0;
  std::vector<Baseline> baselines;               ///< the order of results and aggregate
  std::vector<MonteCarloTrialOutcome> outcomes;  ///< by trial index (a shard's trials only)
  std::vector<MonteCarloAggregate> aggregate;    ///< by baselines, over `outcomes`
  long shard_index = 0, shard_count = 1;         ///< 0 of 1: the whole study
};

/// Runs the study. Throws ConfigError for a bad config or scenario, and InputError naming the
/// lowest failing trial when a trial fails (e.g. no avoidable draw in max_redraws + 1).
/// Not real-time safe.
MonteCarloStudyResult run_monte_carlo_study(const MonteCarloStudyOptions& options);

/// The whole study from its K shards (any order): checks that they are shards 0..K-1 of one
/// study (same seed, trials, ranges, baselines, return time and K) that together hold every trial once,
/// then sums and aggregates exactly as run_monte_carlo_study does (the same outcomes in the same
/// order give the same bits). Throws InputError naming the first inconsistency. Not real-time safe.
MonteCarloStudyResult merge_monte_carlo_shards(std::vector<MonteCarloStudyResult> shards);

/// Sums the rejections and draws of `r.outcomes` and aggregates them per baseline (what
/// run_monte_carlo_study does after the trials; merge_monte_carlo_shards after merging).
/// Not real-time safe.
void finish_monte_carlo_study(MonteCarloStudyResult& r);

/// One trial of a study, one baseline (diagnosis): the draw the study keeps for trial `trial`.
struct MonteCarloSingleRun {
  MonteCarloTrial trial;
  SimulationResult result;
};

/// Runs trial `trial` of the study `options` describes (options.trials and parallel_for are
/// ignored) for `baseline`; `trace` (optional) receives the frames. Throws like
/// run_monte_carlo_study. Not real-time safe.
MonteCarloSingleRun run_monte_carlo_single_trial(const MonteCarloStudyOptions& options, long trial,
                                                 Baseline baseline,
                                                 std::vector<SimulationFrame>* trace = nullptr);

}  // namespace proxguard
