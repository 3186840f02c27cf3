// Fault injection with real processes: proxguardd and proxguard-pxi-sim over
// loopback TCP, with faults injected by the simulator (--fault ...), by the sensor source (a
// generated fakenect dump with a gap and an end), by a competing SCHED_FIFO load on the classify
// CPU, and by bad reconfiguration requests. Each test states the safe behaviour it asserts.
// Bounds are in frames/cycles or generous waits; nothing asserts on elapsed time.
// GCC 12 reports false "potential null pointer dereference" inside nlohmann::json::value().
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>
#include <sched.h>

#include <cmath>
#include <fstream>
#include <set>

#include "proxguard/perception/recording.hpp"
#include "support/cell.hpp"

namespace proxguard::test {
namespace {

CellOptions cell_with(std::vector<std::string> sets, std::vector<std::string> sim_args = {}) {
  CellOptions o;
  o.daemon_sets = std::move(sets);
  o.sim_args = std::move(sim_args);
  return o;
}

// monitor.max_tracking_error_rad of config/proxguard.yaml; the joints' velocity limit is 1.5 rad/s.
constexpr double kMaxTrackingErrorRad = 0.25;

bool running(const nlohmann::json& s) { return s["mode"] == "normal" || s["mode"] == "cap"; }

std::string timeline(const std::vector<nlohmann::json>& samples) {
  std::string out;
  std::string last;
  for (const auto& s : samples) {
    const std::string m = s.value("mode", "") + "/" + s.value("hold_reason", "") +
                          (s["link"]["connected"].get<bool>() ? "/up" : "/down");
    if (m != last) out += (out.empty() ? "" : " -> ") + m;
    last = m;
  }
  return out;
}

// A fakenect-format dump: one 640x480 depth file (every sample `raw`), referenced by INDEX.txt
// lines at the given wall times through symbolic links (fakenect and the replay source open each
// name; one real file keeps the folder small).
void write_dump(const std::filesystem::path& dir, const std::vector<double>& times_s, std::uint16_t raw) {
  std::filesystem::create_directories(dir);
  const auto data = dir / "depth.bin";
  {
    std::ofstream out(data, std::ios::binary);
    out << "P5 640 480 65535\n";
    const std::vector<std::uint16_t> samples(640 * 480, raw);  // little-endian host = fakenect order
    out.write(reinterpret_cast<const char*>(samples.data()),
              static_cast<std::streamsize>(samples.size() * 2));
  }
  std::ofstream index(dir / "INDEX.txt");
  for (std::size_t i = 0; i < times_s.size(); ++i) {
    const std::string name =
        recording::depth_file_name(1000.0 + times_s[i], static_cast<std::uint32_t>(i * 2'000'000));
    std::filesystem::create_symlink(data, dir / name);
    index << name << "\n";
  }
}

std::vector<double> frame_times(int frames, double start_s, double fps = 30.0) {
  std::vector<double> t;
  for (int i = 0; i < frames; ++i) t.push_back(start_s + i / fps);
  return t;
}

// ---- PXI link ---------------------------------------------------------------------------------

// Safe behaviour: the simulator dies (SIGKILL) -> hold at once: every status sample that shows
// the link down, from the second one on (one 30 ms poll = about one 33 ms cycle), shows `hold`
// with reason link-down. Restart -> reconnect, resume, and the new simulator never receives a
// command computed for the old session (it logs `rejected command` for those).
TEST(DaemonFaults, PxiKilledHoldsWithinOneCycleAndResumesWithoutStaleCommands) {
  Cell cell(cell_with({"sensor.sim.loop=true", "link.reconnect_min_s=0.05", "link.reconnect_max_s=0.2"}));
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  const std::size_t before = cell.samples().size();
  cell.sim().kill_hard();
  ASSERT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return !s["link"]["connected"].get<bool>(); }, 5s));
  std::this_thread::sleep_for(300ms);  // let the poller take several samples while the link is down
  cell.start_sim();
  ASSERT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["link"]["reconnects"].get<int>() >= 1; }, 15s))
      << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status(running, 10s)) << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["link_detail"]["commands_sent"].get<int>() > 60; }, 10s))
      << cell.status().dump() << "\n"
      << cell.daemon().log();
  const auto samples = cell.samples();
  int down = 0;
  for (std::size_t i = before; i < samples.size(); ++i) {
    if (samples[i]["link"]["connected"].get<bool>()) {
      if (down > 0) break;  // back up: the outage is over
      continue;
    }
    ++down;
    if (down >= 2) {
      EXPECT_EQ(samples[i]["mode"], "hold") << "sample " << down << " of the outage: " << timeline(samples);
      EXPECT_EQ(samples[i]["hold_reason"], "link-down") << timeline(samples);
    }
  }
  EXPECT_GE(down, 3) << "the poller should have seen the outage: " << timeline(samples);
  EXPECT_EQ(cell.sim().log().find("rejected command"), std::string::npos) << cell.sim().log();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
}

