// The live view's HTTP + WebSocket server (see view_server.hpp).
#include "ops/view_server.hpp"

#include <utility>  // before Asio: boost 1.74 awaitable.hpp uses std::exchange under C++20

#include <atomic>
// GCC 12's flow analysis reports a "potential null pointer dereference" inside Asio's own
// scheduler (boost/asio/detail/impl/scheduler.ipp) once inlined here; it is not in our code.
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <algorithm>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <fstream>
#include <mutex>
#include <sstream>
#include <system_error>
#include <thread>
#include <vector>

#include <pthread.h>

namespace proxguard::daemon {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

constexpr std::uint32_t kHeaderLimitBytes = 8192;
constexpr auto kFirstAcceptBackoff = std::chrono::milliseconds(50);
constexpr auto kMaxAcceptBackoff = std::chrono::milliseconds(1000);
/// A WebSocket peer that neither answers a ping nor sends anything for this long is closed.
constexpr auto kWebSocketIdle = std::chrono::seconds(30);

/// The two messages of one frame, shared by every client's write queue.
struct Message {
  std::string state;  ///< JSON text
  std::string cloud;  ///< binary
};

bool read_file(const std::filesystem::path& file, std::string& out) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  std::stringstream s;
  s << in.rdbuf();
  out = s.str();
  return static_cast<bool>(in) || in.eof();
}

}  // namespace

namespace view_detail {

class WsSession;

/// The server's state, shared by the acceptor and the sessions (io thread; counters atomic).
struct Core {
  Core(const ViewServerOptions& o, ViewServer::Provider p)
      : options(o), provider(std::move(p)), acceptor(io), backoff_timer(io) {
    beast::error_code ec;
    const auto addr = asio::ip::make_address(options.address, ec);
    const std::string what =
        "view.address " + options.address + ", view.port " + std::to_string(options.port);
    if (ec) throw std::system_error(ec, what);
    const tcp::endpoint ep(addr, options.port);
    acceptor.open(ep.protocol(), ec);
    if (!ec) acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor.bind(ep, ec);
    if (!ec) acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec) throw std::system_error(ec, what);
    bound_port = acceptor.local_endpoint().port();
    const auto three = options.three_dir / "three.min.js";
    const auto orbit = options.three_dir / "examples/js/controls/OrbitControls.js";
    if (!read_file(three, three_js)) missing += three.string();
    if (!read_file(orbit, orbit_js)) missing += (missing.empty() ? "" : ", ") + orbit.string();
  }
  ~Core() { stopping.store(true); }  // sessions destroyed with the io_context must not re-arm accept()
  Core(const Core&) = delete;
  Core& operator=(const Core&) = delete;

  void accept();
  void session_closed() {
    open.fetch_sub(1, std::memory_order_relaxed);
    if (stopping.load() || !paused) return;
    paused = false;
    accept();
  }
  void session_opened() {
    const int n = open.fetch_add(1, std::memory_order_relaxed) + 1;
    if (n > max_open.load(std::memory_order_relaxed)) max_open.store(n, std::memory_order_relaxed);
  }
  /// io thread: hand the frame to every open WebSocket.
  void broadcast(const std::shared_ptr<const Message>& m);
  void feed_loop();

  // Declared before the io_context so that they outlive the sessions it destroys.
  ViewServerOptions options;
  ViewServer::Provider provider;
  std::string three_js, orbit_js, missing;
  std::atomic<bool> stopping{false};
  std::atomic<std::uint64_t> accepted{0}, pages{0}, not_found{0}, bad_requests{0}, timed_out{0},
      websockets{0}, oversized{0}, feeds{0}, frames_sent{0}, frames_dropped{0}, accept_errors{0},
      provider_errors{0};
  std::atomic<int> open{0}, max_open{0}, open_ws{0};
  std::atomic<std::int64_t> feed_ns{0};               ///< feed thread: periods with a WebSocket open
  bool paused = false;                                ///< io thread: accepting stopped at max_connections
  std::vector<std::weak_ptr<WsSession>> ws_sessions;  ///< io thread
  std::chrono::milliseconds backoff = kFirstAcceptBackoff;
  std::mutex feed_mutex;  ///< feed thread's sleep vs stop()
  std::condition_variable feed_cv;
  asio::io_context io{1};
  tcp::acceptor acceptor;
  asio::steady_timer backoff_timer;
  std::thread thread, feed_thread;
  std::uint16_t bound_port = 0;
};

