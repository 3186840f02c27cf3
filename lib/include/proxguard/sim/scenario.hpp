// Simulation scenarios (config/scenarios/*.yaml): the world the closed-loop simulator
// (`proxguard simulate`, simulation.hpp) and the daemon's sim sensor source render. A scenario
// names the robot, the sensor pose, the initial joints, whether the task constraint is on, an
// optional joint-space task (the nominal pose over time), and moving obstacles (spheres, boxes,
// capsules) on piecewise-linear paths with times.
// Real-time safety: load_scenario() is not real-time safe (throws ConfigError naming
// file:line, key and rule); obstacle_position(), add_obstacles() and task_nominal() are
// real-time safe.
// A Scenario is a plain value (it owns its vectors).
// File format: docs/robots-render-calibration.md, "Scenario files".
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/sim/body_region.hpp"
#include "proxguard/sim/render.hpp"

namespace proxguard {

enum class ObstacleShape { kSphere, kBox, kCapsule };

struct Waypoint {
  double t_s = 0.0;
  Vec3 xyz_m = Vec3::Zero();
};

struct ObstacleSpec {
  std::string name;
  ObstacleShape shape = ObstacleShape::kSphere;
  double radius_m = 0.05;
  Vec3 half_extents_m = Vec3::Constant(0.05);
  Vec3 rpy_rad = Vec3::Zero();
  Vec3 axis_m = Vec3::Zero();
  std::vector<Waypoint> path;  ///< at least one, strictly increasing times
  /// What the obstacle stands for in the contact-hardness estimate (scenario key body_region;
  /// default default_body_region(shape, radius)).
  BodyRegion body_region = BodyRegion::kHand;
};

/// The body region an obstacle stands for when its file does not say: a sphere of radius
/// < 0.07 m a hand, a larger one a head; a capsule of radius < 0.05 m a forearm, a thicker one
/// an upper arm; a box the chest. Real-time safe.
BodyRegion default_body_region(ObstacleShape shape, double radius_m) noexcept;

/// One waypoint of a scenario's task: the nominal joint pose at time t.
struct TaskWaypoint {
  double t_s = 0.0;
  std::vector<double> joints;  ///< radians, one per robot joint (checked by the simulator)
};

struct Scenario {
  std::filesystem::path source;
  std::filesystem::path robot;  ///< resolved; empty = the config's robot
  std::optional<Pose> sensor_pose;
  std::vector<double> initial_joints;  ///< empty = the robot's home
  std::optional<bool> task_constraint;
  /// The task (scenario key `task`): the nominal pose the controller returns to moves through
  /// these waypoints (times > 0, strictly increasing), starting from the initial pose at t = 0;
  /// empty = the nominal pose stays the initial pose. task_nominal() interpolates.
  std::vector<TaskWaypoint> task;
  double duration_s = 10.0;
  std::vector<Override> overrides;  ///< config overrides (key=value, value as YAML, where = position)
  /// Scenario key ("robot", "sensor_pose", "initial_joints", "task_constraint") -> where it is
  /// written, "<file>:<line>:<col> (scenario <key>)", for messages about the values it sets.
  std::map<std::string, std::string> where;
  std::vector<ObstacleSpec> obstacles;
};

/// Load and validate a scenario file. Throws ConfigError
/// `<file>:<line>:<col>: <key>: <rule> (got <value>)`. Not real-time safe.
Scenario load_scenario(const std::filesystem::path& file);

/// The task's nominal pose at time t (`q_out`, the size of `q_start`): from `q_start` (the
/// initial pose, at t = 0) through the waypoints, each segment blended by
/// s = (1 - cos(pi tau)) / 2, tau the segment's elapsed fraction, so the nominal velocity is 0 at
/// every waypoint and at most pi / 2 times the segment's mean; before t = 0 `q_start`, after the
/// last waypoint its pose. Without a task `q_start`. (The simulator requires one value per joint
/// in every waypoint; a shorter one would leave the others where they were.) Real-time safe.
void task_nominal(const Scenario& scenario, const JointVec& q_start, double t_s, JointVec& q_out) noexcept;

/// Position of the obstacle's reference point at time t (piecewise linear). Real-time safe.
Vec3 obstacle_position(const ObstacleSpec& obstacle, double t_s) noexcept;
/// Velocity (m/s) of the reference point at time t: the slope of the path segment with
/// t_{i-1} < t <= t_i (the one obstacle_position interpolates on); zero before the first and
/// after the last waypoint. Real-time safe.
Vec3 obstacle_velocity(const ObstacleSpec& obstacle, double t_s) noexcept;

/// Signed distance (m) from the point x to the surface of `obstacle` at time t (negative
/// inside). Real-time safe.
double obstacle_point_distance(const ObstacleSpec& obstacle, double t_s, const Vec3& x) noexcept;

/// Add every obstacle at time t to the scene; false if the scene ran out of slots.
/// Real-time safe (the Scene has fixed capacity).
bool add_obstacles(const Scenario& scenario, double t_s, Scene& scene) noexcept;

/// Smallest signed distance (m) between the robot's capsules at `frames` and the obstacles at
/// time t (negative = penetration); +infinity without obstacles. Real-time safe.
double obstacle_clearance(const Scenario& scenario, double t_s, const RobotModel& model,
                          const LinkFrames& frames) noexcept;

}  // namespace proxguard
