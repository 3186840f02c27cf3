// Monte Carlo trial generator (monte_carlo.hpp): deterministic per (seed, trial), different for
// different seeds, parameters inside the documented ranges, the path passes through a point of
// the true link geometry (so without avoidance the obstacle penetrates the arm), the start is
// clear of the arm, and a real closed-loop run without avoidance collides.
#include "proxguard/sim/monte_carlo.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <set>
#include <tuple>

#include "proxguard/config/config.hpp"
#include "proxguard/sim/render.hpp"
#include "proxguard/sim/simulation.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

struct Fixture {
  Scenario base = load_scenario(test::source_dir() / "config/scenarios/paper-demo.yaml");
  RobotModel robot = load_robot(base.robot);
  JointVec q0() const {
    JointVec q = robot.home;
    for (std::size_t i = 0; i < base.initial_joints.size(); ++i)
      q[static_cast<Eigen::Index>(i)] = base.initial_joints[i];
    return q;
  }
};

TEST(MonteCarlo, SameSeedAndTrialGiveTheSameTrial) {
  Fixture f;
  for (int i = 0; i < 5; ++i) {
    const auto a = make_monte_carlo_trial(f.base, f.robot, 42, i);
    const auto b = make_monte_carlo_trial(f.base, f.robot, 42, i);
    EXPECT_EQ(a.seed, monte_carlo_stream(42, i, 0));
    EXPECT_EQ(a.shape, b.shape);
    EXPECT_EQ(a.size_m, b.size_m);
    EXPECT_EQ(a.start_m, b.start_m);
    EXPECT_EQ(a.target_m, b.target_m);
    EXPECT_EQ(a.speed_m_per_s, b.speed_m_per_s);
    EXPECT_EQ(a.scenario.duration_s, b.scenario.duration_s);
  }
}

TEST(MonteCarlo, DifferentSeedsDiffer) {
  Fixture f;
  const auto a = make_monte_carlo_trial(f.base, f.robot, 1, 0);
  const auto b = make_monte_carlo_trial(f.base, f.robot, 1000, 0);
  EXPECT_NE(a.start_m, b.start_m);
  EXPECT_NE(a.speed_m_per_s, b.speed_m_per_s);
}

// The stream hash against values computed independently (Python, 64-bit wrap-around):
// m(z) = SplitMix64's output function, h = m(m(m(S + G) ^ (i + 2G)) ^ (a + 3G)).
TEST(MonteCarlo, StreamMatchesAnIndependentComputation) {
  EXPECT_EQ(monte_carlo_stream(1, 0, 0), 0xda0909b7e1251b72ULL);
  EXPECT_EQ(monte_carlo_stream(1, 7, 2), 0x8f3e4b810b6184b3ULL);
  EXPECT_EQ(monte_carlo_stream(2, 0, 0), 0xd0697b9c73677c9dULL);
}

// Seeds S and S + 1 used to share 199 of 200 trials (stream S + i). Now no two of (seed 1-5,
// trial 0-199, redraw 0-3) share a stream, and seeds 2 and 3 share no trial's draws.
TEST(MonteCarlo, TwoSeedsShareNoTrial) {
  std::set<std::uint64_t> streams;
  for (std::uint64_t seed = 1; seed <= 5; ++seed)
    for (int i = 0; i < 200; ++i)
      for (int a = 0; a < 4; ++a) streams.insert(monte_carlo_stream(seed, i, a));
  EXPECT_EQ(streams.size(), 5U * 200U * 4U);
  Fixture f;
  std::set<std::tuple<int, double, double>> draws2;
  for (int i = 0; i < 200; ++i) {
    const auto t = make_monte_carlo_trial(f.base, f.robot, 2, i, kMonteCarloRangesWide);
    draws2.insert({static_cast<int>(t.shape), t.size_m, t.speed_m_per_s});
  }
  int shared = 0;
  for (int i = 0; i < 200; ++i) {
    const auto t = make_monte_carlo_trial(f.base, f.robot, 3, i, kMonteCarloRangesWide);
    shared += draws2.count({static_cast<int>(t.shape), t.size_m, t.speed_m_per_s}) > 0 ? 1 : 0;
  }
  EXPECT_EQ(shared, 0);
}

