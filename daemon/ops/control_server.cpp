// Control socket server: poll() loop on its own thread (docs/control-protocol.md).
#include "ops/control_server.hpp"

#include <grp.h>
#include <poll.h>
#include <pwd.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <exception>
#include <system_error>
#include <vector>

#include "proxguard/core/error.hpp"

namespace proxguard::daemon {
namespace {

[[noreturn]] void throw_errno(const std::string& what) {
  throw std::system_error(errno, std::generic_category(), what);
}

sockaddr_un make_address(const std::filesystem::path& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const std::string s = path.string();
  if (s.empty() || s.size() >= sizeof(addr.sun_path)) {
    throw InputError("control.socket " + s + ": path must be 1.." +
                     std::to_string(sizeof(addr.sun_path) - 1) + " bytes long");
  }
  std::memcpy(addr.sun_path, s.c_str(), s.size() + 1);
  return addr;
}

std::optional<gid_t> lookup_group(const std::string& name) {
  if (name.empty()) return std::nullopt;
  std::vector<char> buf(16384);
  group gr{};
  group* result = nullptr;
  if (getgrnam_r(name.c_str(), &gr, buf.data(), buf.size(), &result) != 0 || result == nullptr)
    return std::nullopt;
  return gr.gr_gid;
}

void close_fd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

std::int64_t now_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

struct ControlServer::Client {
  int fd = -1;
  PeerCred peer;
  std::string in, out;
  bool closing = false;        ///< close once `out` is flushed; read nothing more
  std::int64_t active_ns = 0;  ///< connected, or the last complete request line (monotonic)
};

ControlServer::ControlServer(ControlServerOptions options, ControlHandler handler)
    : options_(std::move(options)), handler_(std::move(handler)) {
  group_gid_ = lookup_group(options_.group);
  const sockaddr_un addr = make_address(options_.socket_path);
  const std::string path = options_.socket_path.string();

  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) throw InputError("control.socket " + path + ": exists and is not a socket");
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (probe < 0) throw_errno("socket");
    const bool live = ::connect(probe, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) == 0;
    ::close(probe);
    if (live) throw InputError("control.socket " + path + ": another process is listening on it");
    if (::unlink(path.c_str()) != 0) throw_errno("control.socket " + path + ": removing the stale socket");
  }

  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (listen_fd_ < 0) throw_errno("socket");
  try {
    if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
      throw_errno("control.socket " + path + ": bind");
    }
    // Nobody can connect before listen(), so fixing owner and mode here leaves no window.
    if (group_gid_ && ::chown(path.c_str(), static_cast<uid_t>(-1), *group_gid_) != 0) {
      throw_errno("control.socket " + path + ": chown to group " + options_.group);
    }
    if (::chmod(path.c_str(), 0660) != 0) throw_errno("control.socket " + path + ": chmod 0660");
    if (::listen(listen_fd_, SOMAXCONN) != 0) throw_errno("control.socket " + path + ": listen");
    wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (wake_fd_ < 0) throw_errno("eventfd");
  } catch (...) {
    close_fd(listen_fd_);
    ::unlink(path.c_str());
    throw;
  }
}

ControlServer::~ControlServer() {
  stop();
  close_fd(listen_fd_);
  close_fd(wake_fd_);
  ::unlink(options_.socket_path.c_str());
}

void ControlServer::start() {
  if (!thread_.joinable()) thread_ = std::thread([this] { run(); });
}

void ControlServer::stop() {
  if (!thread_.joinable()) return;
  const std::uint64_t one = 1;
  [[maybe_unused]] const auto n = ::write(wake_fd_, &one, sizeof(one));
  thread_.join();
}

bool ControlServer::is_privileged(uid_t uid, gid_t gid, const std::vector<gid_t>& peer_groups) const {
  if (uid == 0) return true;
  if (!group_gid_) return false;
  const gid_t g = *group_gid_;
  if (gid == g || std::find(peer_groups.begin(), peer_groups.end(), g) != peer_groups.end()) return true;
  std::vector<char> buf(16384);
  passwd pw{};
  passwd* result = nullptr;
  if (getpwuid_r(uid, &pw, buf.data(), buf.size(), &result) != 0 || result == nullptr) return false;
  int n = 64;
  std::vector<gid_t> groups(static_cast<std::size_t>(n));
  if (getgrouplist(pw.pw_name, pw.pw_gid, groups.data(), &n) < 0) {
    groups.resize(static_cast<std::size_t>(n));
    if (getgrouplist(pw.pw_name, pw.pw_gid, groups.data(), &n) < 0) return false;
  }
  groups.resize(static_cast<std::size_t>(n));
  return std::find(groups.begin(), groups.end(), g) != groups.end();
}

