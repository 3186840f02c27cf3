// Real processes for integration tests: spawn a program with arguments and extra environment,
// capture its stdout+stderr in a file, signal it, wait for it with a bound. Plus a client of the
// daemon's control socket (JSON lines). Bounds are generous: a test fails only when a condition
// never comes true, never because the machine was slow.
#pragma once

#include "sanitizer_detect.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace proxguard::test {

using namespace std::chrono_literals;

/// Deadline-miss counts are wall-clock properties of the whole machine: they are asserted to be
/// zero only on a machine dedicated to the run (PROXGUARD_DEDICATED_MACHINE=1, as on the control
/// PC), and reported otherwise. On a shared CI host other processes' real-time threads and the
/// kernel's RT throttling can stall any thread for tens of milliseconds.
inline bool dedicated_machine() {
  const char* v = std::getenv("PROXGUARD_DEDICATED_MACHINE");
  return v != nullptr && std::string(v) == "1";
}

/// How much slower the processes under test run in this build: 1, 4 under AddressSanitizer,
/// 8 under ThreadSanitizer. Every wait_for timeout is multiplied by it (timeouts are upper
/// bounds for a behaviour, so only a failing test waits longer), and frame-rate-dependent
/// thresholds divide by it.
inline constexpr int kSanitizerSlowdown = PROXGUARD_TEST_TSAN ? 8 : (PROXGUARD_TEST_ASAN ? 4 : 1);

/// The daemon's extra settings in this build. Sanitizers slow the pipeline several-fold, so:
/// the 33 ms deadline would put it in hold (deadline-misses) before any behaviour under test
/// could be seen, so a sanitized daemon gets a budget of 33 ms x kSanitizerSlowdown x 3 and a
/// stall threshold of 2 x kSanitizerSlowdown frame periods (the sim source renders more slowly
/// than 30 Hz), a joint-state age bound of 50 ms x kSanitizerSlowdown (the sanitized simulator
/// streams late); and its
/// threads run under SCHED_OTHER (priority 0), because a SCHED_FIFO thread doing several times
/// its normal work (run as root, ctest -j2 starts two daemons on the same pinned CPUs) starves
/// the PXI simulator and the other test of CPU. The timing behaviour itself (overload, deadline
/// misses) is tested in the plain build. They are not pinned either (cpu -1): the default
/// placement puts the whole hot path on CPU 1, which a sanitized pipeline would overload; the
/// kernel spreads them over both CPUs.
inline std::vector<std::string> sanitizer_daemon_sets() {
  if (kSanitizerSlowdown == 1) return {};
  std::vector<std::string> sets = {"monitor.budget_ms=" + std::to_string(33 * kSanitizerSlowdown * 3),
                                   "monitor.stall_frames=" + std::to_string(2 * kSanitizerSlowdown),
                                   "monitor.max_state_age_ms=" + std::to_string(50 * kSanitizerSlowdown)};
  for (const char* t : {"capture", "classify", "control", "link", "monitor"}) {
    sets.push_back(std::string("realtime.") + t + ".priority=0");
    sets.push_back(std::string("realtime.") + t + ".cpu=-1");
  }
  return sets;
}

/// Polls `pred` every `poll` until it holds or `timeout` x kSanitizerSlowdown passes (an upper
/// bound for a behaviour, not a timing assertion: only a failing test waits that long).
inline bool wait_for(const std::function<bool()>& pred, std::chrono::milliseconds timeout = 5000ms,
                     std::chrono::milliseconds poll = 5ms) {
  const auto deadline = std::chrono::steady_clock::now() + timeout * kSanitizerSlowdown;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(poll);
  }
  return pred();
}

/// One child process: `args[0]` is the program's path; stdout and stderr go to `log`, stdin is
/// /dev/null, the environment is this process's plus `env_extra`. SIGKILLed when destroyed.
class Process {
 public:
  Process(std::vector<std::string> args, const std::filesystem::path& log,
          std::vector<std::string> env_extra = {})
      : log_(log) {
    std::vector<std::string> env;
    for (char** e = environ; *e != nullptr; ++e) env.emplace_back(*e);
    for (auto& e : env_extra) env.push_back(std::move(e));
    std::vector<char*> argv, envp;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), envp.data()) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Process() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  [[nodiscard]] pid_t pid() const { return pid_; }
  [[nodiscard]] bool alive() {
    if (pid_ <= 0) return false;
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      pid_ = -1;
      return false;
    }
    return true;
  }
  void signal(int sig) const {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  /// Wait for exit up to `timeout`; the exit code (128 + signal when killed), or -1 on timeout.
  int wait(std::chrono::milliseconds timeout) {
    if (!wait_for([&] { return !alive(); }, timeout)) return -1;
    return exit_status_;
  }
  void kill_hard() {
    signal(SIGKILL);
    wait(5000ms);
  }
  /// SIGTERM, then wait up to `timeout`: the exit code (128 + signal when a signal ended it), or
  /// -1 when it did not exit in time (it is then SIGKILLed).
  int terminate(std::chrono::milliseconds timeout) {
    signal(SIGTERM);
    const int rc = wait(timeout);
    if (rc == -1) kill_hard();
    return rc;
  }
  [[nodiscard]] std::string log() const {
    std::ifstream in(log_);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  std::filesystem::path log_;
  pid_t pid_ = -1;
  int exit_status_ = -1;
};

/// One JSON-lines request to the control socket; returns the reply, or a null json when the
/// daemon cannot be reached.
inline nlohmann::json control_request(const std::filesystem::path& socket, const nlohmann::json& request) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return nullptr;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, socket.c_str(), sizeof(addr.sun_path) - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    ::close(fd);
    return nullptr;
  }
  timeval tv{5, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  const std::string line = request.dump() + "\n";
  // MSG_NOSIGNAL: a daemon that closes its socket while a test polls it (SIGTERM at the end of a
  // test, the poller still running) must give EPIPE here, not kill the test with SIGPIPE.
  if (::send(fd, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) {
    ::close(fd);
    return nullptr;
  }
  std::string reply;
  char buf[4096];
  while (reply.find('\n') == std::string::npos) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n <= 0) break;
    reply.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  const auto j = nlohmann::json::parse(reply, nullptr, false);
  return j.is_discarded() ? nlohmann::json(nullptr) : j;
}

/// The daemon's status object, or null.
inline nlohmann::json daemon_status(const std::filesystem::path& socket) {
  const auto r = control_request(socket, {{"cmd", "status"}});
  if (!r.is_object() || !r.value("ok", false)) return nullptr;
  return r["status"];
}

/// Read the port proxguard-pxi-sim wrote with --port-file (0 until it is there).
inline int read_port(const std::filesystem::path& file) {
  std::ifstream in(file);
  int port = 0;
  in >> port;
  return port;
}

}  // namespace proxguard::test
