// Closed loop on the paper demo (Section 4.2): with avoidance no collision, the glass stays
// upright (<= 1 deg) and the arm returns (<= 1 deg); without avoidance the obstacle hits the arm;
// the preparatory term aligns V_soft with the obstacle better than the repulsive term alone.
#include "proxguard/sim/simulation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

SimulationResult run(Baseline b) {
  return simulate_files(test::source_dir() / "config/proxguard.yaml",
                        test::source_dir() / "config/scenarios/paper-demo.yaml", b, 1, {}, nullptr, true);
}

// The speed-and-separation baselines on config/scenarios/ssm-approach.yaml (a hand at 1.6 m/s
// stops beside the forearm for 2 s): full never runs the supervisor. With ssm.retreat off (eq.
// (1) for every motion) full+ssm slows the escape, then stops the arm, and both it and ssm (no
// avoidance) are stopped while the hand is there and back home at the end; ssm never moves the
// arm (no cap-mode escape, nothing to slow). With ssm.retreat (the default) the escape, which
// moves the forearm away, is never slowed or stopped: full+ssm keeps full's clearance, larger
// than the stopped arm's, and only the return towards the hand is slowed.
TEST(Simulation, SsmBaselinesSlowThenStopForAFastHandAndResume) {
  const auto sim = [](Baseline b, std::vector<SimulationFrame>* trace, bool retreat = false) {
    return simulate_files(test::source_dir() / "config/proxguard.yaml",
                          test::source_dir() / "config/scenarios/ssm-approach.yaml", b, 1,
                          {Override("ssm.retreat", retreat ? "true" : "false")}, trace, true);
  };
  const auto full = sim(Baseline::kFull, nullptr);
  EXPECT_EQ(full.ssm_stop_frames, 0);
  EXPECT_EQ(full.ssm_scaled_frames, 0);
  std::vector<SimulationFrame> trace;
  const auto both = sim(Baseline::kFullSsm, &trace);
  EXPECT_GT(both.ssm_scaled_frames, 0);
  EXPECT_GT(both.ssm_stop_frames, 10);  // the hand stays 2 s (60 frames); the stop lasts part of it
  int first_scaled = -1, first_stop = -1;
  for (std::size_t i = 0; i < trace.size(); ++i) {
    if (first_scaled < 0 && trace[i].ssm_scale > 0.0 && trace[i].ssm_scale < 1.0)
      first_scaled = static_cast<int>(i);
    if (first_stop < 0 && trace[i].mode == ControllerMode::kHold) first_stop = static_cast<int>(i);
  }
  ASSERT_GE(first_scaled, 0);
  ASSERT_GE(first_stop, 0);
  EXPECT_LT(first_scaled, first_stop) << "slowed before stopped";
  EXPECT_NE(trace.back().mode, ControllerMode::kHold);
  EXPECT_LT(both.return_error_deg, 1.0);
  const auto alone = sim(Baseline::kSsm, nullptr);
  EXPECT_GT(alone.ssm_stop_frames, 10);
  EXPECT_EQ(alone.ssm_scaled_frames, 0);
  EXPECT_LT(alone.return_error_deg, 0.01);

  const auto retreating = sim(Baseline::kFullSsm, nullptr, true);
  EXPECT_EQ(retreating.collisions, 0);
  EXPECT_EQ(retreating.ssm_stop_frames, 0);
  EXPECT_GT(retreating.ssm_scaled_frames, 0);
  EXPECT_EQ(retreating.min_clearance_m, full.min_clearance_m);
  EXPECT_GT(retreating.min_clearance_m, both.min_clearance_m + 0.01);
  EXPECT_LT(retreating.max_tilt_deg, 1.0);
  EXPECT_LT(retreating.return_error_deg, 1.0);
  // ssm alone never moves the arm, so it never retreats: stopped as without ssm.retreat.
  const auto alone_retreat = sim(Baseline::kSsm, nullptr, true);
  EXPECT_EQ(alone_retreat.ssm_stop_frames, alone.ssm_stop_frames);
  EXPECT_EQ(alone_retreat.ssm_retreat_frames, 0);
}

