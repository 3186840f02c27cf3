// systemd notify protocol sender (sd_notify(3) wire format, implemented directly).
#include "ops/notify.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <cinttypes>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>

namespace proxguard::daemon {

static_assert(sizeof(sockaddr_un) <= 112, "addr_ storage too small");

SystemdNotifier::SystemdNotifier(std::string socket_name,
                                 std::optional<std::chrono::microseconds> watchdog_timeout)
    : name_(std::move(socket_name)), watchdog_(watchdog_timeout) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const bool abstract = !name_.empty() && name_[0] == '@';
  const bool path = !name_.empty() && name_[0] == '/';
  if ((!abstract && !path) || name_.size() >= sizeof(addr.sun_path)) return;
  std::memcpy(addr.sun_path, name_.data(), name_.size());
  if (abstract) addr.sun_path[0] = '\0';
  // Abstract names are not NUL-terminated: the length says where they end.
  addr_len_ = static_cast<unsigned>(offsetof(sockaddr_un, sun_path) + name_.size() + (abstract ? 0 : 1));
  std::memcpy(addr_, &addr, sizeof(addr));
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
}

SystemdNotifier SystemdNotifier::from_environment() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  std::optional<std::chrono::microseconds> watchdog;
  if (const char* usec = std::getenv("WATCHDOG_USEC"); usec != nullptr && *usec != '\0') {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(usec, &end, 10);
    bool mine = true;
    if (const char* pid = std::getenv("WATCHDOG_PID"); pid != nullptr && *pid != '\0') {
      char* pend = nullptr;
      const long p = std::strtol(pid, &pend, 10);
      mine = *pend == '\0' && p == static_cast<long>(::getpid());
    }
    if (*end == '\0' && v > 0 && mine) watchdog = std::chrono::microseconds(v);
  }
  if (socket == nullptr) return SystemdNotifier{};
  return SystemdNotifier(socket, watchdog);
}

SystemdNotifier::~SystemdNotifier() {
  if (fd_ >= 0) ::close(fd_);
}

SystemdNotifier::SystemdNotifier(SystemdNotifier&& other) noexcept
    : name_(std::move(other.name_)),
      fd_(std::exchange(other.fd_, -1)),
      watchdog_(other.watchdog_),
      addr_len_(other.addr_len_) {
  std::memcpy(addr_, other.addr_, sizeof(addr_));
}

SystemdNotifier& SystemdNotifier::operator=(SystemdNotifier&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    name_ = std::move(other.name_);
    fd_ = std::exchange(other.fd_, -1);
    watchdog_ = other.watchdog_;
    addr_len_ = other.addr_len_;
    std::memcpy(addr_, other.addr_, sizeof(addr_));
  }
  return *this;
}

bool SystemdNotifier::notify(std::string_view message) const noexcept {
  if (fd_ < 0 || message.empty()) return false;
  const ssize_t n = ::sendto(fd_, message.data(), message.size(), MSG_DONTWAIT | MSG_NOSIGNAL,
                             reinterpret_cast<const sockaddr*>(addr_), static_cast<socklen_t>(addr_len_));
  return n == static_cast<ssize_t>(message.size());
}

bool SystemdNotifier::ready(std::string_view status_text) const {
  std::string m = "READY=1";
  if (!status_text.empty()) m.append("\nSTATUS=").append(status_text);
  return notify(m);
}

bool SystemdNotifier::status(std::string_view status_text) const {
  return notify(std::string("STATUS=").append(status_text));
}

bool SystemdNotifier::watchdog() const noexcept { return notify("WATCHDOG=1"); }

bool SystemdNotifier::stopping() const noexcept { return notify("STOPPING=1"); }

bool SystemdNotifier::reloading() const noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  const std::uint64_t usec =
      static_cast<std::uint64_t>(ts.tv_sec) * 1000000U + static_cast<std::uint64_t>(ts.tv_nsec) / 1000U;
  char buf[64];
  const int n = std::snprintf(buf, sizeof(buf), "RELOADING=1\nMONOTONIC_USEC=%" PRIu64, usec);
  return n > 0 && notify(std::string_view(buf, static_cast<std::size_t>(n)));
}

std::optional<std::chrono::microseconds> SystemdNotifier::watchdog_period() const {
  if (!watchdog_) return std::nullopt;
  return *watchdog_ / 2;
}

}  // namespace proxguard::daemon
