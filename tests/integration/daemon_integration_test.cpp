// proxguardd and proxguard-pxi-sim as separate processes over loopback TCP: the closed loop,
// the control-socket commands, and PXI and reconfiguration faults.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/perception/proximity.hpp"
#include "support/cell.hpp"

namespace proxguard::test {
namespace {

CellOptions sim_cell(std::vector<std::string> sets = {"sensor.sim.loop=false"}) {
  CellOptions o;
  o.daemon_sets = std::move(sets);
  return o;
}

// The loop works: commands flow, joint states come back, and the paper-demo scenario takes the
// mode normal -> cap -> normal (the paper's controller: without the speed-and-separation
// supervisor, which holds the arm near the ball; its test is FastApproachScalesThenStopsThenResumes).
TEST(Daemon, ClosedLoopNormalCapNormal) {
  Cell cell(sim_cell({"sensor.sim.loop=false", "ssm.enabled=false"}));
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "normal"; }, 20s))
      << cell.daemon().log();
  // The scenario lasts 10 s: the obstacle comes, stays, and leaves at about 6.5 s.
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "cap"; }, 20s))
      << cell.daemon().log();
  EXPECT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "normal"; }, 20s))
      << join(cell.mode_sequence());
  // The poller samples every 30 ms: let it see the last normal before stopping it (a race).
  wait_for(
      [&] {
        const auto m = cell.mode_sequence();
        return !m.empty() && m.back() == "normal";
      },
      2s);
  cell.stop_poller();
  EXPECT_TRUE(contains_in_order(cell.mode_sequence(), {"normal", "cap", "normal"}))
      << join(cell.mode_sequence());
  const auto s = cell.status();
  EXPECT_TRUE(s["link"]["connected"].get<bool>());
  EXPECT_GT(s["frames"]["processed"].get<std::uint64_t>(), 150U / kSanitizerSlowdown);
  ASSERT_EQ(s["joints"]["measured"].size(), 7U);
  ASSERT_EQ(s["joints"]["commanded"].size(), 7U);
  // Joint states come back: the measured pose follows the commands. In a sanitizer build the
  // starved simulator may fall behind; the tracking supervision then holds before the command is
  // more than monitor.max_tracking_error_rad (0.25) + two steps (2 x 1.5 rad/s / 30 Hz) away.
  // (Before it, the commanded pose was seen 1.2 rad ahead of the measured one under ASan.)
  const double tolerance = kSanitizerSlowdown == 1 ? 0.05 : 0.25 + 0.1 + 0.02;
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(s["joints"]["measured"][i].get<double>(), s["joints"]["commanded"][i].get<double>(),
                tolerance);
  }
  EXPECT_LE(s["tracking"]["max_error_rad"].get<double>(), 0.25 + 0.1 + 0.02) << s.dump();
  // A healthy PXI never trips the supervision.
  if (kSanitizerSlowdown == 1) {
    EXPECT_EQ(s["tracking"]["faults"].get<std::uint64_t>(), 0U) << s.dump();
  }
  // Counters: every received frame is processed or dropped. The source is still producing, so a
  // single sample can catch a frame between capture and control (it failed so once, 154 vs 153):
  // wait for a sample with none in flight. A frame lost or counted twice never gives one.
  const auto counted = [](const nlohmann::json& st) {
    return st["frames"]["received"].get<std::uint64_t>() ==
           st["frames"]["processed"].get<std::uint64_t>() + st["frames"]["dropped"].get<std::uint64_t>();
  };
  EXPECT_TRUE(cell.wait_status(counted, 5s)) << cell.status().dump();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
}