// Safe behaviour: a PXI whose replies arrive 2 s late (longer than link.connect_timeout_s) never
// completes the handshake: the daemon never leaves hold, sends no command, counts the failures as
// link errors, and keeps trying.
TEST(DaemonFaults, PxiDelayedRepliesNeverLeaveHold) {
  Cell cell(cell_with({"sensor.sim.loop=true", "link.reconnect_min_s=0.05", "link.reconnect_max_s=0.2"},
                      {"--fault", "delay-ms=2000"}));
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  EXPECT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["link"]["errors"].get<int>() >= 2; }, 15s))
      << cell.daemon().log();
  cell.stop_poller();
  const auto s = cell.status();
  EXPECT_EQ(u64(s["link_detail"]["commands_sent"]), 0U);
  EXPECT_FALSE(s["link"]["connected"].get<bool>());
  for (const auto& x : cell.samples()) EXPECT_FALSE(running(x)) << timeline(cell.samples());
  // Never connected: still "starting" (nothing was ever commanded) or "hold".
  EXPECT_TRUE(s["mode"] == "starting" || s["mode"] == "hold") << s.dump();
  EXPECT_NE(s["hold_reason"], "none") << s.dump();
  EXPECT_TRUE(cell.daemon().alive());
}

// Safe behaviour: corrupted (one bit flipped) and truncated (half a frame) frames from the PXI
// are rejected by the CRC/length checks and counted as decode errors; the decoder resynchronises
// on the next magic, so the link stays (or comes back) up and commands keep flowing.
void expect_resynchronised(const std::string& fault) {
  Cell cell(cell_with({"sensor.sim.loop=true", "link.reconnect_min_s=0.05", "link.reconnect_max_s=0.2"},
                      {"--fault", fault}));
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["link_detail"]["decode_errors"].get<int>() >= 5; }, 20s))
      << fault << "\n"
      << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status(running, 10s)) << fault << ": " << timeline(cell.samples());
  const auto a = cell.status();
  // 30 more commands (about 1 s of frames) after the errors began: the stream goes on.
  ASSERT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) {
        return u64(s["link_detail"]["commands_sent"]) >= u64(a["link_detail"]["commands_sent"]) + 30 &&
               u64(s["link_detail"]["decode_errors"]) > u64(a["link_detail"]["decode_errors"]);
      },
      15s))
      << fault << ": " << cell.status().dump();
  const auto b = cell.status();
  EXPECT_TRUE(running(b)) << fault << ": " << timeline(cell.samples());
  EXPECT_TRUE(b["link"]["connected"].get<bool>());
  for (const auto& q : b["joints"]["measured"]) EXPECT_TRUE(std::isfinite(q.get<double>()));
  EXPECT_EQ(cell.sim().log().find("rejected command"), std::string::npos) << cell.sim().log();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << fault;
}

