// libFuzzer: the control socket's request path, at the line-ending boundary. The input is the
// byte stream a client writes to the socket.
//  1. One-shot: the stream split at '\n'; every complete line goes to ctl::parse_request
//     (limit 512 bytes) and must give ok xor an error; an accepted line is at most 512 bytes
//     after one trailing '\r' is stripped, holds no NUL, and is accepted with its '\n' too (the
//     same request); an accepted line with '\r' inside is the same request with those '\r'
//     written as spaces (JSON whitespace; a raw '\r' inside a string must be rejected). NUL
//     anywhere rejects the line.
//  2. The real reader (for one input in 128, chosen by a hash of the input): a ControlServer
//  (daemon/ops/control_server.cpp, on a socket in a private
//     directory, started once) gets the same stream in chunks at boundaries drawn from the
//     input, and its reply lines must be, byte for byte, the replies the one-shot parse gives:
//     one per line in order, the handler's reply for an accepted request and
//     `{"ok":false,"error":...}` for a rejected one; after a line over the limit (or an
//     unterminated remainder over the limit + 2) one error reply naming the limit, then the
//     connection closes. So the reader never hands a line over the limit to the handler, never
//     merges or splits requests at chunk boundaries, and a '\r' or NUL does not end a line.
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ops/control_server.hpp"
#include "proxguard/protocol/control_protocol.hpp"

