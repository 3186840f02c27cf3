// The live view (view.enabled; docs/view.md): an HTTP/1.1 + WebSocket server of one read-only
// page. GET / answers the page (embedded in the program, no build step), GET /three.min.js and
// /OrbitControls.js answer Debian's libjs-three files (read once at construction from
// view.three_dir), GET /ws upgrades to a WebSocket that receives, view.rate_hz times a second,
// a JSON text message and a binary cloud message (view_frame.hpp). Nothing a browser sends can
// change anything: WebSocket messages from it are read and dropped.
//
// Two threads of its own, both ordinary (not real-time) threads: "view" runs the Asio
// io_context (accept, HTTP, WebSocket writes), "view-feed" calls the provider at view.rate_hz
// while at least one WebSocket is open and encodes the messages. The provider must only read
// what the pipeline already publishes (its snapshot path, atomics).
//
// Limits, as the metrics endpoint's: at most max_connections connections (HTTP and WebSocket)
// are open at once, further ones wait in the kernel's listen queue; an HTTP request must arrive
// (and its answer be read) within idle_timeout; request headers above 8 KiB are refused (431);
// a WebSocket message from a browser above max_message_bytes closes that connection (1009);
// a WebSocket client that reads slower than frames arrive gets only the newest frame (one is
// queued, older ones are dropped and counted); accept() failures back off 50 ms doubling to 1 s.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "ops/view_frame.hpp"

namespace proxguard::daemon {

struct ViewServerOptions {
  std::string address = "127.0.0.1";  ///< IPv4 or IPv6 literal
  std::uint16_t port = 0;             ///< 0 = any free port (see ViewServer::port())
  double rate_hz = 15.0;
  int max_points = 20000;
  int max_connections = 16;
  std::size_t max_message_bytes = 4096;
  std::chrono::milliseconds idle_timeout{5000};
  std::filesystem::path three_dir = "/usr/share/javascript/three";
};

/// What the server has done (totals since start), read from any thread.
struct ViewServerCounters {
  std::uint64_t accepted = 0;            ///< TCP connections accepted
  std::uint64_t pages = 0;               ///< GET answered 200 (page, scripts)
  std::uint64_t not_found = 0;           ///< 404 answers
  std::uint64_t bad_requests = 0;        ///< unparsable or oversized requests, wrong methods, non-upgrade /ws
  std::uint64_t timed_out = 0;           ///< HTTP connections closed by idle_timeout
  std::uint64_t websockets = 0;          ///< WebSocket handshakes completed
  std::uint64_t oversized_messages = 0;  ///< WebSocket connections closed for a message above the limit
  std::uint64_t feeds = 0;               ///< frames the feed thread produced
  double feed_seconds = 0.0;             ///< time with at least one WebSocket open (feeds / this = rate)
  std::uint64_t frames_sent = 0;         ///< frames written to a WebSocket (summed over clients)
  std::uint64_t frames_dropped = 0;      ///< frames replaced by a newer one before a slow client read them
  std::uint64_t accept_errors = 0;
  int open_connections = 0;  ///< now (HTTP + WebSocket)
  int open_websockets = 0;   ///< now
  int max_open_connections = 0;
};

class ViewServer {
 public:
  /// Fills the frame to send; called on the "view-feed" thread only, view.rate_hz times a second
  /// while a WebSocket is open. Returns false to send nothing this time. Exceptions are counted
  /// and dropped.
  using Provider = std::function<bool(ViewFrame&)>;

  /// Binds address:port and reads the three.js files (a missing file is reported by
  /// missing_files(); the page then says so). Throws std::system_error naming view.address and
  /// view.port when the address cannot be bound. Not real-time safe. Threads start with start().
  ViewServer(const ViewServerOptions& options, Provider provider);
  ~ViewServer();  ///< stop()
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  void start();
  void stop();  ///< idempotent; closes the port and every connection (a stopped server does not restart)
  [[nodiscard]] std::uint16_t port() const;
  /// "http://ADDRESS:PORT/" (IPv6 in brackets).
  [[nodiscard]] std::string url() const;
  /// The three.js files that could not be read at construction ("" when both were read).
  [[nodiscard]] std::string missing_files() const;
  [[nodiscard]] ViewServerCounters counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The page (view_page.html, embedded at build time).
[[nodiscard]] const std::string& view_page_html();

}  // namespace proxguard::daemon
