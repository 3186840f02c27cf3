// Monte Carlo trials. See monte_carlo.hpp (the ranges are documented there, once).
#include "proxguard/sim/monte_carlo.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "proxguard/core/error.hpp"

namespace proxguard {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDegToRad = kPi / 180.0;

/// SplitMix64 (Steele, Lea, Flood 2014): a small, well-mixed, portable generator, so the trials
/// are the same on every standard library (std::uniform_real_distribution is not portable).
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1) with 53 random bits.
  double unit() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * unit(); }
  int index(int n) { return static_cast<int>(unit() * n); }

 private:
  std::uint64_t state_;
};

/// SplitMix64's output function (a bijection of 64-bit words with full avalanche).
constexpr std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// Unit vector perpendicular to `axis` (any).
Vec3 any_perpendicular(const Vec3& axis) {
  const Vec3 helper = std::abs(axis.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  return axis.cross(helper).normalized();
}

}  // namespace

const MonteCarloRanges* monte_carlo_ranges(std::string_view name) noexcept {
  static constexpr const MonteCarloRanges* kAll[] = {&kMonteCarloRanges, &kMonteCarloRangesWide,
                                                     &kMonteCarloRangesHuman, &kMonteCarloRangesOccluded};
  for (const MonteCarloRanges* r : kAll)
    if (name == r->name) return r;
  return nullptr;
}

std::uint64_t monte_carlo_stream(std::uint64_t seed, int trial, int redraw) {
  constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15ULL;
  std::uint64_t h = mix64(seed + kGolden);
  h = mix64(h ^ (static_cast<std::uint64_t>(static_cast<std::uint32_t>(trial)) + 2 * kGolden));
  h = mix64(h ^ (static_cast<std::uint64_t>(static_cast<std::uint32_t>(redraw)) + 3 * kGolden));
  return h;
}

const char* to_string(ObstacleShape shape) {
  switch (shape) {
    case ObstacleShape::kSphere:
      return "sphere";
    case ObstacleShape::kBox:
      return "box";
    case ObstacleShape::kCapsule:
      return "capsule";
  }
  return "unknown";
}

