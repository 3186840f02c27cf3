// PxiLink against the real proxguard-pxi-sim process over loopback TCP: commands flow and the
// measured state moves towards the target; the simulator is killed and restarted and the link
// reports the disconnect, reconnects, drops the stale commands and the first command after the
// reconnect is built on (and accepted against) a joint state of the new session; faults
// (corruption, wrong version, a silent peer) are counted and survived.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "proxguard/config.hpp"
#include "pxi_link.hpp"
#include "test_support.hpp"

extern char** environ;

namespace proxguard {
namespace {

using namespace std::chrono_literals;

// Polls `pred` every 5 ms until it holds or `timeout` passes (a generous bound, not a timing
// assertion: the test only fails when the condition never comes true).
bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout = 5000ms) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return pred();
}

// One proxguard-pxi-sim process.
class SimProcess {
 public:
  SimProcess(const test::TempDir& dir, int port, const std::vector<std::string>& extra = {}) {
    port_file_ = (dir.path() / ("port-" + std::to_string(++instances_))).string();
    std::vector<std::string> args = {PROXGUARD_PXI_SIM_PATH,
                                     "--config",
                                     (test::source_dir() / "config/proxguard.yaml").string(),
                                     "--set",
                                     "link.heartbeat_timeout_s=0.3",
                                     "--listen-port",
                                     std::to_string(port),
                                     "--port-file",
                                     port_file_};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) != 0) pid_ = -1;
    wait_until([&] {
      std::ifstream in(port_file_);
      return static_cast<bool>(in >> port_);
    });
  }
  ~SimProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  SimProcess(const SimProcess&) = delete;
  SimProcess& operator=(const SimProcess&) = delete;

  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] bool started() const { return pid_ > 0 && port_ > 0; }

  void kill_hard() {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  /// SIGTERM; returns the exit status (-1 when it did not exit normally).
  int terminate() {
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

 private:
  static inline int instances_ = 0;
  pid_t pid_ = -1;
  int port_ = 0;
  std::string port_file_;
};

LinkConfig link_config(int port) {
  Config cfg = load_config(test::source_dir() / "config/proxguard.yaml");
  LinkConfig link = cfg.link;
  link.pxi_host = "127.0.0.1";
  link.pxi_port = port;
  link.connect_timeout_s = 0.5;
  link.reconnect_min_s = 0.05;
  link.reconnect_max_s = 0.2;
  link.heartbeat_period_s = 0.05;
  link.heartbeat_timeout_s = 0.25;
  return link;
}

constexpr int kJoints = 7;  // config/robots/ss-arm-1.yaml

// Runs the link on its own thread for the test's lifetime.
class LinkThread {
 public:
  explicit LinkThread(const LinkConfig& cfg) : link_(cfg, kJoints), thread_([this] { link_.run(); }) {}
  ~LinkThread() {
    link_.stop();
    thread_.join();
  }
  LinkThread(const LinkThread&) = delete;
  LinkThread& operator=(const LinkThread&) = delete;
  PxiLink& link() { return link_; }

 private:
  PxiLink link_;
  std::thread thread_;
};

MeasuredJointState latest(const PxiLink& link) {
  MeasuredJointState s;
  EXPECT_TRUE(link.joint_state().read(s));
  return s;
}

// A state of the link's current session.
bool fresh_state(const PxiLink& link, MeasuredJointState& out) {
  if (!link.connected() || !link.joint_state().read(out)) return false;
  return out.session_id != 0 && out.session_id == link.session_id();
}

PxiLinkCommand command_from(const MeasuredJointState& s, const std::array<double, kMaxJoints>& target) {
  PxiLinkCommand c;
  c.mode = PxiMode::kTrack;
  c.joint_count = s.joint_count;
  c.session_id = s.session_id;
  c.state_sequence = s.sequence;
  c.segment_duration_s = 1.0 / 30.0;
  c.created_ns = PxiLink::now_ns();
  c.position_rad = target;
  return c;
}

// Sends commands towards `target` at ~30 Hz for `duration`, each built on the latest state.
void drive(PxiLink& link, const std::array<double, kMaxJoints>& target, std::chrono::milliseconds duration) {
  const auto end = std::chrono::steady_clock::now() + duration;
  while (std::chrono::steady_clock::now() < end) {
    MeasuredJointState s;
    if (fresh_state(link, s)) (void)link.submit(command_from(s, target));
    std::this_thread::sleep_for(33ms);
  }
}

TEST(PxiLinkIntegration, CommandsFlowAndTheArmMovesTowardsTheTarget) {
  test::TempDir dir;
  SimProcess sim(dir, 0);
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  MeasuredJointState s0;
  ASSERT_TRUE(wait_until([&] { return fresh_state(link, s0); })) << "no joint state from the simulator";
  EXPECT_EQ(s0.joint_count, kJoints);
  EXPECT_NE(s0.status & pxi_status::kHolding, 0) << "the simulator starts holding at home";

  std::array<double, kMaxJoints> target = s0.position_rad;
  target[0] += 0.2;
  target[2] -= 0.1;
  drive(link, target, 1500ms);
  const MeasuredJointState s1 = latest(link);
  EXPECT_EQ(s1.session_id, s0.session_id);
  EXPECT_GT(s1.sequence, s0.sequence);
  EXPECT_LT(std::abs(s1.position_rad[0] - target[0]), 0.5 * std::abs(s0.position_rad[0] - target[0]));
  EXPECT_LT(std::abs(s1.position_rad[2] - target[2]), 0.5 * std::abs(s0.position_rad[2] - target[2]));
  EXPECT_EQ(s1.status & pxi_status::kCommandRejected, 0);
  EXPECT_GT(s1.last_command_sequence, 0U) << "the simulator applied our commands";

  // A command older than one cycle is dropped, not sent.
  const auto before = link.counters();
  PxiLinkCommand old = command_from(s1, target);
  old.created_ns -= 1'000'000'000ULL;
  ASSERT_TRUE(link.submit(old));
  ASSERT_TRUE(wait_until(
      [&] { return link.counters().commands_dropped_too_old == before.commands_dropped_too_old + 1; }));
  EXPECT_EQ(link.counters().commands_sent, before.commands_sent);

  const auto c = link.counters();
  EXPECT_TRUE(c.connected);
  EXPECT_EQ(c.connects, 1U);
  EXPECT_EQ(c.reconnects, 0U);
  EXPECT_GT(c.commands_sent, 20U);
  EXPECT_GT(c.states_rx, 50U);  // >= 100 Hz for 1.5 s
  EXPECT_EQ(c.sequence_gaps, 0U);
  for (std::size_t k = 2; k < c.decode_errors.size(); ++k) EXPECT_EQ(c.decode_errors[k], 0U) << k;
  EXPECT_EQ(c.last_peer, "127.0.0.1:" + std::to_string(sim.port()));
  EXPECT_EQ(sim.terminate(), 0) << "SIGTERM must exit 0";
}

TEST(PxiLinkIntegration, KillAndRestartReconnectsWithoutReplayingStaleCommands) {
  test::TempDir dir;
  auto sim = std::make_unique<SimProcess>(dir, 0);
  ASSERT_TRUE(sim->started());
  const int port = sim->port();
  LinkThread lt(link_config(port));
  PxiLink& link = lt.link();
  MeasuredJointState s_old;
  ASSERT_TRUE(wait_until([&] { return fresh_state(link, s_old); }));
  std::array<double, kMaxJoints> target = s_old.position_rad;
  target[0] += 0.15;
  drive(link, target, 300ms);
  ASSERT_TRUE(link.joint_state().read(s_old));
  const std::uint32_t old_session = s_old.session_id;

  sim->kill_hard();
  ASSERT_TRUE(wait_until([&] { return !link.connected(); })) << "the link must notice the dead simulator";
  EXPECT_GE(link.counters().disconnects, 1U);
  EXPECT_EQ(link.session_id(), 0U);

  // A command computed before the crash, submitted while down: dropped.
  const auto down = link.counters();
  ASSERT_TRUE(link.submit(command_from(s_old, target)));
  ASSERT_TRUE(wait_until(
      [&] { return link.counters().commands_dropped_disconnected > down.commands_dropped_disconnected; }));

  sim = std::make_unique<SimProcess>(dir, port);
  ASSERT_TRUE(sim->started());
  MeasuredJointState s_new;
  ASSERT_TRUE(wait_until([&] { return fresh_state(link, s_new); })) << "no reconnection";
  EXPECT_NE(s_new.session_id, old_session);
  EXPECT_GE(link.counters().reconnects, 1U);
  EXPECT_EQ(s_new.last_command_sequence, 0U) << "the new PXI session has applied nothing yet";

  // The stale command (old session) is dropped by the link, never reaches the PXI.
  const auto up = link.counters();
  PxiLinkCommand stale = command_from(s_old, target);
  ASSERT_TRUE(link.submit(stale));
  ASSERT_TRUE(wait_until([&] {
    return link.counters().commands_dropped_stale_session == up.commands_dropped_stale_session + 1;
  }));
  EXPECT_EQ(link.counters().commands_sent, up.commands_sent);

  // The first command after the reconnect, built on a fresh state, is sent and accepted.
  ASSERT_TRUE(link.submit(command_from(s_new, target)));
  ASSERT_TRUE(wait_until([&] { return link.counters().commands_sent == up.commands_sent + 1; }));
  const std::uint32_t sent_seq = link.counters().last_command_sequence;
  MeasuredJointState s_after;
  ASSERT_TRUE(wait_until([&] {
    return link.joint_state().read(s_after) && s_after.last_command_sequence == sent_seq;
  })) << "the simulator did not apply the first command of the new session";
  EXPECT_EQ(s_after.status & pxi_status::kCommandRejected, 0) << "the simulator saw a stale command";
  EXPECT_EQ(s_after.session_id, s_new.session_id);
  EXPECT_EQ(sim->terminate(), 0);
}

TEST(PxiLinkIntegration, CorruptFramesAreCountedAndTheStreamResynchronises) {
  test::TempDir dir;
  SimProcess sim(dir, 0, {"--fault", "corrupt-every=7", "--fault", "truncate-every=11"});
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  ASSERT_TRUE(wait_until([&] {
    MeasuredJointState s;
    return fresh_state(link, s) && link.counters().states_rx > 60;
  }));
  const auto c = link.counters();
  EXPECT_TRUE(c.connected);
  EXPECT_GT(c.decode_errors[static_cast<std::size_t>(PxiDecodeStatus::kBadCrc)], 0U);
  EXPECT_GT(c.sequence_gaps, 0U) << "rejected frames show up as sequence gaps";
}

TEST(PxiLinkIntegration, WrongProtocolVersionNeverConnects) {
  test::TempDir dir;
  SimProcess sim(dir, 0, {"--fault", "version=2"});
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  ASSERT_TRUE(wait_until([&] {
    return link.counters().decode_errors[static_cast<std::size_t>(PxiDecodeStatus::kBadVersion)] >= 2;
  }));
  const auto c = link.counters();
  EXPECT_FALSE(c.connected);
  EXPECT_EQ(c.connects, 0U);
  EXPECT_EQ(c.states_rx, 0U);
}

TEST(PxiLinkIntegration, SilentPeerTimesOutAndNanStatesAreRejected) {
  test::TempDir dir;
  SimProcess sim(dir, 0, {"--fault", "silent-after=40", "--fault", "nan-every=5"});
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  ASSERT_TRUE(wait_until([&] { return link.counters().heartbeat_timeouts >= 1; }));
  const auto c = link.counters();
  EXPECT_GE(c.connects, 1U);
  EXPECT_GE(c.disconnects, 1U);
  EXPECT_GT(c.decode_errors[static_cast<std::size_t>(PxiDecodeStatus::kNonFinite)], 0U);
  MeasuredJointState s;
  ASSERT_TRUE(link.joint_state().read(s));
  for (int j = 0; j < s.joint_count; ++j)
    EXPECT_TRUE(std::isfinite(s.position_rad[static_cast<std::size_t>(j)]));
}

}  // namespace
}  // namespace proxguard