TEST(MonteCarlo, ParametersStayInTheDocumentedRangesAndCoverEveryShape) {
  Fixture f;
  const auto& r = kMonteCarloRanges;
  int shapes[3] = {0, 0, 0};
  for (int i = 0; i < 300; ++i) {
    const auto t = make_monte_carlo_trial(f.base, f.robot, 7, i);
    ++shapes[static_cast<int>(t.shape)];
    ASSERT_EQ(t.scenario.obstacles.size(), 1U);
    const auto& ob = t.scenario.obstacles[0];
    switch (t.shape) {
      case ObstacleShape::kSphere:
        EXPECT_GE(ob.radius_m, r.sphere_radius_min_m);
        EXPECT_LE(ob.radius_m, r.sphere_radius_max_m);
        break;
      case ObstacleShape::kBox:
        EXPECT_GE(ob.half_extents_m.minCoeff(), r.box_half_min_m);
        EXPECT_LE(ob.half_extents_m.maxCoeff(), r.box_half_max_m);
        break;
      case ObstacleShape::kCapsule:
        EXPECT_GE(ob.radius_m, r.capsule_radius_min_m);
        EXPECT_LE(ob.radius_m, r.capsule_radius_max_m);
        EXPECT_GE(ob.axis_m.norm(), r.capsule_length_min_m - 1e-12);
        EXPECT_LE(ob.axis_m.norm(), r.capsule_length_max_m + 1e-12);
        break;
    }
    EXPECT_GE(t.speed_m_per_s, r.speed_min_m_per_s);
    EXPECT_LE(t.speed_m_per_s, r.speed_max_m_per_s);
    EXPECT_GE(t.dwell_s, r.dwell_min_s);
    EXPECT_LE(t.dwell_s, r.dwell_max_s);
    EXPECT_GE(t.noise_m, r.noise_min_m);
    EXPECT_LE(t.noise_m, r.noise_max_m);
    EXPECT_NEAR((t.start_m - t.target_m).norm(), t.start_distance_m, 1e-9);
    EXPECT_GE(t.start_m.z(), r.min_start_height_m - 1e-9) << "trial " << i;
    EXPECT_GE(std::abs(t.approach_elevation_deg), 0.0);
    EXPECT_LE(std::abs(t.approach_elevation_deg), r.elevation_max_deg);
    // Path: start, wait, target, dwell, back to the start; the run lasts return_time_s longer.
    ASSERT_EQ(ob.path.size(), 5U);
    EXPECT_EQ(ob.path[2].xyz_m, t.target_m);
    EXPECT_EQ(ob.path[4].xyz_m, t.start_m);
    EXPECT_NEAR(ob.path[2].t_s - ob.path[1].t_s, t.start_distance_m / t.speed_m_per_s, 1e-9);
    EXPECT_NEAR(t.scenario.duration_s, ob.path[4].t_s + r.return_time_s, 1e-9);
  }
  for (int s = 0; s < 3; ++s) EXPECT_GT(shapes[s], 60) << "shape " << s;
}

TEST(MonteCarlo, PathsHitTheStillArmAndStartClearOfIt) {
  Fixture f;
  LinkFrames frames;
  forward_kinematics(f.robot, f.q0(), frames);
  for (int i = 0; i < 100; ++i) {
    const auto t = make_monte_carlo_trial(f.base, f.robot, 11, i);
    const auto& ob = t.scenario.obstacles[0];
    // At the target (dwell) the obstacle penetrates the arm held at its initial pose.
    EXPECT_LT(obstacle_clearance(t.scenario, ob.path[2].t_s, f.robot, frames), 0.0) << "trial " << i;
    // At the start it is clear of the arm by more than the largest cylinder radius.
    EXPECT_GT(obstacle_clearance(t.scenario, 0.0, f.robot, frames), 0.15) << "trial " << i;
  }
}