TEST(DaemonFaults, PxiCorruptFramesAreCountedAndTheStreamResynchronises) {
  expect_resynchronised("corrupt-every=7");
}

TEST(DaemonFaults, PxiTruncatedFramesAreCountedAndTheStreamResynchronises) {
  expect_resynchronised("truncate-every=7");
}

// Safe behaviour: a PXI speaking another protocol version is refused at the first frame; the
// daemon never leaves hold, sends no command, counts the errors, and keeps serving status.
TEST(DaemonFaults, PxiWrongProtocolVersionNeverLeavesHold) {
  Cell cell(cell_with({"sensor.sim.loop=true", "link.reconnect_min_s=0.05", "link.reconnect_max_s=0.2"},
                      {"--fault", "version=2"}));
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["link_detail"]["decode_errors"].get<int>() >= 3; }, 15s))
      << cell.daemon().log();
  cell.stop_poller();
  const auto s = cell.status();
  EXPECT_GE(s["link"]["errors"].get<int>(), 3);
  EXPECT_EQ(u64(s["link_detail"]["commands_sent"]), 0U);
  EXPECT_FALSE(s["link"]["connected"].get<bool>());
  for (const auto& x : cell.samples()) EXPECT_FALSE(running(x)) << timeline(cell.samples());
  EXPECT_TRUE(s["mode"] == "starting" || s["mode"] == "hold") << s.dump();
  EXPECT_NE(s["hold_reason"], "none") << s.dump();
  EXPECT_TRUE(cell.daemon().alive());
}

// Safe behaviour: joint states with NaN are rejected by the decoder (counted), never reach the
// controller (the measured joints stay finite), and the good states keep the loop running.
TEST(DaemonFaults, PxiNanJointStatesAreRejected) {
  Cell cell(cell_with({"sensor.sim.loop=true"}, {"--fault", "nan-every=5"}));
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["link_detail"]["decode_errors"].get<int>() >= 10; }, 20s))
      << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status(running, 10s)) << timeline(cell.samples());
  cell.stop_poller();
  for (const auto& x : cell.samples()) {
    for (const auto& q : x["joints"]["measured"]) ASSERT_TRUE(std::isfinite(q.get<double>())) << x.dump();
    for (const auto& q : x["joints"]["commanded"]) ASSERT_TRUE(std::isfinite(q.get<double>())) << x.dump();
  }
  EXPECT_TRUE(cell.daemon().alive());
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
}

// Safe behaviour: a PXI that takes the commands but does not move the arm (a stuck drive: joint
// state and heartbeats go on) is caught by the tracking supervision: hold with reason tracking
// while the command is still within monitor.max_tracking_error_rad (+ the two steps of the
// fault's two cycles) of the measured pose, never further, however long the drive is stuck;
// the daemon stays up, and once the drive follows again it resumes from where the arm is.
TEST(DaemonFaults, PxiNotFollowingHoldsOnTrackingErrorAndResumes) {
  const std::string freeze_ms = std::to_string(8000 * kSanitizerSlowdown);
  // Without the speed-and-separation supervisor, whose stops near the paper demo's ball would
  // hold the arm (a held arm that does not move cannot show a tracking error).
  Cell cell(cell_with({"sensor.sim.loop=true", "ssm.enabled=false"},
                      {"--fault", "freeze-after=1", "--fault", "freeze-for-ms=" + freeze_ms}));
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["hold_reason"] == "tracking"; }, 30s))
      << timeline(cell.samples()) << "\n"
      << cell.status().dump();
  const auto at_fault = cell.status();
  EXPECT_GE(u64(at_fault["tracking"]["faults"]), 1U) << at_fault.dump();
  // Resumes once the drive follows again (the sim's log says when) and stays healthy.
  ASSERT_TRUE(wait_for([&] { return cell.sim().log().find("following commands again") != std::string::npos; },
                       60000ms))
      << cell.sim().log();
  const std::uint64_t faults_after_freeze = u64(cell.status()["tracking"]["faults"]);
  ASSERT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return running(s) && s["hold_reason"] == "none"; }, 30s))
      << timeline(cell.samples());
  // Two more scenario loops' worth of frames with a drive that follows.
  const std::uint64_t processed = u64(cell.status()["frames"]["processed"]);
  ASSERT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) {
        return u64(s["frames"]["processed"]) >= processed + 200 / kSanitizerSlowdown;
      },
      60s));
  cell.stop_poller();
  const auto end = cell.status();
  if (kSanitizerSlowdown == 1) {
    // A drive that follows never trips the supervision (the sanitized, starved simulator may).
    EXPECT_EQ(u64(end["tracking"]["faults"]), faults_after_freeze) << timeline(cell.samples());
  }
  const double bound = kMaxTrackingErrorRad + 2 * 1.5 / 30.0 + 0.02;
  EXPECT_LE(end["tracking"]["max_error_rad"].get<double>(), bound) << end.dump();
  for (const auto& x : cell.samples()) {
    const auto& m = x["joints"]["measured"];
    const auto& c = x["joints"]["commanded"];
    if (m.size() != c.size()) continue;
    for (std::size_t j = 0; j < m.size(); ++j) {
      ASSERT_LE(std::abs(m[j].get<double>() - c[j].get<double>()), bound) << x.dump();
    }
  }
  EXPECT_TRUE(cell.daemon().alive());
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
}