MonteCarloTrial make_monte_carlo_trial(const Scenario& base, const RobotModel& robot, std::uint64_t seed,
                                       int trial, const MonteCarloRanges& ranges, int redraw) {
  // Candidate targets: capsules of links covered by some cylinder (the base column, link 1 in
  // ss-arm-1, is covered by none: no controller could move it away).
  std::vector<int> candidates;
  for (int c = 0; c < robot.num_capsules; ++c) {
    const int link = robot.capsules[static_cast<std::size_t>(c)].link;
    for (int k = 0; k < robot.num_cylinders; ++k) {
      const auto& cyl = robot.cylinders[static_cast<std::size_t>(k)];
      if (link >= cyl.first_covered_link && link <= cyl.last_covered_link) {
        candidates.push_back(c);
        break;
      }
    }
  }
  if (candidates.empty()) {
    throw ConfigError(robot.source.string() +
                      ": capsules: Monte Carlo needs a capsule on a link covered by a cylinder");
  }

  MonteCarloTrial t;
  t.trial = trial;
  t.redraw = std::max(0, redraw);
  t.seed = monte_carlo_stream(seed, trial, t.redraw);
  SplitMix64 rng(t.seed);

  // Initial pose and its true geometry.
  JointVec q0 = robot.home;
  for (std::size_t i = 0; i < base.initial_joints.size(); ++i)
    q0[static_cast<Eigen::Index>(i)] = base.initial_joints[i];
  LinkFrames frames;
  forward_kinematics(robot, q0, frames);

  ObstacleSpec ob;
  ob.name = "mc-obstacle";
  const int shape = rng.index(3);
  if (shape == 0) {
    ob.shape = ObstacleShape::kSphere;
    ob.radius_m = rng.uniform(ranges.sphere_radius_min_m, ranges.sphere_radius_max_m);
    t.size_m = ob.radius_m;
    t.inscribed_m = ob.radius_m;
  } else if (shape == 1) {
    ob.shape = ObstacleShape::kBox;
    for (int a = 0; a < 3; ++a)
      ob.half_extents_m[a] = rng.uniform(ranges.box_half_min_m, ranges.box_half_max_m);
    for (int a = 0; a < 3; ++a) ob.rpy_rad[a] = rng.uniform(-kPi, kPi);
    t.size_m = ob.half_extents_m.maxCoeff();
    t.inscribed_m = ob.half_extents_m.minCoeff();
  } else {
    ob.shape = ObstacleShape::kCapsule;
    ob.radius_m = rng.uniform(ranges.capsule_radius_min_m, ranges.capsule_radius_max_m);
    const double length = rng.uniform(ranges.capsule_length_min_m, ranges.capsule_length_max_m);
    // Uniform direction on the sphere: z uniform in [-1, 1], azimuth uniform.
    const double z = rng.uniform(-1.0, 1.0);
    const double phi = rng.uniform(0.0, 2.0 * kPi);
    const double rxy = std::sqrt(std::max(0.0, 1.0 - z * z));
    ob.axis_m = length * Vec3(rxy * std::cos(phi), rxy * std::sin(phi), z);
    t.size_m = ob.radius_m;
    t.inscribed_m = ob.radius_m;
  }
  t.shape = ob.shape;
  ob.body_region = default_body_region(ob.shape, ob.radius_m);  // no draw: the streams stay as they are
  t.body_region = ob.body_region;

  // Target point on the true geometry.
  t.target_capsule = candidates[static_cast<std::size_t>(rng.index(static_cast<int>(candidates.size())))];
  t.target_link = robot.capsules[static_cast<std::size_t>(t.target_capsule)].link;
  const Capsule cap = capsule_in_base(robot, frames, t.target_capsule);
  const double u = rng.unit();
  t.target_m = cap.a + u * (cap.b - cap.a);

  // Approach direction around the capsule's axis.
  const Vec3 seg = cap.b - cap.a;
  const Vec3 axis = seg.norm() > 1e-6 ? Vec3(seg.normalized()) : Vec3(Vec3::UnitZ());
  const Vec3 e1 = any_perpendicular(axis);
  const Vec3 e2 = axis.cross(e1);
  t.approach_azimuth_deg = rng.uniform(0.0, 360.0);
  t.approach_elevation_deg = rng.uniform(-ranges.elevation_max_deg, ranges.elevation_max_deg);
  const double az = t.approach_azimuth_deg * kDegToRad;
  const double el = t.approach_elevation_deg * kDegToRad;
  Vec3 dir = std::cos(el) * (std::cos(az) * e1 + std::sin(az) * e2) + std::sin(el) * axis;
  if (ranges.from_behind) {
    // The same draws, about the sensor's line of sight through the target instead.
    const Vec3 sensor(ranges.sensor_m[0], ranges.sensor_m[1], ranges.sensor_m[2]);
    const Vec3 sight = t.target_m - sensor;
    const Vec3 los = sight.norm() > 1e-9 ? Vec3(sight.normalized()) : axis;
    const Vec3 p1 = any_perpendicular(los);
    const Vec3 p2 = los.cross(p1);
    const double off = ranges.elevation_max_deg > 0.0 ? std::abs(t.approach_elevation_deg) /
                                                            ranges.elevation_max_deg * ranges.behind_cone_deg
                                                      : 0.0;
    const double th = off * kDegToRad;
    dir = std::cos(th) * los + std::sin(th) * (std::cos(az) * p1 + std::sin(az) * p2);
  }
  t.start_distance_m = rng.uniform(ranges.start_distance_min_m, ranges.start_distance_max_m);
  const double d_drawn = t.start_distance_m;
  double bound = ob.radius_m;  // bounding sphere of the obstacle about its reference point
  if (ob.shape == ObstacleShape::kBox) bound = ob.half_extents_m.norm();
  if (ob.shape == ObstacleShape::kCapsule) bound = ob.radius_m + 0.5 * ob.axis_m.norm();
  auto sensed = [&](const Vec3& p) {
    for (int c = 0; c < robot.num_cylinders; ++c) {
      const Iso3 f = cylinder_frame(robot, frames, c);
      const Vec3 cyl_axis = f.linear().col(2);
      const double len = ranges.kshp * robot.cylinders[static_cast<std::size_t>(c)].length_m;
      const double u_ax = std::clamp(cyl_axis.dot(p - f.translation()), 0.0, len);
      if ((p - (f.translation() + u_ax * cyl_axis)).norm() - bound <= ranges.sensing_range_m) return true;
    }
    return false;
  };
  // The start distance along a direction: drawn, then (start_outside_sensing) extended.
  auto place = [&](const Vec3& d) {
    double dist = d_drawn;
    for (int k = 0; k < 100 && ranges.start_outside_sensing && sensed(t.target_m + dist * d); ++k)
      dist += 0.01;
    return dist;
  };
  bool mirrored = false;
  if (t.target_m.z() + d_drawn * dir.z() < ranges.min_start_height_m) {
    dir.z() = -dir.z();
    mirrored = true;
  }
  dir.normalize();
  t.start_distance_m = place(dir);
  if (!mirrored && t.target_m.z() + t.start_distance_m * dir.z() < ranges.min_start_height_m) {
    dir.z() = -dir.z();  // the extension went below the height: mirrored after all
    dir.normalize();
    t.start_distance_m = place(dir);
  }
  t.start_m = t.target_m + t.start_distance_m * dir;

  // Timing.
  t.wait_s = rng.uniform(ranges.wait_min_s, ranges.wait_max_s);
  t.speed_m_per_s = rng.uniform(ranges.speed_min_m_per_s, ranges.speed_max_m_per_s);
  t.dwell_s = rng.uniform(ranges.dwell_min_s, ranges.dwell_max_s);
  t.noise_m = rng.uniform(ranges.noise_min_m, ranges.noise_max_m);
  const double travel_s = t.start_distance_m / t.speed_m_per_s;
  const double t_arrive = t.wait_s + travel_s;
  t.arrive_s = t_arrive;
  if (!base.task.empty()) {
    // With a task the arm moves: the target is the same point of the capsule (the same u) at the
    // task's nominal pose at the arrival time, and the whole approach moves with it. (The start
    // point's checks above were made at the initial pose.)
    JointVec q_arrive;
    task_nominal(base, q0, t_arrive, q_arrive);
    LinkFrames frames_arrive;
    forward_kinematics(robot, q_arrive, frames_arrive);
    const Capsule moved = capsule_in_base(robot, frames_arrive, t.target_capsule);
    const Vec3 shift = moved.a + u * (moved.b - moved.a) - t.target_m;
    t.target_m += shift;
    t.start_m += shift;
  }
  const double t_leave = t_arrive + std::max(t.dwell_s, 1e-3);  // times strictly increasing
  const double t_back = t_leave + travel_s;
  ob.path = {Waypoint{0.0, t.start_m}, Waypoint{t.wait_s, t.start_m}, Waypoint{t_arrive, t.target_m},
             Waypoint{t_leave, t.target_m}, Waypoint{t_back, t.start_m}};

  t.scenario = base;
  t.scenario.obstacles = {ob};
  t.scenario.duration_s = t_back + ranges.return_time_s;
  return t;
}

