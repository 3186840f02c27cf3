// Scenes end to end: the paper's demonstration (Section 4.2, Figure 11; SS-Arm I,
// config/scenarios/paper-demo.yaml) and the iiwa 14 read from its URDF
// (config/proxguard-iiwa.yaml, config/scenarios/iiwa-approach.yaml). proxguardd with
// `sensor.source: sim` and proxguard-pxi-sim run as separate processes over loopback TCP. The
// daemon records every frame (`record start`): the CSV holds the measured joints per frame and
// the sim frame index (device_timestamp), so the test evaluates, with the library's own
// kinematics and the scenario's true obstacle geometry:
//  - the mode enters cap once the obstacle enters the sensing volume;
//  - no contact: obstacle_clearance() of the measured arm > 0 at every recorded frame;
//  - glass tilt (tool z axis against vertical, as in simulation.cpp) <= 1 deg throughout;
//  - within 3 s after the obstacle has left (its last waypoint) the arm is back
//    within 1 deg (every joint) of its pose before the obstacle came;
//  - no deadline miss;
//  - `proxguard classify` on two recorded frames agrees with the daemon on whether they hold
//    an obstacle, and on the number of obstacle points to 10%.
// GCC 12 reports false "potential null pointer dereference" inside nlohmann::json::value().
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

#include "proxguard/config/config.hpp"
#include "proxguard/control/constraint.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/scenario.hpp"
#include "support/cell.hpp"

namespace proxguard::test {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

struct Row {
  std::uint64_t device_ts = 0;  ///< the sim frame index (the recorded file's name ends with it)
  double t_s = 0.0;             ///< scenario time of the frame
  std::string mode;
  JointVec q;
  double latency_us = 0.0;  ///< host receipt -> command written (0 when nothing was sent)
  double perception_us = 0.0;
  double control_us = 0.0;
  long obstacle_points = -1;  ///< the daemon's obstacle points of the frame (-1: no column)
};

std::vector<Row> read_csv(const std::filesystem::path& file, int joints, double fps) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) header.push_back(c);
  }
  auto col = [&](const std::string& name) {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  };
  const int ts = col("device_timestamp");
  const int mode = col("mode");
  const int q0 = col("q_meas_0");
  const int lat = col("latency_us");
  const int perc = col("perception_us");
  const int ctrl = col("control_us");
  const int obst = col("obstacle_points");
  std::vector<Row> rows;
  if (ts < 0 || mode < 0 || q0 < 0) return rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    if (static_cast<int>(f.size()) < q0 + joints) continue;
    Row r;
    r.device_ts = std::stoull(f[static_cast<std::size_t>(ts)]);
    r.t_s = static_cast<double>(r.device_ts) / fps;
    r.mode = f[static_cast<std::size_t>(mode)];
    r.q = JointVec::Zero(joints);
    for (int j = 0; j < joints; ++j) r.q(j) = std::stod(f[static_cast<std::size_t>(q0 + j)]);
    if (lat >= 0 && lat < static_cast<int>(f.size()))
      r.latency_us = std::stod(f[static_cast<std::size_t>(lat)]);
    if (perc >= 0 && perc < static_cast<int>(f.size()))
      r.perception_us = std::stod(f[static_cast<std::size_t>(perc)]);
    if (ctrl >= 0 && ctrl < static_cast<int>(f.size()))
      r.control_us = std::stod(f[static_cast<std::size_t>(ctrl)]);
    if (obst >= 0 && obst < static_cast<int>(f.size()))
      r.obstacle_points = std::stol(f[static_cast<std::size_t>(obst)]);
    rows.push_back(r);
  }
  return rows;
}

/// One scene run end to end: `config` with `sets` (a sim source on `scenario`), judged with
/// `robot`'s kinematics. `name` prefixes what the run prints.
struct Scene {
  std::string name;
  std::filesystem::path config;
  std::vector<std::string> sets;
  std::filesystem::path scenario;
  RobotModel robot;
};

/// Obstacle points of the recorded frame of `row`, classified by `proxguard classify` with the
/// scene's configuration and sets at the row's measured joints; -1 when the tool failed.
long classified_obstacle_points(const Scene& scene, const std::filesystem::path& rec, const Row& row,
                                const std::filesystem::path& work) {
  const std::string suffix = "-" + std::to_string(row.device_ts) + ".pgm";
  std::filesystem::path frame;
  for (const auto& e : std::filesystem::directory_iterator(rec)) {
    const std::string name = e.path().filename().string();
    if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      frame = e.path();
  }
  if (frame.empty()) {
    ADD_FAILURE() << "no recorded frame " << row.device_ts << " in " << rec;
    return -1;
  }
  std::ostringstream joints;
  joints.precision(17);
  for (int j = 0; j < row.q.size(); ++j) joints << (j ? "," : "") << row.q(j);
  std::vector<std::string> args = {
      PROXGUARD_TOOL_PATH, "classify",   "--config", scene.config.string(), "--depth", frame.string(),
      "--joints",          joints.str(), "--json"};
  for (const auto& s : scene.sets) {
    args.push_back("--set");
    args.push_back(s);
  }
  const auto log = work / ("classify-" + std::to_string(row.device_ts) + ".json");
  Process tool(args, log);
  const int rc = tool.wait(std::chrono::seconds(30) * kSanitizerSlowdown);
  const std::string out = tool.log();
  if (rc != 0) {
    ADD_FAILURE() << "proxguard classify exited " << rc << ": " << out;
    return -1;
  }
  return nlohmann::json::parse(out)["counts"]["obstacle"].get<long>();
}

