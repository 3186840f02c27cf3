// Faults of the PXI's joint-state stream and of the link, with real processes: proxguardd and
// proxguard-pxi-sim over loopback TCP, the faults injected by the simulator (--fault ...), and
// every command the simulator receives logged by it (--command-log) so that the tests assert
// what the arm was told to do. The sensor replays an empty scene (no obstacle): the arm is
// commanded to stay at, or return to, its home pose. Every test asserts that no accepted
// command steps further than the joint's velocity limit x the segment time (+1e-6 rad) from
// the previous accepted command of the same session (the daemon never jumps).
// GCC 12 reports false "potential null pointer dereference" inside nlohmann::json::value().
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <map>

#include <cmath>
#include <fstream>
#include <sstream>

#include "proxguard/model/robot.hpp"
#include "proxguard/perception/recording.hpp"
#include "support/cell.hpp"

namespace proxguard::test {
namespace {

bool running(const nlohmann::json& s) { return s["mode"] == "normal" || s["mode"] == "cap"; }

std::string timeline(const std::vector<nlohmann::json>& samples) {
  std::string out, last;
  for (const auto& s : samples) {
    const std::string m = s.value("mode", "") + "/" + s.value("hold_reason", "");
    if (m != last) out += (out.empty() ? "" : " -> ") + m;
    last = m;
  }
  return out;
}

/// One line of proxguard-pxi-sim --command-log.
struct Logged {
  double t_s = 0.0;
  std::uint32_t session = 0, sequence = 0, state_sequence = 0;
  bool accepted = false, hold = false;
  double segment_s = 0.0;
  std::vector<double> q;
};

std::vector<Logged> read_log(const std::filesystem::path& path) {
  std::vector<Logged> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    std::stringstream ss(line);
    std::string f;
    std::vector<std::string> fields;
    while (std::getline(ss, f, ',')) fields.push_back(f);
    if (fields.size() < 8) continue;  // a line being written
    Logged l;
    l.t_s = std::stod(fields[0]);
    l.session = static_cast<std::uint32_t>(std::stoul(fields[1]));
    l.sequence = static_cast<std::uint32_t>(std::stoul(fields[2]));
    l.state_sequence = static_cast<std::uint32_t>(std::stoul(fields[3]));
    l.accepted = fields[4] == "1";
    l.hold = fields[5] == "1";
    l.segment_s = std::stod(fields[6]);
    for (std::size_t i = 7; i < fields.size(); ++i) l.q.push_back(std::stod(fields[i]));
    out.push_back(std::move(l));
  }
  return out;
}

RobotModel robot() { return load_robot(source_dir() / "config/robots/ss-arm-1.yaml"); }

/// Largest |q_k - q_{k-1}| / (v_max x segment) over consecutive accepted track commands of one
/// session (1 = exactly at the velocity limit); the worst pair is described in `where`.
double worst_step_ratio(const std::vector<Logged>& log, std::string& where) {
  const RobotModel m = robot();
  double worst = 0.0;
  const Logged* prev = nullptr;
  for (const auto& c : log) {
    if (!c.accepted || c.hold) continue;
    if (prev != nullptr && prev->session == c.session) {
      for (std::size_t j = 0; j < c.q.size() && j < prev->q.size(); ++j) {
        const double bound = m.limits[j].velocity_max_rad_s * c.segment_s + 1e-6;
        const double r = std::abs(c.q[j] - prev->q[j]) / bound;
        if (r > worst) {
          worst = r;
          where = "joint " + std::to_string(j) + ": " + std::to_string(prev->q[j]) + " -> " +
                  std::to_string(c.q[j]) + " (command " + std::to_string(c.sequence) + ", bound " +
                  std::to_string(bound) + " rad)";
        }
      }
    }
    prev = &c;
  }
  return worst;
}

void expect_steps_within_limits(const std::vector<Logged>& log) {
  std::string where;
  const double r = worst_step_ratio(log, where);
  EXPECT_LE(r, 1.0) << "a command step beyond v_max x segment time: " << where;
}

/// Accepted commands computed from the same joint state (the stream's newest when it stopped).
std::size_t most_commands_from_one_state(const std::vector<Logged>& log) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> per_state;
  std::size_t most = 0;
  for (const auto& c : log) {
    if (!c.accepted || c.hold) continue;
    most = std::max(most, ++per_state[{c.session, c.state_sequence}]);
  }
  return most;
}

