// Helpers of the PXI link integration tests: spawn proxguard-pxi-sim, run a PxiLink on its own
// thread, build commands from measured states.
#pragma once

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "link/pxi_link.hpp"
#include "proxguard/config/config.hpp"
#include "test_support.hpp"

extern char** environ;

namespace proxguard::test {

using namespace std::chrono_literals;

// Polls `pred` every 5 ms until it holds or `timeout` passes (a generous bound, not a timing
// assertion: the test only fails when the condition never comes true).
inline bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout = 5000ms) {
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
  SimProcess(const TempDir& dir, int port, const std::vector<std::string>& extra = {}) {
    port_file_ = (dir.path() / ("port-" + std::to_string(++instances_))).string();
    std::vector<std::string> args = {PROXGUARD_PXI_SIM_PATH,
                                     "--config",
                                     (source_dir() / "config/proxguard.yaml").string(),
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

inline LinkConfig link_config(int port) {
  Config cfg = load_config(source_dir() / "config/proxguard.yaml");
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

inline constexpr int kJoints = 7;  // config/robots/ss-arm-1.yaml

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

inline MeasuredJointState latest(const PxiLink& link) {
  MeasuredJointState s;
  EXPECT_TRUE(link.joint_state().read(s));
  return s;
}

// A state of the link's current session.
inline bool fresh_state(const PxiLink& link, MeasuredJointState& out) {
  if (!link.connected() || !link.joint_state().read(out)) return false;
  return out.session_id != 0 && out.session_id == link.session_id();
}

inline PxiLinkCommand command_from(const MeasuredJointState& s,
                                   const std::array<double, kMaxJoints>& target) {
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
inline void drive(PxiLink& link, const std::array<double, kMaxJoints>& target,
                  std::chrono::milliseconds duration) {
  const auto end = std::chrono::steady_clock::now() + duration;
  while (std::chrono::steady_clock::now() < end) {
    MeasuredJointState s;
    if (fresh_state(link, s)) (void)link.submit(command_from(s, target));
    std::this_thread::sleep_for(33ms);
  }
}

}  // namespace proxguard::test