// A base scenario with a task (config/scenarios/task-sweep.yaml): the same draws as without
// it, the target carried to the same point of the capsule at the task's nominal pose at the
// arrival time, so the obstacle meets the arm there (and the approach moves with it).
TEST(MonteCarlo, WithATaskTheTargetIsWhereTheTaskCarriesTheArm) {
  Fixture f;
  const Scenario task = load_scenario(test::source_dir() / "config/scenarios/task-sweep.yaml");
  ASSERT_FALSE(task.task.empty());
  Scenario still = task;
  still.task.clear();
  int moved = 0;
  for (int i = 0; i < 50; ++i) {
    const auto a = make_monte_carlo_trial(still, f.robot, 5, i);
    const auto b = make_monte_carlo_trial(task, f.robot, 5, i);
    EXPECT_EQ(a.target_capsule, b.target_capsule);
    EXPECT_EQ(a.speed_m_per_s, b.speed_m_per_s);
    EXPECT_EQ(a.arrive_s, b.arrive_s);
    EXPECT_LT(((b.start_m - b.target_m) - (a.start_m - a.target_m)).norm(), 1e-12) << "trial " << i;
    JointVec q;
    task_nominal(task, f.q0(), b.arrive_s, q);
    LinkFrames at_arrival;
    forward_kinematics(f.robot, q, at_arrival);
    const auto& ob = b.scenario.obstacles[0];
    EXPECT_LT(obstacle_clearance(b.scenario, ob.path[2].t_s, f.robot, at_arrival), 0.0) << "trial " << i;
    const Capsule cap = capsule_in_base(f.robot, at_arrival, b.target_capsule);
    EXPECT_LT(point_segment_distance(b.target_m, cap.a, cap.b), 1e-9) << "trial " << i;
    if ((b.target_m - a.target_m).norm() > 0.05) ++moved;
  }
  EXPECT_GT(moved, 10);  // most arrivals fall inside the 8 s sweep
}

TEST(MonteCarlo, ClosedLoopWithoutAvoidanceCollides) {
  Fixture f;
  const Config config = load_config(test::source_dir() / "config/proxguard.yaml", f.base.overrides);
  // Trial 0 of seed 3, closed loop (render, classify, control with gains 0, PXI generator).
  const auto t = make_monte_carlo_trial(f.base, f.robot, 3, 0);
  Config c = config;
  c.sensor().sim_noise_m = t.noise_m;
  Simulation sim(c, f.robot, t.scenario, Baseline::kNone, t.seed, true);
  const auto r = sim.run();
  EXPECT_GT(r.collisions, 0);
  EXPECT_LT(r.min_clearance_m, 0.0);
}

TEST(MonteCarlo, WideRangesAreTheSameDrawsWithoutRejection) {
  Fixture f;
  EXPECT_TRUE(kMonteCarloRanges.reject_unavoidable);
  EXPECT_FALSE(kMonteCarloRangesWide.reject_unavoidable);
  for (int i = 0; i < 20; ++i) {
    const auto a = make_monte_carlo_trial(f.base, f.robot, 1, i, kMonteCarloRanges);
    const auto b = make_monte_carlo_trial(f.base, f.robot, 1, i, kMonteCarloRangesWide);
    EXPECT_EQ(a.target_m, b.target_m);
    EXPECT_EQ(a.speed_m_per_s, b.speed_m_per_s);
    EXPECT_EQ(a.approach_azimuth_deg, b.approach_azimuth_deg);
    EXPECT_GE(a.start_distance_m, b.start_distance_m);  // only moved out of the sensing volumes
    const auto c = make_monte_carlo_trial(f.base, f.robot, 1, i, kMonteCarloRanges, 1);  // a redraw
    EXPECT_EQ(c.redraw, 1);
    EXPECT_NE(c.start_m, a.start_m);
  }
}