// Killing and restarting the PXI simulator: hold, reconnect, resume, and no stale command.
TEST(Daemon, PxiRestartHoldsReconnectsResumesWithoutStaleCommands) {
  Cell cell(sim_cell({"sensor.sim.loop=true", "link.reconnect_min_s=0.05", "link.reconnect_max_s=0.2"}));
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["mode"] == "normal" || s["mode"] == "cap"; }, 20s))
      << cell.daemon().log();
  cell.sim().kill_hard();
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["mode"] == "hold" && !s["link"]["connected"].get<bool>(); },
      5s));
  EXPECT_EQ(cell.status()["hold_reason"], "link-down");
  cell.start_sim();  // same port
  ASSERT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["link"]["reconnects"].get<int>() >= 1; }, 15s))
      << cell.daemon().log();
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["mode"] == "normal" || s["mode"] == "cap"; }, 10s))
      << cell.daemon().log();
  // The new simulator accepted commands and never saw one computed for the old session.
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["link_detail"]["commands_sent"].get<int>() > 30; }, 10s));
  EXPECT_EQ(cell.sim().log().find("rejected command"), std::string::npos) << cell.sim().log();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
}

// Live reconfiguration through the control socket: rules, next-frame effect, broken YAML.
TEST(Daemon, LiveReconfigurationIsValidatedAndAppliedBetweenFrames) {
  TempDir dir;
  const auto config = dir.path() / "proxguard.yaml";
  copy_source_config(config);
  CellOptions o = sim_cell({"sensor.sim.loop=true"});
  o.config = config;
  Cell cell(o);
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] != "starting"; }, 20s))
      << cell.daemon().log();

  auto r = cell.request({{"cmd", "set"}, {"key", "kshp"}, {"value", 0.8}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r.value("error", "")
                .find("--set perception.kshp=0.8: perception.kshp: must be >= 1.0 and <= 3.0 (got 0.8)"),
            std::string::npos)
      << r.dump();
  EXPECT_DOUBLE_EQ(cell.status()["params"]["kshp"].get<double>(), 1.2);

  const auto before = cell.status();
  r = cell.request({{"cmd", "set"}, {"key", "kshp"}, {"value", 1.3}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["params"]["kshp"].get<double>() == 1.3; }, 2s));
  r = cell.request({{"cmd", "set"}, {"key", "sensing_range"}, {"value", 0.2}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r.value("error", "").find("larger than the largest cylinder radius"), std::string::npos)
      << r.dump();
  r = cell.request({{"cmd", "set"}, {"key", "sensing_range"}, {"value", 0.5}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["params"]["sensing_range_m"].get<double>() == 0.5; }, 2s));
  r = cell.request({{"cmd", "set"}, {"key", "sensor.source"}, {"value", "freenect"}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r.value("error", "").find("needs a restart"), std::string::npos) << r.dump();

  // set --persist writes the value into the overrides file next to the config (never the
  // config file itself), atomically.
  const auto read_text = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  };
  const std::string config_text = read_text(config);
  r = cell.request({{"cmd", "set"}, {"key", "kshp"}, {"value", 1.4}, {"persist", true}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_TRUE(r.value("persisted", false)) << r.dump();
  EXPECT_EQ(r.value("overrides_file", ""), (dir.path() / "overrides.yaml").string()) << r.dump();
  EXPECT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["params"]["kshp"].get<double>() == 1.4; }, 2s));
  EXPECT_EQ(read_text(config), config_text);
  EXPECT_NE(read_text(dir.path() / "overrides.yaml").find("\nperception.kshp: 1.4\n"), std::string::npos)
      << read_text(dir.path() / "overrides.yaml");

  // A broken YAML on reload changes nothing.
  { std::ofstream(config, std::ios::app) << "perception: [broken\n"; }
  r = cell.request({{"cmd", "reload"}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r.value("error", "").find("proxguard.yaml:"), std::string::npos) << r.dump();
  const auto after = cell.status();
  EXPECT_DOUBLE_EQ(after["params"]["kshp"].get<double>(), 1.4);
  EXPECT_DOUBLE_EQ(after["params"]["sensing_range_m"].get<double>(), 0.5);
  // No frame was dropped by any of it.
  EXPECT_EQ(after["frames"]["dropped"].get<int>(), before["frames"]["dropped"].get<int>());

  // SIGHUP re-reads the (now repaired) file like `reload`; with the overrides file deleted, the
  // config file's value applies.
  {
    std::string t = read_text(config);
    t = t.substr(0, t.rfind("perception: [broken"));
    const auto k = t.find("  kshp: 1.2 ");
    ASSERT_NE(k, std::string::npos);
    t.replace(k, 12, "  kshp: 1.6 ");
    std::ofstream(config, std::ios::trunc) << t;
    std::filesystem::remove(dir.path() / "overrides.yaml");
  }
  cell.daemon().signal(SIGHUP);
  EXPECT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["params"]["kshp"].get<double>() == 1.6; }, 5s))
      << cell.daemon().log();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
}