// ---- Sensor ------------------------------------------------------------------------------------

// Safe behaviour: the replay stalls (a 1.5 s gap in the recording) -> hold with reason
// sensor-stall, resume when frames flow again; the recording ends (no loop) -> hold again, the
// source reports the end, the daemon stays up and keeps serving status.
TEST(DaemonFaults, SensorStallHoldsResumesAndEndHolds) {
  TempDir dump;
  auto times = frame_times(180, 0.0);                      // 6 s of frames
  const auto more = frame_times(120, times.back() + 1.5);  // 1.5 s gap, then 4 s more
  times.insert(times.end(), more.begin(), more.end());
  write_dump(dump.path() / "rec", times, 2047);  // 2047: no reading (an empty scene)
  Cell cell(cell_with({"sensor.source=replay", "sensor.replay.path=" + (dump.path() / "rec").string(),
                       "sensor.replay.loop=false"}));
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  EXPECT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["hold_reason"] == "sensor-stall"; }, 10s))
      << timeline(cell.samples());
  const auto stalled = cell.status();
  EXPECT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) {
        return running(s) && u64(s["frames"]["received"]) > u64(stalled["frames"]["received"]);
      },
      10s))
      << timeline(cell.samples());
  EXPECT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["source_detail"]["ended"].get<bool>(); }, 15s))
      << timeline(cell.samples());
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["mode"] == "hold" && s["hold_reason"] == "sensor-stall"; }, 5s))
      << timeline(cell.samples());
  // Every frame of the recording arrived (frames the pipeline had no buffer for count as
  // dropped), and every one leaves the pipeline: processed or dropped, none lost in flight.
  const bool settled = cell.wait_status(
      [&](const nlohmann::json& st) {
        return u64(st["frames"]["received"]) == times.size() &&
               u64(st["frames"]["received"]) == u64(st["frames"]["processed"]) + u64(st["frames"]["dropped"]);
      },
      5s);
  // After the last frame the sensor is stalled for good: hold (again, if the last frames' late
  // processing had briefly resumed the pipeline).
  EXPECT_TRUE(cell.wait_status([](const nlohmann::json& st) { return st["mode"] == "hold"; }, 5s))
      << timeline(cell.samples());
  const auto s = cell.status();
  ASSERT_FALSE(s.is_null()) << "the daemon must keep serving status after the end";
  EXPECT_TRUE(settled) << s.dump() << "\n" << cell.daemon().log();
  EXPECT_EQ(u64(s["frames"]["received"]), times.size());
  EXPECT_EQ(u64(s["frames"]["received"]), u64(s["frames"]["processed"]) + u64(s["frames"]["dropped"]));
  EXPECT_TRUE(cell.daemon().alive());
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
  // The gap is a fault: a warning and the black box (the last cycle records).
  const std::string log = cell.daemon().log();
  const auto gap = log.find(" warning hold: sensor-stall");
  ASSERT_NE(gap, std::string::npos) << log;
  EXPECT_NE(log.find("   frame ", gap), std::string::npos) << "no black box after the stall\n" << log;
}