/// An empty scene (every sample "no reading") as a fakenect dump of 300 frames at 30 Hz.
std::filesystem::path empty_scene(const TempDir& dir, int frames = 300) {
  const auto rec = dir.path() / "rec";
  std::filesystem::create_directories(rec);
  const auto data = rec / "depth.bin";
  {
    std::ofstream out(data, std::ios::binary);
    out << "P5 640 480 65535\n";
    const std::vector<std::uint16_t> samples(640 * 480, 2047);
    out.write(reinterpret_cast<const char*>(samples.data()),
              static_cast<std::streamsize>(samples.size() * 2));
  }
  std::ofstream index(rec / "INDEX.txt");
  for (int i = 0; i < frames; ++i) {
    const std::string name =
        recording::depth_file_name(1000.0 + i / 30.0, static_cast<std::uint32_t>(i) * 2'000'000U);
    std::filesystem::create_symlink(data, rec / name);
    index << name << "\n";
  }
  return rec;
}

struct Bench {
  TempDir dir;
  std::filesystem::path log = dir.path() / "commands.csv";
  std::filesystem::path scene = empty_scene(dir);
  CellOptions options(std::vector<std::string> faults, std::vector<std::string> extra_sets = {}) const {
    CellOptions o;
    o.daemon_sets = {"sensor.source=replay", "sensor.replay.path=" + scene.string(),
                     "sensor.replay.loop=true"};
    o.daemon_sets.insert(o.daemon_sets.end(), extra_sets.begin(), extra_sets.end());
    o.sim_args = {"--command-log", log.string()};
    for (const auto& f : faults) {
      o.sim_args.push_back("--fault");
      o.sim_args.push_back(f);
    }
    return o;
  }
};

bool sim_says(Cell& cell, const std::string& what, std::chrono::milliseconds timeout) {
  return wait_for([&] { return cell.sim().log().find(what) != std::string::npos; }, timeout);
}

// ---- implausible values -----------------------------------------------------------------------

// Safe behaviour: an impossible but finite joint state (joint J reported as `value` for 25
// states = 250 ms, the arm itself does not move) is never believed: hold with reason
// state-implausible, the controller never restarts from it, and after the glitch the arm is
// commanded on from where it is (no command steps beyond the velocity limit; the glitched joint
// stays within 0.05 rad of home).
void expect_glitch_rejected(int joint, const std::string& value) {
  Bench setup;
  Cell cell(setup.options({"glitch-after=300", "glitch-joint=" + std::to_string(joint),
                           "glitch-value=" + value, "glitch-count=25"}));
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  ASSERT_TRUE(sim_says(cell, "glitch begins", 20s)) << cell.sim().log();
  ASSERT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return u64(s["state"]["implausible"]) >= 1; }, 5s))
      << cell.status().dump();
  // Back to running after the glitch, then 60 more commands.
  ASSERT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return running(s) && s["hold_reason"] == "none"; }, 10s))
      << timeline(cell.samples());
  const auto sent = u64(cell.status()["link_detail"]["commands_sent"]);
  ASSERT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) { return u64(s["link_detail"]["commands_sent"]) >= sent + 60; }, 15s));
  cell.stop_poller();
  bool saw_reason = false;
  for (const auto& s : cell.samples()) saw_reason = saw_reason || s["hold_reason"] == "state-implausible";
  EXPECT_TRUE(saw_reason) << "the status never said state-implausible: " << timeline(cell.samples());
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
  // The simulator logs each command as it reads it, so the daemon's exit can precede the last
  // lines: wait until the log holds every command the daemon had sent when it was stopped (the
  // run up to the glitch, the hold and the 60 after it).
  std::vector<Logged> log;
  ASSERT_TRUE(wait_for(
      [&] {
        log = read_log(setup.log);
        return log.size() >= sent + 60;
      },
      5s * kSanitizerSlowdown))
      << "the command log holds " << log.size() << " commands, the daemon had sent at least " << sent + 60;
  expect_steps_within_limits(log);
  const double home = robot().home[joint];
  for (const auto& c : log) {
    if (!c.accepted || c.hold) continue;
    ASSERT_LE(std::abs(c.q[static_cast<std::size_t>(joint)] - home), 0.05)
        << "command " << c.sequence << " moved joint " << joint << " to "
        << c.q[static_cast<std::size_t>(joint)];
  }
}