Avoidability assess_avoidability(const MonteCarloTrial& trial, const RobotModel& robot,
                                 double none_first_cap_s, double none_first_collision_s) {
  Avoidability a;
  a.observable = std::isfinite(none_first_cap_s) && none_first_cap_s < none_first_collision_s;
  const auto& capsule = robot.capsules.at(static_cast<std::size_t>(trial.target_capsule));
  a.required_m = capsule.radius_m + trial.inscribed_m;
  // Jacobian of the target point at the initial pose (the trial's scenario gives it), or with
  // a task at its nominal pose at the arrival time (where the target was placed).
  JointVec q0 = robot.home;
  for (std::size_t i = 0; i < trial.scenario.initial_joints.size(); ++i)
    q0[static_cast<Eigen::Index>(i)] = trial.scenario.initial_joints[i];
  LinkFrames frames;
  forward_kinematics(robot, q0, frames);
  Jacobian3 j = Jacobian3::Zero(3, robot.num_joints);
  if (trial.scenario.task.empty()) {
    point_jacobian_translational(robot, frames, trial.target_link, trial.target_m, j);
  } else {
    JointVec q_arrive;
    task_nominal(trial.scenario, q0, trial.arrive_s, q_arrive);
    LinkFrames frames_arrive;
    forward_kinematics(robot, q_arrive, frames_arrive);
    point_jacobian_translational(robot, frames_arrive, trial.target_link, trial.target_m, j);
  }
  // max over unit d of sum_j c_j |J_j . d| = max over sign vectors s of |sum_j s_j c_j J_j|
  // (the support of the zonotope {J diag(c) u : |u|_inf <= 1} is attained at a vertex).
  auto bound = [&](bool accel) {
    const int n = robot.num_joints;
    double best = 0.0;
    for (std::uint32_t signs = 0; signs < (1U << n); ++signs) {
      Vec3 v = Vec3::Zero();
      for (int k = 0; k < n; ++k) {
        const auto& l = robot.limits[static_cast<std::size_t>(k)];
        const double c = accel ? l.acceleration_max_rad_s2 : l.velocity_max_rad_s;
        v += ((signs >> k) & 1U ? c : -c) * j.col(k);
      }
      best = std::max(best, v.norm());
    }
    return best;
  };
  a.escape_speed_m_s = bound(false);
  a.escape_accel_m_s2 = bound(true);
  a.warning_s = a.observable ? std::max(0.0, trial.arrive_s - none_first_cap_s) : 0.0;
  const double v = a.escape_speed_m_s, acc = a.escape_accel_m_s2, t = a.warning_s;
  if (v > 0.0 && acc > 0.0) a.reach_m = t <= v / acc ? 0.5 * acc * t * t : v * t - v * v / (2.0 * acc);
  a.escapable = a.reach_m >= a.required_m;
  // Fixed geometry: capsules that no joint moves (both segment ends have J = 0 for every joint,
  // at the initial pose: they lie on the axes of all joints up to their link, like SS-Arm I's
  // base column and shoulder housing). An obstacle whose path reaches one of them (sampled every
  // 10 ms from the start to the arrival; the dwell and the retreat repeat those positions) hits
  // the arm whatever any controller does.
  RobotModel fixed = robot;
  fixed.num_capsules = 0;
  for (int k = 0; k < robot.num_capsules; ++k) {
    const auto& cs = robot.capsules[static_cast<std::size_t>(k)];
    const Iso3& link_frame = frames.frames[static_cast<std::size_t>(cs.link)];
    double moved = 0.0;
    for (const Vec3& local : {cs.from_m, cs.to_m}) {
      if (cs.link == 0) break;  // the base frame: nothing moves it
      point_jacobian_translational(robot, frames, cs.link, link_frame * local, j);
      moved = std::max(moved, j.norm());
    }
    if (!(moved > 1e-9)) fixed.capsules[static_cast<std::size_t>(fixed.num_capsules++)] = cs;
  }
  a.fixed_clearance_m = std::numeric_limits<double>::infinity();
  if (fixed.num_capsules > 0) {
    constexpr double kStep = 0.01;
    const int steps = static_cast<int>(std::ceil(trial.arrive_s / kStep));
    for (int s = 0; s <= steps; ++s) {
      const double ts = std::min(s * kStep, trial.arrive_s);
      a.fixed_clearance_m =
          std::min(a.fixed_clearance_m, obstacle_clearance(trial.scenario, ts, fixed, frames));
    }
  }
  a.clear_of_fixed = a.fixed_clearance_m >= 0.0;
  return a;
}

}  // namespace proxguard