// The end of a scenario (sensor.sim.loop false) is expected, not a fault: the hold is one info
// line naming the ended source, and no black box (cycle records) is logged.
TEST(DaemonFaults, EndOfTheScenarioIsOneInfoLineWithoutTheBlackBox) {
  Cell cell(cell_with({"sensor.sim.loop=false"}));
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) {
        return s["source_detail"]["ended"].get<bool>() && s["mode"] == "hold" &&
               s["hold_reason"] == "sensor-stall";
      },
      30s))
      << timeline(cell.samples());
  EXPECT_TRUE(wait_for(
      [&] {
        return cell.daemon().log().find(" info hold: sensor-stall: the sim source ended") !=
               std::string::npos;
      },
      5s))
      << cell.daemon().log();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
  const std::string log = cell.daemon().log();
  EXPECT_EQ(log.find("   frame "), std::string::npos) << "a black box at the end of the scenario\n" << log;
  EXPECT_EQ(log.find(" warning hold: sensor-stall"), std::string::npos) << log;
}

// Safe behaviour: the Kinect disappears (the freenect source through Debian's fakenect: at the
// end of its recording freenect_process_events returns -1, as libusb does for an unplugged
// device, and a reopened fakenect never delivers again: a device that does not come back) ->
// hold with reason sensor-stall, the device is reported lost, and the source retries with
// exponential back-off, 0.1 s doubling up to the 2 s cap, while the daemon stays up and stops
// cleanly. (Resuming after the device returns cannot be produced with fakenect; the resume
// after a sensor stall is SensorStallHoldsAndResumes, on the replay source.)
TEST(DaemonFaults, FreenectDeviceLostHoldsAndReconnectsWithBackoff) {
  if (!have_fakenect()) GTEST_SKIP() << "Debian's fakenect library is not installed (" << kFakenectLib << ")";
  TempDir dump;
  const auto times = frame_times(150, 0.0);
  write_dump(dump.path() / "rec", times, 2047);
  CellOptions o = cell_with({"sensor.source=freenect"});
  o.daemon_env = {"LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/fakenect",
                  "FAKENECT_PATH=" + (dump.path() / "rec").string()};
  Cell cell(o);
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  EXPECT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return u64(s["source_detail"]["errors"]) >= 1; }, 20s))
      << cell.daemon().log();
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return s["mode"] == "hold" && s["hold_reason"] == "sensor-stall"; }, 5s))
      << timeline(cell.samples());
  // Attempts after 0.1 + 0.2 + 0.4 + 0.8 + 1.6 s of back-off; the sixth waits the 2 s cap.
  EXPECT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return u64(s["source_detail"]["reconnect_attempts"]) >= 6; }, 15s))
      << cell.status().dump();
  cell.stop_poller();
  const auto s = cell.status();
  EXPECT_EQ(u64(s["frames"]["received"]), times.size()) << s.dump();
  EXPECT_FALSE(s["source_detail"]["ended"].get<bool>()) << "a lost device is not the end of a stream";
  EXPECT_EQ(s["mode"], "hold");
  // The back-off seen by the poller (every 20 ms): never decreasing while no frame arrives,
  // each value 0.1 s * 2^k, reaching the cap, and the wait before attempt k + 1 is
  // min(0.1 s * 2^k, 2 s): a fixed retry interval or an uncapped one fails here.
  std::int64_t last = 0;
  std::set<std::int64_t> seen;
  for (const auto& sample : cell.samples()) {
    if (!sample.contains("source_detail")) continue;
    const auto b = sample["source_detail"]["backoff_ms"].get<std::int64_t>();
    if (b == 0) continue;  // before the device was lost
    EXPECT_GE(b, last) << "back-off decreased without a frame";
    last = b;
    seen.insert(b);
  }
  const std::set<std::int64_t> allowed{100, 200, 400, 800, 1600, 2000};
  for (const auto b : seen) EXPECT_TRUE(allowed.count(b) == 1) << "unexpected back-off " << b << " ms";
  EXPECT_TRUE(seen.count(800) == 1 && seen.count(1600) == 1 && seen.count(2000) == 1)
      << "the back-off must double up to the 2 s cap";
  EXPECT_GE(u64(s["source_detail"]["reconnect_attempts"]), u64(s["source_detail"]["reconnects"]));
  EXPECT_TRUE(cell.daemon().alive());
  cell.daemon().signal(SIGTERM);  // during a back-off wait: the stop must not wait for it
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
}