void run_scene(const Scene& scene) {
  TempDir tmp;
  const auto rec = tmp.path() / "rec";
  CellOptions o;
  o.config = scene.config;
  o.daemon_sets = scene.sets;
  Cell cell(o);
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  auto r = cell.request({{"cmd", "record"}, {"action", "start"}, {"dir", rec.string()}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  ASSERT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["source_detail"]["ended"].get<bool>(); }, 40s))
      << cell.daemon().log();
  r = cell.request({{"cmd", "record"}, {"action", "stop"}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  if (kSanitizerSlowdown == 1) {
    EXPECT_EQ(r.value("dropped", std::uint64_t{1}), 0U)
        << "every frame must be in the recording: " << r.dump();
  } else {
    // The sanitized recorder writes its PGM files several times more slowly than 30 Hz.
    std::cout << scene.name << ": recorder dropped " << r.value("dropped", std::uint64_t{0})
              << " frames (asserted 0 in the plain build only)\n";
  }
  cell.stop_poller();
  const auto status = cell.status();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);

  const RobotModel& robot = scene.robot;
  const Scenario scenario = load_scenario(scene.scenario);
  const auto rows = read_csv(rec / "frames.csv", robot.num_joints, 30.0);
  ASSERT_GT(rows.size(), 200U) << "frames.csv: too few rows";
  // The obstacle starts moving at t = 1.0 s (its second waypoint); the recording must have begun
  // before, so the pose before the obstacle came is known.
  ASSERT_LT(rows.front().t_s, 1.0) << "the recording began after the obstacle started moving";
  const JointVec q_initial = rows.front().q;
  double leave_t = 0.0;
  for (const auto& w : scenario.obstacles.front().path) leave_t = std::max(leave_t, w.t_s);

  LinkFrames frames;
  double min_clearance = std::numeric_limits<double>::infinity();
  double max_tilt_deg = 0.0;
  double first_cap_t = -1.0;
  double first_obstacle_in_range_t = -1.0;
  double max_return_error_deg = 0.0;
  const double range = status["params"]["sensing_range_m"].get<double>();
  for (const auto& row : rows) {
    forward_kinematics(robot, row.q, frames);
    const double c = obstacle_clearance(scenario, row.t_s, robot, frames);
    min_clearance = std::min(min_clearance, c);
    if (first_obstacle_in_range_t < 0.0 && c < range) first_obstacle_in_range_t = row.t_s;
    max_tilt_deg =
        std::max(max_tilt_deg, tilt_angle_rad(Vec3::UnitZ(), frames.tool.linear().col(2)) * kRadToDeg);
    if (first_cap_t < 0.0 && row.mode == "cap") first_cap_t = row.t_s;
    if (row.t_s >= leave_t + 3.0) {
      for (int j = 0; j < robot.num_joints; ++j)
        max_return_error_deg = std::max(max_return_error_deg, std::abs(row.q(j) - q_initial(j)) * kRadToDeg);
    }
  }
  std::string late;  // recorded frames over the budget: where the misses were
  for (const auto& row : rows) {
    if (row.latency_us > 33000.0)
      late += " t=" + std::to_string(row.t_s) + "s:" + std::to_string(row.latency_us) + "us (perception " +
              std::to_string(row.perception_us) + ", control " + std::to_string(row.control_us) + ")";
  }
  std::cout << scene.name << ": frames over the 33 ms budget:" << (late.empty() ? " none" : late) << "\n";
  std::cout << scene.name << ": " << rows.size() << " frames recorded from t = " << rows.front().t_s
            << " s; obstacle within the sensing range at t = " << first_obstacle_in_range_t
            << " s; cap at t = " << first_cap_t << " s; min clearance " << min_clearance << " m; max tilt "
            << max_tilt_deg << " deg; return error " << max_return_error_deg << " deg; deadline misses "
            << status["deadline"]["misses"] << "; latency_us " << status["latency_us"].dump() << "\n";
  EXPECT_GE(first_cap_t, 0.0) << "the mode never entered cap";
  EXPECT_GT(first_cap_t, 1.0) << "cap before the obstacle started moving toward the arm";
  ASSERT_GT(rows.back().t_s, leave_t + 3.0) << "the recording ended before the return window";

  // The offline tool agrees with the daemon on the recorded frames: `proxguard classify` with
  // the same configuration and the recorded joints finds an obstacle (at least
  // perception.min_obstacle_points) where the daemon did, in the frame where the daemon counted
  // the most obstacle points, and none in the first normal frame (obstacle far). (Not the frame
  // of the smallest clearance: there the obstacle can be inside a cylinder, labelled
  // manipulator, while the controller remembers it.)
  const Row* first_normal = nullptr;  // the daemon holds until the first joint state has come
  const Row* most = nullptr;          // the daemon's most obstacle points
  for (const auto& row : rows) {
    if (first_normal == nullptr && row.mode == "normal") first_normal = &row;
    if (most == nullptr || row.obstacle_points > most->obstacle_points) most = &row;
  }
  ASSERT_NE(first_normal, nullptr);
  ASSERT_LT(first_normal->t_s, 1.0) << "no normal frame before the obstacle started moving";
  std::vector<Override> overrides;
  for (const auto& set : scene.sets) overrides.push_back(parse_override(set));
  const long min_points = load_config(scene.config, overrides).perception.min_obstacle_points;
  ASSERT_GE(most->obstacle_points, min_points) << "frames.csv: the daemon never saw the obstacle";
  const long first_obstacles = classified_obstacle_points(scene, rec, *first_normal, tmp.path());
  const long most_obstacles = classified_obstacle_points(scene, rec, *most, tmp.path());
  std::cout << scene.name << ": proxguard classify on the recording: " << first_obstacles
            << " obstacle points at t = " << first_normal->t_s << " s (daemon "
            << first_normal->obstacle_points << "), " << most_obstacles << " at t = " << most->t_s
            << " s (daemon " << most->obstacle_points << ")\n";
  EXPECT_LT(first_obstacles, min_points);
  EXPECT_GE(most_obstacles, min_points);
  // The same pixels, but for the self-filter: the daemon places the body at the joint state of
  // the frame's receipt time, padded by its motion, the tool at the recorded joints.
  EXPECT_NEAR(static_cast<double>(most_obstacles), static_cast<double>(most->obstacle_points),
              0.1 * static_cast<double>(most->obstacle_points));

  if (kSanitizerSlowdown != 1) {
    // A sanitized daemon and simulator run several times slower than the 30 Hz loop the
    // avoidance is tuned for (the sim source renders a frame in ~80 ms under ASan): the
    // closed-loop figures (clearance, tilt, return) are asserted in the plain build only; here
    // the run checks the same path for memory errors, undefined behaviour and data races.
    std::cout << scene.name << ": closed-loop figures not asserted in a sanitizer build\n";
    return;
  }
  EXPECT_GT(min_clearance, 0.0) << "contact with the true link geometry";
  EXPECT_LE(max_tilt_deg, 1.0);
  EXPECT_LE(max_return_error_deg, 1.0);
  // The daemon log has the black box (the cycle records around a miss) when this fails.
  if (dedicated_machine()) {
    EXPECT_EQ(status["deadline"]["misses"].get<std::uint64_t>(), 0U) << status.dump() << "\n"
                                                                     << cell.daemon().log();
  } else {
    ::testing::Test::RecordProperty("deadline_misses",
                                    std::to_string(status["deadline"]["misses"].get<std::uint64_t>()));
    std::cout << scene.name << ": deadline misses asserted only with PROXGUARD_DEDICATED_MACHINE=1\n";
  }
}