namespace {

namespace ctl = proxguard::ctl;
using nlohmann::json;

constexpr std::size_t kLimit = 512;
constexpr std::uint32_t kServerShare = 128;

void check(bool ok) {
  if (!ok) std::abort();
}

// The fake daemon: a pure function of the request (called on the server thread).
json handle(const ctl::Request& r) {
  return ctl::ok_reply({{"cmd", std::string(ctl::command_name(r.cmd))},
                        {"key", r.key},
                        {"value", r.value},
                        {"persist", r.persist},
                        {"dir", r.dir},
                        {"png", r.png},
                        {"ply", r.ply}});
}

bool same_request(const ctl::Request& a, const ctl::Request& b) {
  return a.cmd == b.cmd && a.key == b.key && a.value == b.value && a.persist == b.persist && a.dir == b.dir &&
         a.png == b.png && a.ply == b.ply;
}

bool same_result(const ctl::ParseResult& a, const ctl::ParseResult& b) {
  if (a.ok() != b.ok()) return false;
  return a.ok() ? same_request(*a.request, *b.request) : a.error == b.error;
}

// Part 1 for one line (without its '\n'); returns the parse result.
ctl::ParseResult check_line(std::string_view line) {
  ctl::ParseResult r = ctl::parse_request(line, kLimit);  // noexcept: a throw would abort
  check(r.ok() != !r.error.empty());
  std::string_view body = line;
  if (!body.empty() && body.back() == '\r') body.remove_suffix(1);
  if (body.size() > kLimit)
    check(!r.ok() && r.error.find("exceeds the limit of 512 bytes") != std::string::npos);
  if (line.find('\0') != std::string_view::npos) check(!r.ok());
  check(same_result(r, ctl::parse_request(std::string(line) + "\n", kLimit)));
  if (r.ok()) {
    (void)ctl::is_changing(r.request->cmd);
    std::string spaced(body);
    bool had_cr = false;
    for (char& c : spaced) {
      if (c == '\r') {
        c = ' ';
        had_cr = true;
      }
    }
    if (had_cr) check(same_result(r, ctl::parse_request(spaced, kLimit)));
  }
  return r;
}

// What the server must answer for a stream: reply lines, and whether it closes early.
struct Expected {
  std::vector<std::string> replies;
  bool closes = false;
  bool overlong_either = false;  // the last reply is a limit error whose wording depends on chunking
};

Expected one_shot(std::string_view stream, bool privileged) {
  Expected e;
  std::size_t start = 0;
  for (std::size_t nl; (nl = stream.find('\n', start)) != std::string_view::npos; start = nl + 1) {
    const std::string_view line = stream.substr(start, nl - start);
    const ctl::ParseResult r = check_line(line);
    if (line.size() > kLimit + 2) {
      // Over the limit + "\r\n": the reader may already have refused it unterminated.
      e.replies.push_back(ctl::to_line(ctl::error_reply(r.error)));
      e.closes = true;
      e.overlong_either = true;
      return e;
    }
    if (!r.ok()) {
      e.replies.push_back(ctl::to_line(ctl::error_reply(r.error)));
    } else if (ctl::is_changing(r.request->cmd) && !privileged) {
      e.replies.emplace_back();  // permission denied: checked by prefix
    } else {
      e.replies.push_back(ctl::to_line(handle(*r.request)));
    }
    if (line.size() > kLimit) {
      e.closes = true;
      return e;
    }
  }
  if (stream.size() - start > kLimit + 2) {
    e.replies.push_back(ctl::to_line(ctl::error_reply("request exceeds the limit of 512 bytes")));
    e.closes = true;
  }
  return e;
}

struct Server {
  std::filesystem::path dir;
  std::unique_ptr<proxguard::daemon::ControlServer> server;
  Server() {
    const char* base = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
    std::string templ = std::string(base) + "/proxguard-ctlfuzz-XXXXXX";
    if (mkdtemp(templ.data()) == nullptr) std::abort();
    dir = templ;
    proxguard::daemon::ControlServerOptions o;
    o.socket_path = dir / "control.sock";
    o.group = "";  // root only
    o.max_request_bytes = kLimit;
    server = std::make_unique<proxguard::daemon::ControlServer>(
        o, [](const ctl::Request& r, const proxguard::daemon::PeerCred&) { return handle(r); });
    server->start();
  }
};

int connect_to(const std::filesystem::path& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  check(fd >= 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const std::string s = path.string();
  check(s.size() < sizeof(addr.sun_path));
  std::memcpy(addr.sun_path, s.c_str(), s.size() + 1);
  check(::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) == 0);
  return fd;
}

// Reads what is there (wait_ms < 0: until EOF). Returns false once the peer has closed.
bool drain(int fd, std::string& got, int wait_ms) {
  char buf[65536];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    const int ready = ::poll(&p, 1, wait_ms < 0 ? 20000 : wait_ms);
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) {
      check(wait_ms >= 0);  // 20 s without a reply or EOF: the server hangs
      return true;
    }
    const ssize_t n = ::recv(fd, buf, sizeof(buf), MSG_DONTWAIT);
    if (n > 0) {
      got.append(buf, static_cast<std::size_t>(n));
      continue;
    }
    if (n == 0 || errno == ECONNRESET) return false;
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
      if (wait_ms >= 0) return true;
      continue;
    }
    check(false);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Server server;
  static const bool privileged = ::geteuid() == 0;
  const std::string_view stream(reinterpret_cast<const char*>(data), size);
  const Expected want = one_shot(stream, privileged);

  // The socket round trip costs milliseconds of thread hand-offs on a loaded machine: it is done
  // for one input in kServerShare, picked by a hash of the input (the same input always is).
  std::uint32_t lcg = 2166136261U;
  for (std::size_t i = 0; i < size; ++i) lcg = (lcg ^ data[i]) * 16777619U;
  if (lcg % kServerShare != 0) return 0;
  const int fd = connect_to(server.server->path());
  std::string got;
  bool open = true;
  std::size_t sent = 0;
  while (open && sent < size) {
    lcg = lcg * 1664525U + 1013904223U;
    const std::size_t chunk = std::min<std::size_t>(1 + (lcg >> 8) % 700, size - sent);
    const ssize_t n = ::send(fd, data + sent, chunk, MSG_NOSIGNAL);
    if (n < 0) {
      check(errno == EPIPE || errno == ECONNRESET);  // the server closed after a limit error
      break;
    }
    sent += static_cast<std::size_t>(n);
    open = drain(fd, got, 0);
  }
  ::shutdown(fd, SHUT_WR);
  if (open) drain(fd, got, -1);
  ::close(fd);

  // Compare line by line.
  std::vector<std::string> lines;
  std::size_t start = 0;
  for (std::size_t nl; (nl = got.find('\n', start)) != std::string::npos; start = nl + 1)
    lines.push_back(got.substr(start, nl - start + 1));
  check(start == got.size());  // nothing after the last reply's '\n'
  check(lines.size() == want.replies.size());
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const bool last = i + 1 == lines.size();
    if (want.replies[i].empty()) {
      check(lines[i].starts_with("{\"error\":\"permission denied: "));
    } else if (last && want.overlong_either) {
      check(lines[i] == want.replies[i] ||
            lines[i] == ctl::to_line(ctl::error_reply("request exceeds the limit of 512 bytes")));
    } else {
      check(lines[i] == want.replies[i]);
    }
  }
  if (!want.closes) check(sent == size);
  return 0;
}
