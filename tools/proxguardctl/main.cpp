// proxguardctl: command-line client of the proxguardd control socket (docs/control-protocol.md).
// Exit codes: 0 ok, 1 rejected by the daemon (reason on stderr), 2 usage, 3 daemon unreachable.
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/protocol/control_protocol.hpp"

namespace {

namespace ctl = proxguard::ctl;
using nlohmann::json;

constexpr int kOk = 0, kRejected = 1, kUsage = 2, kUnreachable = 3;

constexpr const char* kUsageText =
    "usage: proxguardctl [--socket PATH] [--timeout S] COMMAND [ARGS]\n"
    "\n"
    "commands:\n"
    "  status [--json]                 mode, frames, latency, link, parameters\n"
    "  watch [--count N] [--interval S] refreshing status view (like top)\n"
    "  get KEY                         a configuration value (dotted key, or kshp / sensing_range)\n"
    "  set KEY VALUE [--persist]       change a run-time key: set kshp 1.3, set sensing_range 0.5 (m)\n"
    "  reload                          re-read and validate the YAML file (like SIGHUP)\n"
    "  hold | resume                   stop the arm where it is / continue\n"
    "  record start DIR | record stop  fakenect-format depth recording plus per-frame CSV\n"
    "  snapshot [--png FILE] [--ply FILE]  the latest classified frame (Figure 7 colours)\n"
    "\n"
    "--socket defaults to /run/proxguard/control.sock (control.socket).\n"
    "exit codes: 0 ok, 1 rejected by the daemon, 2 usage, 3 daemon unreachable\n";

struct Usage {
  std::string message;
};
struct Unreachable {
  std::string message;
};

/// One connection to the daemon; request() sends a line and waits for the reply line.
class Connection {
 public:
  Connection(const std::string& path, double timeout_s)
      : path_(path), timeout_ms_(static_cast<int>(timeout_s * 1000)) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (path.empty() || path.size() >= sizeof(addr.sun_path))
      throw Usage{"--socket " + path + ": bad path length"};
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0 || ::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
      const std::string why = std::strerror(errno);
      if (fd_ >= 0) ::close(fd_);
      fd_ = -1;
      throw Unreachable{"cannot connect to " + path + ": " + why};
    }
  }
  ~Connection() {
    if (fd_ >= 0) ::close(fd_);
  }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  json request(const json& req) {
    const std::string line = ctl::to_line(req);
    for (std::size_t off = 0; off < line.size();) {
      const ssize_t n = ::send(fd_, line.data() + off, line.size() - off, MSG_NOSIGNAL);
      if (n <= 0) throw Unreachable{"sending to " + path_ + ": " + std::strerror(errno)};
      off += static_cast<std::size_t>(n);
    }
    for (;;) {
      if (const auto nl = buf_.find('\n'); nl != std::string::npos) {
        const std::string reply = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        json j = json::parse(reply, nullptr, false);
        if (j.is_discarded() || !j.is_object() || !j.contains("ok") || !j["ok"].is_boolean()) {
          throw Unreachable{"invalid reply from " + path_ + ": " + reply.substr(0, 200)};
        }
        return j;
      }
      pollfd p{fd_, POLLIN, 0};
      const int r = ::poll(&p, 1, timeout_ms_);
      if (r == 0) throw Unreachable{"no reply from " + path_ + " within the timeout"};
      if (r < 0 && errno == EINTR) continue;
      char tmp[65536];
      const ssize_t n = r < 0 ? -1 : ::recv(fd_, tmp, sizeof(tmp), 0);
      if (n <= 0) throw Unreachable{"connection to " + path_ + " closed without a reply"};
      buf_.append(tmp, static_cast<std::size_t>(n));
    }
  }

 private:
  std::string path_;
  int timeout_ms_;
  int fd_ = -1;
  std::string buf_;
};

// Returns the reply when ok; prints the reason and yields nullopt when rejected.
std::optional<json> checked(const json& reply) {
  if (reply["ok"].get<bool>()) return reply;
  const auto e = reply.find("error");
  std::fprintf(stderr, "proxguardctl: rejected: %s\n",
               e != reply.end() && e->is_string() ? e->get<std::string>().c_str() : reply.dump().c_str());
  return std::nullopt;
}

std::string value_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