TEST(DaemonStateFaults, JointReportedAtTwoPiIsImplausibleAndNeverBelieved) {
  expect_glitch_rejected(0, "6.283185307");
}

TEST(DaemonStateFaults, JointReportedAt1e300IsImplausibleAndNeverBelieved) {
  expect_glitch_rejected(3, "1e300");
}

// ---- stale states -----------------------------------------------------------------------------

// Safe behaviour: the newest joint state stops changing while the link stays up (heartbeats go
// on) -> hold with reason state-stale; at most 3 commands are ever computed from one state (the
// bound is 50 ms; a frame comes every 33 ms); the status says so.
void expect_stale_hold(const std::vector<std::string>& faults, const std::string& reason,
                       const char* counter) {
  Bench setup;
  Cell cell(setup.options(faults));
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status([&](const nlohmann::json& s) { return s["hold_reason"] == reason; }, 20s))
      << timeline(cell.samples()) << "\n"
      << cell.status().dump();
  const auto at = cell.status();
  EXPECT_TRUE(at["link"]["connected"].get<bool>()) << "heartbeats go on: the link is up";
  EXPECT_EQ(at["mode"], "hold");
  // It stays so (1 s more of frames), and the commands stop.
  const auto processed = u64(at["frames"]["processed"]);
  ASSERT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) { return u64(s["frames"]["processed"]) >= processed + 30; }, 10s));
  const auto later = cell.status();
  EXPECT_EQ(later["hold_reason"], reason) << later.dump();
  EXPECT_GE(u64(later["state"][counter]), 1U) << later.dump();
  EXPECT_LE(u64(later["link_detail"]["commands_sent"]), u64(at["link_detail"]["commands_sent"]) + 1)
      << later.dump();
  EXPECT_EQ(u64(later["deadline"]["misses"]), u64(at["deadline"]["misses"]))
      << "a hold is not a deadline miss";
  cell.stop_poller();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
  const auto log = read_log(setup.log);
  expect_steps_within_limits(log);
  // The age bound (50 ms, x kSanitizerSlowdown in sanitizer builds) over 33 ms frames, + 1.
  EXPECT_LE(most_commands_from_one_state(log), static_cast<std::size_t>(2 + 50 * kSanitizerSlowdown / 33));
}

TEST(DaemonStateFaults, StatesStopWhileHeartbeatsGoOnHoldsStateStale) {
  expect_stale_hold({"stop-states-after=300"}, "state-stale", "stale");
}

TEST(DaemonStateFaults, ReplayedOldStateFramesHoldStateStale) {
  expect_stale_hold({"replay-states-after=300"}, "state-stale", "stale");
}

TEST(DaemonStateFaults, ChangedJointCountHoldsWithItsReason) {
  expect_stale_hold({"joint-count-after=300"}, "state-joint-count", "joint_count");
}

