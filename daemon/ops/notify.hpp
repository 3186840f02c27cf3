// The systemd notify protocol (sd_notify(3)) without libsystemd: datagrams to $NOTIFY_SOCKET
// (a filesystem path or an abstract name starting with '@'), and the watchdog interval from
// $WATCHDOG_USEC / $WATCHDOG_PID (sd_watchdog_enabled(3)).
//
// Used by proxguardd: ready() once the pipeline runs, status() with mode and frame rate,
// watchdog() from the monitor only while the pipeline is healthy, reloading() + ready() around
// a reload, stopping() on shutdown. Without $NOTIFY_SOCKET every call is a no-op returning false.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <string_view>

namespace proxguard::daemon {

class SystemdNotifier {
 public:
  /// Disabled notifier (no socket, no watchdog).
  SystemdNotifier() = default;
  /// Notifier for `socket_name` ("/run/..." or "@abstract"; anything else disables it) and an
  /// optional watchdog timeout. Opens the datagram socket. Not real-time safe.
  explicit SystemdNotifier(std::string socket_name,
                           std::optional<std::chrono::microseconds> watchdog_timeout = std::nullopt);
  /// From $NOTIFY_SOCKET, $WATCHDOG_USEC and $WATCHDOG_PID (the watchdog counts only when
  /// WATCHDOG_PID is unset or this process's pid). The variables are left in place. Not
  /// real-time safe.
  static SystemdNotifier from_environment();

  ~SystemdNotifier();
  SystemdNotifier(SystemdNotifier&& other) noexcept;
  SystemdNotifier& operator=(SystemdNotifier&& other) noexcept;
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  /// True when a notify socket is configured and open.
  [[nodiscard]] bool enabled() const { return fd_ >= 0; }
  [[nodiscard]] const std::string& socket_name() const { return name_; }

  /// Send one datagram of NEWLINE-separated assignments. Non-blocking (a full systemd queue
  /// drops the message); no allocation: real-time safe. False when disabled or not sent.
  bool notify(std::string_view message) const noexcept;

  bool ready(std::string_view status = {}) const;  ///< READY=1 (+ STATUS=), not real-time safe
  bool status(std::string_view status) const;      ///< STATUS=..., not real-time safe
  bool watchdog() const noexcept;                  ///< WATCHDOG=1, real-time safe
  bool stopping() const noexcept;                  ///< STOPPING=1, real-time safe
  /// RELOADING=1 with MONOTONIC_USEC=<CLOCK_MONOTONIC now> (required by Type=notify-reload,
  /// harmless for Type=notify). Real-time safe (formats into a stack buffer).
  bool reloading() const noexcept;

  /// $WATCHDOG_USEC when the watchdog is enabled for this process.
  [[nodiscard]] std::optional<std::chrono::microseconds> watchdog_timeout() const { return watchdog_; }
  /// How often to send WATCHDOG=1: half the timeout (sd_watchdog_enabled(3) advice).
  [[nodiscard]] std::optional<std::chrono::microseconds> watchdog_period() const;

 private:
  std::string name_;
  int fd_ = -1;
  std::optional<std::chrono::microseconds> watchdog_;
  // sockaddr_un storage (kept opaque here): family + path, and its used length.
  alignas(8) unsigned char addr_[112] = {};
  unsigned addr_len_ = 0;
};

}  // namespace proxguard::daemon