// SIGTERM during cap: hold commanded to the PXI, clean exit 0.
TEST(Daemon, SigtermDuringCapHoldsAndExitsZero) {
  Cell cell(sim_cell());
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "cap"; }, 20s))
      << cell.daemon().log();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
  EXPECT_TRUE(
      wait_for([&] { return cell.sim().log().find("holding (hold requested)") != std::string::npos; }, 5s))
      << cell.sim().log();
}

}  // namespace
}  // namespace proxguard::test

namespace proxguard::test {
namespace {

struct Ctl {
  int rc = -1;
  std::string out;
};

/// Run proxguardctl (optionally as another user through setpriv) and capture its output.
Ctl ctl(const Cell& cell, const std::vector<std::string>& args, bool as_nobody = false) {
  static int n = 0;
  const auto log = cell.dir().path() / ("ctl-" + std::to_string(++n) + ".log");
  std::vector<std::string> argv;
  if (as_nobody) argv = {"/usr/bin/setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"};
  argv.push_back(PROXGUARDCTL_PATH);
  argv.push_back("--socket");
  argv.push_back(cell.socket().string());
  argv.insert(argv.end(), args.begin(), args.end());
  Process p(argv, log);
  Ctl r;
  r.rc = p.wait(30s);
  r.out = p.log();
  return r;
}

// Speed and separation monitoring (ssm.hpp) end to end: config/scenarios/ssm-approach.yaml
// brings a hand at 1.6 m/s to the forearm and keeps it there for 2 s. With ISO 13855's speeds
// (the scenario sets ssm.human_speed standard and a sensing range of 0.9 m, so that the hand is
// seen before it is inside the protective separation distance) the supervisor slows the escape
// of cap mode (scaled commands), then stops the
// arm (hold, reason ssm, in the status and the log, and in proxguardctl status), and the arm
// resumes once the hand has left and returns to normal mode.
TEST(Daemon, FastApproachScalesThenStopsThenResumes) {
  Cell cell(sim_cell(
      {"sensor.sim.loop=false",
       "sensor.sim.scenario=" + (test::source_dir() / "config/scenarios/ssm-approach.yaml").string()}));
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "normal"; }, 20s))
      << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["mode"] == "hold" && s["hold_reason"] == "ssm"; }, 30s))
      << join(cell.mode_sequence()) << "\n"
      << cell.daemon().log();
  const auto stopped = cell.status();
  EXPECT_TRUE(stopped["ssm"]["stopped"].get<bool>()) << stopped["ssm"].dump();
  EXPECT_GE(stopped["ssm"]["stops"].get<std::uint64_t>(), 1U);
  // Slowing needs a cap-mode step between the first sight of the hand and the stop: at the
  // plain build's 30 FPS there are a few; a sanitized build renders a frame in about 80 ms and
  // its T_r holds the sanitized latency, so the stop may come first (asserted in the plain build).
  if (kSanitizerSlowdown == 1) {
    EXPECT_GE(stopped["ssm"]["scaled_cycles"].get<std::uint64_t>(), 1U) << stopped["ssm"].dump();
  }
  // The stop distance of some cylinder is above its separation (that is why it stopped).
  bool below = false;
  for (const auto& c : stopped["ssm"]["cylinders"]) {
    if (!c["separation_m"].is_null() && c["separation_m"].get<double>() < c["stop_m"].get<double>() + 0.05)
      below = true;
  }
  EXPECT_TRUE(below) << stopped["ssm"].dump();
  const auto r = ctl(cell, {"status"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("hold (ssm)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("PROTECTIVE STOP"), std::string::npos) << r.out;
  // The hand leaves at t = 4.5 s: the arm resumes and returns to normal mode.
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["mode"] == "normal" && !s["ssm"]["stopped"].get<bool>(); }, 30s))
      << join(cell.mode_sequence()) << "\n"
      << cell.daemon().log();
  wait_for(  // let the poller see the last normal before stopping it
      [&] {
        const auto m = cell.mode_sequence();
        return !m.empty() && m.back() == "normal";
      },
      2s);
  cell.stop_poller();
  EXPECT_TRUE(contains_in_order(cell.mode_sequence(), {"normal", "hold", "normal"}))
      << join(cell.mode_sequence());
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
  // The log, complete once the daemon has exited: the stop has its own line even when the
  // start's hold was logged less than the repeat interval (5 s) before it.
  const std::string log = cell.daemon().log();
  if (kSanitizerSlowdown == 1) {
    EXPECT_NE(log.find("ssm: speed scaling"), std::string::npos) << log;
  }
  const auto stop_line = log.find("hold: ssm");
  EXPECT_NE(stop_line, std::string::npos) << log;
  EXPECT_NE(log.find("resumed", stop_line == std::string::npos ? 0 : stop_line), std::string::npos) << log;
}