/// One WebSocket client: reads (and drops) what the browser sends, writes the frames.
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket socket, Core& server) : ws_(std::move(socket)), server_(server) {
    server_.session_opened();
  }
  ~WsSession() {
    if (counted_) server_.open_ws.fetch_sub(1, std::memory_order_relaxed);
    server_.session_closed();
  }
  WsSession(const WsSession&) = delete;
  WsSession& operator=(const WsSession&) = delete;

  void run(http::request<http::empty_body> req) {
    beast::get_lowest_layer(ws_).expires_never();
    websocket::stream_base::timeout t{};
    t.handshake_timeout = server_.options.idle_timeout;
    t.idle_timeout = kWebSocketIdle;
    t.keep_alive_pings = true;
    ws_.set_option(t);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "proxguardd"); }));
    ws_.read_message_max(server_.options.max_message_bytes);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) {
        self->server_.bad_requests.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      self->counted_ = true;
      self->server_.open_ws.fetch_add(1, std::memory_order_relaxed);
      self->server_.websockets.fetch_add(1, std::memory_order_relaxed);
      self->server_.ws_sessions.push_back(self);
      self->read();
    });
  }

  /// io thread: write `m` now, or keep it as the next one (replacing an unsent older frame).
  void send(const std::shared_ptr<const Message>& m) {
    if (writing_) {
      if (pending_) server_.frames_dropped.fetch_add(1, std::memory_order_relaxed);
      pending_ = m;
      return;
    }
    write(m);
  }

 private:
  void read() {
    // The page sends nothing; whatever a client sends is read and dropped (the view is read-only).
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        if (ec == websocket::error::message_too_big)
          self->server_.oversized.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      self->in_.consume(self->in_.size());
      self->read();
    });
  }

  void write(const std::shared_ptr<const Message>& m) {
    writing_ = m;
    ws_.text(true);
    ws_.async_write(asio::buffer(m->state), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;
      self->ws_.binary(true);
      self->ws_.async_write(asio::buffer(self->writing_->cloud), [self](beast::error_code e, std::size_t) {
        if (e) return;
        self->server_.frames_sent.fetch_add(1, std::memory_order_relaxed);
        self->writing_.reset();
        if (self->pending_) {
          auto next = std::move(self->pending_);
          self->pending_.reset();
          self->write(next);
        }
      });
    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  Core& server_;
  beast::flat_buffer in_;
  std::shared_ptr<const Message> writing_, pending_;
  bool counted_ = false;
};

void Core::broadcast(const std::shared_ptr<const Message>& m) {
  auto live = ws_sessions.begin();
  for (auto& w : ws_sessions) {
    if (auto s = w.lock()) {
      s->send(m);
      *live++ = w;
    }
  }
  ws_sessions.erase(live, ws_sessions.end());
}

}  // namespace view_detail

struct ViewServer::Impl : view_detail::Core {
  using Core::Core;
};

