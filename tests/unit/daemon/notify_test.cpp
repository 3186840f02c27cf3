// systemd notify helper: messages arrive on a NOTIFY_SOCKET bound by the test, both as a
// filesystem path and as an abstract name; watchdog interval parsing from the environment.
#include "ops/notify.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>

#include "support/test_support.hpp"

using proxguard::daemon::SystemdNotifier;
using namespace std::chrono_literals;

namespace {

// A bound datagram receiver standing in for systemd (PID 1's notify socket).
class FakeSystemd {
 public:
  explicit FakeSystemd(const std::string& name) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, name.data(), name.size());
    if (name[0] == '@') addr.sun_path[0] = '\0';
    const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + name.size());
    bound_ = ::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), len) == 0;
    timeval tv{5, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  }
  ~FakeSystemd() { ::close(fd_); }
  FakeSystemd(const FakeSystemd&) = delete;
  FakeSystemd& operator=(const FakeSystemd&) = delete;
  [[nodiscard]] bool bound() const { return bound_; }
  std::string receive() {
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
    return n < 0 ? std::string("<nothing>") : std::string(buf, static_cast<std::size_t>(n));
  }

 private:
  int fd_ = -1;
  bool bound_ = false;
};

std::uint64_t monotonic_usec() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000U + static_cast<std::uint64_t>(ts.tv_nsec) / 1000U;
}

void check_protocol(const std::string& name) {
  FakeSystemd systemd(name);
  ASSERT_TRUE(systemd.bound()) << name;
  ::setenv("NOTIFY_SOCKET", name.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "3000000", 1);
  ::unsetenv("WATCHDOG_PID");
  const SystemdNotifier n = SystemdNotifier::from_environment();
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  ASSERT_TRUE(n.enabled());
  EXPECT_EQ(n.watchdog_timeout(), std::optional(3000000us));
  EXPECT_EQ(n.watchdog_period(), std::optional(1500000us));

  EXPECT_TRUE(n.ready("mode normal, 30.0 fps"));
  EXPECT_EQ(systemd.receive(), "READY=1\nSTATUS=mode normal, 30.0 fps");
  EXPECT_TRUE(n.ready());
  EXPECT_EQ(systemd.receive(), "READY=1");
  EXPECT_TRUE(n.status("mode cap, 29.8 fps"));
  EXPECT_EQ(systemd.receive(), "STATUS=mode cap, 29.8 fps");
  EXPECT_TRUE(n.watchdog());
  EXPECT_EQ(systemd.receive(), "WATCHDOG=1");
  const std::uint64_t before = monotonic_usec();
  EXPECT_TRUE(n.reloading());
  const std::uint64_t after = monotonic_usec();
  const std::string reload = systemd.receive();
  ASSERT_EQ(reload.rfind("RELOADING=1\nMONOTONIC_USEC=", 0), 0U) << reload;
  const std::uint64_t stamp = std::stoull(reload.substr(std::strlen("RELOADING=1\nMONOTONIC_USEC=")));
  EXPECT_GE(stamp, before);
  EXPECT_LE(stamp, after);
  EXPECT_TRUE(n.stopping());
  EXPECT_EQ(systemd.receive(), "STOPPING=1");
}

std::string unique(const std::string& prefix) {
  std::random_device rd;
  return prefix + std::to_string(::getpid()) + "-" + std::to_string(rd());
}

}  // namespace

TEST(SystemdNotifier, SendsToAFilesystemSocket) {
  proxguard::test::TempDir dir;
  check_protocol((dir.path() / "notify.sock").string());
}

TEST(SystemdNotifier, SendsToAnAbstractSocket) { check_protocol(unique("@proxguard-notify-test-")); }

TEST(SystemdNotifier, DisabledWithoutAUsableSocket) {
  ::unsetenv("NOTIFY_SOCKET");
  const SystemdNotifier none = SystemdNotifier::from_environment();
  EXPECT_FALSE(none.enabled());
  EXPECT_FALSE(none.ready("x"));
  EXPECT_FALSE(none.watchdog());
  EXPECT_FALSE(SystemdNotifier("relative/path").enabled());
  EXPECT_FALSE(SystemdNotifier("").enabled());
  EXPECT_FALSE(SystemdNotifier("/" + std::string(200, 'x')).enabled());
  // Nobody listening: sending fails, quietly.
  proxguard::test::TempDir dir;
  const SystemdNotifier orphan((dir.path() / "gone.sock").string());
  EXPECT_TRUE(orphan.enabled());
  EXPECT_FALSE(orphan.watchdog());
}

TEST(SystemdNotifier, WatchdogBelongsToTheNamedPidOnly) {
  ::setenv("NOTIFY_SOCKET", "@x", 1);
  ::setenv("WATCHDOG_USEC", "500000", 1);
  ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
  EXPECT_EQ(SystemdNotifier::from_environment().watchdog_timeout(), std::optional(500000us));
  ::setenv("WATCHDOG_PID", std::to_string(::getpid() + 1).c_str(), 1);
  EXPECT_FALSE(SystemdNotifier::from_environment().watchdog_timeout().has_value());
  ::unsetenv("WATCHDOG_PID");
  ::setenv("WATCHDOG_USEC", "12abc", 1);
  EXPECT_FALSE(SystemdNotifier::from_environment().watchdog_timeout().has_value());
  ::setenv("WATCHDOG_USEC", "0", 1);
  EXPECT_FALSE(SystemdNotifier::from_environment().watchdog_timeout().has_value());
  ::unsetenv("WATCHDOG_USEC");
  EXPECT_FALSE(SystemdNotifier::from_environment().watchdog_timeout().has_value());
  ::unsetenv("NOTIFY_SOCKET");
}

TEST(SystemdNotifier, MovesKeepTheSocket) {
  proxguard::test::TempDir dir;
  const std::string name = (dir.path() / "n.sock").string();
  FakeSystemd systemd(name);
  SystemdNotifier a(name);
  SystemdNotifier b(std::move(a));
  EXPECT_FALSE(a.enabled());  // NOLINT(bugprone-use-after-move): moved-from state is specified
  EXPECT_TRUE(b.watchdog());
  EXPECT_EQ(systemd.receive(), "WATCHDOG=1");
  SystemdNotifier c;
  c = std::move(b);
  EXPECT_TRUE(c.stopping());
  EXPECT_EQ(systemd.receive(), "STOPPING=1");
}