// ssm.retreat end to end: config/scenarios/ssm-retreat.yaml brings the same hand into the
// default sensing range, so it is first seen inside the protective separation distance of the
// arm at rest: the supervisor latches a protective stop, and cap mode's escape, which moves the
// forearm away from the hand, goes on as a retreat (status ssm.retreat_cycles, the log line);
// after the hand has left the stop ends and the arm is back in normal mode. (A sanitized build
// renders a frame in about 80 ms: the escape's cap-mode steps may all fall after the hand has
// stopped beside the arm, so there only the stop and the resume are asserted.)
TEST(Daemon, LatchedStopLetsTheEscapeRetreat) {
  Cell cell(sim_cell(
      {"sensor.sim.loop=false",
       "sensor.sim.scenario=" + (test::source_dir() / "config/scenarios/ssm-retreat.yaml").string()}));
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  const std::uint64_t want_retreats = kSanitizerSlowdown == 1 ? 1 : 0;
  ASSERT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) {
        return s["ssm"]["stops"].get<std::uint64_t>() >= 1 &&
               s["ssm"]["retreat_cycles"].get<std::uint64_t>() >= want_retreats;
      },
      30s))
      << join(cell.mode_sequence()) << "\n"
      << cell.status().dump() << "\n"
      << cell.daemon().log();
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["mode"] == "normal" && !s["ssm"]["stopped"].get<bool>(); }, 30s))
      << join(cell.mode_sequence()) << "\n"
      << cell.daemon().log();
  const auto r = ctl(cell, {"status"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("retreats"), std::string::npos) << r.out;
  const std::string log = cell.daemon().log();
  if (kSanitizerSlowdown == 1) {
    EXPECT_NE(log.find("ssm: protective stop: the command retreats"), std::string::npos) << log;
  }
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
}

