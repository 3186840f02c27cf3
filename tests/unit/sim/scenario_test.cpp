// Scenario loader: the shipped paper demo, hand-checked obstacle motion, and messages that name
// file, line and key.
#include "proxguard/sim/scenario.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

std::filesystem::path write(const test::TempDir& dir, const std::string& text) {
  const auto p = dir.path() / "s.yaml";
  std::ofstream(p) << text;
  return p;
}

std::string error_of(const std::filesystem::path& p) {
  try {
    load_scenario(p);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Scenario, PaperDemoLoads) {
  const auto s = load_scenario(test::source_dir() / "config/scenarios/paper-demo.yaml");
  EXPECT_EQ(s.robot.filename(), "ss-arm-1.yaml");
  EXPECT_TRUE(std::filesystem::exists(s.robot));
  ASSERT_EQ(s.obstacles.size(), 1U);
  EXPECT_EQ(s.obstacles[0].shape, ObstacleShape::kSphere);
  EXPECT_EQ(s.initial_joints.size(), 7U);
  ASSERT_TRUE(s.task_constraint.has_value());
  EXPECT_TRUE(*s.task_constraint);
  EXPECT_GT(s.duration_s, 5.0);
  EXPECT_FALSE(s.overrides.empty());
}

TEST(Scenario, PiecewiseLinearPath) {
  ObstacleSpec o;
  o.path = {{1.0, Vec3(0, 0, 0)}, {3.0, Vec3(2, 0, 0)}, {4.0, Vec3(2, 1, 0)}};
  EXPECT_EQ(obstacle_position(o, 0.0), Vec3(0, 0, 0));  // before the first waypoint
  EXPECT_NEAR((obstacle_position(o, 2.0) - Vec3(1, 0, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((obstacle_position(o, 3.5) - Vec3(2, 0.5, 0)).norm(), 0.0, 1e-15);
  EXPECT_EQ(obstacle_position(o, 9.0), Vec3(2, 1, 0));  // after the last
}

TEST(Scenario, SceneAndClearance) {
  Scenario s;
  ObstacleSpec ball;
  ball.shape = ObstacleShape::kSphere;
  ball.radius_m = 0.1;
  ball.path = {{0.0, Vec3(1, 0, 0)}};
  ObstacleSpec stick;
  stick.shape = ObstacleShape::kCapsule;
  stick.radius_m = 0.05;
  stick.axis_m = Vec3(0, 0, 0.4);
  stick.path = {{0.0, Vec3(0, 2, 0)}};
  ObstacleSpec box;
  box.shape = ObstacleShape::kBox;
  box.half_extents_m = Vec3(0.1, 0.1, 0.1);
  box.path = {{0.0, Vec3(0, -3, 0)}};
  s.obstacles = {ball, stick, box};
  Scene scene;
  ASSERT_TRUE(add_obstacles(s, 0.0, scene));
  EXPECT_EQ(scene.num_spheres, 1);
  EXPECT_EQ(scene.num_capsules, 1);
  EXPECT_EQ(scene.num_boxes, 1);
  EXPECT_NEAR((scene.capsules[0].a - Vec3(0, 2, -0.2)).norm(), 0.0, 1e-15);
  // A robot with one capsule from (0,0,0) to (0,0,1), radius 0.05: the ball is 1 - 0.1 - 0.05 away.
  RobotModel m;
  m.num_joints = 1;
  m.num_capsules = 1;
  m.capsules[0] = CapsuleSpec{0, Vec3::Zero(), Vec3(0, 0, 1), 0.05};
  LinkFrames f;
  f.num_joints = 1;
  EXPECT_NEAR(obstacle_clearance(s, 0.0, m, f), 0.85, 1e-9);
}

TEST(Scenario, ErrorsNameFileLineAndKey) {
  test::TempDir dir;
  const std::string f = (dir.path() / "s.yaml").string();
  EXPECT_EQ(error_of(write(dir,
                           "duration_s: 5\nobstacles:\n  - shape: cone\n    radius_m: 0.1\n    path: [{t: 0, "
                           "xyz: [0, 0, 0]}]\n")),
            f + ":3:12: obstacles[0].shape: must be one of: sphere, box, capsule (got cone)");
  EXPECT_EQ(
      error_of(write(dir,
                     "duration_s: 5\nobstacles:\n  - shape: sphere\n    radius_m: 0.1\n    path:\n      - "
                     "{t: 1, xyz: [0, 0, 0]}\n      - {t: 1, xyz: [1, 0, 0]}\n")),
      f + ":7:13: obstacles[0].path[1].t: times must increase (got 1)");
  EXPECT_EQ(error_of(write(dir, "duration_s: -1\nobstacles: []\n")),
            f + ":1:13: duration_s: must be > 0.0 and <= 3600.0 (got -1)");
  EXPECT_EQ(error_of(write(dir, "duration_s: 5\nobstacles: []\nspeed: 3\n")),
            f + ":3:1: speed: unknown key (allowed: robot, sensor_pose, initial_joints, task_constraint, "
                "task, duration_s, overrides, obstacles, description)");
  EXPECT_EQ(error_of(write(dir, "duration_s: 5\nobstacles: []\ntask:\n  - {t: 0, joints: [0.1]}\n")),
            f + ":4:9: task[0].t: must be > 0.0 (got 0)");
  EXPECT_EQ(error_of(write(dir,
                           "duration_s: 5\nobstacles: []\ntask:\n  - {t: 2, joints: [0.1]}\n  - {t: 1, "
                           "joints: [0.2]}\n")),
            f + ":5:9: task[1].t: times must increase (got 1)");
  EXPECT_EQ(error_of(write(dir, "duration_s: 5\nobstacles: []\ntask:\n  - {t: 1, q: [0.1]}\n")),
            f + ":4:12: task[0].q: unknown key (allowed: t, joints)");
  EXPECT_EQ(
      error_of(write(dir, "duration_s: 5\nobstacles:\n  - shape: box\n    path: [{t: 0, xyz: [0, 0, 0]}]\n")),
      f + ":3:5: obstacles[0].half_extents_m: required key is missing");
  EXPECT_EQ(error_of(write(dir, "duration_s: 5\ntask_constraint: maybe\nobstacles: []\n")),
            f + ":2:18: task_constraint: must be true or false (got maybe)");
  EXPECT_EQ(error_of(write(dir, "obstacles: []\n")), f + ":1:1: duration_s: required key is missing");
}

// task_nominal(): the cosine blend by hand. Segment 1 from q0 = (0, 1) at t = 0 to (2, 1) at
// t = 2, segment 2 to (2, -1) at t = 4: at t = 0.5, tau = 1/4 and s = (1 - cos(pi/4))/2 =
// 0.146447; at t = 1 (the middle) s = 1/2; at t = 3, segment 2's middle, (2, 0).
TEST(Scenario, TaskNominalBlendsBetweenWaypoints) {
  test::TempDir dir;
  const auto s = load_scenario(write(
      dir, "duration_s: 5\nobstacles: []\ntask:\n  - {t: 2, joints: [2, 1]}\n  - {t: 4, joints: [2, -1]}\n"));
  ASSERT_EQ(s.task.size(), 2U);
  JointVec q0(2);
  q0 << 0.0, 1.0;
  JointVec q;
  const auto at = [&](double t) {
    task_nominal(s, q0, t, q);
    return q;
  };
  EXPECT_DOUBLE_EQ(at(-1.0)[0], 0.0);
  EXPECT_DOUBLE_EQ(at(0.0)[0], 0.0);
  EXPECT_NEAR(at(0.5)[0], 2.0 * 0.1464466094067262, 1e-12);
  EXPECT_NEAR(at(1.0)[0], 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(at(1.0)[1], 1.0);
  EXPECT_DOUBLE_EQ(at(2.0)[0], 2.0);
  EXPECT_DOUBLE_EQ(at(2.0)[1], 1.0);
  EXPECT_NEAR(at(3.0)[1], 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(at(3.0)[0], 2.0);
  EXPECT_DOUBLE_EQ(at(4.0)[1], -1.0);
  EXPECT_DOUBLE_EQ(at(100.0)[1], -1.0);
  // The nominal velocity is zero at the waypoints and at most pi/2 times the segment's mean.
  const double h = 1e-6;
  EXPECT_NEAR((at(2.0 + h)[1] - at(2.0)[1]) / h, 0.0, 1e-5);
  EXPECT_NEAR((at(1.0 + h)[0] - at(1.0 - h)[0]) / (2 * h), 3.14159265358979 / 2.0, 1e-6);
  // Without a task: the start pose at every time.
  const auto plain = load_scenario(write(dir, "duration_s: 5\nobstacles: []\n"));
  task_nominal(plain, q0, 1.0, q);
  EXPECT_EQ(q, q0);
}

TEST(Scenario, OverridesKeepTheirYamlText) {
  test::TempDir dir;
  const auto s = load_scenario(write(
      dir,
      "duration_s: 5\nobstacles: []\noverrides:\n  perception.kshp: 1.5\n  sensor.pose.xyz: [1, 0, 0.5]\n"));
  ASSERT_EQ(s.overrides.size(), 2U);
  EXPECT_EQ(s.overrides[0].key, "perception.kshp");
  EXPECT_EQ(s.overrides[0].value, "1.5");
  EXPECT_EQ(s.overrides[1].value, "[1, 0, 0.5]");
}

}  // namespace
}  // namespace proxguard
