// Real recordings through the real daemon:
//  - the freenect source through Debian's fakenect on
//    the real walk-in recording (../shared/data/kinect/openiss-walkin), with the arm placed
//    virtually in the scene by tests/config/walkin.yaml: normal -> cap -> normal, every one of
//    the 346 frames processed, no deadline miss;
//  - a recording made by the daemon (`record start DIR`) replays through fakenect.
// GCC 12 reports false "potential null pointer dereference" inside nlohmann::json::value().
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>

#include <fstream>
#include <iostream>

#include "support/cell.hpp"

namespace proxguard::test {
namespace {

// At the end of its recording fakenect fails like an unplugged Kinect: the freenect source
// reports the device lost (source_detail.errors) and starts reconnecting.
bool device_lost(const nlohmann::json& s) { return u64(s["source_detail"]["errors"]) >= 1; }

std::size_t depth_lines(const std::filesystem::path& index) {
  std::ifstream in(index);
  std::size_t n = 0;
  for (std::string line; std::getline(in, line);) n += line.rfind("d-", 0) == 0 ? 1 : 0;
  return n;
}

// The real walk-in recording, replayed by Debian's fakenect into the freenect source.
TEST(DaemonRecording, WalkInThroughFakenectGoesNormalCapNormalWithEveryFrame) {
  PROXGUARD_REQUIRE_DATA(archive, "kinect/openiss-walkin/fakenect-record.tar.xz");
  if (!have_fakenect()) GTEST_SKIP() << "Debian's fakenect library is not installed (" << kFakenectLib << ")";
  TempDir tmp;
  {
    Process tar({"/usr/bin/tar", "-xJf", archive.string(), "-C", tmp.path().string()},
                tmp.path() / "tar.log");
    ASSERT_EQ(tar.wait(60s), 0) << tar.log();
  }
  const auto dump = tmp.path() / "fakenect-record";
  ASSERT_EQ(depth_lines(dump / "INDEX.txt"), 346U);
  CellOptions o;
  o.config = source_dir() / "tests/config/walkin.yaml";
  o.daemon_env = {std::string("LD_LIBRARY_PATH=") + kFakenectLib, "FAKENECT_PATH=" + dump.string()};
  Cell cell(o);
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  // 12 s of recording at its recorded timing; then fakenect fails like an unplugged device.
  ASSERT_TRUE(cell.wait_status(device_lost, 60s)) << cell.daemon().log();
  // Let the last frames leave the pipeline.
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) {
        return u64(s["frames"]["received"]) == u64(s["frames"]["processed"]) + u64(s["frames"]["dropped"]);
      },
      5s));
  cell.stop_poller();
  const auto s = cell.status();
  // The hold at the end of the recording (sensor stall) follows normal -> cap -> normal.
  EXPECT_TRUE(contains_in_order(cell.mode_sequence(), {"normal", "cap", "normal"}))
      << join(cell.mode_sequence());
  EXPECT_EQ(u64(s["frames"]["received"]), 346U) << s.dump();
  EXPECT_EQ(u64(s["frames"]["processed"]), 346U) << s.dump();
  EXPECT_EQ(u64(s["frames"]["dropped"]), 0U) << s.dump();
  if (dedicated_machine()) {
    EXPECT_EQ(u64(s["deadline"]["misses"]), 0U) << s.dump();
  } else {
    std::cout << "walk-in: " << u64(s["deadline"]["misses"])
              << " deadline misses (asserted only with PROXGUARD_DEDICATED_MACHINE=1)\n";
  }
  EXPECT_GE(u64(s["cap_entries"]), 1U);
  std::cout << "walk-in: modes " << join(cell.mode_sequence()) << "; latency_us " << s["latency_us"].dump()
            << "; cap_entries " << s["cap_entries"] << "\n";
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
}

// A recording made by the daemon replays through Debian's fakenect: a second daemon with the
// freenect source under fakenect receives exactly the frames the first one wrote.
TEST(DaemonRecording, DaemonRecordingReplaysThroughFakenect) {
  if (!have_fakenect()) GTEST_SKIP() << "Debian's fakenect library is not installed (" << kFakenectLib << ")";
  TempDir tmp;
  const auto rec = tmp.path() / "rec";
  std::uint64_t written = 0;
  {
    CellOptions o;
    o.daemon_sets = {"sensor.sim.loop=true"};
    Cell cell(o);
    ASSERT_TRUE(cell.wait_status(
        [](const nlohmann::json& s) { return s["mode"] == "normal" || s["mode"] == "cap"; }, 20s))
        << cell.daemon().log();
    auto r = cell.request({{"cmd", "record"}, {"action", "start"}, {"dir", rec.string()}});
    ASSERT_TRUE(r.value("ok", false)) << r.dump();
    ASSERT_TRUE(cell.wait_status(
        [](const nlohmann::json& s) { return s["recording"].value("written", 0) >= 60; }, 20s))
        << cell.status().dump();
    r = cell.request({{"cmd", "record"}, {"action", "stop"}});
    ASSERT_TRUE(r.value("ok", false)) << r.dump();
    // docs/control-protocol.md names the count "frames"; the daemon replies "written".
    written =
        r.contains("written") ? r.value("written", std::uint64_t{0}) : r.value("frames", std::uint64_t{0});
    EXPECT_GE(written, 60U) << r.dump();
    cell.daemon().signal(SIGTERM);
    EXPECT_EQ(cell.daemon().wait(10s), 0);
  }
  ASSERT_EQ(depth_lines(rec / "INDEX.txt"), written);
  ASSERT_TRUE(std::filesystem::exists(rec / "frames.csv"));

  CellOptions o;
  o.daemon_sets = {"sensor.source=freenect"};
  o.daemon_env = {std::string("LD_LIBRARY_PATH=") + kFakenectLib, "FAKENECT_PATH=" + rec.string()};
  Cell replay(o);
  ASSERT_TRUE(replay.daemon().alive()) << replay.daemon().log();
  ASSERT_TRUE(replay.wait_status(device_lost, 30s)) << replay.daemon().log();
  const auto s = replay.status();
  EXPECT_EQ(u64(s["frames"]["received"]), written) << s.dump();
  EXPECT_EQ(s["sensor"]["source"], "freenect");
  replay.daemon().signal(SIGTERM);
  EXPECT_EQ(replay.daemon().wait(10s), 0);
}

}  // namespace
}  // namespace proxguard::test
