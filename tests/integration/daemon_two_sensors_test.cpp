// proxguardd with two sensors, both real recordings, through the real processes:
//  - `front`: the walk-in recording (../shared/data/kinect/openiss-walkin) through Debian's
//    fakenect into the freenect source, placed as in tests/config/walkin.yaml;
//  - `side`: the table recording (../shared/data/kinect/openiss-table) through the replay
//    source, looped, with its own pose (tests/config/walkin-two-sensors.yaml).
// The status shows both sensors and their fusion; when the walk-in ends (fakenect fails like an
// unplugged Kinect) the front sensor is named stalled and, with monitor.min_sensors 1, the arm
// goes on under the side sensor. A recording of two sensors is one fakenect folder per sensor on
// one clock, and replays into two replay sources.
// GCC 12 reports false "potential null pointer dereference" inside nlohmann::json::value().
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>

#include <fstream>
#include <iostream>

#include "support/cell.hpp"

namespace proxguard::test {
namespace {

/// The depth lines of a fakenect INDEX.txt: their timestamps (seconds), in order.
std::vector<double> depth_times(const std::filesystem::path& index) {
  std::ifstream in(index);
  std::vector<double> t;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("d-", 0) == 0) t.push_back(std::stod(line.substr(2, line.find('-', 2) - 2)));
  }
  return t;
}

TEST(DaemonTwoSensors, WalkInThroughFakenectAndATableReplayAreFusedAndAStallIsNamed) {
  PROXGUARD_REQUIRE_DATA(archive, "kinect/openiss-walkin/fakenect-record.tar.xz");
  PROXGUARD_REQUIRE_DATA(table_index, "kinect/openiss-table/INDEX.txt");
  if (!have_fakenect()) GTEST_SKIP() << "Debian's fakenect library is not installed (" << kFakenectLib << ")";
  TempDir tmp;
  {
    Process tar({"/usr/bin/tar", "-xJf", archive.string(), "-C", tmp.path().string()},
                tmp.path() / "tar.log");
    ASSERT_EQ(tar.wait(60s), 0) << tar.log();
  }
  CellOptions o;
  o.config = source_dir() / "tests/config/walkin-two-sensors.yaml";
  o.daemon_sets = {"sensors.side.replay.path=" + table_index.parent_path().string()};
  o.daemon_env = {std::string("LD_LIBRARY_PATH=") + kFakenectLib,
                  "FAKENECT_PATH=" + (tmp.path() / "fakenect-record").string()};
  Cell cell(o);
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  // Both deliver and both enter the cycles.
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) {
        return s["fusion"]["fused"] == 2 && u64(s["sensors"][0]["received"]) > 30 &&
               u64(s["sensors"][1]["received"]) > 30;
      },
      20s))
      << cell.status().dump() << cell.daemon().log();
  // The walk-in ends after 346 frames; fakenect then fails like an unplugged device (a source
  // error), and the front sensor stalls for good (gaps in the recording stall it briefly before).
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) {
        return u64(s["sensors"][0]["errors"]) >= 1 && s["sensors"][0]["stalled"] == true &&
               s["fusion"]["live"] == 1;
      },
      60s))
      << cell.status().dump();
  // min_sensors 1: the side sensor leads the cycles now; the arm is not held for the stall.
  const auto before = cell.status();
  ASSERT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) {
        return u64(s["frames"]["processed"]) >= u64(before["frames"]["processed"]) + 30 &&
               s["fusion"]["fused"] == 1;
      },
      10s))
      << cell.status().dump();
  cell.stop_poller();
  const auto s = cell.status();
  const auto& front = s["sensors"][0];
  const auto& side = s["sensors"][1];
  EXPECT_EQ(front["name"], "front");
  EXPECT_EQ(front["source"], "freenect");
  EXPECT_EQ(side["name"], "side");
  EXPECT_EQ(side["source"], "replay");
  EXPECT_EQ(s["sensor"]["source"], "freenect+replay");
  EXPECT_EQ(u64(front["received"]), 346U) << s.dump();
  EXPECT_EQ(u64(front["dropped"]), 0U) << s.dump();
  EXPECT_EQ(front["fused"], false);
  EXPECT_EQ(side["stalled"], false);
  EXPECT_EQ(side["fused"], true);
  EXPECT_TRUE(side["latency_us"].is_number());
  EXPECT_EQ(s["fusion"]["required"], 1);
  EXPECT_EQ(s["fusion"]["stalled"], nlohmann::json::array({"front"}));
  EXPECT_NE(s["hold_reason"], "sensor-stall") << s.dump();
  EXPECT_EQ(u64(s["frames"]["received"]), u64(front["received"]) + u64(side["received"]));
  // Over the run: the walker entered the front sensor's sensing volumes (cap, then normal
  // again), and while both delivered the fused frames saw part of every sensing volume.
  EXPECT_TRUE(contains_in_order(cell.mode_sequence(), {"cap", "normal"})) << join(cell.mode_sequence());
  double best_coverage = 0.0;
  std::uint64_t front_points = 0;
  for (const auto& x : cell.samples()) {
    if (x["fusion"]["fused"] != 2) continue;
    front_points = std::max(front_points, u64(x["sensors"][0]["obstacle_points"]));
    for (const auto& c : x["fusion"]["cylinders"]) {
      EXPECT_GE(c["coverage"].get<double>(), 0.0);
      EXPECT_LE(c["coverage"].get<double>(), 1.0);
      best_coverage = std::max(best_coverage, c["coverage"].get<double>());
    }
    // The fused obstacle points are the sum of the sensors' (fusion.hpp).
    EXPECT_GE(u64(x["obstacle_points"]),
              std::min(u64(x["sensors"][0]["obstacle_points"]), u64(x["sensors"][1]["obstacle_points"])));
  }
  EXPECT_GT(best_coverage, 0.2);
  EXPECT_GT(front_points, 100U);
  std::cout << "two sensors: modes " << join(cell.mode_sequence()) << "; best coverage " << best_coverage
            << "; front obstacle points up to " << front_points << "; status " << s["fusion"].dump() << "\n";
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
  const std::string log = cell.daemon().log();
  EXPECT_NE(log.find("sensor front (freenect) stalled"), std::string::npos) << log;
  EXPECT_NE(log.find("sensors front (freenect), side (replay)"), std::string::npos) << log;
}