bool ControlServer::accept_clients(std::vector<Client>& clients) {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (fd < 0) {
      // EMFILE / ENFILE / ENOBUFS / ENOMEM stay until a descriptor or memory is freed: the
      // pending connection keeps the socket readable, so polling again at once would spin.
      if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
        accept_errors_.fetch_add(1, std::memory_order_relaxed);
        return false;
      }
      return true;  // EAGAIN (or a transient error such as ECONNABORTED): poll again
    }
    Client c;
    c.fd = fd;
    ucred cred{};
    socklen_t len = sizeof(cred);
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0) {
      ::close(fd);
      continue;
    }
    std::vector<gid_t> peer_groups(64);
    socklen_t glen = static_cast<socklen_t>(peer_groups.size() * sizeof(gid_t));
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, peer_groups.data(), &glen) != 0 && errno == ERANGE) {
      peer_groups.resize(glen / sizeof(gid_t) + 1);
      glen = static_cast<socklen_t>(peer_groups.size() * sizeof(gid_t));
      if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, peer_groups.data(), &glen) != 0) glen = 0;
    }
    peer_groups.resize(glen / sizeof(gid_t));
    c.peer = {cred.pid, cred.uid, cred.gid, is_privileged(cred.uid, cred.gid, peer_groups)};
    c.active_ns = now_ns();
    // A full table: close the client that has been idle longest (every client is idle between
    // its requests: a request is answered within the poll round that completed it), so idle
    // connections cannot lock anyone out.
    const auto live =
        std::count_if(clients.begin(), clients.end(), [](const Client& x) { return x.fd >= 0; });
    if (live >= options_.max_clients) {
      Client* oldest = nullptr;
      for (auto& x : clients) {
        if (x.fd >= 0 && (oldest == nullptr || x.active_ns < oldest->active_ns)) oldest = &x;
      }
      if (oldest != nullptr) {
        close_fd(oldest->fd);
        idle_closed_.fetch_add(1, std::memory_order_relaxed);
      }
    }
    clients.push_back(std::move(c));
  }
}

nlohmann::json ControlServer::answer(std::string_view line, const PeerCred& peer, bool& close_after) {
  const auto parsed = ctl::parse_request(line, options_.max_request_bytes);
  if (!parsed.ok()) {
    close_after = line.size() > options_.max_request_bytes;
    return ctl::error_reply(parsed.error);
  }
  const ctl::Request& r = *parsed.request;
  if (ctl::is_changing(r.cmd) && !peer.privileged) {
    return ctl::error_reply("permission denied: '" + std::string(ctl::command_name(r.cmd)) +
                            "' needs root or group '" + options_.group + "'");
  }
  try {
    nlohmann::json reply = handler_(r, peer);
    if (!reply.is_object() || !reply.contains("ok"))
      return ctl::error_reply("internal error: handler gave no reply");
    return reply;
  } catch (const std::exception& e) {
    return ctl::error_reply(std::string("internal error: ") + e.what());
  } catch (...) {
    return ctl::error_reply("internal error");
  }
}

bool ControlServer::serve_input(Client& c) {
  char buf[4096];
  for (;;) {
    const ssize_t n = ::recv(c.fd, buf, sizeof(buf), MSG_DONTWAIT);
    if (n == 0) {
      c.closing = true;  // peer closed its side: flush what is left, then close
      break;
    }
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      if (errno == EINTR) continue;
      return false;
    }
    c.in.append(buf, static_cast<std::size_t>(n));
    std::size_t start = 0;
    for (std::size_t nl; !c.closing && (nl = c.in.find('\n', start)) != std::string::npos; start = nl + 1) {
      bool close_after = false;
      const nlohmann::json reply =
          answer(std::string_view(c.in).substr(start, nl - start), c.peer, close_after);
      c.out += ctl::to_line(reply);
      served_.fetch_add(1, std::memory_order_relaxed);
      c.active_ns = now_ns();
      c.closing = close_after;
    }
    c.in.erase(0, start);
    // An unterminated line already over the limit (+2 for "\r\n") cannot become valid.
    if (!c.closing && c.in.size() > options_.max_request_bytes + 2) {
      c.out += ctl::to_line(ctl::error_reply("request exceeds the limit of " +
                                             std::to_string(options_.max_request_bytes) + " bytes"));
      served_.fetch_add(1, std::memory_order_relaxed);
      c.closing = true;
    }
    if (c.closing) {
      c.in.clear();
      break;
    }
    if (c.out.size() > options_.max_reply_backlog) return false;  // it sends but never reads
  }
  return true;
}