// Safe behaviour: a reconnected PXI session that never streams joint states is reported as
// such: the link is up, hold with reason state-stale, no command is sent in it (none dropped as
// stale-session either), and no deadline miss is counted for it.
TEST(DaemonStateFaults, ReconnectedSessionWithoutStatesHoldsStateStale) {
  Bench setup;
  Cell cell(setup.options({"drop-after=300", "mute-after-reconnect=1"},
                          {"link.reconnect_min_s=0.05", "link.reconnect_max_s=0.2"}));
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) {
        return u64(s["link"]["reconnects"]) >= 1 && s["link"]["connected"].get<bool>() &&
               s["hold_reason"] == "state-stale";
      },
      20s))
      << timeline(cell.samples());
  const auto at = cell.status();
  const auto processed = u64(at["frames"]["processed"]);
  ASSERT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) { return u64(s["frames"]["processed"]) >= processed + 60; }, 10s));
  cell.stop_poller();
  const auto later = cell.status();
  if (later["link"]["connected"].get<bool>()) {
    EXPECT_EQ(later["hold_reason"], "state-stale") << later.dump();
  }
  EXPECT_EQ(u64(later["link_detail"]["dropped_stale_session"]), 0U) << later.dump();
  EXPECT_EQ(u64(later["deadline"]["misses"]), u64(at["deadline"]["misses"])) << later.dump();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
  const auto log = read_log(setup.log);
  ASSERT_FALSE(log.empty());
  const std::uint32_t first = log.front().session;
  for (const auto& c : log) EXPECT_EQ(c.session, first) << "a command in a session that streams no state";
  expect_steps_within_limits(log);
}

// ---- reconnects ---------------------------------------------------------------------------------

// Safe behaviour: the PXI reconnects with the arm displaced (moved 0.8 rad on joint 0 while the
// link was down): the controller restarts from the measured pose and the arm returns home (the
// operator's nominal pose is kept across the reconnect); the first command of the new session
// is one limited step from the displaced pose.
TEST(DaemonStateFaults, ReconnectAtADisplacedPoseReturnsHome) {
  Bench setup;
  Cell cell(setup.options({"drop-after=400", "displace-on-reconnect=0.8"},
                          {"link.reconnect_min_s=0.05", "link.reconnect_max_s=0.2"}));
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  ASSERT_TRUE(sim_says(cell, "displaced", 30s)) << cell.sim().log();
  const double home = robot().home[0];
  // The second session's commands reach home within 0.01 rad.
  const auto second_session_home = [&] {
    const auto log = read_log(setup.log);
    std::vector<std::uint32_t> sessions;
    for (const auto& c : log) {
      if (sessions.empty() || sessions.back() != c.session) sessions.push_back(c.session);
    }
    if (sessions.size() < 2) return false;
    for (const auto& c : log) {
      if (c.session == sessions[1] && c.accepted && !c.hold && std::abs(c.q[0] - home) < 0.01) return true;
    }
    return false;
  };
  EXPECT_TRUE(wait_for(second_session_home, 30000ms)) << "the arm did not return home after the reconnect";
  cell.stop_poller();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
  const auto log = read_log(setup.log);
  expect_steps_within_limits(log);
  std::uint32_t second = 0;
  for (const auto& c : log) {
    if (c.session != log.front().session) {
      second = c.session;
      // The first command of the new session starts from the displaced pose.
      EXPECT_NEAR(c.q[0], home + 0.8, 1.5 / 30.0 + 1e-6);
      break;
    }
  }
  ASSERT_NE(second, 0U) << "no second session";
}

// Safe behaviour: a PXI that hangs up right after its hello does not get reconnects at a fixed
// rate: the back-off (0.1 s doubling to 2 s) is reset only by a session that streamed states,
// so within 6 s there are at most 8 handshakes (0.1 + 0.2 + 0.4 + 0.8 + 1.6 + 2 s of waits).
TEST(DaemonStateFaults, PxiClosingAfterHelloKeepsTheBackoff) {
  Bench setup;
  Cell cell(setup.options({"close-after-hello=1"}));
  ASSERT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return u64(s["link"]["reconnects"]) >= 2; }, 20s))
      << cell.daemon().log();
  const auto start = std::chrono::steady_clock::now();
  const auto before = u64(cell.status()["link"]["reconnects"]);
  std::this_thread::sleep_for(6s);
  const auto after = u64(cell.status()["link"]["reconnects"]);
  const auto waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LE(after - before, 8U) << (after - before) << " handshakes in " << waited << " s";
  for (const auto& s : cell.samples()) EXPECT_FALSE(running(s)) << timeline(cell.samples());
  cell.stop_poller();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
}