// Two simulated sensors recorded by the daemon: one fakenect folder per sensor, their frame
// times on one clock; a second daemon replays both folders as two replay sources and receives
// exactly the frames written.
TEST(DaemonTwoSensors, RecordingTwoSensorsReplaysAsTwoReplaySources) {
  TempDir tmp;
  const auto rec = tmp.path() / "rec";
  std::uint64_t written = 0;
  {
    CellOptions o;
    o.config = source_dir() / "config/proxguard-two-sensors.yaml";
    Cell cell(o);
    ASSERT_TRUE(cell.wait_status(
        [](const nlohmann::json& s) { return s["fusion"]["fused"] == 2 && s["hold_reason"] == "none"; }, 20s))
        << cell.status().dump() << cell.daemon().log();
    auto r = cell.request({{"cmd", "record"}, {"action", "start"}, {"dir", rec.string()}});
    ASSERT_TRUE(r.value("ok", false)) << r.dump();
    ASSERT_TRUE(cell.wait_status(
        [](const nlohmann::json& s) { return s["recording"].value("written", 0) >= 80; }, 20s))
        << cell.status().dump();
    r = cell.request({{"cmd", "record"}, {"action", "stop"}});
    ASSERT_TRUE(r.value("ok", false)) << r.dump();
    written = r.value("frames", std::uint64_t{0});  // the reply's count (docs/control-protocol.md)
    cell.daemon().signal(SIGTERM);
    EXPECT_EQ(cell.daemon().wait(10s), 0);
  }
  const auto front = depth_times(rec / "front" / "INDEX.txt");
  const auto side = depth_times(rec / "side" / "INDEX.txt");
  ASSERT_TRUE(std::filesystem::exists(rec / "front" / "frames.csv"));
  ASSERT_TRUE(std::filesystem::exists(rec / "side" / "frames.csv"));
  EXPECT_EQ(front.size() + side.size(), written);
  ASSERT_GE(front.size(), 30U);
  ASSERT_GE(side.size(), 30U);
  // One clock: both sensors run at 30 Hz from the same start, so their first frames are less
  // than a few frame periods apart and their spans overlap.
  EXPECT_LT(std::abs(front.front() - side.front()), 0.2);
  EXPECT_LT(std::abs(front.back() - side.back()), 0.2);

  CellOptions o;
  o.config = source_dir() / "config/proxguard-two-sensors.yaml";
  o.daemon_sets = {"sensors.front.source=replay", "sensors.front.replay.path=" + (rec / "front").string(),
                   "sensors.side.source=replay", "sensors.side.replay.path=" + (rec / "side").string(),
                   "monitor.min_sensors=1"};
  Cell replay(o);
  ASSERT_TRUE(replay.daemon().alive()) << replay.daemon().log();
  // Both recordings end (no loop): both sensors stall after their last frame, and the arm holds.
  ASSERT_TRUE(replay.wait_status(
      [](const nlohmann::json& s) {
        return s["hold_reason"] == "sensor-stall" && u64(s["sensors"][0]["received"]) > 0 &&
               u64(s["sensors"][1]["received"]) > 0 && s["fusion"]["live"] == 0;
      },
      30s))
      << replay.status().dump();
  const auto s = replay.status();
  EXPECT_EQ(u64(s["sensors"][0]["received"]), front.size()) << s.dump();
  EXPECT_EQ(u64(s["sensors"][1]["received"]), side.size()) << s.dump();
  EXPECT_EQ(s["source_detail"]["ended"], true);
  EXPECT_EQ(s["fusion"]["stalled"], nlohmann::json::array({"front", "side"}));
  replay.daemon().signal(SIGTERM);
  EXPECT_EQ(replay.daemon().wait(10s), 0);
}

}  // namespace
}  // namespace proxguard::test
