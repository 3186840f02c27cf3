// Scenario loader and obstacle motion. See scenario.hpp for the format.
#include "proxguard/sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>
#include <utility>

#include "proxguard/config/yaml_reader.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard {

namespace {

Pose read_pose(const yaml::Node& n) {
  n.allow_only({"xyz", "rpy"});
  Pose p;
  if (const auto xyz = n.find("xyz")) p.xyz = xyz->vec3();
  if (const auto rpy = n.find("rpy")) p.rpy = rpy->vec3();
  return p;
}

ObstacleSpec read_obstacle(const yaml::Node& o, std::size_t index) {
  o.allow_only({"name", "shape", "radius_m", "half_extents_m", "rpy", "axis_m", "path", "body_region"});
  ObstacleSpec spec;
  const auto name = o.find("name");
  spec.name = name ? name->text() : "obstacle" + std::to_string(index);
  static const std::vector<std::string> kShapes{"sphere", "box", "capsule"};
  static constexpr ObstacleShape kShapeOf[] = {ObstacleShape::kSphere, ObstacleShape::kBox,
                                               ObstacleShape::kCapsule};
  const std::size_t shape = o.at("shape").choice(kShapes);
  spec.shape = kShapeOf[shape];
  if (spec.shape != ObstacleShape::kBox) spec.radius_m = o.at("radius_m").number(yaml::greater_than(0.0));
  if (spec.shape == ObstacleShape::kBox) {
    const yaml::Node h = o.at("half_extents_m");
    spec.half_extents_m = h.vec3();
    if (!(spec.half_extents_m.minCoeff() > 0.0)) h.fail("must all be > 0");
    if (const auto rpy = o.find("rpy")) spec.rpy_rad = rpy->vec3();
  }
  if (spec.shape == ObstacleShape::kCapsule) spec.axis_m = o.at("axis_m").vec3();
  spec.body_region = default_body_region(spec.shape, spec.radius_m);
  if (const auto region = o.find("body_region")) {
    static const std::vector<std::string> kRegions{"hand", "forearm", "upper_arm", "chest", "head"};
    spec.body_region = *parse_body_region(kRegions[region->choice(kRegions)]);
  }
  for (const yaml::Node& w : o.at("path").items(1, std::numeric_limits<std::size_t>::max(), "waypoints")) {
    w.allow_only({"t", "xyz"});
    const yaml::Node t = w.at("t");
    const Waypoint wp{t.number(), w.at("xyz").vec3()};
    if (!spec.path.empty() && !(wp.t_s > spec.path.back().t_s)) t.fail("times must increase");
    spec.path.push_back(wp);
  }
  return spec;
}

}  // namespace

Scenario load_scenario(const std::filesystem::path& file) {
  const yaml::Node root = yaml::load_file(file, "scenario file");
  root.allow_only({"robot", "sensor_pose", "initial_joints", "task_constraint", "task", "duration_s",
                   "overrides", "obstacles", "description"});
  Scenario s;
  s.source = file;
  const auto dir = file.parent_path();
  const auto mark = [&s](const yaml::Node& n) {
    s.where[n.key()] = n.where() + " (scenario " + n.key() + ")";
  };
  if (const auto robot = root.find("robot")) {
    const auto p = std::filesystem::path(robot->nonempty_text());
    s.robot = p.is_absolute() ? p : dir / p;
    mark(*robot);
  }
  if (const auto pose = root.find("sensor_pose")) {
    s.sensor_pose = read_pose(*pose);
    mark(*pose);
  }
  if (const auto q = root.find("initial_joints")) {
    s.initial_joints = q->numbers(0, static_cast<std::size_t>(kMaxJoints));
    mark(*q);
  }
  if (const auto tc = root.find("task_constraint")) {
    s.task_constraint = tc->boolean();
    mark(*tc);
  }
  if (const auto task = root.find("task")) {
    for (const yaml::Node& w : task->items(1, 256, "task waypoints")) {
      w.allow_only({"t", "joints"});
      const yaml::Node t = w.at("t");
      TaskWaypoint wp{t.number(yaml::greater_than(0.0)),
                      w.at("joints").numbers(1, static_cast<std::size_t>(kMaxJoints))};
      if (!s.task.empty() && !(wp.t_s > s.task.back().t_s)) t.fail("times must increase");
      s.task.push_back(std::move(wp));
    }
    mark(*task);
  }
  s.duration_s = root.at("duration_s").number(yaml::Bounds{0.0, 3600.0, true, false});
  if (const auto ov = root.find("overrides")) {
    for (const auto& [key, value] : ov->entries())
      s.overrides.push_back({key, value.flow(), value.where() + " (scenario " + value.key() + ")"});
  }
  const auto obstacles =
      root.at("obstacles")
          .items(0, static_cast<std::size_t>(std::min({kMaxSceneSpheres, kMaxSceneBoxes, 16})), "obstacles");
  for (std::size_t i = 0; i < obstacles.size(); ++i) s.obstacles.push_back(read_obstacle(obstacles[i], i));
  return s;
}

