// The control socket of proxguardd (docs/control-protocol.md): a Unix stream socket served by
// one non-real-time thread with poll(). Many clients at once, one JSON line per request, a
// per-request size limit, and SO_PEERCRED permission checks for changing requests. Nobody can
// lock the operator out: a client that sends no complete request for idle_timeout_s is closed,
// and when the client table is full the client idle the longest is closed to make room, so a
// new connection is always served. The daemon supplies the handler; it must only talk to the
// real-time threads through rings and atomics, and must not block (the server has one thread).
//
// Nothing in this file is real-time safe (it allocates and does blocking-free socket I/O on its
// own thread); it never runs on a real-time thread.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "proxguard/protocol/control_protocol.hpp"

namespace proxguard::daemon {

/// Credentials of the connected peer (SO_PEERCRED at accept time).
struct PeerCred {
  pid_t pid = 0;
  uid_t uid = 0;
  gid_t gid = 0;
  bool privileged = false;  ///< root or member of the control group: may send changing requests
};

struct ControlServerOptions {
  std::filesystem::path socket_path = "/run/proxguard/control.sock";  ///< control.socket
  std::string group = "proxguard";          ///< control.group; an absent group means root only
  std::size_t max_request_bytes = 4096;     ///< control.max_request_bytes
  int max_clients = 64;                     ///< control.max_clients; a further one evicts the most idle
  double idle_timeout_s = 5.0;              ///< control.idle_timeout_s: no complete request -> closed
  std::size_t max_reply_backlog = 1 << 20;  ///< unsent reply bytes per client before it is dropped
};

/// Request handler: called on the server thread for every valid request the peer is allowed to
/// send; returns the reply object (use ctl::ok_reply / ctl::error_reply). An exception becomes
/// an error reply ("internal error: ...") and the server keeps serving.
using ControlHandler = std::function<nlohmann::json(const ctl::Request&, const PeerCred&)>;

class ControlServer {
 public:
  /// Creates the socket file (removing a stale socket left by a dead daemon; refusing when
  /// another process still listens or the path is not a socket), sets its group to
  /// `options.group` when that group exists and its mode to 0660, then listens. Throws
  /// std::system_error / InputError naming the path. Does not start the thread.
  ControlServer(ControlServerOptions options, ControlHandler handler);
  ~ControlServer();  ///< stop() and unlink the socket file
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  void start();  ///< launch the server thread
  void stop();   ///< wake the thread, close all clients, join; idempotent

  [[nodiscard]] const std::filesystem::path& path() const { return options_.socket_path; }
  /// The control group's gid, when the group exists.
  [[nodiscard]] std::optional<gid_t> group_id() const { return group_gid_; }
  /// Requests answered so far (valid or not), for tests and metrics.
  [[nodiscard]] std::uint64_t requests_served() const { return served_.load(std::memory_order_relaxed); }
  /// Clients closed for being idle (timeout or evicted to make room), for tests and logs.
  [[nodiscard]] std::uint64_t idle_closed() const { return idle_closed_.load(std::memory_order_relaxed); }
  /// accept() calls that failed for want of a resource (EMFILE, ENFILE, ENOBUFS, ENOMEM). Each
  /// pauses accepting (10 ms, doubling up to 1 s, reset by the next accepted client) instead of
  /// polling the listening socket again at once. For tests and logs.
  [[nodiscard]] std::uint64_t accept_errors() const { return accept_errors_.load(std::memory_order_relaxed); }

  /// True when `uid` is 0, `gid` is the control group, or the group is among the user's groups
  /// (getgrouplist) or the peer's supplementary groups (`peer_groups`).
  [[nodiscard]] bool is_privileged(uid_t uid, gid_t gid, const std::vector<gid_t>& peer_groups) const;

 private:
  struct Client;
  void run();
  /// Accept every pending client; false when accept() failed for want of a resource.
  bool accept_clients(std::vector<Client>& clients);
  bool serve_input(Client& c);  ///< false: close the client
  nlohmann::json answer(std::string_view line, const PeerCred& peer, bool& close_after);

  ControlServerOptions options_;
  ControlHandler handler_;
  std::optional<gid_t> group_gid_;
  int listen_fd_ = -1;
  int wake_fd_ = -1;  ///< eventfd that stop() signals
  std::thread thread_;
  std::atomic<std::uint64_t> served_{0};
  std::atomic<std::uint64_t> idle_closed_{0};
  std::atomic<std::uint64_t> accept_errors_{0};
};

}  // namespace proxguard::daemon
