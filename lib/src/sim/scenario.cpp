// Scenario loader and obstacle motion. See scenario.hpp for the format.
#include "proxguard/sim/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <ios>
#include <limits>
#include <set>
#include <sstream>
#include <system_error>

#include "proxguard/config/yaml_file.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard {

namespace {

class Reader {
 public:
  explicit Reader(std::filesystem::path file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key, const std::string& rule) const {
    std::ostringstream os;
    os << file_.string();
    if (node.IsDefined() && node.Mark().line >= 0) os << ':' << (node.Mark().line + 1);
    os << ": " << key << ": " << rule;
    throw ConfigError(os.str());
  }

  /// A scalar as a string (fuzzing found `robot:` given a list escaping as YAML::BadConversion).
  std::string text(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, key, "must be a string");
    try {
      return n.as<std::string>();
    } catch (const YAML::Exception&) {
      fail(n, key, "must be a string");
    }
  }

  void check_keys(const YAML::Node& map, const std::string& prefix,
                  const std::set<std::string>& allowed) const {
    if (!map.IsMap()) fail(map, prefix.empty() ? "(top level)" : prefix, "must be a mapping");
    for (const auto& kv : map) {
      const auto k = text(kv.first, prefix.empty() ? "(key)" : prefix + ".(key)");
      if (allowed.count(k) == 0) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(kv.first, prefix.empty() ? k : prefix + "." + k, "unknown key (allowed: " + list + ")");
      }
    }
  }

  double real(const YAML::Node& n, const std::string& key) const {
    double v = 0.0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, key, "must be a number");
    }
    if (!std::isfinite(v)) fail(n, key, "must be finite");
    return v;
  }

  Vec3 vec3(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() != 3) fail(n, key, "must be a list of 3 numbers");
    return {real(n[0], key + "[0]"), real(n[1], key + "[1]"), real(n[2], key + "[2]")};
  }

  Pose pose(const YAML::Node& n, const std::string& key) const {
    check_keys(n, key, {"xyz", "rpy"});
    Pose p;
    if (n["xyz"]) p.xyz = vec3(n["xyz"], key + ".xyz");
    if (n["rpy"]) p.rpy = vec3(n["rpy"], key + ".rpy");
    return p;
  }

 private:
  std::filesystem::path file_;
};

}  // namespace

Scenario load_scenario(const std::filesystem::path& file) {
  YAML::Node root = detail::load_yaml_file(file, "scenario file", file.string());
  const Reader rd(file);
  rd.check_keys(root, "",
                {"robot", "sensor_pose", "initial_joints", "task_constraint", "duration_s", "overrides",
                 "obstacles", "description"});
  Scenario s;
  s.source = file;
  const auto dir = file.parent_path();
  if (root["robot"]) {
    const auto p = std::filesystem::path(rd.text(root["robot"], "robot"));
    s.robot = p.is_absolute() ? p : dir / p;
  }
  if (root["sensor_pose"]) s.sensor_pose = rd.pose(root["sensor_pose"], "sensor_pose");
  if (const auto q = root["initial_joints"]) {
    if (!q.IsSequence()) rd.fail(q, "initial_joints", "must be a list of joint angles (radians)");
    for (std::size_t i = 0; i < q.size(); ++i) {
      s.initial_joints.push_back(rd.real(q[i], "initial_joints[" + std::to_string(i) + "]"));
    }
  }
  if (const auto tc = root["task_constraint"]) {
    try {
      s.task_constraint = tc.as<bool>();
    } catch (const YAML::Exception&) {
      rd.fail(tc, "task_constraint", "must be true or false");
    }
  }
  const auto dur = root["duration_s"];
  if (!dur) rd.fail(root, "duration_s", "required key is missing");
  s.duration_s = rd.real(dur, "duration_s");
  if (!(s.duration_s > 0.0) || s.duration_s > 3600.0) rd.fail(dur, "duration_s", "must be in (0, 3600] s");
  if (const auto ov = root["overrides"]) {
    if (!ov.IsMap()) rd.fail(ov, "overrides", "must map dotted config keys to values");
    for (const auto& kv : ov) {
      YAML::Emitter e;
      e << YAML::Flow << kv.second;
      s.overrides.push_back({rd.text(kv.first, "overrides.(key)"), e.c_str()});
    }
  }
  const auto obs = root["obstacles"];
  if (!obs || !obs.IsSequence()) rd.fail(root, "obstacles", "required: a list of obstacles");
  if (obs.size() > static_cast<std::size_t>(std::min({kMaxSceneSpheres, kMaxSceneBoxes, 16}))) {
    rd.fail(obs, "obstacles", "at most 16 obstacles");
  }
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const auto o = obs[i];
    const std::string key = "obstacles[" + std::to_string(i) + "]";
    rd.check_keys(o, key, {"name", "shape", "radius_m", "half_extents_m", "rpy", "axis_m", "path"});
    ObstacleSpec spec;
    spec.name = o["name"] ? rd.text(o["name"], key + ".name") : "obstacle" + std::to_string(i);
    const auto shape = o["shape"];
    if (!shape) rd.fail(o, key + ".shape", "required: sphere | box | capsule");
    const auto sh = rd.text(shape, key + ".shape");
    if (sh == "sphere") {
      spec.shape = ObstacleShape::kSphere;
    } else if (sh == "box") {
      spec.shape = ObstacleShape::kBox;
    } else if (sh == "capsule") {
      spec.shape = ObstacleShape::kCapsule;
    } else {
      rd.fail(shape, key + ".shape", "must be sphere, box or capsule");
    }
    if (spec.shape != ObstacleShape::kBox) {
      const auto r = o["radius_m"];
      if (!r) rd.fail(o, key + ".radius_m", "required for a " + sh);
      spec.radius_m = rd.real(r, key + ".radius_m");
      if (!(spec.radius_m > 0.0)) rd.fail(r, key + ".radius_m", "must be > 0");
    }
    if (spec.shape == ObstacleShape::kBox) {
      const auto h = o["half_extents_m"];
      if (!h) rd.fail(o, key + ".half_extents_m", "required for a box");
      spec.half_extents_m = rd.vec3(h, key + ".half_extents_m");
      if (!(spec.half_extents_m.minCoeff() > 0.0)) rd.fail(h, key + ".half_extents_m", "must all be > 0");
      if (o["rpy"]) spec.rpy_rad = rd.vec3(o["rpy"], key + ".rpy");
    }
    if (spec.shape == ObstacleShape::kCapsule) {
      const auto a = o["axis_m"];
      if (!a) rd.fail(o, key + ".axis_m", "required for a capsule");
      spec.axis_m = rd.vec3(a, key + ".axis_m");
    }
    const auto path = o["path"];
    if (!path || !path.IsSequence() || path.size() == 0)
      rd.fail(o, key + ".path", "required: a list of {t, xyz}");
    for (std::size_t w = 0; w < path.size(); ++w) {
      const std::string wk = key + ".path[" + std::to_string(w) + "]";
      rd.check_keys(path[w], wk, {"t", "xyz"});
      if (!path[w]["t"] || !path[w]["xyz"]) rd.fail(path[w], wk, "needs t and xyz");
      Waypoint wp{rd.real(path[w]["t"], wk + ".t"), rd.vec3(path[w]["xyz"], wk + ".xyz")};
      if (!spec.path.empty() && !(wp.t_s > spec.path.back().t_s))
        rd.fail(path[w]["t"], wk + ".t", "times must increase");
      spec.path.push_back(wp);
    }
    s.obstacles.push_back(std::move(spec));
  }
  return s;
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