TEST(Simulation, PaperDemoFullAvoidsKeepsTheGlassUprightAndReturns) {
  std::vector<SimulationFrame> trace;
  const auto r = simulate_files(test::source_dir() / "config/proxguard.yaml",
                                test::source_dir() / "config/scenarios/paper-demo.yaml", Baseline::kFull, 1,
                                {}, &trace, true);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_GT(r.min_clearance_m, 0.05);
  EXPECT_LE(r.max_tilt_deg, 1.0);
  EXPECT_LE(r.return_error_deg, 1.0);
  EXPECT_GT(r.cap_frames, 30);
  EXPECT_EQ(r.frames, 300);
  ASSERT_EQ(trace.size(), 300U);
  // It did enter cap mode while the ball approached and left it at the end.
  EXPECT_EQ(trace.back().mode, ControllerMode::kNormal);
  // first_cap_s is the time of the first cap frame of the trace; no collision: +infinity.
  double first_cap = -1.0;
  for (const auto& fr : trace) {
    if (fr.mode == ControllerMode::kCap) {
      first_cap = fr.t_s;
      break;
    }
  }
  EXPECT_EQ(r.first_cap_s, first_cap);
  EXPECT_TRUE(std::isinf(r.first_collision_s));
  // returned_s: the first frame from which every joint stays within 1 deg of the initial pose.
  ASSERT_TRUE(std::isfinite(r.returned_s));
  EXPECT_GT(r.returned_s, r.first_cap_s);
  for (const auto& fr : trace) {
    const double e = (fr.q - trace.front().q).cwiseAbs().maxCoeff() * 180.0 / std::numbers::pi;
    if (fr.t_s >= r.returned_s) {
      EXPECT_LE(e, 1.0) << fr.t_s;
    } else if (fr.t_s >= r.returned_s - 1e-9 - 1.0 / 30.0) {
      EXPECT_GT(e, 1.0) << "the frame before returned_s is still away, t = " << fr.t_s;
    }
  }
}

TEST(Simulation, PaperDemoWithoutAvoidanceCollides) {
  const auto r = run(Baseline::kNone);
  EXPECT_GT(r.collisions, 10);
  EXPECT_LT(r.min_clearance_m, 0.0);
  // The ball is seen (cap mode, gains 0) before it reaches the still arm.
  EXPECT_LT(r.first_cap_s, r.first_collision_s);
  EXPECT_TRUE(std::isfinite(r.first_collision_s));
  EXPECT_EQ(r.returned_s, 0.0);  // no avoidance: the arm never left its pose
}

TEST(Simulation, PreparatoryTermAlignsBetterThanRepulsionAlone) {
  const auto full = run(Baseline::kFull);
  const auto repulsive = run(Baseline::kRepulsive);
  EXPECT_EQ(repulsive.collisions, 0);
  EXPECT_LT(full.vsj_alignment_deg_p50, 0.5 * repulsive.vsj_alignment_deg_p50)
      << "full " << full.vsj_alignment_deg_p50 << " repulsive " << repulsive.vsj_alignment_deg_p50;
}

// A hand that comes at the still forearm from behind a panel the sensor cannot see through
// (config/scenarios/occluded-approach.yaml): ignoring occlusion the arm never reacts and is hit;
// with conservative occlusion the space behind the panel may be occupied, pushes, and the arm
// escapes before the hand arrives (docs/perception.md, "Occlusion").
TEST(Simulation, HiddenHandIsEscapedOnlyWithConservativeOcclusion) {
  const auto sim = [](const char* occlusion) {
    return simulate_files(test::source_dir() / "config/proxguard.yaml",
                          test::source_dir() / "config/scenarios/occluded-approach.yaml", Baseline::kFull, 1,
                          {Override("perception.occlusion", occlusion)}, nullptr, true);
  };
  const auto ignore = sim("ignore");
  EXPECT_EQ(ignore.cap_frames, 0) << "the hidden hand was seen";
  EXPECT_GT(ignore.collisions, 10);
  const auto conservative = sim("conservative");
  EXPECT_GT(conservative.cap_frames, 30);
  EXPECT_EQ(conservative.collisions, 0);
  EXPECT_GT(conservative.min_clearance_m, 0.05);
  EXPECT_LE(conservative.max_tilt_deg, 1.0);
}