// ---- flood ----------------------------------------------------------------------------------------

// Safe behaviour: the PXI floods the link with valid joint states (200 per 1 ms tick): the link
// thread reads at most its budget per 10 ms window (link_detail.flood_pauses counts the
// deferrals), the sustained flood holds with reason link-flood (the backlog also delays the
// heartbeat echoes, so the link may time out and reconnect: link-down), capture goes on (frames
// keep arriving), the status answers and SIGTERM exits 0.
TEST(DaemonStateFaults, LinkFloodHoldsWithALinkReasonAndStarvesNothing) {
  Bench setup;
  Cell cell(setup.options({"flood-after=300", "flood=200"}));
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["hold_reason"] == "link-flood"; }, 20s))
      << timeline(cell.samples()) << "\n"
      << cell.status().dump();
  const auto at = cell.status();
  EXPECT_GT(u64(at["link_detail"]["flood_pauses"]), 0U);
  const std::size_t first = cell.samples().size();
  const auto received = u64(at["frames"]["received"]);
  EXPECT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) { return u64(s["frames"]["received"]) >= received + 30; }, 10s))
      << "capture starved: " << cell.status().dump();
  cell.stop_poller();
  const auto samples = cell.samples();
  for (std::size_t i = first; i < samples.size(); ++i) {
    const auto& x = samples[i];
    if (!x["link_detail"]["flooded"].get<bool>()) continue;
    EXPECT_TRUE(x["hold_reason"] == "link-flood" || x["hold_reason"] == "link-down")
        << "while flooded: " << timeline(samples);
  }
  // Prompt: 5 s is generous for a stop that flushes one hold (it took 8.8 s under a flood that
  // starved CPU 0).
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(5s * kSanitizerSlowdown), 0) << cell.daemon().log();
  expect_steps_within_limits(read_log(setup.log));
}

// ---- sensor and recorder ------------------------------------------------------------------------