namespace {

using view_detail::Core;

/// One HTTP request: a file, an error, or the WebSocket upgrade of /ws.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket socket, Core& server) : stream_(std::move(socket)), server_(server) {
    server_.session_opened();
  }
  ~HttpSession() { server_.session_closed(); }
  HttpSession(const HttpSession&) = delete;
  HttpSession& operator=(const HttpSession&) = delete;

  void run() {
    parser_.header_limit(kHeaderLimitBytes);
    parser_.body_limit(0);
    stream_.expires_after(server_.options.idle_timeout);
    http::async_read(stream_, buffer_, parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

 private:
  void on_read(beast::error_code ec) {
    if (ec == beast::error::timeout) {
      server_.timed_out.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (ec == http::error::header_limit) {
      answer(http::status::request_header_fields_too_large, "text/plain; charset=utf-8",
             "request header above 8 KiB\n", 11);
      server_.bad_requests.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (ec == http::error::body_limit) {
      // The page's requests carry no body: refuse one (405 for a method other than GET/HEAD).
      const auto m = parser_.get().method();
      const bool get = m == http::verb::get || m == http::verb::head;
      answer(get ? http::status::payload_too_large : http::status::method_not_allowed,
             "text/plain; charset=utf-8", get ? "request bodies are refused\n" : "read-only: GET only\n",
             parser_.get().version());
      server_.bad_requests.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (ec) {
      if (ec != http::error::end_of_stream) server_.bad_requests.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    respond();
  }

  void respond() {
    const auto& req = parser_.get();
    std::string target(req.target());
    target = target.substr(0, target.find('?'));
    const bool get = req.method() == http::verb::get || req.method() == http::verb::head;
    if (!get) {
      server_.bad_requests.fetch_add(1, std::memory_order_relaxed);
      answer(http::status::method_not_allowed, "text/plain; charset=utf-8", "read-only: GET only\n",
             req.version());
      return;
    }
    if (target == "/ws") {
      if (!websocket::is_upgrade(req)) {
        server_.bad_requests.fetch_add(1, std::memory_order_relaxed);
        answer(http::status::bad_request, "text/plain; charset=utf-8", "/ws is a WebSocket\n", req.version());
        return;
      }
      // The socket moves to a WebSocket session (which counts as one open connection itself).
      std::make_shared<view_detail::WsSession>(stream_.release_socket(), server_)->run(parser_.release());
      return;
    }
    const std::string* body = nullptr;
    const char* type = "text/plain; charset=utf-8";
    if (target == "/" || target == "/index.html") {
      body = &view_page_html();
      type = "text/html; charset=utf-8";
    } else if (target == "/three.min.js" && !server_.three_js.empty()) {
      body = &server_.three_js;
      type = "application/javascript";
    } else if (target == "/OrbitControls.js" && !server_.orbit_js.empty()) {
      body = &server_.orbit_js;
      type = "application/javascript";
    }
    if (body == nullptr) {
      server_.not_found.fetch_add(1, std::memory_order_relaxed);
      const bool script = target == "/three.min.js" || target == "/OrbitControls.js";
      answer(http::status::not_found, "text/plain; charset=utf-8",
             script ? "not found: " + server_.missing + " (install Debian's libjs-three)\n"
                    : std::string("not found: the view is at /\n"),
             req.version());
      return;
    }
    server_.pages.fetch_add(1, std::memory_order_relaxed);
    answer(http::status::ok, type, req.method() == http::verb::head ? std::string() : *body, req.version(),
           req.method() == http::verb::head ? body->size() : 0);
  }

  void answer(http::status status, const char* type, std::string body, unsigned version,
              std::size_t head_length = 0) {
    auto res = std::make_shared<http::response<http::string_body>>(status, version);
    res->keep_alive(false);
    res->set(http::field::server, "proxguardd");
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-store");
    if (status == http::status::method_not_allowed) res->set(http::field::allow, "GET, HEAD");
    res->body() = std::move(body);
    res->prepare_payload();
    if (head_length > 0) res->content_length(head_length);
    stream_.expires_after(server_.options.idle_timeout);
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
      if (ec == beast::error::timeout) self->server_.timed_out.fetch_add(1, std::memory_order_relaxed);
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  http::request_parser<http::empty_body> parser_;
  Core& server_;
};

}  // namespace

void view_detail::Core::accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted || stopping.load()) return;
    if (ec) {
      accept_errors.fetch_add(1, std::memory_order_relaxed);
      backoff_timer.expires_after(backoff);
      backoff = std::min(backoff * 2, std::chrono::milliseconds(kMaxAcceptBackoff));
      backoff_timer.async_wait([this](beast::error_code e) {
        if (!e && !stopping.load()) accept();
      });
      return;
    }
    backoff = kFirstAcceptBackoff;
    accepted.fetch_add(1, std::memory_order_relaxed);
    std::make_shared<HttpSession>(std::move(socket), *this)->run();
    if (open.load(std::memory_order_relaxed) >= options.max_connections) {
      paused = true;  // further connections wait in the listen queue until a session ends
      return;
    }
    accept();
  });
}

void view_detail::Core::feed_loop() {
  (void)pthread_setname_np(pthread_self(), "view-feed");
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / options.rate_hz));
  auto next = std::chrono::steady_clock::now();
  ViewFrame frame;
  for (;;) {
    next += period;
    {
      std::unique_lock<std::mutex> lock(feed_mutex);
      if (feed_cv.wait_until(lock, next, [this] { return stopping.load(); })) return;
    }
    const auto now = std::chrono::steady_clock::now();
    if (now > next + period) next = now;  // late (a slow provider): skip ahead, do not burst
    if (open_ws.load(std::memory_order_relaxed) == 0) continue;
    feed_ns.fetch_add(std::chrono::duration_cast<std::chrono::nanoseconds>(period).count(),
                      std::memory_order_relaxed);
    auto m = std::make_shared<Message>();
    try {
      if (!provider(frame)) continue;
      m->state = encode_view_state(frame);
      m->cloud = encode_view_cloud(frame, options.max_points);
    } catch (const std::exception&) {
      provider_errors.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    feeds.fetch_add(1, std::memory_order_relaxed);
    asio::post(io, [this, m = std::shared_ptr<const Message>(std::move(m))] { broadcast(m); });
  }
}

