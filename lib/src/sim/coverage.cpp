// Sensor coverage of the sensing volumes. See coverage.hpp.
#include "proxguard/sim/coverage.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "proxguard/core/error.hpp"
#include "proxguard/sim/render.hpp"

namespace proxguard {

namespace {

/// Whether the segment from `eye` to `p` meets a capsule of the arm.
bool occluded(const std::vector<Capsule>& capsules, const Vec3& eye, const Vec3& p) {
  for (const Capsule& c : capsules) {
    if (segment_segment_distance(eye, p, c.a, c.b) < c.radius_m) return true;
  }
  return false;
}

bool inside_any(const std::vector<Capsule>& capsules, const Vec3& p) {
  for (const Capsule& c : capsules) {
    if (point_segment_distance(p, c.a, c.b) < c.radius_m) return true;
  }
  return false;
}

}  // namespace

CoverageResult compute_coverage(const Config& config, const RobotModel& robot,
                                const std::vector<CoverageSensor>& sensors, const CoverageOptions& options) {
  if (sensors.empty()) throw InputError("coverage: no sensor");
  if (options.poses < 1) throw InputError("coverage: poses must be >= 1");
  if (options.samples_per_cylinder < 1) throw InputError("coverage: samples must be >= 1");
  // The renderers are used for their projection only (each sensor's camera model).
  std::vector<DepthRenderer> cameras;
  cameras.reserve(sensors.size());
  for (const auto& s : sensors) cameras.emplace_back(s.camera, s.width, s.height);
  const double zmin = config.perception.min_depth_m, zmax = config.perception.max_depth_m;
  const double sr = config.perception.sensing_range_m, kshp = config.perception.kshp;
  std::vector<Iso3> sensor_from_base;
  for (const auto& s : sensors) sensor_from_base.push_back(s.base_from_sensor.inverse());

  const auto nc = static_cast<std::size_t>(robot.num_cylinders);
  const auto ns = sensors.size();
  CoverageResult result;
  result.poses = options.poses;
  result.cylinders.resize(nc);
  for (std::size_t k = 0; k < nc; ++k) {
    result.cylinders[k].name = robot.cylinders[k].name;
    result.cylinders[k].min = std::numeric_limits<double>::infinity();
    result.cylinders[k].per_sensor_mean.assign(ns, 0.0);
  }
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Capsule> capsules(static_cast<std::size_t>(robot.num_capsules));
  LinkFrames frames;
  JointVec q = robot.home;
  for (int pose = 0; pose < options.poses; ++pose) {
    if (pose > 0) {
      for (int j = 0; j < robot.num_joints; ++j) {
        const JointLimits& l = robot.limits[static_cast<std::size_t>(j)];
        q(j) = l.position_min_rad + u01(rng) * (l.position_max_rad - l.position_min_rad);
      }
    }
    forward_kinematics(robot, q, frames);
    for (int i = 0; i < robot.num_capsules; ++i)
      capsules[static_cast<std::size_t>(i)] = capsule_in_base(robot, frames, i);
    for (std::size_t k = 0; k < nc; ++k) {
      const CylinderSpec& spec = robot.cylinders[k];
      const Iso3 cyl = cylinder_frame(robot, frames, static_cast<int>(k));
      const double r_in = spec.radius_m, r_out = std::max(sr, spec.radius_m);
      const double height = kshp * spec.length_m;
      long counted = 0, seen_any = 0;
      std::vector<long> seen_by(ns, 0);
      for (int n = 0; n < options.samples_per_cylinder; ++n) {
        // Uniform in the annulus r_in <= rho < r_out (area element rho d rho) and along the band.
        const double rho = std::sqrt(r_in * r_in + u01(rng) * (r_out * r_out - r_in * r_in));
        const double theta = 2.0 * std::numbers::pi * u01(rng);
        const double z = height * u01(rng);
        const Vec3 p = cyl * Vec3(rho * std::cos(theta), rho * std::sin(theta), z);
        if (inside_any(capsules, p)) continue;
        ++counted;
        bool any = false;
        for (std::size_t s = 0; s < ns; ++s) {
          const Vec3 ps = sensor_from_base[s] * p;
          if (!(ps.z() >= zmin && ps.z() <= zmax)) continue;
          const Eigen::Vector2d px = cameras[s].project(ps);
          const int w = sensors[s].width, h = sensors[s].height;
          if (!(px.x() >= -0.5 && px.x() < w - 0.5 && px.y() >= -0.5 && px.y() < h - 0.5)) continue;
          if (occluded(capsules, sensors[s].base_from_sensor.translation(), p)) continue;
          ++seen_by[s];
          any = true;
        }
        seen_any += any ? 1 : 0;
        if (options.keep_points) result.points.push_back({p, pose, static_cast<int>(k), any});
      }
      CylinderCoverage& c = result.cylinders[k];
      c.samples += counted;
      const double f = counted > 0 ? static_cast<double>(seen_any) / static_cast<double>(counted) : 0.0;
      c.mean += f / options.poses;
      if (f < c.min) {
        c.min = f;
        c.worst_pose = pose;
      }
      for (std::size_t s = 0; s < ns; ++s) {
        c.per_sensor_mean[s] +=
            (counted > 0 ? static_cast<double>(seen_by[s]) / static_cast<double>(counted) : 0.0) /
            options.poses;
      }
    }
  }
  return result;
}

}  // namespace proxguard