// Safe behaviour: unreadable replay frames (a FIFO, a zero-byte file, a file with a wrong
// header) neither block nor spin capture: each is counted (source_detail.bad_frames and
// errors), the source reports disconnected, the retries back off, the daemon holds with reason
// sensor-error, and every readable frame after them arrives.
TEST(DaemonSensorFaults, UnreadableReplayFramesAreCountedAndNeverBlockCapture) {
  TempDir dir;
  const auto rec = dir.path() / "rec";
  std::filesystem::create_directories(rec);
  const auto data = rec / "depth.bin";
  {
    std::ofstream out(data, std::ios::binary);
    out << "P5 640 480 65535\n";
    const std::vector<std::uint16_t> samples(640 * 480, 2047);
    out.write(reinterpret_cast<const char*>(samples.data()),
              static_cast<std::streamsize>(samples.size() * 2));
  }
  std::ofstream index(rec / "INDEX.txt");
  constexpr int kGood = 90;
  int i = 0;
  auto name_of = [&](int k) {
    return recording::depth_file_name(1000.0 + k / 30.0, static_cast<std::uint32_t>(k) * 2'000'000U);
  };
  for (; i < kGood; ++i) {
    std::filesystem::create_symlink(data, rec / name_of(i));
    index << name_of(i) << "\n";
  }
  ASSERT_EQ(::mkfifo((rec / name_of(i)).c_str(), 0600), 0);  // a FIFO: open() would block
  index << name_of(i++) << "\n";
  std::ofstream(rec / name_of(i)).close();  // zero bytes
  index << name_of(i++) << "\n";
  {
    std::ofstream bad(rec / name_of(i), std::ios::binary);
    bad << "P6 640 480 255\n" << std::string(640 * 480 * 3, 'x');  // a colour PPM, not depth
  }
  index << name_of(i++) << "\n";
  for (int k = 0; k < kGood; ++k, ++i) {
    std::filesystem::create_symlink(data, rec / name_of(i));
    index << name_of(i) << "\n";
  }
  index.close();
  CellOptions o;
  o.daemon_sets = {"sensor.source=replay", "sensor.replay.path=" + rec.string(), "sensor.replay.loop=false"};
  Cell cell(o);
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  ASSERT_TRUE(cell.wait_status(
      [&](const nlohmann::json& s) { return u64(s["frames"]["received"]) == 2 * kGood; }, 20s))
      << "capture blocked: " << cell.status().dump();
  cell.stop_poller();
  const auto s = cell.status();
  EXPECT_EQ(u64(s["source_detail"]["bad_frames"]), 3U) << s.dump();
  EXPECT_GE(u64(s["source_detail"]["errors"]), 3U) << s.dump();
  bool disconnected = false, sensor_error = false, back_off = false;
  for (const auto& x : cell.samples()) {
    disconnected = disconnected || !x["sensor"]["connected"].get<bool>();
    sensor_error = sensor_error || x["hold_reason"] == "sensor-error";
    back_off = back_off || u64(x["source_detail"]["backoff_ms"]) >= 200;
  }
  EXPECT_TRUE(disconnected) << "the source must report the errors: " << timeline(cell.samples());
  EXPECT_TRUE(sensor_error) << timeline(cell.samples());
  EXPECT_TRUE(back_off) << "retries must back off";
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
}

// Safe behaviour: a recording whose disk fills (a 1 MiB tmpfs: the second depth frame does not
// fit) is an error: logged at error level, shown in status (recording.error) and `record stop`
// replies ok: false naming the failure; the daemon goes on.
TEST(DaemonRecorderFaults, RecordingToAFullDiskIsAnError) {
  TempDir dir;
  const auto mnt = dir.path() / "small";
  std::filesystem::create_directories(mnt);
  if (::geteuid() != 0 ||
      std::system(("mount -t tmpfs -o size=1m tmpfs " + mnt.string() + " 2>/dev/null").c_str()) != 0) {
    GTEST_SKIP() << "needs root to mount a 1 MiB tmpfs";
  }
  struct Unmount {
    std::filesystem::path p;
    ~Unmount() {
      // (a failed umount leaves a 1 MiB tmpfs under the test's temporary folder: nothing to do)
      if (std::system(("umount " + p.string()).c_str()) != 0)
        std::fprintf(stderr, "umount %s failed\n", p.c_str());
    }
  } unmount{mnt};
  CellOptions o;
  o.daemon_sets = {"sensor.sim.loop=true"};
  Cell cell(o);
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  auto r = cell.request({{"cmd", "record"}, {"action", "start"}, {"dir", (mnt / "rec").string()}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  ASSERT_TRUE(cell.wait_status(
      [](const nlohmann::json& s) { return !s["recording"]["error"].get<std::string>().empty(); }, 10s))
      << cell.status().dump();
  const auto st = cell.status();
  EXPECT_NE(st["recording"]["error"].get<std::string>().find("write failed"), std::string::npos) << st.dump();
  r = cell.request({{"cmd", "record"}, {"action", "stop"}});
  EXPECT_FALSE(r.value("ok", true)) << r.dump();
  EXPECT_NE(r.value("error", "").find("incomplete"), std::string::npos) << r.dump();
  EXPECT_TRUE(
      wait_for([&] { return cell.daemon().log().find("error recording") != std::string::npos; }, 5000ms))
      << cell.daemon().log();
  EXPECT_TRUE(cell.daemon().alive());
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0);
}

}  // namespace
}  // namespace proxguard::test