// ---- Overload ----------------------------------------------------------------------------------

// A SCHED_FIFO busy loop at priority 80 on CPU 1 for 3 s (above capture, classify and control;
// below the link, which must keep answering heartbeats), with the daemon started with `sets`:
// waits for `reason` in the status, then for the recovery; returns the deadline misses counted
// over the overload, or -1 when the test cannot run here (the caller skips).
std::int64_t overload_cpu1(const std::vector<std::string>& sets, const std::string& reason,
                           std::string& why) {
  if (sysconf(_SC_NPROCESSORS_ONLN) < 2) {
    why = "needs CPU 1 (the hot path's CPU of the default config)";
    return -1;
  }
  {
    sched_param p{};
    p.sched_priority = 1;
    if (sched_setscheduler(0, SCHED_FIFO, &p) != 0) {
      why = "SCHED_FIFO not permitted here";
      return -1;
    }
    p.sched_priority = 0;
    sched_setscheduler(0, SCHED_OTHER, &p);
  }
  if (!std::filesystem::exists("/usr/bin/stress-ng")) {
    why = "stress-ng not installed";
    return -1;
  }
  if (kSanitizerSlowdown != 1) {
    // The sanitized daemon runs with a stretched deadline (sanitizer_daemon_sets) that a 3 s
    // stall does not exceed often enough for K consecutive misses; deadline accounting is a
    // timing behaviour, checked by this test in the plain build.
    why = "deadline accounting under overload is tested in the non-sanitizer build";
    return -1;
  }
  std::vector<std::string> all = {"sensor.sim.loop=true"};
  all.insert(all.end(), sets.begin(), sets.end());
  Cell cell(cell_with(all));
  // The PXI simulator stands for a machine of its own: keep it off the CPU the load takes, or it
  // stops streaming joint states and the daemon holds (rightly) for state-stale instead.
  cpu_set_t cpu0;
  CPU_ZERO(&cpu0);
  CPU_SET(0, &cpu0);
  EXPECT_EQ(sched_setaffinity(cell.sim().pid(), sizeof cpu0, &cpu0), 0);
  EXPECT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  const auto before = cell.status();
  bool fifo = false;
  for (const auto& t : before["threads"]) fifo = fifo || t["policy"] == "fifo";
  Process stress({"/usr/bin/stress-ng", "--cpu", "1", "--taskset", "1", "--sched", "fifo", "--sched-prio",
                  "80", "--timeout", "3s", "--quiet"},
                 cell.dir().path() / "stress.log");
  EXPECT_TRUE(cell.wait_status([&](const nlohmann::json& s) { return s["hold_reason"] == reason; }, 15s))
      << "threads fifo: " << fifo << "; " << timeline(cell.samples()) << "\n"
      << stress.log();
  EXPECT_EQ(stress.wait(20s), 0) << stress.log();
  EXPECT_TRUE(cell.wait_status(running, 15s)) << timeline(cell.samples());
  const auto after = cell.status();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
  return static_cast<std::int64_t>(u64(after["deadline"]["misses"]) - u64(before["deadline"]["misses"]));
}

