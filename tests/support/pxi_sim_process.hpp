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
#include "process.hpp"
#include "proxguard/config/config.hpp"
#include "test_support.hpp"

namespace proxguard::test {

using namespace std::chrono_literals;

// One proxguard-pxi-sim process on `port` (0: an ephemeral port, read back from its port file),
// with a 0.3 s heartbeat timeout; its output goes to <dir>/pxi-sim-<n>.log.
class SimProcess {
 public:
  SimProcess(const TempDir& dir, int port, const std::vector<std::string>& extra = {})
      : SimProcess(dir, next_instance(), port, extra) {}

  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] bool started() { return process_.alive() && port_ > 0; }
  void kill_hard() { process_.kill_hard(); }
  /// SIGTERM; the exit code (-1 when it did not exit within 10 s).
  int terminate() { return process_.terminate(10000ms); }

 private:
  SimProcess(const TempDir& dir, int instance, int port, const std::vector<std::string>& extra)
      : port_file_(dir.path() / ("port-" + std::to_string(instance))),
        process_(arguments(port, port_file_, extra),
                 dir.path() / ("pxi-sim-" + std::to_string(instance) + ".log")) {
    wait_for([&] {
      std::ifstream in(port_file_);
      return static_cast<bool>(in >> port_);
    });
  }
  static int next_instance() {
    static int instances = 0;
    return ++instances;
  }
  static std::vector<std::string> arguments(int port, const std::filesystem::path& port_file,
                                            const std::vector<std::string>& extra) {
    std::vector<std::string> args = {PROXGUARD_PXI_SIM_PATH,
                                     "--config",
                                     (source_dir() / "config/proxguard.yaml").string(),
                                     "--set",
                                     "link.heartbeat_timeout_s=0.3",
                                     "--listen-port",
                                     std::to_string(port),
                                     "--port-file",
                                     port_file.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }

  std::filesystem::path port_file_;
  Process process_;
  int port_ = 0;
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
