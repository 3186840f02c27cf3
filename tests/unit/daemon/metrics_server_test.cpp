// Loopback Prometheus endpoint: GET /metrics returns the provider's text with the exposition
// content type; other paths 404, other methods 405; bound to 127.0.0.1 only. Abuse: at most
// max_connections open at once, idle connections closed after the timeout, no busy loop when
// accept() runs out of descriptors (RLIMIT_NOFILE lowered), thread CPU time read from /proc.
#include "ops/metrics_server.hpp"

#include <arpa/inet.h>
#include <dirent.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "proxguard/protocol/metrics.hpp"

using proxguard::daemon::MetricsServer;
using proxguard::daemon::MetricsServerOptions;
using namespace std::chrono_literals;

namespace {

std::string http(std::uint16_t port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    ::close(fd);
    return "<connect failed>";
  }
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof(buf), 0)) > 0;) out.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  return out;
}

/// A connected loopback client socket (not sending anything), or -1.
int connect_idle(std::uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

/// utime + stime of this process's thread named `name`, in clock ticks; -1 when there is none.
long thread_cpu_ticks(const std::string& name) {
  DIR* d = ::opendir("/proc/self/task");
  if (d == nullptr) return -1;
  long ticks = -1;
  while (const dirent* e = ::readdir(d)) {
    if (e->d_name[0] == '.') continue;
    const std::string base = std::string("/proc/self/task/") + e->d_name;
    std::ifstream comm(base + "/comm");
    std::string c;
    std::getline(comm, c);
    if (c != name) continue;
    std::ifstream stat(base + "/stat");
    std::string line;
    std::getline(stat, line);
    std::istringstream rest(line.substr(line.rfind(')') + 2));
    std::string f;
    long utime = 0, stime = 0;
    for (int i = 3; i <= 15 && rest >> f; ++i) {
      if (i == 14) utime = std::stol(f);
      if (i == 15) stime = std::stol(f);
    }
    ticks = utime + stime;
  }
  ::closedir(d);
  return ticks;
}

/// Seconds until the peer closes `fd` (recv returns 0 or an error), at most `limit`.
bool closed_by_peer_within(int fd, std::chrono::milliseconds limit) {
  timeval tv{static_cast<time_t>(limit.count() / 1000),
             static_cast<suseconds_t>((limit.count() % 1000) * 1000)};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  char c = 0;
  const ssize_t n = ::recv(fd, &c, 1, 0);
  return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK);
}

std::string body_of(const std::string& response) {
  const auto p = response.find("\r\n\r\n");
  return p == std::string::npos ? "" : response.substr(p + 4);
}

}  // namespace