// Safe behaviour: with capture on CPU 0, frames keep arriving while classify and control on
// CPU 1 are starved -> deadline misses counted, hold after K (monitor.hold_after_consecutive_misses)
// consecutive misses with reason deadline-misses, and recovery once the load stops.
TEST(DaemonFaults, OverloadOnTheClassifyCpuHoldsAndRecovers) {
  std::string why;
  const std::int64_t misses =
      overload_cpu1({"realtime.capture.cpu=0", "realtime.classify.priority=70"}, "deadline-misses", why);
  if (misses < 0) GTEST_SKIP() << why;
  EXPECT_GE(misses, 3);  // monitor.hold_after_consecutive_misses of the default config
}

// With the default placement the whole hot path (capture too) is on CPU 1: the same overload
// stops the frames, so the monitor (on CPU 0) holds for the sensor stall; a frame that was never
// received is not a deadline miss. The daemon recovers once the load stops.
TEST(DaemonFaults, OverloadOnTheHotPathCpuHoldsForTheSensorStallAndRecovers) {
  std::string why;
  const std::int64_t misses = overload_cpu1({}, "sensor-stall", why);
  if (misses < 0) GTEST_SKIP() << why;
  EXPECT_LE(misses, 1);  // at most the frame in flight when the load began
}

// ---- Bad reconfiguration during cap --------------------------------------------------------------

// Safe behaviour: while in cap, a broken YAML on reload and out-of-range values are rejected
// with the reason, the parameters (and their version) do not change, no frame is dropped.
TEST(DaemonFaults, BadReconfigurationDuringCapChangesNothing) {
  TempDir dir;
  const auto config = dir.path() / "proxguard.yaml";
  copy_source_config(config);
  CellOptions o = cell_with({"sensor.sim.loop=true"});
  o.config = config;
  Cell cell(o);
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "cap"; }, 25s))
      << cell.daemon().log();
  const auto before = cell.status();
  const std::vector<nlohmann::json> bad = {
      {{"cmd", "set"}, {"key", "kshp"}, {"value", 0.8}},
      {{"cmd", "set"}, {"key", "kshp"}, {"value", "abc"}},
      {{"cmd", "set"}, {"key", "sensing_range"}, {"value", 0.1}},
      {{"cmd", "set"}, {"key", "sensing_range"}, {"value", 100.0}},
      {{"cmd", "set"}, {"key", "controller.cap_leave_frames"}, {"value", -3}},
  };
  for (const auto& r : bad) {
    const auto reply = cell.request(r);
    EXPECT_FALSE(reply.value("ok", true)) << r.dump() << " -> " << reply.dump();
    EXPECT_FALSE(reply.value("error", "").empty()) << r.dump() << " -> " << reply.dump();
  }
  std::ofstream(config, std::ios::app) << "perception: [broken\n";
  const auto reply = cell.request({{"cmd", "reload"}});
  EXPECT_FALSE(reply.value("ok", true)) << reply.dump();
  EXPECT_NE(reply.value("error", "").find("proxguard.yaml:"), std::string::npos) << reply.dump();
  const auto after = cell.status();
  EXPECT_EQ(after["params"], before["params"]);
  EXPECT_EQ(after["params_version"], before["params_version"]);
  EXPECT_EQ(u64(after["frames"]["dropped"]), u64(before["frames"]["dropped"]));
  // Frames keep being processed, and still none is dropped.
  const auto processed = u64(before["frames"]["processed"]);
  EXPECT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) { return u64(s["frames"]["processed"]) > processed + 30; }, 10s));
  EXPECT_EQ(u64(cell.status()["frames"]["dropped"]), u64(before["frames"]["dropped"]));
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
}

}  // namespace
}  // namespace proxguard::test