// The shoulder housing of SS-Arm I is a sphere at the intersection of the axes of joints 1-3:
// no joint moves it, so no trial aimed at it is escapable, however long the warning.
TEST(MonteCarlo, ShoulderHousingIsNeverEscapable) {
  Fixture f;
  int seen = 0;
  for (int i = 0; i < 200; ++i) {
    const auto t = make_monte_carlo_trial(f.base, f.robot, 5, i, kMonteCarloRangesWide);
    if (t.target_link != 2) continue;
    ++seen;
    const Avoidability a = assess_avoidability(t, f.robot, 0.0, 1e9);
    EXPECT_TRUE(a.observable);
    EXPECT_NEAR(a.escape_speed_m_s, 0.0, 1e-12);
    EXPECT_FALSE(a.escapable);
  }
  EXPECT_GT(seen, 5);
}

// Fixed geometry: SS-Arm I's base column (segment z in [0, 0.30] m on the axis of joint 1,
// radius 0.07 m) and shoulder housing (sphere of radius 0.08 m at (0, 0, 0.30), on the axes of
// joints 1-3) are the capsules no joint moves. A sphere (radius 0.05 m) moving along x at the
// shoulder's height towards the shoulder: its clearance to the fixed geometry at the arrival
// is |c - shoulder| - 0.08 - 0.05 (the base column is 0.01 m farther), and it is avoidable only
// when that is >= 0. A sphere on the upper arm (link 3, moved by joints 1-2) 0.25 m from the
// shoulder penetrates the arm but is 0.25 - 0.13 = 0.12 m clear of the fixed geometry.
TEST(MonteCarlo, ObstacleReachingGeometryNoJointMovesIsNotAvoidable) {
  Fixture f;
  MonteCarloTrial t = make_monte_carlo_trial(f.base, f.robot, 1, 0);
  const Vec3 shoulder(0.0, 0.0, 0.30);
  auto aim = [&](const Vec3& end) {
    ObstacleSpec o;
    o.shape = ObstacleShape::kSphere;
    o.radius_m = 0.05;
    o.path = {Waypoint{0.0, end + Vec3(0.8, 0.0, 0.0)}, Waypoint{2.0, end}, Waypoint{3.0, end}};
    t.scenario.obstacles = {o};
    t.arrive_s = 2.0;
    return assess_avoidability(t, f.robot, 0.0, 1e9);
  };
  const Avoidability far = aim(shoulder + Vec3(0.20, 0.0, 0.0));
  EXPECT_NEAR(far.fixed_clearance_m, 0.07, 1e-9);
  EXPECT_TRUE(far.clear_of_fixed);
  const Avoidability touching = aim(shoulder + Vec3(0.10, 0.0, 0.0));
  EXPECT_NEAR(touching.fixed_clearance_m, -0.03, 1e-9);
  EXPECT_FALSE(touching.clear_of_fixed);
  EXPECT_TRUE(touching.observable);
  EXPECT_FALSE(touching.avoidable());
  // On the upper arm (home: q1 = 0, q2 = 0.4, the arm along (sin 0.4, 0, cos 0.4)).
  const Vec3 upper_arm = shoulder + 0.25 * Vec3(std::sin(0.4), 0.0, std::cos(0.4));
  const Avoidability arm = aim(upper_arm);
  EXPECT_NEAR(arm.fixed_clearance_m, 0.12, 1e-9);
  EXPECT_TRUE(arm.clear_of_fixed);
  LinkFrames frames;
  forward_kinematics(f.robot, f.q0(), frames);
  Scene scene;
  add_obstacles(t.scenario, 2.0, scene);
  EXPECT_LT(distance_to_robot(f.robot, frames, scene), -0.05);  // it does hit the (movable) arm
}

