// The Monte Carlo study API (monte_carlo_study.hpp): the same seed gives the same result
// whatever the number of threads and the order the trials run in, the aggregate is the one of
// the per-trial results, and the single-trial diagnosis reproduces the study's trial.
#include "proxguard/sim/monte_carlo_study.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

MonteCarloStudyOptions small_study(long trials, std::uint64_t seed) {
  MonteCarloStudyOptions o;
  o.trials = trials;
  o.seed = seed;
  o.config_file = test::source_dir() / "config/proxguard.yaml";
  o.scenario_file = test::source_dir() / "config/scenarios/paper-demo.yaml";
  o.fast = true;
  return o;
}

/// `threads` workers taking indices from the END (the opposite order of the sequential run).
ParallelFor reversed_pool(int threads) {
  return [threads](long n, const std::function<void(long)>& body) {
    std::atomic<long> next{n - 1};
    auto worker = [&] {
      for (long i = next--; i >= 0; i = next--) body(i);
    };
    std::vector<std::thread> pool;
    for (int k = 0; k < threads; ++k) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  };
}

void expect_same_result(const SimulationResult& a, const SimulationResult& b) {
  EXPECT_EQ(a.collisions, b.collisions);
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(a.cap_frames, b.cap_frames);
  EXPECT_EQ(a.min_clearance_m, b.min_clearance_m);
  EXPECT_EQ(a.max_tilt_deg, b.max_tilt_deg);
  EXPECT_EQ(a.return_error_deg, b.return_error_deg);
  EXPECT_EQ(a.contact.valid, b.contact.valid);
  EXPECT_EQ(a.contact.t_s, b.contact.t_s);
  EXPECT_EQ(a.contact.energy_j, b.contact.energy_j);
  EXPECT_EQ(a.contact.normal_speed_m_s, b.contact.normal_speed_m_s);
}

TEST(MonteCarloStudy, SameSeedSameResultWhateverTheThreadsAndOrder) {
  MonteCarloStudyOptions o = small_study(3, 11);
  o.baselines = {Baseline::kNone, Baseline::kRepulsive, Baseline::kFull};
  const MonteCarloStudyResult seq = run_monte_carlo_study(o);
  o.parallel_for = reversed_pool(3);
  const MonteCarloStudyResult par = run_monte_carlo_study(o);
  ASSERT_EQ(seq.outcomes.size(), 3U);
  ASSERT_EQ(par.outcomes.size(), 3U);
  EXPECT_EQ(seq.draws, par.draws);
  for (std::size_t i = 0; i < seq.outcomes.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(seq.outcomes[i].trial.trial, static_cast<int>(i));
    EXPECT_EQ(par.outcomes[i].trial.trial, static_cast<int>(i));
    EXPECT_EQ(seq.outcomes[i].trial.seed, par.outcomes[i].trial.seed);
    EXPECT_EQ(seq.outcomes[i].trial.start_m, par.outcomes[i].trial.start_m);
    EXPECT_EQ(seq.outcomes[i].trial.redraw, par.outcomes[i].trial.redraw);
    for (std::size_t b = 0; b < 3; ++b)
      expect_same_result(seq.outcomes[i].results[b], par.outcomes[i].results[b]);
  }
  for (std::size_t b = 0; b < 3; ++b) {
    EXPECT_EQ(seq.aggregate[b].contacts, par.aggregate[b].contacts);
    EXPECT_EQ(seq.aggregate[b].collisions, par.aggregate[b].collisions);
    EXPECT_EQ(seq.aggregate[b].min_clearance_m, par.aggregate[b].min_clearance_m);
    EXPECT_EQ(seq.aggregate[b].frames, par.aggregate[b].frames);
  }
  // a different seed draws different trials
  const MonteCarloStudyResult other = run_monte_carlo_study(small_study(1, 12));
  EXPECT_NE(other.outcomes[0].trial.start_m, seq.outcomes[0].trial.start_m);
}