// Conservative occlusion through the processes: the hand behind the panel
// (config/scenarios/occluded-approach.yaml) is never in view; with perception.occlusion:
// conservative the panel's hidden segment reaches the forearm's sensing volume and pushes the
// arm into cap mode, and the status and proxguardctl count the hidden points; with ignore the
// daemon sees nothing (docs/perception.md, "Occlusion").
TEST(Daemon, ConservativeOcclusionCountsHiddenPointsAndCaps) {
  const std::string scenario =
      "sensor.sim.scenario=" + (test::source_dir() / "config/scenarios/occluded-approach.yaml").string();
  {
    Cell cell(sim_cell(
        {"sensor.sim.loop=false", scenario, "perception.occlusion=conservative", "ssm.enabled=false"}));
    ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
    ASSERT_TRUE(cell.wait_status(
        [](const nlohmann::json& s) {
          return s["mode"] == "cap" && s["hidden_points"].get<std::uint64_t>() > 0;
        },
        30s * kSanitizerSlowdown))
        << join(cell.mode_sequence()) << "\n"
        << cell.status().dump() << "\n"
        << cell.daemon().log();
    const auto s = cell.status();
    // (The two counts are separate atomics of the latest frame: no order between them is asserted.)
    EXPECT_GT(s["obstacle_points"].get<std::uint64_t>(), 0U) << s.dump();
    const auto r = ctl(cell, {"status"});
    EXPECT_EQ(r.rc, 0) << r.out;
    EXPECT_NE(r.out.find(" hidden), min distance"), std::string::npos) << r.out;
  }
  Cell cell(
      sim_cell({"sensor.sim.loop=false", scenario, "perception.occlusion=ignore", "ssm.enabled=false"}));
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  // 60 frames (2 s) in normal mode: the panel is outside every sensing volume, the hand hidden.
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["frames"]["processed"].get<std::uint64_t>() >= 60; },
      30s * kSanitizerSlowdown))
      << cell.daemon().log();
  const auto s = cell.status();
  EXPECT_EQ(s["hidden_points"].get<std::uint64_t>(), 0U) << s.dump();
  EXPECT_EQ(s["cap_entries"].get<std::uint64_t>(), 0U) << s.dump();
}

