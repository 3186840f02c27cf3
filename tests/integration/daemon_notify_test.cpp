// The systemd notify protocol spoken for real: the test binds the NOTIFY_SOCKET
// datagram socket (a filesystem path, then an abstract name "@..."), runs proxguardd with
// NOTIFY_SOCKET and WATCHDOG_USEC, and reads what arrives: READY=1 once the pipeline runs,
// STATUS= lines, WATCHDOG=1 only while the pipeline is healthy, STOPPING=1 on SIGTERM.
// GCC 12 reports false "potential null pointer dereference" inside nlohmann::json::value().
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>

#include <atomic>
#include <mutex>

#include "support/cell.hpp"

namespace proxguard::test {
namespace {

/// A datagram socket like systemd's notify socket; a thread collects every message.
class NotifyListener {
 public:
  /// `name`: a filesystem path, or "@name" for the abstract namespace.
  explicit NotifyListener(const std::string& name) : name_(name) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    socklen_t len = 0;
    if (name[0] == '@') {
      addr.sun_path[0] = '\0';
      std::memcpy(addr.sun_path + 1, name.data() + 1, name.size() - 1);
      len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + name.size());
    } else {
      std::strncpy(addr.sun_path, name.c_str(), sizeof(addr.sun_path) - 1);
      len = sizeof(addr);
    }
    bound_ = ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), len) == 0;
    timeval tv{0, 100'000};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    thread_ = std::thread([this] {
      char buf[4096];
      while (!stop_.load()) {
        const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
        if (n <= 0) continue;
        const std::lock_guard<std::mutex> lock(mutex_);
        messages_.emplace_back(buf, static_cast<std::size_t>(n));
      }
    });
  }
  ~NotifyListener() {
    stop_.store(true);
    thread_.join();
    ::close(fd_);
  }
  NotifyListener(const NotifyListener&) = delete;
  NotifyListener& operator=(const NotifyListener&) = delete;

  [[nodiscard]] bool bound() const { return bound_; }
  std::vector<std::string> messages() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return messages_;
  }
  /// How many messages from index `from` on contain the assignment `line` (e.g. "WATCHDOG=1").
  std::size_t count(const std::string& line, std::size_t from = 0) const {
    const auto m = messages();
    std::size_t n = 0;
    for (std::size_t i = from; i < m.size(); ++i) n += has(m[i], line) ? 1 : 0;
    return n;
  }
  static bool has(const std::string& message, const std::string& line) {
    std::size_t pos = 0;
    while (pos <= message.size()) {
      const auto end = message.find('\n', pos);
      const auto part = message.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
      if (part == line || (line.back() == '=' && part.rfind(line, 0) == 0)) return true;
      if (end == std::string::npos) break;
      pos = end + 1;
    }
    return false;
  }
  bool wait(const std::string& line, std::size_t from, std::chrono::milliseconds timeout) const {
    return wait_for([&] { return count(line, from) > 0; }, timeout);
  }
  std::string dump() const {
    std::string s;
    for (const auto& m : messages()) s += "[" + m + "] ";
    return s;
  }

 private:
  std::string name_;
  int fd_ = -1;
  bool bound_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<std::string> messages_;
};

CellOptions notify_cell(const std::string& socket_name) {
  CellOptions o;
  o.daemon_sets = {"sensor.sim.loop=true", "link.reconnect_min_s=0.05", "link.reconnect_max_s=0.2"};
  o.daemon_env = {"NOTIFY_SOCKET=" + socket_name, "WATCHDOG_USEC=500000"};
  return o;
}

bool running(const nlohmann::json& s) { return s["mode"] == "normal" || s["mode"] == "cap"; }

// Path socket: READY, STATUS, WATCHDOG while healthy; no WATCHDOG while the link is down (the
// pipeline holds), WATCHDOG again after the reconnect; STOPPING on SIGTERM.
TEST(DaemonNotify, PathSocketReadyStatusWatchdogStopping) {
  TempDir dir;
  const auto path = (dir.path() / "notify").string();
  NotifyListener listener(path);
  ASSERT_TRUE(listener.bound()) << path;
  Cell cell(notify_cell(path));
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  ASSERT_TRUE(listener.wait("READY=1", 0, 20s)) << listener.dump() << cell.daemon().log();
  EXPECT_TRUE(listener.wait("STATUS=", 0, 5s)) << listener.dump();
  ASSERT_TRUE(cell.wait_status(running, 20s));
  EXPECT_TRUE(listener.wait("WATCHDOG=1", 0, 5s)) << listener.dump();
  // READY=1 comes before the first WATCHDOG=1.
  const auto m = listener.messages();
  std::size_t first_ready = m.size(), first_watchdog = m.size();
  for (std::size_t i = m.size(); i-- > 0;) {
    if (NotifyListener::has(m[i], "READY=1")) first_ready = i;
    if (NotifyListener::has(m[i], "WATCHDOG=1")) first_watchdog = i;
  }
  EXPECT_LT(first_ready, first_watchdog) << listener.dump();

  // Unhealthy pipeline: the PXI is gone -> hold -> the watchdog is no longer fed.
  cell.sim().kill_hard();
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "hold"; }, 5s));
  std::this_thread::sleep_for(100ms);  // a WATCHDOG=1 decided just before the hold may still be in flight
  const std::size_t mark = listener.messages().size();
  std::this_thread::sleep_for(1500ms);  // three WATCHDOG_USEC: six feeding periods when healthy
  ASSERT_EQ(cell.status()["mode"], "hold") << "the link must still be down";
  EXPECT_EQ(listener.count("WATCHDOG=1", mark), 0U) << listener.dump();
  EXPECT_GT(listener.count("STATUS=", mark), 0U) << "STATUS= goes on while holding: " << listener.dump();

  // Healthy again: the watchdog is fed again.
  cell.start_sim();
  ASSERT_TRUE(cell.wait_status(running, 15s)) << cell.daemon().log();
  EXPECT_TRUE(listener.wait("WATCHDOG=1", mark, 5s)) << listener.dump();

  const std::size_t before_stop = listener.messages().size();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
  EXPECT_TRUE(listener.wait("STOPPING=1", before_stop, 2s)) << listener.dump();
}

// Abstract socket name ("@..."): the same messages arrive.
TEST(DaemonNotify, AbstractSocketReadyStatusWatchdogStopping) {
  const std::string name = "@proxguard-notify-test-" + std::to_string(::getpid());
  NotifyListener listener(name);
  ASSERT_TRUE(listener.bound()) << name;
  Cell cell(notify_cell(name));
  ASSERT_TRUE(cell.daemon().alive()) << cell.daemon().log();
  ASSERT_TRUE(listener.wait("READY=1", 0, 20s)) << listener.dump() << cell.daemon().log();
  EXPECT_TRUE(listener.wait("STATUS=", 0, 5s)) << listener.dump();
  ASSERT_TRUE(cell.wait_status(running, 20s));
  EXPECT_TRUE(listener.wait("WATCHDOG=1", 0, 5s)) << listener.dump();
  const std::size_t before_stop = listener.messages().size();
  cell.daemon().signal(SIGTERM);
  EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
  EXPECT_TRUE(listener.wait("STOPPING=1", before_stop, 2s)) << listener.dump();
}

}  // namespace
}  // namespace proxguard::test
