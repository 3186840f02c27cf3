// Web clients for integration tests, over real loopback sockets: a raw HTTP exchange (for bad
// requests), a WebSocket client (Boost.Beast; every operation bounded by a timeout), a Chrome
// DevTools Protocol client driving a headless Chromium, base64 and RGB PNG decoding (libpng).
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <png.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <utility>  // before Asio: boost 1.74 awaitable.hpp uses std::exchange under C++20

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tcp.hpp"

namespace proxguard::test {

/// Send `request` (raw bytes) to 127.0.0.1:port and read until the peer closes or `timeout`
/// passes; the bytes received ("" when the connection failed).
inline std::string http_exchange(int port, const std::string& request,
                                 std::chrono::milliseconds timeout = std::chrono::milliseconds(5000)) {
  const int fd = tcp_connect(port);
  if (fd < 0) return {};
  std::size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<std::size_t>(n);
  }
  std::string reply;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  char buf[65536];
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    reply.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return reply;
}

/// "GET target" over HTTP/1.1; the status code (0 when no answer) and the body.
inline int http_get(int port, const std::string& target, std::string* body = nullptr) {
  const std::string reply =
      http_exchange(port, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                              "\r\nConnection: close\r\n\r\n");
  if (reply.rfind("HTTP/1.1 ", 0) != 0) return 0;
  if (body != nullptr) {
    const auto end = reply.find("\r\n\r\n");
    *body = end == std::string::npos ? std::string() : reply.substr(end + 4);
  }
  return std::atoi(reply.c_str() + 9);
}

/// A WebSocket client; every call returns within its timeout (the operation is then cancelled).
class WsClient {
 public:
  /// Connect to ws://127.0.0.1:port/target; false (and error()) when that fails.
  bool connect(int port, const std::string& target, std::chrono::milliseconds timeout,
               const std::string& host = "127.0.0.1") {
    const boost::asio::ip::tcp::endpoint ep(boost::asio::ip::make_address("127.0.0.1"),
                                            static_cast<std::uint16_t>(port));
    ec_ = run([&](auto h) { ws_.next_layer().async_connect(ep, h); }, timeout);
    if (ec_) return false;
    ec_ = run([&](auto h) { ws_.async_handshake(host + ":" + std::to_string(port), target, h); }, timeout);
    return !ec_;
  }
  /// One message: its payload and whether it was text. False on error or timeout.
  bool read(std::string& payload, bool& text, std::chrono::milliseconds timeout) {
    boost::beast::flat_buffer buffer;
    ec_ = run([&](auto h) { ws_.async_read(buffer, h); }, timeout);
    if (ec_) return false;
    payload = boost::beast::buffers_to_string(buffer.data());
    text = ws_.got_text();
    return true;
  }
  bool write(const std::string& payload, bool text, std::chrono::milliseconds timeout) {
    ws_.text(text);
    ec_ = run([&](auto h) { ws_.async_write(boost::asio::buffer(payload), h); }, timeout);
    return !ec_;
  }
  [[nodiscard]] boost::beast::error_code error() const { return ec_; }
  [[nodiscard]] boost::beast::websocket::close_reason reason() const { return ws_.reason(); }

 private:
  template <class Start>
  boost::beast::error_code run(Start start, std::chrono::milliseconds timeout) {
    boost::beast::error_code result = boost::asio::error::timed_out;
    bool done = false;
    io_.restart();
    start([&](boost::beast::error_code ec, auto&&...) {
      result = ec;
      done = true;
    });
    io_.run_for(timeout);
    if (!done) {
      boost::beast::error_code ignored;
      ws_.next_layer().cancel(ignored);
      ws_.next_layer().close(ignored);
      io_.restart();
      io_.run();
      result = boost::asio::error::timed_out;
    }
    return result;
  }

  boost::asio::io_context io_;
  boost::beast::websocket::stream<boost::asio::ip::tcp::socket> ws_{io_};
  boost::beast::error_code ec_;
};

/// Chrome DevTools Protocol over a page target's WebSocket.
class DevTools {
 public:
  /// `ws_url`: ws://127.0.0.1:PORT/devtools/page/ID.
  bool connect(const std::string& ws_url, std::chrono::milliseconds timeout) {
    const std::string prefix = "ws://127.0.0.1:";
    if (ws_url.rfind(prefix, 0) != 0) return false;
    const auto slash = ws_url.find('/', prefix.size());
    const int port = std::atoi(ws_url.substr(prefix.size(), slash - prefix.size()).c_str());
    return ws_.connect(port, ws_url.substr(slash), timeout);
  }
  /// The result of `method` (null on error or timeout).
  nlohmann::json call(const std::string& method, const nlohmann::json& params,
                      std::chrono::milliseconds timeout) {
    const int id = ++id_;
    if (!ws_.write(nlohmann::json{{"id", id}, {"method", method}, {"params", params}}.dump(), true, timeout))
      return nullptr;
    for (;;) {
      std::string payload;
      bool text = false;
      if (!ws_.read(payload, text, timeout)) return nullptr;
      const auto j = nlohmann::json::parse(payload, nullptr, false);
      if (j.is_object() && j.value("id", -1) == id)
        return j.contains("result") ? j["result"] : nlohmann::json(nullptr);
    }
  }
  /// Evaluate a JavaScript expression in the page; its value (null when it threw).
  nlohmann::json eval(const std::string& expression,
                      std::chrono::milliseconds timeout = std::chrono::milliseconds(10000)) {
    const auto r = call("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}}, timeout);
    if (!r.is_object() || r.contains("exceptionDetails") || !r.contains("result")) return nullptr;
    return r["result"].value("value", nlohmann::json(nullptr));
  }

 private:
  WsClient ws_;
  int id_ = 0;
};

inline std::vector<std::uint8_t> base64_decode(const std::string& in) {
  std::vector<std::uint8_t> out;
  std::uint32_t acc = 0;
  int bits = 0;
  for (const char ch : in) {
    int v = -1;
    if (ch >= 'A' && ch <= 'Z') v = ch - 'A';
    if (ch >= 'a' && ch <= 'z') v = ch - 'a' + 26;
    if (ch >= '0' && ch <= '9') v = ch - '0' + 52;
    if (ch == '+') v = 62;
    if (ch == '/') v = 63;
    if (v < 0) continue;
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>((acc >> bits) & 0xFFU));
    }
  }
  return out;
}

/// An 8-bit RGB image.
struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  [[nodiscard]] const std::uint8_t* at(int x, int y) const {
    return &rgb[3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                     static_cast<std::size_t>(x))];
  }
};

/// Decode a PNG (any colour type) to RGB8 with libpng's simplified API; false when it is not one.
inline bool decode_png_rgb(const std::uint8_t* data, std::size_t size, RgbImage& out) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_memory(&image, data, size) == 0) return false;
  image.format = PNG_FORMAT_RGBA;  // alpha dropped below (no background to composite onto)
  std::vector<std::uint8_t> rgba(PNG_IMAGE_SIZE(image), 0);
  if (png_image_finish_read(&image, nullptr, rgba.data(), 0, nullptr) == 0) {
    png_image_free(&image);
    return false;
  }
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.rgb.resize(rgba.size() / 4 * 3);
  for (std::size_t i = 0; i < rgba.size() / 4; ++i) {
    for (std::size_t k = 0; k < 3; ++k) out.rgb[3 * i + k] = rgba[4 * i + k];
  }
  return true;
}

}  // namespace proxguard::test