// Every proxguardctl command against the running daemon.
TEST(Daemon, ProxguardctlCommandsAgainstTheRunningDaemon) {
  Cell cell(sim_cell({"sensor.sim.loop=true"}));
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] != "starting"; }, 20s))
      << cell.daemon().log();
  auto r = ctl(cell, {"status"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("sim"), std::string::npos) << r.out;
  r = ctl(cell, {"status", "--json"});
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << r.out;
  for (const char* key : {"mode", "uptime_s", "frames", "deadline", "latency_us", "sensor", "link", "params",
                          "obstacle_points", "min_distance_m", "joints", "threads"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["threads"].size(), 5U);
  r = ctl(cell, {"get", "kshp"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("1.2"), std::string::npos) << r.out;

  r = ctl(cell, {"set", "kshp", "0.8"});
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_NE(r.out.find("must be >= 1.0"), std::string::npos) << r.out;
  r = ctl(cell, {"set", "kshp", "1.3"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["params"]["kshp"] == 1.3; }, 2s));
  r = ctl(cell, {"set", "sensing_range", "0.5"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["params"]["sensing_range_m"] == 0.5; }, 2s));
  r = ctl(cell, {"reload"});
  EXPECT_EQ(r.rc, 0) << r.out;  // the file is valid; the --set values of the command line stay

  r = ctl(cell, {"hold"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "hold"; }, 3s));
  EXPECT_EQ(cell.status()["hold_reason"], "operator");
  r = ctl(cell, {"resume"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] != "hold"; }, 5s));

  const auto rec = cell.dir().path() / "rec";
  r = ctl(cell, {"record", "start", rec.string()});
  EXPECT_EQ(r.rc, 0) << r.out;
  std::this_thread::sleep_for(1s);
  r = ctl(cell, {"record", "stop"});
  EXPECT_EQ(r.rc, 0) << r.out;
  std::ifstream index(rec / "INDEX.txt");
  int lines = 0;
  for (std::string line; std::getline(index, line);) {
    EXPECT_EQ(line.rfind("d-", 0), 0U) << line;
    EXPECT_TRUE(std::filesystem::exists(rec / line)) << line;
    ++lines;
  }
  EXPECT_GT(lines, 10 / kSanitizerSlowdown);  // 1 s of frames (30 Hz; slower under a sanitizer)
  EXPECT_TRUE(std::filesystem::exists(rec / "frames.csv"));

  const auto png = cell.dir().path() / "snap.png";
  const auto ply = cell.dir().path() / "snap.ply";
  r = ctl(cell, {"snapshot", "--png", png.string(), "--ply", ply.string()});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_GT(std::filesystem::file_size(png), 1000U);
  std::ifstream plyin(ply);
  std::string header;
  for (std::string line; std::getline(plyin, line) && line != "end_header";) header += line + "\n";
  EXPECT_NE(header.find("element vertex 76800"), std::string::npos);  // 320 x 240 after decimation
  {
    // The snapshot's frame was classified with its per-pixel outputs (the daemon's other frames
    // store none): the rendered arm gives manipulator points with finite coordinates and a
    // cylinder index (or the self-filter's kBodyCapsule); a snapshot of a summary-only frame
    // would hold the initial 'invalid'.
    std::vector<char> body(76800 * 14);
    plyin.read(body.data(), static_cast<std::streamsize>(body.size()));
    ASSERT_EQ(plyin.gcount(), static_cast<std::streamsize>(body.size()));
    int manipulator = 0, bad = 0;
    for (std::size_t i = 0; i < 76800; ++i) {
      const char* v = body.data() + 14 * i;
      float xyz[3];
      std::memcpy(xyz, v, sizeof(xyz));
      if (v[12] != 1) continue;  // Label::kManipulator
      ++manipulator;
      bad += !(std::isfinite(xyz[0]) && std::isfinite(xyz[1]) && std::isfinite(xyz[2])) ||
             (static_cast<unsigned char>(v[13]) >= kMaxCylinders &&
              static_cast<unsigned char>(v[13]) != kBodyCapsule);
    }
    EXPECT_GT(manipulator, 100);
    EXPECT_EQ(bad, 0);
  }

  r = ctl(cell, {"watch", "--count", "1"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("fps"), std::string::npos) << r.out;
  r = ctl(cell, {"frobnicate"});
  EXPECT_EQ(r.rc, 2) << r.out;

  // A peer outside the control group (nobody, no supplementary groups) may read, not change.
  if (::geteuid() == 0) {
    std::filesystem::permissions(cell.socket(), std::filesystem::perms::all);  // let nobody connect at all
    r = ctl(cell, {"status"}, true);
    EXPECT_EQ(r.rc, 0) << r.out;
    r = ctl(cell, {"set", "kshp", "1.5"}, true);
    EXPECT_EQ(r.rc, 1) << r.out;
    EXPECT_NE(r.out.find("permission denied"), std::string::npos) << r.out;
    EXPECT_DOUBLE_EQ(cell.status()["params"]["kshp"].get<double>(), 1.3);
  }
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
  r = ctl(cell, {"status"});
  EXPECT_EQ(r.rc, 3) << r.out;  // daemon unreachable
}

// Prometheus metrics on loopback when enabled (and no TCP listener otherwise).
TEST(Daemon, PrometheusMetricsOnLoopback) {
  const int port = 20000 + static_cast<int>(::getpid() % 20000);
  Cell cell(
      sim_cell({"sensor.sim.loop=true", "metrics.enabled=true", "metrics.port=" + std::to_string(port)}));
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] != "starting"; }, 20s))
      << cell.daemon().log();
  std::this_thread::sleep_for(500ms);
  Process curl({"/usr/bin/curl", "-s", "http://127.0.0.1:" + std::to_string(port) + "/metrics"},
               cell.dir().path() / "curl.log");
  ASSERT_EQ(curl.wait(20s), 0);
  const std::string text = curl.log();
  EXPECT_NE(text.find("proxguard_frames_received_total"), std::string::npos) << text;
  EXPECT_NE(text.find("_bucket{le=\"+Inf\"}"), std::string::npos) << text;
  EXPECT_NE(text.find("proxguard_mode{mode=\""), std::string::npos) << text;
}

}  // namespace
}  // namespace proxguard::test