// A ball that comes at the upper arm along the front sensor's line of sight through the
// forearm (config/scenarios/forearm-shadow.yaml): the arm hides it from that sensor all the way.
// One sensor never sees it, with either occlusion rule (space the arm hides adds nothing), and
// the arm is hit; with the side sensor of config/proxguard-two-sensors.yaml the fused summary
// has its points and the arm escapes, keeps the glass upright and returns.
TEST(Simulation, BallInTheForearmsShadowIsEscapedOnlyWithASecondSensor) {
  const auto scenario = test::source_dir() / "config/scenarios/forearm-shadow.yaml";
  const auto sim = [&](const char* config, const char* occlusion, std::vector<SimulationFrame>* trace) {
    return simulate_files(test::source_dir() / "config" / config, scenario, Baseline::kFull, 1,
                          {Override("perception.occlusion", occlusion)}, trace, true);
  };
  std::vector<SimulationFrame> trace;
  const auto one = sim("proxguard.yaml", "ignore", &trace);
  EXPECT_EQ(one.cap_frames, 0) << "the front sensor saw the ball";
  EXPECT_GT(one.collisions, 10);
  for (const auto& f : trace) ASSERT_EQ(f.obstacle_points, 0) << "t = " << f.t_s;
  const auto conservative = sim("proxguard.yaml", "conservative", nullptr);
  EXPECT_EQ(conservative.cap_frames, 0);
  EXPECT_GT(conservative.collisions, 10);
  trace.clear();
  const auto two = sim("proxguard-two-sensors.yaml", "ignore", &trace);
  EXPECT_GT(two.cap_frames, 30);
  EXPECT_EQ(two.collisions, 0);
  EXPECT_GT(two.min_clearance_m, 0.05);
  EXPECT_LE(two.max_tilt_deg, 1.0);
  EXPECT_LE(two.return_error_deg, 1.0);
  int seen = 0;
  for (const auto& f : trace) seen = std::max(seen, f.obstacle_points);
  EXPECT_GT(seen, 50);
}