TEST(MonteCarlo, ObservableOnlyWhenCapModeComesBeforeContact) {
  Fixture f;
  const auto t = make_monte_carlo_trial(f.base, f.robot, 1, 0);
  EXPECT_TRUE(assess_avoidability(t, f.robot, 1.0, 2.0).observable);
  EXPECT_FALSE(assess_avoidability(t, f.robot, 2.0, 2.0).observable);
  EXPECT_FALSE(assess_avoidability(t, f.robot, 3.0, 2.0).observable);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(assess_avoidability(t, f.robot, inf, 2.0).observable);
  EXPECT_TRUE(assess_avoidability(t, f.robot, 1.0, inf).observable);
  EXPECT_EQ(assess_avoidability(t, f.robot, inf, 2.0).reach_m, 0.0);
}

// v_esc against an independent estimate: the largest point speed over random unit directions d
// of sum_j v_max_j |J_j . d| (a lower bound, close for many directions) and over random joint
// velocities in the box (|J qd| is never above v_esc). The reach follows the bang-bang formula.
TEST(MonteCarlo, EscapeSpeedIsTheMaximumPointSpeedInTheVelocityBox) {
  Fixture f;
  LinkFrames frames;
  forward_kinematics(f.robot, f.q0(), frames);
  std::mt19937_64 rng(99);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int checked = 0;
  for (int i = 0; i < 40 && checked < 8; ++i) {
    const auto t = make_monte_carlo_trial(f.base, f.robot, 9, i, kMonteCarloRangesWide);
    if (t.target_link == 2) continue;
    ++checked;
    const double t_cap = t.arrive_s - 0.05;  // short warning: the acceleration phase
    const Avoidability a = assess_avoidability(t, f.robot, t_cap, 1e9);
    Jacobian3 j = Jacobian3::Zero(3, f.robot.num_joints);
    point_jacobian_translational(f.robot, frames, t.target_link, t.target_m, j);
    double best_dir = 0.0;
    for (int k = 0; k < 20000; ++k) {
      const Vec3 d = Vec3(g(rng), g(rng), g(rng)).normalized();
      double s = 0.0;
      for (int c = 0; c < f.robot.num_joints; ++c)
        s += f.robot.limits[static_cast<std::size_t>(c)].velocity_max_rad_s * std::abs(j.col(c).dot(d));
      best_dir = std::max(best_dir, s);
    }
    EXPECT_LE(best_dir, a.escape_speed_m_s * (1.0 + 1e-12));
    EXPECT_GE(best_dir, 0.98 * a.escape_speed_m_s);
    for (int k = 0; k < 2000; ++k) {
      JointVec qd(f.robot.num_joints);
      for (int c = 0; c < f.robot.num_joints; ++c)
        qd[c] = u(rng) * f.robot.limits[static_cast<std::size_t>(c)].velocity_max_rad_s;
      EXPECT_LE((j * qd).norm(), a.escape_speed_m_s * (1.0 + 1e-12));
    }
    ASSERT_GT(a.escape_accel_m_s2, 0.0);
    EXPECT_NEAR(a.warning_s, 0.05, 1e-9);
    if (0.05 <= a.escape_speed_m_s / a.escape_accel_m_s2) {
      EXPECT_NEAR(a.reach_m, 0.5 * a.escape_accel_m_s2 * 0.05 * 0.05, 1e-12);
    }
    EXPECT_EQ(a.escapable, a.reach_m >= a.required_m);
    const double r_link = f.robot.capsules[static_cast<std::size_t>(t.target_capsule)].radius_m;
    EXPECT_NEAR(a.required_m, r_link + t.inscribed_m, 1e-15);
  }
  EXPECT_EQ(checked, 8);
}