TEST(MonteCarloStudy, AggregateIsThatOfTheTrials) {
  const MonteCarloStudyResult r = run_monte_carlo_study(small_study(2, 5));  // all five baselines
  ASSERT_EQ(r.outcomes.size(), 2U);
  ASSERT_EQ(r.baselines.size(), kStudyBaselines.size());
  ASSERT_EQ(r.aggregate.size(), kStudyBaselines.size());
  EXPECT_EQ(r.ranges, "default");
  EXPECT_EQ(r.draws, r.trials + r.rejected_unobservable + r.rejected_unescapable + r.rejected_fixed_contact);
  for (std::size_t b = 0; b < r.baselines.size(); ++b) {
    SCOPED_TRACE(baseline_name(r.baselines[b]));
    EXPECT_EQ(r.baselines[b], kStudyBaselines[b]);
    const auto& a = r.aggregate[b];
    int collisions = 0, collision_trials = 0, frames = 0, contacts = 0, within = 0;
    double min_clearance = 1e300, energy_max = -1.0;
    for (const auto& o : r.outcomes) {
      ASSERT_EQ(o.results.size(), r.baselines.size());
      const SimulationResult& x = o.results[b];
      collisions += x.collisions;
      collision_trials += x.collisions > 0 ? 1 : 0;
      frames += x.frames;
      min_clearance = std::min(min_clearance, x.min_clearance_m);
      EXPECT_EQ(x.contact.valid, x.collisions > 0);
      if (x.contact.valid) {
        ++contacts;
        within += x.contact.within_limit ? 1 : 0;
        energy_max = std::max(energy_max, x.contact.energy_j);
        EXPECT_EQ(x.contact.region, o.trial.body_region);
      }
    }
    EXPECT_EQ(a.contacts, contacts);
    EXPECT_EQ(a.contacts_within_limit, within);
    if (contacts > 0) {
      EXPECT_EQ(a.energy_j_max, energy_max);
      EXPECT_LE(a.energy_j_p50, a.energy_j_p95);
    } else {
      EXPECT_TRUE(std::isnan(a.energy_j_p50));
    }
    EXPECT_EQ(a.trials, 2);
    EXPECT_EQ(a.collisions, collisions);
    EXPECT_EQ(a.frames, frames);
    EXPECT_EQ(a.collision_rate, collision_trials / 2.0);
    EXPECT_EQ(a.min_clearance_m, min_clearance);
    EXPECT_LE(a.min_clearance_m_p5, a.min_clearance_m_p95);
  }
  // without avoidance the designed trials hit the arm
  EXPECT_GT(r.aggregate[0].collision_rate, 0.0);
}

TEST(MonteCarloStudy, SingleTrialReproducesTheStudysTrial) {
  MonteCarloStudyOptions o = small_study(2, 5);
  o.baselines = {Baseline::kNone, Baseline::kRepulsive, Baseline::kFull};
  const MonteCarloStudyResult r = run_monte_carlo_study(o);
  std::vector<SimulationFrame> trace;
  const MonteCarloSingleRun one = run_monte_carlo_single_trial(o, 1, Baseline::kFull, &trace);
  EXPECT_EQ(one.trial.trial, 1);
  EXPECT_EQ(one.trial.redraw, r.outcomes[1].trial.redraw);
  EXPECT_EQ(one.trial.start_m, r.outcomes[1].trial.start_m);
  expect_same_result(one.result, r.outcomes[1].results[2]);
  EXPECT_FALSE(trace.empty());
}

TEST(MonteCarloStudy, BaselinesStartWithNoneAndAppearOnce) {
  MonteCarloStudyOptions o = small_study(1, 1);
  o.baselines = {Baseline::kFull};
  EXPECT_THROW(run_monte_carlo_study(o), InputError);
  o.baselines = {Baseline::kNone, Baseline::kFull, Baseline::kFull};
  EXPECT_THROW(run_monte_carlo_study(o), InputError);
  EXPECT_EQ(parse_baseline("full+ssm"), Baseline::kFullSsm);
  EXPECT_FALSE(parse_baseline("fast").has_value());
}

TEST(MonteCarloStudy, HumanRangesReachTwoMetresPerSecondAndKeepEveryDraw) {
  const MonteCarloRanges* h = monte_carlo_ranges("human");
  ASSERT_NE(h, nullptr);
  EXPECT_EQ(h->speed_max_m_per_s, 2.0);
  EXPECT_FALSE(h->reject_unavoidable);
  EXPECT_TRUE(h->start_outside_sensing);
  EXPECT_EQ(monte_carlo_ranges("wide"), &kMonteCarloRangesWide);
  EXPECT_EQ(monte_carlo_ranges("fast"), nullptr);
  MonteCarloStudyOptions o = small_study(1, 3);
  o.ranges = *h;
  o.baselines = {Baseline::kNone};
  const MonteCarloStudyResult r = run_monte_carlo_study(o);
  EXPECT_EQ(r.ranges, "human");
  EXPECT_EQ(r.outcomes[0].trial.redraw, 0);
  EXPECT_LE(r.outcomes[0].trial.speed_m_per_s, 2.0);
}

TEST(MonteCarloStudy, RejectsAnEmptyStudyAndABadConfig) {
  EXPECT_THROW(run_monte_carlo_study(small_study(0, 1)), InputError);
  MonteCarloStudyOptions o = small_study(1, 1);
  o.overrides.push_back(parse_override("perception.kshp=0.5"));
  EXPECT_THROW(run_monte_carlo_study(o), ConfigError);
}

}  // namespace
}  // namespace proxguard
