// Monte Carlo trials for the collision-avoidance evaluation (the paper's future work,
// Section 5): one obstacle per trial on an approach-dwell-retreat path aimed at a point of the
// robot's true link geometry, run through the closed-loop simulator (simulation.hpp). Draws
// are reproducible from the study seed (trial i, redraw a uses SplitMix64(monte_carlo_stream(S,
// i, a)), so two seeds share no trial); with
// reject_unavoidable, draws that fail a necessary condition of avoidance (observable,
// escapable, clear of fixed geometry; assess_avoidability()) are redrawn.
// kMonteCarloRanges below is the one place the ranges are set; kMonteCarloRangesWide keeps
// every first draw.
// Real-time safety: none; this is offline evaluation code and allocates.
// Ranges and conditions: docs/control.md, "Monte Carlo study: sampled ranges".
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "proxguard/config/config.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/scenario.hpp"

namespace proxguard {

struct MonteCarloRanges {
  const char* name = "default";  ///< how the study reports them: default, wide, human, occluded
  double sphere_radius_min_m = 0.04, sphere_radius_max_m = 0.10;
  double box_half_min_m = 0.03, box_half_max_m = 0.10;
  double capsule_radius_min_m = 0.03, capsule_radius_max_m = 0.07;
  double capsule_length_min_m = 0.10, capsule_length_max_m = 0.30;
  double elevation_max_deg = 30.0;
  double min_start_height_m = 0.10;
  double start_distance_min_m = 0.70, start_distance_max_m = 0.90;
  double wait_min_s = 0.3, wait_max_s = 1.0;
  double speed_min_m_per_s = 0.15, speed_max_m_per_s = 0.45;
  double dwell_min_s = 0.0, dwell_max_s = 1.5;
  /// The run after the obstacle is back at its start, for the arm to return (returned_s). Longer
  /// than the return from the study's largest escapes takes (docs/evaluation.md, "Metrics").
  double return_time_s = 12.0;
  double noise_min_m = 0.0, noise_max_m = 0.01;
  bool reject_unavoidable = true;  ///< redraw draws that fail assess_avoidability()
  bool start_outside_sensing = true;
  double sensing_range_m = 0.45;  ///< SR and Kshp for start_outside_sensing: the study sets them
  double kshp = 1.2;              ///< from perception.sensing_range_m and perception.kshp
  int max_redraws = 50;           ///< then the study fails (ConfigError) rather than loop
  /// Approach from behind the arm as the first sensor sees it: the start lies beyond the target
  /// point on the sensor's line of sight through it, within behind_cone_deg of that line (the
  /// drawn azimuth turns it about the line, |elevation| / elevation_max_deg scales the angle),
  /// so the target link hides part of the approach from that sensor.
  bool from_behind = false;
  double behind_cone_deg = 20.0;
  std::array<double, 3> sensor_m{0.0, 0.0, 0.0};  ///< the first sensor's position: the study sets it
};

inline constexpr MonteCarloRanges kMonteCarloRanges{};
/// The same ranges without the rejection: every first draw is kept (harder; includes trials no
/// controller can avoid).
inline constexpr MonteCarloRanges kMonteCarloRangesWide = [] {
  MonteCarloRanges r;
  r.name = "wide";
  r.reject_unavoidable = false;
  r.start_outside_sensing = false;
  return r;
}();
/// Human speeds: the default ranges with obstacle speeds up to 2.0 m/s (ISO 13855's hand
/// speed; 1.6 m/s is its walking speed), every first draw kept (at these speeds most draws fail
/// the escapability condition, and those are the contacts whose hardness matters), still
/// starting outside the sensing range.
inline constexpr MonteCarloRanges kMonteCarloRangesHuman = [] {
  MonteCarloRanges r;
  r.name = "human";
  r.speed_max_m_per_s = 2.0;
  r.reject_unavoidable = false;
  return r;
}();

/// Obstacles from behind the arm as the first sensor sees it (from_behind), at the default
/// speeds, every first draw kept (an obstacle the arm hides is what the set is for; the
/// avoidability criterion would redraw it), starting outside the sensing range.
inline constexpr MonteCarloRanges kMonteCarloRangesOccluded = [] {
  MonteCarloRanges r;
  r.name = "occluded";
  r.reject_unavoidable = false;
  r.from_behind = true;
  return r;
}();

/// The ranges named `name` (default, wide, human, occluded); nullptr otherwise. Real-time safe.
const MonteCarloRanges* monte_carlo_ranges(std::string_view name) noexcept;

/// The randomised parameters of one trial (reported per trial in the JSON).
struct MonteCarloTrial {
  int trial = 0;
  std::uint64_t seed = 0;  ///< monte_carlo_stream(S, trial, redraw): parameter stream and renderer noise seed
  ObstacleShape shape = ObstacleShape::kSphere;
  double size_m = 0.0;  ///< sphere/capsule radius, box largest half extent
  int target_capsule = -1;
  int target_link = 0;
  Vec3 target_m = Vec3::Zero();
  Vec3 start_m = Vec3::Zero();
  double approach_azimuth_deg = 0.0;
  double approach_elevation_deg = 0.0;
  double start_distance_m = 0.0;
  double speed_m_per_s = 0.0;
  double wait_s = 0.0;
  double dwell_s = 0.0;
  double noise_m = 0.0;
  BodyRegion body_region = BodyRegion::kHand;  ///< default_body_region(shape, radius): what it stands for
  double arrive_s = 0.0;                       ///< time the obstacle reaches the target (end of the approach)
  double inscribed_m = 0.0;  ///< radius of the obstacle's inscribed ball about its reference point
  int redraw = 0;            ///< a: 0 = the first draw of trial i
  Scenario scenario;         ///< the base scenario with this trial's obstacle and duration
};

/// The stream of trial `trial`, redraw `redraw` of the study with seed `seed`: the seed of its
/// SplitMix64 parameter generator and of the renderer's noise. A hash of the three (SplitMix64's
/// output function applied after each is mixed in), so streams of different (seed, trial,
/// redraw) are unrelated: seeds S and S + 1 share no trial. Real-time safe (pure arithmetic).
std::uint64_t monte_carlo_stream(std::uint64_t seed, int trial, int redraw);

/// Draw trial `trial` of the study with seed `seed`. `base` gives the robot, sensor pose,
/// initial joints, task constraint, task and overrides (its obstacles are replaced); `robot` is
/// the base scenario's robot. With a task (scenario.hpp) the drawn target point is carried to
/// the arm's nominal pose at the arrival time (the same point of the same capsule) and the
/// approach with it, so the obstacle meets the moving arm there; the draws themselves are the
/// same. Throws ConfigError when the robot has no capsule on a covered link.
/// Not real-time safe.
MonteCarloTrial make_monte_carlo_trial(const Scenario& base, const RobotModel& robot, std::uint64_t seed,
                                       int trial, const MonteCarloRanges& ranges = kMonteCarloRanges,
                                       int redraw = 0);

/// The necessary conditions of avoidance of a trial (docs/control.md), from its run
/// without avoidance (`none`: first_cap_s, first_collision_s).
struct Avoidability {
  bool observable = false;
  bool escapable = false;
  double warning_s = 0.0;          ///< t_arrive - t_first_cap (0 when not observable)
  double required_m = 0.0;         ///< r_link + r_in
  double reach_m = 0.0;            ///< the bound on the target point's displacement in warning_s
  double escape_speed_m_s = 0.0;   ///< v_esc
  double escape_accel_m_s2 = 0.0;  ///< a_esc
  /// Smallest clearance between the obstacle on its approach and the capsules no joint moves.
  double fixed_clearance_m = 0.0;
  bool clear_of_fixed = false;  ///< fixed_clearance_m >= 0
  [[nodiscard]] bool avoidable() const noexcept { return observable && escapable && clear_of_fixed; }
};

/// `none_first_cap_s` / `none_first_collision_s`: SimulationResult of the trial's `none` run.
/// Not real-time safe (setup code).
Avoidability assess_avoidability(const MonteCarloTrial& trial, const RobotModel& robot,
                                 double none_first_cap_s, double none_first_collision_s);

/// "sphere", "box", "capsule". Real-time safe.
const char* to_string(ObstacleShape shape);

}  // namespace proxguard
