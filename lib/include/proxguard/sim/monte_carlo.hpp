// Monte Carlo trials for the collision-avoidance evaluation (issue 7, item 3; the paper's
// future work, Section 5: "a framework to evaluate the collision avoidance that considers the
// acceleration, velocity, joint limits and inertia of the robot"). A trial is one obstacle on an
// approach-dwell-retreat path aimed at a point of the robot's TRUE link geometry (the capsules
// of the robot file), so that without avoidance most trials hit the arm. The plant is the
// Simulation's (simulation.hpp): the PXI cubic trajectory generator with the robot's velocity
// and acceleration limits.
//
// The randomisation ranges are kMonteCarloRanges below (the one place; docs/evaluation.md
// quotes them). Per trial (all uniform unless stated):
//   shape          sphere, box or capsule (1/3 each)
//   sphere         radius_m in [0.04, 0.10]
//   box            half extents each in [0.03, 0.10] m, rpy each in [-pi, pi]
//   capsule        radius_m in [0.03, 0.07], axis length in [0.10, 0.30] m, axis direction
//                  uniform on the sphere
//   target         a capsule of a link covered by some cylinder (uniform among them), a point
//                  u in [0, 1] along its segment, at the initial pose
//   approach       direction u_a: azimuth uniform in [0, 2 pi) around the target capsule's
//                  axis, elevation in [-30, 30] deg out of the plane perpendicular to it (for a
//                  point-like capsule, the axis is the base z axis); when the start point would
//                  lie below z = 0.10 m, the vertical component of u_a is mirrored
//   start distance the path starts at target + d u_a, d in [0.70, 0.90] m (the tests check
//                  that the start is more than 0.15 m clear of the arm); with
//                  start_outside_sensing (default ranges; not the wide ones), d is then
//                  increased in 1 cm steps (at most 1 m) until the obstacle at the start is
//                  outside every sensing volume of the arm at its initial pose (surface of its
//                  bounding sphere farther than SR from each cylinder's axis segment of length
//                  Kshp l): the retreat then really takes the obstacle away, so "the arm returns
//                  within 3 s after the obstacle has left" is a fair test. Before, about a
//                  third of the paths ended inside the sensing volume of the initial pose, and
//                  an arm that had escaped stayed (correctly) in cap mode to the end of the run.
//   path           wait at the start for [0.3, 1.0] s, move to the target at speed
//                  v in [0.15, 0.45] m/s, dwell at the target (the obstacle's reference point
//                  on the capsule axis) for [0.0, 1.5] s, retreat to the start at the same speed
//   duration       the retreat's end + 3.0 s (time to return to the initial pose)
//   sensor noise   sensor.sim.noise_m in [0.0, 0.01] m (extra Gaussian depth noise)
// Trial i of a study with seed S draws its parameters from SplitMix64(S + i) and uses S + i as
// the renderer's noise seed: the trials are the same for every baseline. Redraw a (a >= 1, see
// below) uses S + i + a * 0x9E3779B97F4A7C15 instead.
//
// Unavoidable trials (reject_unavoidable, on in kMonteCarloRanges, off in
// kMonteCarloRangesWide): a draw is rejected and trial i redrawn (a = 1, 2, ... up to
// max_redraws) when it fails one of three necessary conditions of avoidance, computed from the
// `none` run of the draw (assess_avoidability()):
//   observable  the controller enters cap mode before the first collision of the still arm.
//               Until its first cap frame every baseline commands the initial pose, sees the
//               same frames (same noise seed) and so follows the `none` run exactly: if
//               contact comes first, every baseline collides. (This is where obstacles that
//               approach through a cylinder's end cap, the blind spot of the sensing volume of
//               Section 2.3, or stay outside the field of view, end up.)
//   escapable   the target point can move clear of the obstacle before the obstacle reaches
//               the target: at the end of the approach the obstacle's reference point sits on
//               the target, so the point must have moved by at least r_link + r_in (the target
//               capsule's radius plus the radius of the obstacle's inscribed ball: sphere and
//               capsule radius, box smallest half extent) within T = t_arrive - t_first_cap.
//               Upper bound of any controller: the point's speed and acceleration in any
//               direction are at most v_esc = max_|d|=1 sum_j v_max_j |J_j . d| and a_esc (the
//               same with a_max_j), J the point's translational Jacobian at the initial pose
//               (joints moving its link, the robot's own limits, linearised at the initial
//               pose), so from rest it covers at most a T^2/2 (T <= v/a) or v T - v^2/(2a).
//               The shoulder housing of SS-Arm I (a sphere at the intersection of the axes of
//               joints 1-3) has J = 0: no joint can move it, every such trial is rejected.
//   clear of fixed geometry  the obstacle on its approach (start to arrival, every 10 ms) never
//               touches a capsule that no joint moves (both segment ends with J = 0 at the
//               initial pose: SS-Arm I's base column and shoulder housing). An obstacle aimed at
//               the upper arm near the shoulder otherwise ends in the shoulder housing, which
//               no controller can move out of its way. Counted as rejected_fixed_contact.
// The study reports the rejected draws per reason; `--ranges wide` (kMonteCarloRangesWide)
// keeps every first draw (the earlier, harder study) so nothing is hidden.
//
// Construction-time code (not real-time safe; allocates): this is offline evaluation.
#pragma once

#include <cstdint>
#include <string>

#include "proxguard/config/config.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/scenario.hpp"

namespace proxguard {

struct MonteCarloRanges {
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
  double return_time_s = 3.0;
  double noise_min_m = 0.0, noise_max_m = 0.01;
  bool reject_unavoidable = true;  ///< redraw draws that fail assess_avoidability()
  bool start_outside_sensing = true;
  double sensing_range_m = 0.45;  ///< SR and Kshp for start_outside_sensing: the study sets them
  double kshp = 1.2;              ///< from perception.sensing_range_m and perception.kshp
  int max_redraws = 50;           ///< then the study fails (ConfigError) rather than loop
};

inline constexpr MonteCarloRanges kMonteCarloRanges{};
/// The same ranges without the rejection: every first draw is kept (harder; includes trials no
/// controller can avoid).
inline constexpr MonteCarloRanges kMonteCarloRangesWide = [] {
  MonteCarloRanges r;
  r.reject_unavoidable = false;
  r.start_outside_sensing = false;
  return r;
}();

/// The randomised parameters of one trial (reported per trial in the JSON).
struct MonteCarloTrial {
  int trial = 0;
  std::uint64_t seed = 0;  ///< S + trial: parameter stream and renderer noise seed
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
  double arrive_s = 0.0;     ///< time the obstacle reaches the target (end of the approach)
  double inscribed_m = 0.0;  ///< radius of the obstacle's inscribed ball about its reference point
  int redraw = 0;            ///< a: 0 = the first draw of trial i
  Scenario scenario;         ///< the base scenario with this trial's obstacle and duration
};

/// Draw trial `trial` of the study with seed `seed`. `base` gives the robot, sensor pose,
/// initial joints, task constraint and overrides (its obstacles are replaced); `robot` is the
/// base scenario's robot. Throws ConfigError when the robot has no capsule on a covered link.
/// Not real-time safe.
MonteCarloTrial make_monte_carlo_trial(const Scenario& base, const RobotModel& robot, std::uint64_t seed,
                                       int trial, const MonteCarloRanges& ranges = kMonteCarloRanges,
                                       int redraw = 0);

/// The two necessary conditions of avoidance (see the file comment) of a trial, from its run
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

/// "sphere", "box", "capsule".
const char* to_string(ObstacleShape shape);

}  // namespace proxguard