// The scenes check the paper's controller against the simulator's `full` baseline, which has no
// speed-and-separation supervisor: ssm.enabled=false (the supervisor's own end-to-end test is
// Daemon.FastApproachScalesThenStopsThenResumes).
TEST(DaemonE2e, PaperDemonstration) {
  run_scene({"paper demo",
             source_dir() / "config/proxguard.yaml",
             {"sensor.sim.loop=false", "ssm.enabled=false"},
             source_dir() / "config/scenarios/paper-demo.yaml",
             load_robot(source_dir() / "config/robots/ss-arm-1.yaml")});
}

// The iiwa 14 from its URDF (real data): config/proxguard-iiwa.yaml with its sim scene, the
// same criteria as the paper demo.
TEST(DaemonE2e, IiwaFromItsUrdf) {
  PROXGUARD_REQUIRE_DATA(urdf, "robots/kuka-iiwa/model.urdf");
  const auto config = source_dir() / "config/proxguard-iiwa.yaml";
  const std::string description = "robot.description=" + urdf.string();
  run_scene({"iiwa",
             config,
             {"sensor.source=sim", "sensor.sim.loop=false", "ssm.enabled=false", description},
             source_dir() / "config/scenarios/iiwa-approach.yaml",
             load_robot(load_config(config, {parse_override(description)}))});
}

}  // namespace
}  // namespace proxguard::test