std::string fixed3(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

std::string joints_text(const std::vector<double>& q) {
  std::string s = "[";
  for (std::size_t i = 0; i < q.size(); ++i) s += (i ? " " : "") + fixed3(q[i]);
  return s + "]";
}

void print_status(const ctl::StatusSnapshot& s, std::FILE* out) {
  std::fprintf(out, "mode:        %s   uptime %.1f s\n", std::string(ctl::mode_name(s.mode)).c_str(),
               s.uptime_s);
  std::fprintf(out, "sensor:      %s, %s, %.1f fps\n", s.sensor.source.c_str(),
               s.sensor.connected ? "connected" : "DISCONNECTED", s.sensor.fps);
  std::fprintf(out, "frames:      %llu received, %llu processed, %llu dropped\n",
               static_cast<unsigned long long>(s.frames.received),
               static_cast<unsigned long long>(s.frames.processed),
               static_cast<unsigned long long>(s.frames.dropped));
  std::fprintf(out, "latency:     p50 %.0f us, p99 %.0f us, p99.9 %.0f us, max %.0f us\n", s.latency_us.p50,
               s.latency_us.p99, s.latency_us.p999, s.latency_us.max);
  std::fprintf(out, "deadline:    %.1f ms budget, %llu misses (%llu consecutive)\n", s.deadline.budget_ms,
               static_cast<unsigned long long>(s.deadline.misses),
               static_cast<unsigned long long>(s.deadline.consecutive_misses));
  std::fprintf(out, "obstacle:    %llu points, min distance %s\n",
               static_cast<unsigned long long>(s.obstacle_points),
               s.min_distance_m ? (fixed3(*s.min_distance_m) + " m").c_str() : "none in range");
  std::fprintf(out, "link:        %s %s, %llu reconnects, %llu errors\n",
               s.link.connected ? "connected" : "DOWN", s.link.peer.c_str(),
               static_cast<unsigned long long>(s.link.reconnects),
               static_cast<unsigned long long>(s.link.errors));
  std::fprintf(out, "params:      kshp %.3f, sensing range %.3f m\n", s.params.kshp,
               s.params.sensing_range_m);
  std::fprintf(out, "joints:      measured %s\n             commanded %s\n",
               joints_text(s.joints.measured).c_str(), joints_text(s.joints.commanded).c_str());
  for (const auto& t : s.threads) {
    std::fprintf(out, "thread:      %-10s cpu %d, %s %d\n", t.name.c_str(), t.cpu, t.policy.c_str(),
                 t.priority);
  }
}

ctl::StatusSnapshot parse_status(const json& reply) {
  const auto it = reply.find("status");
  if (it == reply.end()) throw Unreachable{"status reply without \"status\""};
  try {
    return ctl::status_from_json(*it);
  } catch (const proxguard::InputError& e) {
    throw Unreachable{std::string("invalid status reply: ") + e.what()};
  }
}

double parse_number(const std::string& what, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end == nullptr || *end != '\0' || !std::isfinite(v)) {
    throw Usage{what + ": '" + text + "' is not a finite number"};
  }
  return v;
}

struct Args {
  std::string socket = proxguard::ControlSocketConfig{}.socket.string();
  double timeout_s = 5.0;
  std::vector<std::string> rest;
};

