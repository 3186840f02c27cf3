// Loopback Prometheus endpoint: GET /metrics returns the provider's text with the exposition
// content type; other paths 404, other methods 405; bound to 127.0.0.1 only.
#include "ops/metrics_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <string>

#include "proxguard/protocol/metrics.hpp"

using proxguard::daemon::MetricsServer;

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
