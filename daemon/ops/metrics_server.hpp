// Optional Prometheus endpoint of proxguardd (metrics.enabled, metrics.port): HTTP/1.1 on
// 127.0.0.1 only, `GET /metrics` answers the exposition text (proxguard/protocol/metrics.hpp). Runs on its
// own non-real-time thread (named "metrics"; Boost.Beast over an Asio io_context); the provider it
// calls must only read snapshots the monitor publishes (atomics / a seqlock), never lock the
// pipeline.
//
// Any local user can connect to the port, so the server bounds what a connection costs: at
// most max_connections are open at once (further ones wait in the kernel's listen queue, using
// no descriptor of the daemon), a connection that has not sent its request or read the answer
// within idle_timeout is closed, and when accept() fails for lack of descriptors (EMFILE,
// ENFILE) or memory the server waits (back-off 50 ms doubling to 1 s) instead of retrying at once.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace proxguard::daemon {

struct MetricsServerOptions {
  std::uint16_t port = 0;  ///< 0 = any free port (see MetricsServer::port())
  int max_connections = 16;
  std::chrono::milliseconds idle_timeout{5000};
};

/// What the server has done (totals since start), read from any thread.
struct MetricsServerCounters {
  std::uint64_t scrapes = 0;         ///< GET /metrics answered 200
  std::uint64_t accepted = 0;        ///< connections accepted
  std::uint64_t timed_out = 0;       ///< connections closed by idle_timeout
  std::uint64_t accept_errors = 0;   ///< accept() failures (each followed by a back-off wait)
  std::uint64_t at_limit_waits = 0;  ///< times accepting paused at max_connections
  int open_connections = 0;          ///< now
  int max_open_connections = 0;      ///< largest number open at once
};

class MetricsServer {
 public:
  /// Returns the current exposition text; called on the server thread for every scrape.
  using Provider = std::function<std::string()>;

  /// Binds 127.0.0.1:`options.port`. Throws std::system_error naming the port (e.g. when another
  /// process listens there). Not real-time safe. The thread starts with start().
  MetricsServer(const MetricsServerOptions& options, Provider provider);
  /// Same with the default limits.
  MetricsServer(std::uint16_t port, Provider provider);
  ~MetricsServer();  ///< stop()
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  void start();
  void stop();  ///< idempotent; closes the port (a stopped server does not restart)
  [[nodiscard]] std::uint16_t port() const;
  [[nodiscard]] std::uint64_t scrapes() const;
  [[nodiscard]] MetricsServerCounters counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace proxguard::daemon