ViewServer::ViewServer(const ViewServerOptions& options, Provider provider)
    : impl_(std::make_unique<Impl>(options, std::move(provider))) {}

ViewServer::~ViewServer() { stop(); }

void ViewServer::start() {
  if (impl_->thread.joinable()) return;
  impl_->accept();
  impl_->thread = std::thread([this] {
    (void)pthread_setname_np(pthread_self(), "view");
    impl_->io.run();
  });
  impl_->feed_thread = std::thread([this] { impl_->feed_loop(); });
}

void ViewServer::stop() {
  {
    const std::lock_guard<std::mutex> lock(impl_->feed_mutex);
    impl_->stopping.store(true);
  }
  impl_->feed_cv.notify_all();
  if (impl_->feed_thread.joinable()) impl_->feed_thread.join();
  if (!impl_->thread.joinable()) return;
  impl_->io.stop();
  impl_->thread.join();
  beast::error_code ignored;
  impl_->acceptor.close(ignored);
}

std::uint16_t ViewServer::port() const { return impl_->bound_port; }

std::string ViewServer::url() const {
  const std::string& a = impl_->options.address;
  const bool v6 = a.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + a + "]" : a) + ":" + std::to_string(impl_->bound_port) + "/";
}

std::string ViewServer::missing_files() const { return impl_->missing; }

ViewServerCounters ViewServer::counters() const {
  constexpr auto r = std::memory_order_relaxed;
  ViewServerCounters c;
  c.accepted = impl_->accepted.load(r);
  c.pages = impl_->pages.load(r);
  c.not_found = impl_->not_found.load(r);
  c.bad_requests = impl_->bad_requests.load(r);
  c.timed_out = impl_->timed_out.load(r);
  c.websockets = impl_->websockets.load(r);
  c.oversized_messages = impl_->oversized.load(r);
  c.feeds = impl_->feeds.load(r);
  c.feed_seconds = static_cast<double>(impl_->feed_ns.load(r)) * 1e-9;
  c.frames_sent = impl_->frames_sent.load(r);
  c.frames_dropped = impl_->frames_dropped.load(r);
  c.accept_errors = impl_->accept_errors.load(r);
  c.open_connections = impl_->open.load(r);
  c.open_websockets = impl_->open_ws.load(r);
  c.max_open_connections = impl_->max_open.load(r);
  return c;
}

}  // namespace proxguard::daemon
