// The paper's demonstration end to end (Section 4.2, Figure 11): proxguardd with
// `sensor.source: sim` on config/scenarios/paper-demo.yaml and proxguard-pxi-sim as separate
// processes over loopback TCP. The daemon records every frame (`record start`): the CSV holds
// the measured joints per frame and the sim frame index (device_timestamp), so the test
// evaluates, with the library's own kinematics and the scenario's true obstacle geometry:
//  - the mode enters cap once the obstacle enters the sensing volume;
//  - no contact: obstacle_clearance() of the measured arm > 0 at every recorded frame;
//  - glass tilt (tool z axis against vertical, as in simulation.cpp) <= 1 deg throughout;
//  - within 3 s after the obstacle has left (its last waypoint, t = 6.5 s) the arm is back
//    within 1 deg (every joint) of its pose before the obstacle came;
//  - no deadline miss.
// GCC 12 reports false "potential null pointer dereference" inside nlohmann::json::value().
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

#include "proxguard/control/constraint.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/scenario.hpp"
#include "support/cell.hpp"

namespace proxguard::test {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

struct Row {
  double t_s = 0.0;  ///< scenario time of the frame
  std::string mode;
  JointVec q;
  double latency_us = 0.0;  ///< host receipt -> command written (0 when nothing was sent)
  double perception_us = 0.0;
  double control_us = 0.0;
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
  std::vector<Row> rows;
  if (ts < 0 || mode < 0 || q0 < 0) return rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    if (static_cast<int>(f.size()) < q0 + joints) continue;
    Row r;
    r.t_s = std::stod(f[static_cast<std::size_t>(ts)]) / fps;
    r.mode = f[static_cast<std::size_t>(mode)];
    r.q = JointVec::Zero(joints);
    for (int j = 0; j < joints; ++j) r.q(j) = std::stod(f[static_cast<std::size_t>(q0 + j)]);
    if (lat >= 0 && lat < static_cast<int>(f.size()))
      r.latency_us = std::stod(f[static_cast<std::size_t>(lat)]);
    if (perc >= 0 && perc < static_cast<int>(f.size()))
      r.perception_us = std::stod(f[static_cast<std::size_t>(perc)]);
    if (ctrl >= 0 && ctrl < static_cast<int>(f.size()))
      r.control_us = std::stod(f[static_cast<std::size_t>(ctrl)]);
    rows.push_back(r);
  }
  return rows;
}

TEST(DaemonE2e, PaperDemonstration) {
  TempDir tmp;
  const auto rec = tmp.path() / "rec";
  CellOptions o;
  o.daemon_sets = {"sensor.sim.loop=false"};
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
    std::cout << "paper demo: recorder dropped " << r.value("dropped", std::uint64_t{0})
              << " frames (asserted 0 in the plain build only)\n";
  }
  cell.stop_poller();
  const auto status = cell.status();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);

  const RobotModel robot = load_robot(source_dir() / "config/robots/ss-arm-1.yaml");
  const Scenario scenario = load_scenario(source_dir() / "config/scenarios/paper-demo.yaml");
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
  std::cout << "paper demo: frames over the 33 ms budget:" << (late.empty() ? " none" : late) << "\n";
  std::cout << "paper demo: " << rows.size() << " frames recorded from t = " << rows.front().t_s
            << " s; obstacle within the sensing range at t = " << first_obstacle_in_range_t
            << " s; cap at t = " << first_cap_t << " s; min clearance " << min_clearance << " m; max tilt "
            << max_tilt_deg << " deg; return error " << max_return_error_deg << " deg; deadline misses "
            << status["deadline"]["misses"] << "; latency_us " << status["latency_us"].dump() << "\n";
  EXPECT_GE(first_cap_t, 0.0) << "the mode never entered cap";
  EXPECT_GT(first_cap_t, 1.0) << "cap before the obstacle started moving toward the arm";
  ASSERT_GT(rows.back().t_s, leave_t + 3.0) << "the recording ended before the return window";
  if (kSanitizerSlowdown != 1) {
    // A sanitized daemon and simulator run several times slower than the 30 Hz loop the
    // avoidance is tuned for (the sim source renders a frame in ~80 ms under ASan): the
    // closed-loop figures (clearance, tilt, return) are asserted in the plain build only; here
    // the run checks the same path for memory errors, undefined behaviour and data races.
    std::cout << "paper demo: closed-loop figures not asserted in a sanitizer build\n";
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
    std::cout << "paper demo: deadline misses asserted only with PROXGUARD_DEDICATED_MACHINE=1\n";
  }
}

}  // namespace
}  // namespace proxguard::test
