// Optional Prometheus endpoint of proxguardd (metrics.enabled, metrics.port): HTTP/1.1 on
// 127.0.0.1 only, `GET /metrics` answers the exposition text (proxguard/protocol/metrics.hpp). Runs on its
// own non-real-time thread (Boost.Beast over an Asio io_context); the provider it calls must
// only read snapshots the monitor publishes (atomics / a seqlock), never lock the pipeline.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace proxguard::daemon {

class MetricsServer {
 public:
  /// Returns the current exposition text; called on the server thread for every scrape.
  using Provider = std::function<std::string()>;

  /// Binds 127.0.0.1:`port` (0 = any free port, see port()). Throws std::system_error naming
  /// the port. Not real-time safe. The thread starts with start().
  MetricsServer(std::uint16_t port, Provider provider);
  ~MetricsServer();  ///< stop()
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  void start();
  void stop();  ///< idempotent; closes the port (a stopped server does not restart)
  [[nodiscard]] std::uint16_t port() const;
  [[nodiscard]] std::uint64_t scrapes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace proxguard::daemon