TEST(MetricsServer, ServesTheExpositionOnLoopback) {
  proxguard::metrics::MetricsSnapshot snap;
  snap.frames_received = 42;
  const std::string text = proxguard::metrics::format_prometheus(snap);
  MetricsServer server(0, [&] { return text; });
  server.start();
  ASSERT_NE(server.port(), 0);

  const std::string ok = http(server.port(), "GET /metrics HTTP/1.1\r\nHost: localhost\r\n\r\n");
  EXPECT_EQ(ok.rfind("HTTP/1.1 200 OK\r\n", 0), 0U) << ok;
  EXPECT_NE(ok.find("Content-Type: text/plain; version=0.0.4; charset=utf-8\r\n"), std::string::npos);
  EXPECT_EQ(body_of(ok), text);
  EXPECT_NE(body_of(ok).find("proxguard_frames_received_total 42\n"), std::string::npos);

  const std::string missing = http(server.port(), "GET /other HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(missing.rfind("HTTP/1.1 404 Not Found\r\n", 0), 0U) << missing;
  const std::string post =
      http(server.port(), "POST /metrics HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n");
  EXPECT_EQ(post.rfind("HTTP/1.1 405 Method Not Allowed\r\n", 0), 0U) << post;
  EXPECT_EQ(http(server.port(), "garbage\r\n\r\n"), "");  // unparsable: closed without a reply
  EXPECT_EQ(body_of(http(server.port(), "GET /metrics HTTP/1.0\r\n\r\n")), text);  // still serving
  EXPECT_EQ(server.scrapes(), 2U);
  server.stop();
  EXPECT_EQ(http(server.port(), "GET /metrics HTTP/1.1\r\n\r\n"), "<connect failed>");
}

TEST(MetricsServer, ProviderErrorsBecome500) {
  MetricsServer server(0, []() -> std::string { throw std::runtime_error("no snapshot yet"); });
  server.start();
  const std::string r = http(server.port(), "GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(r.rfind("HTTP/1.1 500 Internal Server Error\r\n", 0), 0U) << r;
  EXPECT_EQ(body_of(r), "metrics unavailable: no snapshot yet\n");
}

TEST(MetricsServer, PortInUseThrows) {
  MetricsServer a(0, [] { return std::string(); });
  EXPECT_THROW(MetricsServer(a.port(), [] { return std::string(); }), std::system_error);
}

// More clients than max_connections: the server holds at most the limit open (the rest wait in
// the listen queue), closes idle ones after the timeout, and answers a scrape afterwards.
TEST(MetricsServer, CapsConnectionsAndClosesIdleOnes) {
  MetricsServerOptions o;
  o.max_connections = 4;
  o.idle_timeout = 500ms;
  MetricsServer server(o, [] { return std::string("x 1\n"); });
  server.start();
  std::vector<int> clients;
  for (int i = 0; i < 12; ++i) {
    const int fd = connect_idle(server.port());  // completes in the kernel's listen queue
    ASSERT_GE(fd, 0);
    clients.push_back(fd);
  }
  std::this_thread::sleep_for(200ms);
  auto c = server.counters();
  EXPECT_EQ(c.open_connections, 4);
  EXPECT_EQ(c.accepted, 4U);
  // The first four are cut off by the idle timeout (bounded wait, not a speed assertion).
  for (int i = 0; i < 4; ++i)
    EXPECT_TRUE(closed_by_peer_within(clients[static_cast<std::size_t>(i)], 10s)) << i;
  // All twelve are served (accepted, then timed out) in groups of at most four.
  for (int i = 0; i < 400 && server.counters().timed_out < 12; ++i) std::this_thread::sleep_for(25ms);
  c = server.counters();
  EXPECT_EQ(c.timed_out, 12U);
  EXPECT_LE(c.max_open_connections, 4);
  EXPECT_GE(c.at_limit_waits, 1U);
  for (int fd : clients) ::close(fd);
  EXPECT_EQ(body_of(http(server.port(), "GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n")), "x 1\n");
}

// accept() failing with EMFILE (descriptor limit lowered to what is open now) must not make the
// server thread spin: its CPU time over 2 s of EMFILE stays a small fraction of the 2 s. Once
// descriptors are free again it serves.
TEST(MetricsServer, BacksOffWhenOutOfDescriptors) {
  MetricsServerOptions o;
  o.max_connections = 64;
  o.idle_timeout = 60s;
  MetricsServer server(o, [] { return std::string("x 1\n"); });
  server.start();
  const long tick = ::sysconf(_SC_CLK_TCK);
  // The server thread names itself once it runs: wait for it (bounded).
  for (int i = 0; i < 200 && thread_cpu_ticks("metrics") < 0; ++i) std::this_thread::sleep_for(5ms);
  ASSERT_GE(thread_cpu_ticks("metrics"), 0) << "no thread named metrics";

  // Hold connections open at the descriptor limit: each accepted one costs the server a
  // descriptor and each client one more here; then lower the limit below what is open.
  std::vector<int> clients;
  for (int i = 0; i < 8; ++i) clients.push_back(connect_idle(server.port()));
  std::this_thread::sleep_for(200ms);
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &old), 0);
  int max_fd = 0;
  if (DIR* d = ::opendir("/proc/self/fd")) {
    while (const dirent* e = ::readdir(d)) {
      if (e->d_name[0] != '.') max_fd = std::max(max_fd, std::atoi(e->d_name));
    }
    ::closedir(d);
  }
  rlimit low = old;
  low.rlim_cur = static_cast<rlim_t>(max_fd + 1);
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
  // Fill every free number below the limit, then free one for the client socket of a
  // connection the server cannot accept (it has no descriptor left for it).
  std::vector<int> fillers;
  for (int f; (f = ::dup(0)) >= 0;) fillers.push_back(f);
  ASSERT_FALSE(fillers.empty());
  ::close(fillers.back());
  fillers.pop_back();
  const int pending = connect_idle(server.port());
  ASSERT_GE(pending, 0) << "the test could not create its client socket";
  std::this_thread::sleep_for(100ms);
  const long before = thread_cpu_ticks("metrics");
  std::this_thread::sleep_for(2s);
  const long after = thread_cpu_ticks("metrics");
  const std::uint64_t errors = server.counters().accept_errors;
  for (int f : fillers) ::close(f);
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &old), 0);
  EXPECT_GE(errors, 1U) << "accept never failed: the limit was not low enough";
  EXPECT_LE(errors, 20U);  // back-off 50 ms doubling to 1 s: a handful of attempts in 2 s
  EXPECT_LT(static_cast<double>(after - before) / static_cast<double>(tick), 0.2)
      << "metrics thread used " << (after - before) << " ticks in 2 s";
  for (int fd : clients) ::close(fd);
  ::close(pending);
  EXPECT_EQ(body_of(http(server.port(), "GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n")), "x 1\n");
}