int run(const Args& a) {
  const auto& r = a.rest;
  if (r.empty()) throw Usage{"no command"};
  const std::string& cmd = r[0];
  auto expect_args = [&](std::size_t n) {
    if (r.size() != n) throw Usage{cmd + ": wrong number of arguments"};
  };

  if (cmd == "status") {
    bool as_json = false;
    for (std::size_t i = 1; i < r.size(); ++i) {
      if (r[i] == "--json") {
        as_json = true;
      } else {
        throw Usage{"status: unknown option " + r[i]};
      }
    }
    Connection c(a.socket, a.timeout_s);
    const auto reply = checked(c.request({{"cmd", "status"}}));
    if (!reply) return kRejected;
    const auto s = parse_status(*reply);
    if (as_json) {
      std::printf("%s\n", ctl::to_json(s).dump(2).c_str());
    } else {
      print_status(s, stdout);
    }
    return kOk;
  }
  if (cmd == "watch") {
    long count = -1;
    double interval_s = 1.0;
    for (std::size_t i = 1; i < r.size(); ++i) {
      if ((r[i] == "--count" || r[i] == "--interval") && i + 1 < r.size()) {
        const double v = parse_number(r[i], r[i + 1]);
        if (r[i] == "--count") {
          if (v < 1 || v != std::floor(v)) throw Usage{"--count must be a positive integer"};
          count = static_cast<long>(v);
        } else {
          if (v <= 0) throw Usage{"--interval must be > 0 seconds"};
          interval_s = v;
        }
        ++i;
      } else {
        throw Usage{"watch: unknown option " + r[i]};
      }
    }
    const bool tty = ::isatty(STDOUT_FILENO) != 0;
    Connection c(a.socket, a.timeout_s);
    for (long n = 0; count < 0 || n < count; ++n) {
      if (n > 0) std::this_thread::sleep_for(std::chrono::duration<double>(interval_s));
      const auto reply = checked(c.request({{"cmd", "status"}}));
      if (!reply) return kRejected;
      const auto s = parse_status(*reply);
      if (tty) std::fputs("\033[H\033[2J", stdout);
      std::printf("proxguardd on %s  (every %.1f s)\n", a.socket.c_str(), interval_s);
      print_status(s, stdout);
      if (!tty) std::puts("");
      std::fflush(stdout);
    }
    return kOk;
  }
  if (cmd == "get") {
    expect_args(2);
    const std::string key = ctl::canonical_key(r[1]);
    Connection c(a.socket, a.timeout_s);
    const auto reply = checked(c.request({{"cmd", "get"}, {"key", key}}));
    if (!reply) return kRejected;
    std::printf("%s\n", value_text(reply->value("value", json())).c_str());
    return kOk;
  }
  if (cmd == "set") {
    bool persist = false;
    std::vector<std::string> pos;
    for (std::size_t i = 1; i < r.size(); ++i) {
      if (r[i] == "--persist") {
        persist = true;
      } else {
        pos.push_back(r[i]);
      }
    }
    if (pos.size() != 2) throw Usage{"set: needs KEY VALUE"};
    const std::string key = ctl::canonical_key(pos[0]);
    json value;
    if (key == "perception.kshp" || key == "perception.sensing_range_m") {
      value = parse_number(pos[0], pos[1]);
    } else {
      value = json::parse(pos[1], nullptr, false);
      if (value.is_discarded() || !(value.is_number() || value.is_boolean() || value.is_string()))
        value = pos[1];
    }
    Connection c(a.socket, a.timeout_s);
    const auto reply =
        checked(c.request({{"cmd", "set"}, {"key", key}, {"value", value}, {"persist", persist}}));
    if (!reply) return kRejected;
    std::printf("%s = %s%s\n", key.c_str(), value_text(reply->value("value", value)).c_str(),
                reply->value("persisted", false) ? " (persisted)" : "");
    return kOk;
  }
  if (cmd == "reload" || cmd == "hold" || cmd == "resume") {
    expect_args(1);
    Connection c(a.socket, a.timeout_s);
    const auto reply = checked(c.request({{"cmd", cmd}}));
    if (!reply) return kRejected;
    if (cmd == "reload") {
      std::printf("reloaded");
      for (const char* list : {"changed", "restart_needed"}) {
        const auto it = reply->find(list);
        if (it == reply->end() || !it->is_array() || it->empty()) continue;
        std::printf("; %s:", list);
        for (const auto& k : *it) std::printf(" %s", value_text(k).c_str());
      }
      std::printf("\n");
    } else {
      std::printf("mode: %s\n",
                  value_text(reply->value("mode", json(cmd == "hold" ? "hold" : "resumed"))).c_str());
    }
    return kOk;
  }
  if (cmd == "record") {
    if (r.size() == 3 && r[1] == "start") {
      const std::string dir = std::filesystem::absolute(r[2]).lexically_normal().string();
      Connection c(a.socket, a.timeout_s);
      const auto reply = checked(c.request({{"cmd", "record"}, {"action", "start"}, {"dir", dir}}));
      if (!reply) return kRejected;
      std::printf("recording to %s\n", dir.c_str());
      return kOk;
    }
    if (r.size() == 2 && r[1] == "stop") {
      Connection c(a.socket, a.timeout_s);
      const auto reply = checked(c.request({{"cmd", "record"}, {"action", "stop"}}));
      if (!reply) return kRejected;
      std::printf("recording stopped: %s frames, %s dropped\n",
                  value_text(reply->value("frames", json(0))).c_str(),
                  value_text(reply->value("dropped", json(0))).c_str());
      return kOk;
    }
    throw Usage{"record: use 'record start DIR' or 'record stop'"};
  }
  if (cmd == "snapshot") {
    json req{{"cmd", "snapshot"}};
    for (std::size_t i = 1; i < r.size(); ++i) {
      if ((r[i] == "--png" || r[i] == "--ply") && i + 1 < r.size()) {
        req[r[i].substr(2)] = std::filesystem::absolute(r[i + 1]).lexically_normal().string();
        ++i;
      } else {
        throw Usage{"snapshot: unknown option " + r[i]};
      }
    }
    if (!req.contains("png") && !req.contains("ply"))
      throw Usage{"snapshot: needs --png FILE and/or --ply FILE"};
    Connection c(a.socket, a.timeout_s);
    const auto reply = checked(c.request(req));
    if (!reply) return kRejected;
    for (const char* k : {"png", "ply"}) {
      if (req.contains(k)) std::printf("wrote %s\n", req[k].get<std::string>().c_str());
    }
    return kOk;
  }
  throw Usage{"unknown command '" + cmd + "'"};
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string_view arg = argv[i];
      if (arg == "--help" || arg == "-h") {
        std::fputs(kUsageText, stdout);
        return kOk;
      }
      if (a.rest.empty() && (arg == "--socket" || arg == "--timeout")) {
        if (i + 1 >= argc) throw Usage{std::string(arg) + " needs a value"};
        if (arg == "--socket") {
          a.socket = argv[++i];
        } else {
          a.timeout_s = parse_number("--timeout", argv[++i]);
          if (a.timeout_s <= 0) throw Usage{"--timeout must be > 0 seconds"};
        }
        continue;
      }
      a.rest.emplace_back(arg);
    }
    return run(a);
  } catch (const Usage& u) {
    std::fprintf(stderr, "proxguardctl: %s\n\n%s", u.message.c_str(), kUsageText);
    return kUsage;
  } catch (const Unreachable& u) {
    std::fprintf(stderr, "proxguardctl: %s\n", u.message.c_str());
    return kUnreachable;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "proxguardctl: %s\n", e.what());
    return kUnreachable;
  }
}