// With start_outside_sensing (default ranges) the obstacle at the start and back there after
// the retreat is outside every sensing volume of the arm at its initial pose: closed loop
// without avoidance, the first frame sees no obstacle and the run ends in normal mode.
TEST(MonteCarlo, StartIsOutsideTheSensingVolumesOfTheInitialPose) {
  Fixture f;
  const Config config = load_config(test::source_dir() / "config/proxguard.yaml", f.base.overrides);
  MonteCarloRanges ranges = kMonteCarloRanges;
  ranges.sensing_range_m = config.perception.sensing_range_m;
  ranges.kshp = config.perception.kshp;
  int extended = 0;
  for (int i = 0; i < 100 && extended < 3; ++i) {
    const auto t = make_monte_carlo_trial(f.base, f.robot, 21, i, ranges);
    const auto w = make_monte_carlo_trial(f.base, f.robot, 21, i, kMonteCarloRangesWide);
    EXPECT_GE(t.start_distance_m, w.start_distance_m);
    EXPECT_GE(t.start_m.z(), ranges.min_start_height_m);
    if (!(t.start_distance_m > w.start_distance_m)) continue;  // closed loop only for moved starts
    ++extended;
    Config c = config;
    c.sensor().sim_noise_m = t.noise_m;
    std::vector<SimulationFrame> trace;
    Simulation(c, f.robot, t.scenario, Baseline::kNone, t.seed, true).run(&trace);
    ASSERT_FALSE(trace.empty());
    EXPECT_EQ(trace.front().obstacle_points, 0) << "trial " << i;
    EXPECT_EQ(trace.back().mode, ControllerMode::kNormal) << "trial " << i;
  }
  EXPECT_EQ(extended, 3);
}

// The occluded set: the same target, speed and timing draws as the default ranges, but the
// start lies beyond the target on the sensor's line of sight through it (within the cone), and
// every first draw is kept.
TEST(MonteCarlo, OccludedRangesStartBehindTheTargetAsTheSensorSeesIt) {
  Fixture f;
  ASSERT_EQ(monte_carlo_ranges("occluded"), &kMonteCarloRangesOccluded);
  MonteCarloRanges r = kMonteCarloRangesOccluded;
  EXPECT_FALSE(r.reject_unavoidable);
  EXPECT_TRUE(r.start_outside_sensing);
  const Vec3 sensor(1.6, 0.0, 0.9);  // config/proxguard.yaml's sensor
  r.sensor_m = {sensor.x(), sensor.y(), sensor.z()};
  double largest_deg = 0.0;
  for (int i = 0; i < 40; ++i) {
    const auto t = make_monte_carlo_trial(f.base, f.robot, 3, i, r);
    const auto d = make_monte_carlo_trial(f.base, f.robot, 3, i, kMonteCarloRanges);
    EXPECT_EQ(t.target_m, d.target_m);
    EXPECT_EQ(t.speed_m_per_s, d.speed_m_per_s);
    const Vec3 los = (t.target_m - sensor).normalized();
    const Vec3 out = (t.start_m - t.target_m).normalized();
    // Within the cone about the line of sight, or, where a start below the minimum height was
    // mirrored (the vertical component flipped, as in every range set), about the mirrored line.
    const Vec3 mirrored(los.x(), los.y(), -los.z());
    const auto angle = [&](const Vec3& axis) {
      return std::acos(std::clamp(axis.dot(out), -1.0, 1.0)) * 180.0 / M_PI;
    };
    const double angle_deg = std::min(angle(los), angle(mirrored.normalized()));
    EXPECT_LE(angle_deg, r.behind_cone_deg + 1e-6) << "trial " << i;
    EXPECT_GE(t.start_m.z(), r.min_start_height_m) << "trial " << i;
    if (angle(los) <= r.behind_cone_deg + 1e-6) largest_deg = std::max(largest_deg, angle(los));
    // Beyond the target: farther from the sensor than the target.
    EXPECT_GT((t.start_m - sensor).norm(), (t.target_m - sensor).norm()) << "trial " << i;
  }
  EXPECT_GT(largest_deg, 0.5 * r.behind_cone_deg);  // the cone is used, not only its axis
}

TEST(MonteCarlo, ObstacleShapeNames) {
  EXPECT_STREQ(to_string(ObstacleShape::kSphere), "sphere");
  EXPECT_STREQ(to_string(ObstacleShape::kBox), "box");
  EXPECT_STREQ(to_string(ObstacleShape::kCapsule), "capsule");
}

}  // namespace
}  // namespace proxguard