void ControlServer::run() {
  std::vector<Client> clients;
  std::vector<pollfd> fds;
  constexpr std::int64_t kFirstBackoffNs = 10'000'000, kMaxBackoffNs = 1'000'000'000;
  std::int64_t backoff_ns = kFirstBackoffNs;
  std::int64_t accept_paused_until = 0;  // no accept() before this time (after a resource error)
  for (;;) {
    fds.clear();
    fds.push_back({wake_fd_, POLLIN, 0});
    // While accepting is paused, poll() ignores the listening socket (a negative descriptor).
    const bool paused = now_ns() < accept_paused_until;
    fds.push_back({paused ? -1 : listen_fd_, POLLIN, 0});
    for (const auto& c : clients) {
      short events = 0;
      if (!c.closing && c.out.size() <= options_.max_reply_backlog / 2) events |= POLLIN;
      if (!c.out.empty()) events |= POLLOUT;
      fds.push_back({c.fd, events, 0});
    }
    // Wake up when the next client's idle time runs out.
    const std::int64_t idle_ns = static_cast<std::int64_t>(options_.idle_timeout_s * 1e9);
    int timeout_ms = -1;
    const std::int64_t start = now_ns();
    for (const auto& c : clients) {
      if (c.fd < 0) continue;
      const std::int64_t left_ms = std::max<std::int64_t>(0, (c.active_ns + idle_ns - start) / 1'000'000 + 1);
      if (timeout_ms < 0 || left_ms < timeout_ms)
        timeout_ms = static_cast<int>(std::min<std::int64_t>(left_ms, 60'000));
    }
    if (paused) {
      const std::int64_t left_ms = std::max<std::int64_t>(0, (accept_paused_until - start) / 1'000'000 + 1);
      if (timeout_ms < 0 || left_ms < timeout_ms) timeout_ms = static_cast<int>(left_ms);
    }
    if (::poll(fds.data(), fds.size(), timeout_ms) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (fds[0].revents != 0) break;
    const std::int64_t now = now_ns();
    for (std::size_t i = 0; i < clients.size(); ++i) {
      Client& c = clients[i];
      if (c.fd < 0) continue;
      const short re = fds[i + 2].revents;
      bool keep = true;
      if ((re & POLLIN) != 0) keep = serve_input(c);
      if (keep && (re & (POLLERR | POLLNVAL)) != 0) keep = false;
      if (keep && (re & POLLHUP) != 0 && (re & POLLIN) == 0) c.closing = true;
      while (keep && !c.out.empty()) {
        const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
        if (n < 0) {
          if (errno == EINTR) continue;
          keep = errno == EAGAIN || errno == EWOULDBLOCK;
          break;
        }
        c.out.erase(0, static_cast<std::size_t>(n));
      }
      if (keep && c.closing && c.out.empty()) keep = false;
      if (keep && now - c.active_ns >= idle_ns) {
        keep = false;  // no complete request for idle_timeout_s (or a reply it does not read)
        idle_closed_.fetch_add(1, std::memory_order_relaxed);
      }
      if (!keep) close_fd(c.fd);
    }
    std::erase_if(clients, [](const Client& c) { return c.fd < 0; });
    if (!paused && (fds[1].revents & POLLIN) != 0) {
      const std::size_t before = clients.size();
      if (accept_clients(clients)) {
        if (clients.size() > before) backoff_ns = kFirstBackoffNs;
      } else {
        accept_paused_until = now_ns() + backoff_ns;
        backoff_ns = std::min(backoff_ns * 2, kMaxBackoffNs);
      }
      std::erase_if(clients, [](const Client& c) { return c.fd < 0; });  // evicted to make room
    }
  }
  for (auto& c : clients) close_fd(c.fd);
}

}  // namespace proxguard::daemon
