// Loopback Prometheus endpoint (see metrics_server.hpp).
#include "ops/metrics_server.hpp"

#include <utility>  // before Asio: boost 1.74 awaitable.hpp uses std::exchange under C++20

#include <atomic>
// GCC 12's flow analysis reports a "potential null pointer dereference" inside Asio's own
// scheduler (boost/asio/detail/impl/scheduler.ipp) once inlined here; it is not in our code.
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <algorithm>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <exception>
#include <system_error>
#include <thread>

#include <pthread.h>

namespace proxguard::daemon {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

namespace {

constexpr std::uint32_t kHeaderLimitBytes = 8192;
constexpr auto kFirstAcceptBackoff = std::chrono::milliseconds(50);
constexpr auto kMaxAcceptBackoff = std::chrono::milliseconds(1000);

}  // namespace

namespace metrics_detail {

/// The server's state, shared by the acceptor and the sessions (io thread; counters atomic).
struct Core {
  using Provider = MetricsServer::Provider;
  Core(const MetricsServerOptions& o, Provider p)
      : options(o), provider(std::move(p)), acceptor(io), backoff_timer(io) {
    const tcp::endpoint ep(asio::ip::make_address_v4("127.0.0.1"), options.port);
    beast::error_code ec;
    acceptor.open(ep.protocol(), ec);
    if (!ec) acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor.bind(ep, ec);
    if (!ec) acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec) throw std::system_error(ec, "metrics.port " + std::to_string(options.port) + ": 127.0.0.1");
    bound_port = acceptor.local_endpoint().port();
  }
  ~Core() { stopping.store(true); }  // sessions destroyed with the io_context must not re-arm accept()
  Core(const Core&) = delete;
  Core& operator=(const Core&) = delete;

  void accept();
  /// A session ended (io thread): resume accepting if it had paused at max_connections.
  void session_closed() {
    open.fetch_sub(1, std::memory_order_relaxed);
    if (stopping.load() || !paused) return;
    paused = false;
    accept();
  }

  // Declared before the io_context so that they outlive the sessions it destroys.
  MetricsServerOptions options;
  Provider provider;
  std::atomic<bool> stopping{false};
  std::atomic<std::uint64_t> scrapes{0}, accepted{0}, timed_out{0}, accept_errors{0}, at_limit_waits{0};
  std::atomic<int> open{0}, max_open{0};
  bool paused = false;  ///< io thread: accepting stopped at max_connections
  std::chrono::milliseconds backoff = kFirstAcceptBackoff;
  asio::io_context io{1};
  tcp::acceptor acceptor;
  asio::steady_timer backoff_timer;
  std::thread thread;
  std::uint16_t bound_port = 0;
};

}  // namespace metrics_detail

struct MetricsServer::Impl : metrics_detail::Core {
  using Core::Core;
};

namespace {

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, metrics_detail::Core& server) : stream_(std::move(socket)), server_(server) {
    const int n = server_.open.fetch_add(1, std::memory_order_relaxed) + 1;
    if (n > server_.max_open.load(std::memory_order_relaxed))
      server_.max_open.store(n, std::memory_order_relaxed);
  }
  ~Session() { server_.session_closed(); }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  void run() {
    parser_.header_limit(kHeaderLimitBytes);
    parser_.body_limit(0);
    // The whole request must arrive within the idle timeout (a slow or silent client is cut off).
    stream_.expires_after(server_.options.idle_timeout);
    http::async_read(stream_, buffer_, parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       if (ec == beast::error::timeout)
                         self->server_.timed_out.fetch_add(1, std::memory_order_relaxed);
                       if (!ec) self->respond();
                     });
  }

 private:
  void respond() {
    const auto& req = parser_.get();
    auto res = std::make_shared<http::response<http::string_body>>();
    res->version(req.version());
    res->keep_alive(false);
    res->set(http::field::server, "proxguardd");
    const std::string target(req.target());
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      res->result(http::status::method_not_allowed);
      res->set(http::field::allow, "GET, HEAD");
      res->set(http::field::content_type, "text/plain; charset=utf-8");
      res->body() = "only GET /metrics\n";
    } else if (target != "/metrics" && target.rfind("/metrics?", 0) != 0) {
      res->result(http::status::not_found);
      res->set(http::field::content_type, "text/plain; charset=utf-8");
      res->body() = "not found: try /metrics\n";
    } else {
      try {
        res->body() = server_.provider();
        res->result(http::status::ok);
        res->set(http::field::content_type, "text/plain; version=0.0.4; charset=utf-8");
        server_.scrapes.fetch_add(1, std::memory_order_relaxed);
      } catch (const std::exception& e) {
        res->result(http::status::internal_server_error);
        res->set(http::field::content_type, "text/plain; charset=utf-8");
        res->body() = std::string("metrics unavailable: ") + e.what() + "\n";
      }
    }
    res->prepare_payload();
    if (req.method() == http::verb::head) res->body().clear();
    // A client that does not read the answer is cut off after the idle timeout as well.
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
  metrics_detail::Core& server_;
};

}  // namespace

void metrics_detail::Core::accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted || stopping.load()) return;
    if (ec) {
      // EMFILE / ENFILE / ENOBUFS / ENOMEM stay until something else closes a descriptor:
      // retrying at once would spin. Wait, doubling the wait up to 1 s; any error is treated so.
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
    std::make_shared<Session>(std::move(socket), *this)->run();
    if (open.load(std::memory_order_relaxed) >= options.max_connections) {
      // At the limit: leave further connections in the listen queue until a session ends.
      paused = true;
      at_limit_waits.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    accept();
  });
}

MetricsServer::MetricsServer(const MetricsServerOptions& options, Provider provider)
    : impl_(std::make_unique<Impl>(options, std::move(provider))) {}

MetricsServer::MetricsServer(std::uint16_t port, Provider provider)
    : MetricsServer(MetricsServerOptions{port, MetricsServerOptions{}.max_connections,
                                         MetricsServerOptions{}.idle_timeout},
                    std::move(provider)) {}

MetricsServer::~MetricsServer() { stop(); }

void MetricsServer::start() {
  if (impl_->thread.joinable()) return;
  impl_->accept();
  impl_->thread = std::thread([this] {
    (void)pthread_setname_np(pthread_self(), "metrics");
    impl_->io.run();
  });
}

void MetricsServer::stop() {
  impl_->stopping.store(true);
  if (!impl_->thread.joinable()) return;
  impl_->io.stop();
  impl_->thread.join();
  beast::error_code ignored;
  impl_->acceptor.close(ignored);  // refuse further connections; the server cannot restart
}

std::uint16_t MetricsServer::port() const { return impl_->bound_port; }

std::uint64_t MetricsServer::scrapes() const { return impl_->scrapes.load(std::memory_order_relaxed); }

MetricsServerCounters MetricsServer::counters() const {
  constexpr auto r = std::memory_order_relaxed;
  MetricsServerCounters c;
  c.scrapes = impl_->scrapes.load(r);
  c.accepted = impl_->accepted.load(r);
  c.timed_out = impl_->timed_out.load(r);
  c.accept_errors = impl_->accept_errors.load(r);
  c.at_limit_waits = impl_->at_limit_waits.load(r);
  c.open_connections = impl_->open.load(r);
  c.max_open_connections = impl_->max_open.load(r);
  return c;
}

}  // namespace proxguard::daemon