BodyRegion default_body_region(ObstacleShape shape, double radius_m) noexcept {
  switch (shape) {
    case ObstacleShape::kSphere:
      return radius_m < 0.07 ? BodyRegion::kHand : BodyRegion::kHead;
    case ObstacleShape::kCapsule:
      return radius_m < 0.05 ? BodyRegion::kForearm : BodyRegion::kUpperArm;
    case ObstacleShape::kBox:
      return BodyRegion::kChest;
  }
  return BodyRegion::kChest;
}

void task_nominal(const Scenario& scenario, const JointVec& q_start, double t_s, JointVec& q_out) noexcept {
  q_out = q_start;
  double t_prev = 0.0;
  for (const TaskWaypoint& w : scenario.task) {
    const auto n = std::min(static_cast<std::size_t>(q_out.size()), w.joints.size());
    if (t_s >= w.t_s) {
      for (std::size_t j = 0; j < n; ++j) q_out[static_cast<Eigen::Index>(j)] = w.joints[j];
      t_prev = w.t_s;
      continue;
    }
    if (t_s > t_prev) {
      const double tau = (t_s - t_prev) / (w.t_s - t_prev);
      const double blend = 0.5 * (1.0 - std::cos(std::numbers::pi * tau));
      for (std::size_t j = 0; j < n; ++j) {
        const auto i = static_cast<Eigen::Index>(j);
        q_out[i] += blend * (w.joints[j] - q_out[i]);
      }
    }
    return;
  }
}

Vec3 obstacle_position(const ObstacleSpec& obstacle, double t_s) noexcept {
  const auto& p = obstacle.path;
  if (p.empty()) return Vec3::Zero();
  if (t_s <= p.front().t_s) return p.front().xyz_m;
  for (std::size_t i = 1; i < p.size(); ++i) {
    if (t_s <= p[i].t_s) {
      const double u = (t_s - p[i - 1].t_s) / (p[i].t_s - p[i - 1].t_s);
      return (1.0 - u) * p[i - 1].xyz_m + u * p[i].xyz_m;
    }
  }
  return p.back().xyz_m;
}

Vec3 obstacle_velocity(const ObstacleSpec& obstacle, double t_s) noexcept {
  const auto& p = obstacle.path;
  if (p.size() < 2 || t_s <= p.front().t_s || t_s > p.back().t_s) return Vec3::Zero();
  for (std::size_t i = 1; i < p.size(); ++i) {
    if (t_s <= p[i].t_s) return (p[i].xyz_m - p[i - 1].xyz_m) / (p[i].t_s - p[i - 1].t_s);
  }
  return Vec3::Zero();
}

namespace {

Capsule capsule_of(const ObstacleSpec& o, const Vec3& c) {
  return Capsule{c - 0.5 * o.axis_m, c + 0.5 * o.axis_m, o.radius_m};
}

Box box_of(const ObstacleSpec& o, const Vec3& c) {
  Box b;
  b.pose = iso_from_xyz_rpy(c, o.rpy_rad);
  b.half_extents_m = o.half_extents_m;
  return b;
}

}  // namespace

double obstacle_point_distance(const ObstacleSpec& o, double t_s, const Vec3& x) noexcept {
  const Vec3 c = obstacle_position(o, t_s);
  switch (o.shape) {
    case ObstacleShape::kSphere:
      return (x - c).norm() - o.radius_m;
    case ObstacleShape::kBox:
      return point_signed_distance(x, box_of(o, c));
    case ObstacleShape::kCapsule: {
      const Capsule k = capsule_of(o, c);
      return point_segment_distance(x, k.a, k.b) - k.radius_m;
    }
  }
  return std::numeric_limits<double>::infinity();
}

bool add_obstacles(const Scenario& scenario, double t_s, Scene& scene) noexcept {
  bool ok = true;
  for (const auto& o : scenario.obstacles) {
    const Vec3 c = obstacle_position(o, t_s);
    switch (o.shape) {
      case ObstacleShape::kSphere:
        ok &= scene.add(Sphere{c, o.radius_m});
        break;
      case ObstacleShape::kBox:
        ok &= scene.add(box_of(o, c));
        break;
      case ObstacleShape::kCapsule:
        ok &= scene.add(capsule_of(o, c));
        break;
    }
  }
  return ok;
}

double obstacle_clearance(const Scenario& scenario, double t_s, const RobotModel& model,
                          const LinkFrames& frames) noexcept {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& o : scenario.obstacles) {
    const Vec3 c = obstacle_position(o, t_s);
    switch (o.shape) {
      case ObstacleShape::kSphere:
        d = std::min(d, distance_to_robot(model, frames, Sphere{c, o.radius_m}));
        break;
      case ObstacleShape::kBox:
        d = std::min(d, distance_to_robot(model, frames, box_of(o, c)));
        break;
      case ObstacleShape::kCapsule:
        d = std::min(d, distance_to_robot(model, frames, capsule_of(o, c)));
        break;
    }
  }
  return d;
}

}  // namespace proxguard
