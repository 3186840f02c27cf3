// Loopback Prometheus endpoint (see metrics_server.hpp).
#include "ops/metrics_server.hpp"

#include <utility>  // before Asio: boost 1.74 awaitable.hpp uses std::exchange under C++20

#include <atomic>
// GCC 12's flow analysis reports a "potential null pointer dereference" inside Asio's own
// scheduler (boost/asio/detail/impl/scheduler.ipp) once inlined here; it is not in our code.
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <exception>
#include <system_error>
#include <thread>

namespace proxguard::daemon {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

namespace {

constexpr std::uint32_t kHeaderLimitBytes = 8192;
constexpr auto kTimeout = std::chrono::seconds(5);

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, const MetricsServer::Provider& provider, std::atomic<std::uint64_t>& scrapes)
      : stream_(std::move(socket)), provider_(provider), scrapes_(scrapes) {}

  void run() {
    parser_.header_limit(kHeaderLimitBytes);
    parser_.body_limit(0);
    stream_.expires_after(kTimeout);
    http::async_read(stream_, buffer_, parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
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
        res->body() = provider_();
        res->result(http::status::ok);
        res->set(http::field::content_type, "text/plain; version=0.0.4; charset=utf-8");
        scrapes_.fetch_add(1, std::memory_order_relaxed);
      } catch (const std::exception& e) {
        res->result(http::status::internal_server_error);
        res->set(http::field::content_type, "text/plain; charset=utf-8");
        res->body() = std::string("metrics unavailable: ") + e.what() + "\n";
      }
    }
    res->prepare_payload();
    if (req.method() == http::verb::head) res->body().clear();
    stream_.expires_after(kTimeout);
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code, std::size_t) {
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  http::request_parser<http::empty_body> parser_;
  const MetricsServer::Provider& provider_;
  std::atomic<std::uint64_t>& scrapes_;
};

}  // namespace

struct MetricsServer::Impl {
  Impl(std::uint16_t port, Provider p) : provider(std::move(p)), acceptor(io) {
    const tcp::endpoint ep(asio::ip::make_address_v4("127.0.0.1"), port);
    beast::error_code ec;
    acceptor.open(ep.protocol(), ec);
    if (!ec) acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor.bind(ep, ec);
    if (!ec) acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec) throw std::system_error(ec, "metrics.port " + std::to_string(port) + ": 127.0.0.1");
    bound_port = acceptor.local_endpoint().port();
  }
  void accept() {
    acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
      if (ec == asio::error::operation_aborted) return;
      if (!ec) std::make_shared<Session>(std::move(socket), provider, scrapes)->run();
      accept();
    });
  }

  Provider provider;
  asio::io_context io{1};
  tcp::acceptor acceptor;
  std::thread thread;
  std::atomic<std::uint64_t> scrapes{0};
  std::uint16_t bound_port = 0;
};

MetricsServer::MetricsServer(std::uint16_t port, Provider provider)
    : impl_(std::make_unique<Impl>(port, std::move(provider))) {}

MetricsServer::~MetricsServer() { stop(); }

void MetricsServer::start() {
  if (impl_->thread.joinable()) return;
  impl_->accept();
  impl_->thread = std::thread([this] { impl_->io.run(); });
}

void MetricsServer::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->io.stop();
  impl_->thread.join();
  beast::error_code ignored;
  impl_->acceptor.close(ignored);  // refuse further connections; the server cannot restart
}

std::uint16_t MetricsServer::port() const { return impl_->bound_port; }

std::uint64_t MetricsServer::scrapes() const { return impl_->scrapes.load(std::memory_order_relaxed); }

}  // namespace proxguard::daemon
