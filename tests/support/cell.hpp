// A simulated cell for integration tests: a real proxguard-pxi-sim process on an ephemeral
// loopback port and a real proxguardd process connected to it, with its control socket in a
// temporary folder. A background poller records the status timeline (mode per sample).
#pragma once

#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>

#include "process.hpp"
#include "test_support.hpp"

namespace proxguard::test {

/// Debian's fakenect (libfreenect-dev's replacement library that replays a recording folder
/// named by FAKENECT_PATH); tests that need it skip when it is absent.
inline constexpr const char* kFakenectLib = "/usr/lib/x86_64-linux-gnu/fakenect";
inline bool have_fakenect() {
  return std::filesystem::exists(std::string(kFakenectLib) + "/libfreenect.so.0.5");
}

/// A status count as an unsigned integer (throws when it is not one).
inline std::uint64_t u64(const nlohmann::json& j) { return j.get<std::uint64_t>(); }

/// True when `want` appears in `seq` as a subsequence (e.g. a mode timeline).
inline bool contains_in_order(const std::vector<std::string>& seq, const std::vector<std::string>& want) {
  std::size_t k = 0;
  for (const auto& m : seq) {
    if (k < want.size() && m == want[k]) ++k;
  }
  return k == want.size();
}

/// "a -> b -> c", for failure messages.
/// Copies config/proxguard.yaml to `to` with its relative robots/ and scenarios/ references made
/// absolute (into the checkout's config/), so a daemon reading the copy finds them. Throws
/// std::runtime_error when the source config no longer has such a reference.
inline void copy_source_config(const std::filesystem::path& to) {
  std::ifstream in(source_dir() / "config/proxguard.yaml");
  std::stringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  for (const std::string from : {"description: robots/", "scenario: scenarios/"}) {
    const auto pos = text.find(from);
    if (pos == std::string::npos) throw std::runtime_error("config/proxguard.yaml has no '" + from + "'");
    const std::string key = from.substr(0, from.find(' ') + 1);
    const std::string folder = from.substr(from.find(' ') + 1);
    text.replace(pos, from.size(), key + (source_dir() / "config" / folder).string());
  }
  std::ofstream(to) << text;
}

inline std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : " -> ") + x;
  return s;
}

struct CellOptions {
  std::vector<std::string> daemon_sets;  ///< extra --set for proxguardd (and the simulator)
  std::vector<std::string> sim_args;     ///< extra proxguard-pxi-sim arguments (faults)
  std::vector<std::string> daemon_env;   ///< extra environment for proxguardd
  std::filesystem::path config = source_dir() / "config/proxguard.yaml";
  bool start_daemon = true;
};

class Cell {
 public:
  explicit Cell(CellOptions options) : options_(std::move(options)) {
    socket_ = dir_.path() / "control.sock";
    start_sim();
    if (options_.start_daemon) start_daemon();
  }
  ~Cell() { stop_poller(); }

  void start_sim() {
    const auto port_file = dir_.path() / ("port-" + std::to_string(++sims_));
    std::vector<std::string> args = {
        PROXGUARD_PXI_SIM_PATH, "--config",    options_.config.string(), "--listen-port",
        std::to_string(port_),  "--port-file", port_file.string()};
    for (const auto& s : options_.daemon_sets) {
      args.push_back("--set");
      args.push_back(s);
    }
    args.insert(args.end(), options_.sim_args.begin(), options_.sim_args.end());
    sim_ = std::make_unique<Process>(args, dir_.path() / ("sim-" + std::to_string(sims_) + ".log"));
    wait_for([&] { return read_port(port_file) > 0 || !sim_->alive(); }, 10000ms);
    port_ = read_port(port_file);
  }

  /// Start proxguardd (again, after the previous one exited: the poller restarts with it).
  void start_daemon() {
    stop_poller();
    stop_.store(false);
    std::vector<std::string> args = {PROXGUARDD_PATH,
                                     "--config",
                                     options_.config.string(),
                                     "--set",
                                     "realtime.policy=warn",
                                     "--set",
                                     "control.socket=" + socket_.string(),
                                     "--set",
                                     "link.pxi.port=" + std::to_string(port_)};
    for (const auto& s : sanitizer_daemon_sets()) {  // before the test's own: it may override
      args.push_back("--set");
      args.push_back(s);
    }
    for (const auto& s : options_.daemon_sets) {
      args.push_back("--set");
      args.push_back(s);
    }
    daemon_ = std::make_unique<Process>(args, dir_.path() / "daemon.log", options_.daemon_env);
    wait_for([&] { return !daemon_status(socket_).is_null() || !daemon_->alive(); }, 20000ms);
    start_poller();
  }

  /// Status now (null when unreachable).
  nlohmann::json status() const { return daemon_status(socket_); }
  nlohmann::json request(const nlohmann::json& r) const { return control_request(socket_, r); }

  /// Wait until pred(status) holds (status polled every 20 ms).
  bool wait_status(const std::function<bool(const nlohmann::json&)>& pred,
                   std::chrono::milliseconds timeout) const {
    return wait_for(
        [&] {
          const auto s = status();
          return !s.is_null() && pred(s);
        },
        timeout);
  }

  /// Distinct consecutive modes seen by the poller, e.g. {"starting","normal","cap","normal"}.
  std::vector<std::string> mode_sequence() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return modes_;
  }
  /// Every status sample the poller took.
  std::vector<nlohmann::json> samples() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return samples_;
  }

  Process& daemon() { return *daemon_; }
  Process& sim() { return *sim_; }
  void reset_sim() { sim_.reset(); }
  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] const std::filesystem::path& socket() const { return socket_; }
  [[nodiscard]] const TempDir& dir() const { return dir_; }
  void stop_poller() {
    stop_.store(true);
    if (poller_.joinable()) poller_.join();
  }

 private:
  void start_poller() {
    poller_ = std::thread([this] {
      while (!stop_.load()) {
        const auto s = daemon_status(socket_);
        if (!s.is_null()) {
          const std::lock_guard<std::mutex> lock(mutex_);
          const std::string m = s.value("mode", "");
          if (modes_.empty() || modes_.back() != m) modes_.push_back(m);
          samples_.push_back(s);
        }
        std::this_thread::sleep_for(30ms);
      }
    });
  }

  CellOptions options_;
  TempDir dir_;
  std::filesystem::path socket_;
  int port_ = 0;
  int sims_ = 0;
  std::unique_ptr<Process> sim_;
  std::unique_ptr<Process> daemon_;
  std::thread poller_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::vector<std::string> modes_;
  std::vector<nlohmann::json> samples_;
};

}  // namespace proxguard::test