/// Constructing the simulation of `s` throws ConfigError whose message contains `what`.
void expect_config_error(const Config& c, const RobotModel& m, const Scenario& s, const std::string& what) {
  try {
    Simulation(c, m, s, Baseline::kFull, 1);
    ADD_FAILURE() << "no error; expected " << what;
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(Simulation, InitialJointsMustMatchTheRobot) {
  const Config c = load_config(test::source_dir() / "config/proxguard.yaml");
  const RobotModel m = load_robot(c);
  Scenario s = load_scenario(test::source_dir() / "config/scenarios/paper-demo.yaml");
  s.initial_joints = {0.0, 0.1};
  expect_config_error(c, m, s, "initial_joints: has 2 entries, robot ss-arm-1 has 7 joints");
  // A value that is no number is outside every limit (a scenario built in code can carry one).
  s.initial_joints.assign(static_cast<std::size_t>(m.num_joints), 0.0);
  s.initial_joints[2] = std::numeric_limits<double>::quiet_NaN();
  expect_config_error(c, m, s, "initial_joints[2]: must be within the joint limits");
}

TEST(Simulation, TaskWaypointsMustMatchTheRobotAndItsLimits) {
  const Config c = load_config(test::source_dir() / "config/proxguard.yaml");
  const RobotModel m = load_robot(c);
  Scenario s = load_scenario(test::source_dir() / "config/scenarios/task-sweep.yaml");
  ASSERT_EQ(s.task.size(), 2U);
  s.task[1].joints.pop_back();
  expect_config_error(c, m, s, "task[1].joints: has 6 entries, robot ss-arm-1 has 7 joints");
  s = load_scenario(test::source_dir() / "config/scenarios/task-sweep.yaml");
  s.task[0].joints[0] = 4.0;  // joint 1's limit is 2.9671 rad
  expect_config_error(c, m, s, "task[0].joints[0]: must be within the joint limits");
}

// config/scenarios/task-sweep.yaml: the nominal pose sweeps joint 1 to 1.6 rad and back. With
// the hand moved 3 m away every baseline follows the task (joint 1 passes 1.5 rad) and ends at
// its last pose. With the hand in the way, the first sight of it puts the controller in cap
// mode, which leaves the task: `none` stops short of the hand and stays there (not returned);
// `ssm` brakes earlier than `none` (the supervisor slows the task motion towards the hand), so
// it stops farther away; `full` escapes and, once the sweep has turned back, returns.
TEST(Simulation, TaskMovesTheNominalPoseAndCapModeLeavesIt) {
  test::TempDir dir;
  std::ifstream in(test::source_dir() / "config/scenarios/task-sweep.yaml");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  const std::string hand = "[0.04, 0.58, 0.59]";
  ASSERT_NE(text.find(hand), std::string::npos);
  const auto robot = (test::source_dir() / "config/robots/ss-arm-1.yaml").string();
  std::string far = text;
  far.replace(far.find(hand), hand.size(), "[3.0, 3.0, 0.59]");
  far.replace(far.find("../robots/ss-arm-1.yaml"), std::string("../robots/ss-arm-1.yaml").size(), robot);
  const auto far_file = dir.path() / "far.yaml";
  std::ofstream(far_file) << far;
  const auto cfg = test::source_dir() / "config/proxguard.yaml";
  for (const Baseline b : {Baseline::kNone, Baseline::kFull, Baseline::kSsm}) {
    std::vector<SimulationFrame> trace;
    const auto r = simulate_files(cfg, far_file, b, 1, {}, &trace, true);
    double reached = 0.0;
    for (const auto& f : trace) reached = std::max(reached, f.q[0]);
    EXPECT_GT(reached, 1.5) << static_cast<int>(b);
    EXPECT_EQ(r.cap_frames, 0) << static_cast<int>(b);
    EXPECT_LT(r.return_error_deg, 0.1) << static_cast<int>(b);
    EXPECT_TRUE(std::isfinite(r.returned_s)) << static_cast<int>(b);
  }
  const auto task = test::source_dir() / "config/scenarios/task-sweep.yaml";
  const auto none = simulate_files(cfg, task, Baseline::kNone, 1, {}, nullptr, true);
  EXPECT_EQ(none.collisions, 0);
  EXPECT_GT(none.cap_frames, 0);
  EXPECT_GT(none.return_error_deg, 10.0);  // stopped short of the sweep's return
  EXPECT_TRUE(std::isinf(none.returned_s));
  const auto ssm = simulate_files(cfg, task, Baseline::kSsm, 1, {}, nullptr, true);
  EXPECT_GT(ssm.ssm_scaled_frames + ssm.ssm_stop_frames, 0);
  EXPECT_GT(ssm.min_clearance_m, none.min_clearance_m);
  const auto full = simulate_files(cfg, task, Baseline::kFull, 1, {}, nullptr, true);
  EXPECT_EQ(full.collisions, 0);
  EXPECT_LT(full.return_error_deg, 1.0);
}

// The iiwa 14 read from its URDF (real data) with config/proxguard-iiwa.yaml runs its own scene:
// the ball that hits the still forearm is avoided, the glass stays upright, the arm returns, and
// the preparatory term turns the VSJ towards the ball better than the repulsion alone.
TEST(Simulation, IiwaFromItsUrdfAvoidsKeepsTheGlassUprightAndReturns) {
  PROXGUARD_REQUIRE_DATA(urdf, "robots/kuka-iiwa/model.urdf");
  const std::vector<Override> urdf_path{parse_override("robot.description=" + urdf.string())};
  auto iiwa = [&](Baseline b) {
    return simulate_files(test::source_dir() / "config/proxguard-iiwa.yaml",
                          test::source_dir() / "config/scenarios/iiwa-approach.yaml", b, 1, urdf_path,
                          nullptr, true);
  };
  const auto none = iiwa(Baseline::kNone);
  EXPECT_GT(none.collisions, 10);
  EXPECT_LT(none.min_clearance_m, 0.0);
  EXPECT_LT(none.first_cap_s, none.first_collision_s);
  const auto full = iiwa(Baseline::kFull);
  EXPECT_EQ(full.collisions, 0);
  EXPECT_GT(full.min_clearance_m, 0.05);
  EXPECT_LE(full.max_tilt_deg, 1.0);
  EXPECT_LE(full.return_error_deg, 1.0);
  EXPECT_GT(full.cap_frames, 30);
  const auto repulsive = iiwa(Baseline::kRepulsive);
  EXPECT_EQ(repulsive.collisions, 0);
  EXPECT_LT(full.vsj_alignment_deg_p50, 0.75 * repulsive.vsj_alignment_deg_p50)
      << "full " << full.vsj_alignment_deg_p50 << " repulsive " << repulsive.vsj_alignment_deg_p50;
}

}  // namespace
}  // namespace proxguard
