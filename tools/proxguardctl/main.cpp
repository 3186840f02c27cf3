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
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/protocol/control_protocol.hpp"

namespace {

namespace ctl = proxguard::ctl;
namespace cli = proxguard::cli;
using nlohmann::json;

// Exit codes: 0 ok, 1 rejected by the daemon, cli::kUsageExit (2) misuse, 3 daemon unreachable.
constexpr int kOk = 0, kRejected = 1, kUnreachable = 3;

constexpr const char* kFooter =
    "--socket defaults to /run/proxguard/control.sock (control.socket).\n"
    "exit codes: 0 ok, 1 rejected by the daemon, 2 usage, 3 daemon unreachable";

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
  for (std::size_t i = 0; i < q.size(); ++i) {
    if (i > 0) s += ' ';
    s += fixed3(q[i]);
  }
  return s + "]";
}

/// "hold (operator)" when held, else the mode's name.
std::string mode_text(ctl::Mode mode, const std::string& hold_reason) {
  std::string m(ctl::mode_name(mode));
  if (mode == ctl::Mode::kHold) m += " (" + hold_reason + ")";
  return m;
}

void print_status(const ctl::StatusSnapshot& s, std::FILE* out) {
  std::fprintf(out, "mode:        %s   uptime %.1f s\n", mode_text(s.mode, s.hold_reason).c_str(),
               s.uptime_s);
  std::fprintf(out, "sensor:      %s, %s, %.1f fps\n", s.sensor.source.c_str(),
               s.sensor.connected ? "connected" : "DISCONNECTED", s.sensor.fps);
  if (s.sensors.size() > 1) {
    std::fprintf(out, "fusion:      %d of %zu sensors delivering (%d required), %d fused in the last cycle\n",
                 s.fusion.live, s.sensors.size(), s.fusion.required, s.fusion.fused);
    for (const auto& x : s.sensors) {
      std::fprintf(
          out, "  %-12s %s, %s%s, %.1f fps, %llu received, %llu dropped, latency %s, %llu obstacle points\n",
          x.name.c_str(), x.source.c_str(), x.connected ? "connected" : "DISCONNECTED",
          x.stalled ? ", STALLED" : (x.fused ? ", fused" : ", not fused"), x.fps,
          static_cast<unsigned long long>(x.received), static_cast<unsigned long long>(x.dropped),
          x.latency_us ? (std::to_string(static_cast<long long>(*x.latency_us)) + " us").c_str() : "-",
          static_cast<unsigned long long>(x.obstacle_points));
    }
  }
  if (!s.fusion.cylinders.empty()) {
    std::string cov;
    for (const auto& c : s.fusion.cylinders) {
      char b[64];
      std::snprintf(b, sizeof b, "%s %.0f%%", c.name.c_str(), c.coverage * 100.0);
      cov += (cov.empty() ? "" : ", ") + std::string(b);
    }
    std::fprintf(out, "coverage:    %s\n", cov.c_str());
  }
  std::fprintf(out, "frames:      %llu received, %llu processed, %llu dropped\n",
               static_cast<unsigned long long>(s.frames.received),
               static_cast<unsigned long long>(s.frames.processed),
               static_cast<unsigned long long>(s.frames.dropped));
  std::fprintf(out, "latency:     p50 %.0f us, p99 %.0f us, p99.9 %.0f us, max %.0f us\n", s.latency_us.p50,
               s.latency_us.p99, s.latency_us.p999, s.latency_us.max);
  const auto hop = [&](const char* name, const ctl::StatusSnapshot::Percentiles& p) {
    std::fprintf(out, "  %-22s p50 %.0f us, p99 %.0f us, max %.0f us\n", name, p.p50, p.p99, p.max);
  };
  hop("receipt->classified", s.latency_us.receipt_classified);
  hop("classified->controlled", s.latency_us.classified_controlled);
  hop("controlled->sent", s.latency_us.controlled_sent);
  std::string causes;
  for (const auto& [cause, n] : s.deadline.causes) {
    if (n == 0) continue;
    causes += (causes.empty() ? ": " : ", ") + cause + " " + std::to_string(n);
  }
  std::fprintf(out, "deadline:    %.1f ms budget, %llu misses (%llu consecutive)%s\n", s.deadline.budget_ms,
               static_cast<unsigned long long>(s.deadline.misses),
               static_cast<unsigned long long>(s.deadline.consecutive_misses), causes.c_str());
  std::fprintf(out, "obstacle:    %llu points (%llu hidden), min distance %s\n",
               static_cast<unsigned long long>(s.obstacle_points),
               static_cast<unsigned long long>(s.hidden_points),
               s.min_distance_m ? (fixed3(*s.min_distance_m) + " m").c_str() : "none in range");
  std::fprintf(out, "link:        %s %s, %llu reconnects, %llu errors\n",
               s.link.connected ? "connected" : "DOWN", s.link.peer.c_str(),
               static_cast<unsigned long long>(s.link.reconnects),
               static_cast<unsigned long long>(s.link.errors));
  std::fprintf(out, "params:      kshp %.3f, sensing range %.3f m (version %llu)\n", s.params.kshp,
               s.params.sensing_range_m, static_cast<unsigned long long>(s.params_version));
  std::fprintf(out, "tracking:    error %.4f rad (max %.4f rad), %llu faults\n", s.tracking.error_rad,
               s.tracking.max_error_rad, static_cast<unsigned long long>(s.tracking.faults));
  if (!s.ssm.enabled) {
    std::fprintf(out, "ssm:         off\n");
  } else {
    std::fprintf(out,
                 "ssm:         %s, speed scale %.2f%s, T_r %.0f ms, %llu stops, %llu slowed commands, "
                 "%llu retreats\n",
                 s.ssm.stopped ? (s.ssm.retreating ? "PROTECTIVE STOP (retreating)" : "PROTECTIVE STOP")
                               : "monitoring",
                 s.ssm.scale, s.ssm.limiting ? (" (" + *s.ssm.limiting + ")").c_str() : "",
                 s.ssm.reaction_time_s * 1e3, static_cast<unsigned long long>(s.ssm.stops),
                 static_cast<unsigned long long>(s.ssm.scaled_cycles),
                 static_cast<unsigned long long>(s.ssm.retreat_cycles));
    for (const auto& c : s.ssm.cylinders) {
      if (!c.separation_m) continue;
      std::fprintf(
          out, "  %-12s separation %.3f m, closing %.2f m/s, contact in %s, S_p %.3f m, stop below %.3f m\n",
          c.name.c_str(), *c.separation_m, c.closing_speed_m_s,
          c.time_to_contact_s ? (fixed3(*c.time_to_contact_s) + " s").c_str() : "-", c.protective_m,
          c.stop_m);
    }
  }
  if (s.recording.active) {
    std::fprintf(out, "recording:   %s, %llu frames written, %llu dropped\n", s.recording.dir.c_str(),
                 static_cast<unsigned long long>(s.recording.written),
                 static_cast<unsigned long long>(s.recording.dropped));
  } else {
    std::fprintf(out, "recording:   off\n");
  }
  if (s.overrides.empty()) std::fprintf(out, "overrides:   none\n");
  for (const auto& o : s.overrides) {
    std::fprintf(out, "override:    %s = %s (%s)\n", o.key.c_str(), o.value.c_str(),
                 o.origin == "set" ? "proxguardctl set" : "--set on the command line");
  }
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

/// A reply of the protocol's type T (control_protocol.hpp); a reply of another shape is a
/// daemon that does not speak this protocol (exit 3).
template <typename T>
T parse_reply(const json& reply) {
  T out;
  try {
    ctl::from_reply(reply, out);
  } catch (const proxguard::InputError& e) {
    throw Unreachable{std::string("invalid reply: ") + e.what()};
  }
  return out;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : " ") + x;
  return s;
}

double parse_number(const std::string& what, const std::string& text) {
  const auto v = cli::to_finite(text);
  if (!v) throw Usage{what + ": '" + text + "' is not a finite number"};
  return *v;
}

/// The command line: the global options and the selected command's arguments.
struct Args {
  std::string socket = proxguard::ControlSocketConfig{}.socket.string();
  double timeout_s = 5.0;
  bool json = false;        // status --json
  long count = -1;          // watch --count (-1: until interrupted)
  double interval_s = 1.0;  // watch --interval
  std::string key, value;   // get KEY, set KEY VALUE
  bool persist = false;     // set --persist
  std::string dir;          // record start DIR
  std::string png, ply;     // snapshot --png / --ply
};

int cmd_status(const Args& a) {
  Connection c(a.socket, a.timeout_s);
  const auto reply = checked(c.request({{"cmd", "status"}}));
  if (!reply) return kRejected;
  const auto s = parse_status(*reply);
  if (a.json) {
    std::printf("%s\n", ctl::to_json(s).dump(2).c_str());
  } else {
    print_status(s, stdout);
  }
  return kOk;
}

int cmd_watch(const Args& a) {
  const bool tty = ::isatty(STDOUT_FILENO) != 0;
  std::unique_ptr<Connection> c;
  bool waiting = false;
  const auto started = std::chrono::steady_clock::now();
  for (long n = 0; a.count < 0 || n < a.count;) {
    std::optional<json> reply;
    std::string why;
    // A daemon that restarts, or closes an idle connection: connect again (at once, once).
    for (int attempt = 0; attempt < 2 && !reply; ++attempt) {
      const bool fresh = c == nullptr;
      try {
        if (!c) c = std::make_unique<Connection>(a.socket, a.timeout_s);
        reply = c->request({{"cmd", "status"}});
      } catch (const Unreachable& u) {
        c.reset();
        why = u.message;
        if (fresh) break;  // a new connection failed: the daemon is not there
      }
    }
    if (!reply) {
      if (tty) std::fputs("\033[H\033[2J", stdout);
      if (tty || !waiting) {
        const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
        std::printf("waiting for proxguardd on %s (%s), %.0f s since start\n", a.socket.c_str(), why.c_str(),
                    t);
        std::fflush(stdout);
      }
      waiting = true;
      std::this_thread::sleep_for(std::chrono::duration<double>(a.interval_s));
      continue;
    }
    if (!checked(*reply)) return kRejected;
    const auto s = parse_status(*reply);
    if (tty) std::fputs("\033[H\033[2J", stdout);
    if (waiting) std::printf("proxguardd is back on %s\n", a.socket.c_str());
    waiting = false;
    std::printf("proxguardd on %s  (every %.1f s)\n", a.socket.c_str(), a.interval_s);
    print_status(s, stdout);
    if (!tty) std::puts("");
    std::fflush(stdout);
    if (++n < a.count || a.count < 0)
      std::this_thread::sleep_for(std::chrono::duration<double>(a.interval_s));
  }
  return kOk;
}

int cmd_get(const Args& a) {
  const std::string key = ctl::canonical_key(a.key);
  Connection c(a.socket, a.timeout_s);
  const auto reply = checked(c.request({{"cmd", "get"}, {"key", key}}));
  if (!reply) return kRejected;
  std::printf("%s\n", value_text(parse_reply<ctl::GetReply>(*reply).value).c_str());
  return kOk;
}

int cmd_set(const Args& a) {
  const std::string key = ctl::canonical_key(a.key);
  json value;
  if (key == "perception.kshp" || key == "perception.sensing_range_m") {
    value = parse_number(a.key, a.value);
  } else {
    value = json::parse(a.value, nullptr, false);
    if (value.is_discarded() || !(value.is_number() || value.is_boolean() || value.is_string()))
      value = a.value;
  }
  Connection c(a.socket, a.timeout_s);
  const auto reply =
      checked(c.request({{"cmd", "set"}, {"key", key}, {"value", value}, {"persist", a.persist}}));
  if (!reply) return kRejected;
  const auto r = parse_reply<ctl::SetReply>(*reply);
  std::printf("%s = %s%s%s\n", r.key.c_str(), value_text(r.value).c_str(),
              r.persisted ? (" (persisted to " + r.overrides_file + ")").c_str() : "",
              r.applied ? "" : "; not in effect yet: applies from the next frame");
  return kOk;
}

/// reload, hold, resume: a request without arguments.
int cmd_simple(const Args& a, const std::string& cmd) {
  Connection c(a.socket, a.timeout_s);
  const auto reply = checked(c.request({{"cmd", cmd}}));
  if (!reply) return kRejected;
  if (cmd == "reload") {
    const auto r = parse_reply<ctl::ReloadReply>(*reply);
    std::printf("reloaded (parameters version %llu)", static_cast<unsigned long long>(r.params_version));
    if (!r.changed.empty()) std::printf("; changed: %s", joined(r.changed).c_str());
    if (!r.restart_required.empty())
      std::printf("; restart required (not applied): %s", joined(r.restart_required).c_str());
    if (!r.applied) std::printf("; not in effect yet: applies from the next frame");
    std::printf("\n");
  } else {
    const auto r = parse_reply<ctl::ModeReply>(*reply);
    std::printf("mode: %s\n", mode_text(r.mode, r.hold_reason).c_str());
  }
  return kOk;
}

int cmd_record_start(const Args& a) {
  const std::string dir = std::filesystem::absolute(a.dir).lexically_normal().string();
  Connection c(a.socket, a.timeout_s);
  const auto reply = checked(c.request({{"cmd", "record"}, {"action", "start"}, {"dir", dir}}));
  if (!reply) return kRejected;
  std::printf("recording to %s\n", parse_reply<ctl::RecordStartReply>(*reply).dir.c_str());
  return kOk;
}

int cmd_record_stop(const Args& a) {
  Connection c(a.socket, a.timeout_s);
  const auto reply = checked(c.request({{"cmd", "record"}, {"action", "stop"}}));
  if (!reply) return kRejected;
  const auto r = parse_reply<ctl::RecordStopReply>(*reply);
  std::printf("recording stopped: %llu frames, %llu dropped\n", static_cast<unsigned long long>(r.frames),
              static_cast<unsigned long long>(r.dropped));
  if (!r.error.empty())
    std::fprintf(stderr, "proxguardctl: the recording stopped early: %s\n", r.error.c_str());
  return kOk;
}

int cmd_snapshot(const Args& a) {
  json req{{"cmd", "snapshot"}};
  if (!a.png.empty()) req["png"] = std::filesystem::absolute(a.png).lexically_normal().string();
  if (!a.ply.empty()) req["ply"] = std::filesystem::absolute(a.ply).lexically_normal().string();
  if (!req.contains("png") && !req.contains("ply")) throw Usage{"needs --png FILE and/or --ply FILE"};
  Connection c(a.socket, a.timeout_s);
  const auto reply = checked(c.request(req));
  if (!reply) return kRejected;
  const auto r = parse_reply<ctl::SnapshotReply>(*reply);
  for (const std::string& f : {r.png, r.ply}) {
    if (!f.empty()) std::printf("wrote %s\n", f.c_str());
  }
  return kOk;
}

/// A command: its subcommand and what runs it.
struct Command {
  CLI::App* app;
  std::function<int(const Args&)> run;
};

/// Declares the global options and every command on `app`, storing into `a`.
std::vector<Command> declare(CLI::App& app, Args& a) {
  app.add_option("--socket", a.socket, "control socket of the daemon")->type_name("PATH");
  app.add_option("--timeout", a.timeout_s, "seconds to wait for each reply (default 5)")
      ->type_name("S")
      ->check(cli::number("> 0 seconds", [](double v) { return v > 0.0; }));
  app.require_subcommand(1);
  app.footer(kFooter);
  std::vector<Command> commands;
  CLI::App* status = app.add_subcommand("status", "mode, frames, latency, link, parameters");
  cli::add_json(*status, a.json);
  commands.push_back({status, cmd_status});
  CLI::App* watch =
      app.add_subcommand("watch", "refreshing status view (like top); waits for the daemon when it is away");
  watch->add_option("--count", a.count, "views to print (default: until interrupted)")
      ->type_name("N")
      ->check(cli::integer(1, std::numeric_limits<long>::max(), "a positive integer"));
  watch->add_option("--interval", a.interval_s, "seconds between views (default 1)")
      ->type_name("S")
      ->check(cli::number("> 0 seconds", [](double v) { return v > 0.0; }));
  commands.push_back({watch, cmd_watch});
  CLI::App* get = app.add_subcommand("get", "a configuration value (dotted key, or kshp / sensing_range)");
  get->add_option("KEY", a.key, "configuration key")->required();
  commands.push_back({get, cmd_get});
  CLI::App* set = app.add_subcommand("set", "change a run-time key: set kshp 1.3, set sensing_range 0.5 (m)");
  set->add_option("KEY", a.key, "run-time key (kshp, sensing_range or a dotted key)")->required();
  set->add_option("VALUE", a.value, "new value")->required();
  set->add_flag("--persist", a.persist, "also write the value into the YAML file");
  commands.push_back({set, cmd_set});
  for (const char* name : {"reload", "hold", "resume"}) {
    const std::string cmd = name;
    const char* help = cmd == "reload"
                           ? "re-read and validate the YAML file (like SIGHUP); exit 1 when rejected"
                       : cmd == "hold" ? "stop the arm where it is"
                                       : "continue after hold";
    commands.push_back({app.add_subcommand(cmd, help), [cmd](const Args& x) { return cmd_simple(x, cmd); }});
  }
  CLI::App* record = app.add_subcommand("record", "fakenect-format depth recording plus per-frame CSV");
  record->require_subcommand(1);
  CLI::App* start = record->add_subcommand("start", "start recording into DIR");
  start->add_option("DIR", a.dir, "recording folder")->required();
  commands.push_back({start, cmd_record_start});
  commands.push_back({record->add_subcommand("stop", "stop recording"), cmd_record_stop});
  CLI::App* snapshot = app.add_subcommand("snapshot", "the latest classified frame (Figure 7 colours)");
  snapshot->add_option("--png", a.png, "write the labels as a PNG")->type_name("FILE");
  snapshot->add_option("--ply", a.ply, "write the labelled points as a PLY")->type_name("FILE");
  commands.push_back({snapshot, cmd_snapshot});
  return commands;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"proxguardctl: status and control client of proxguardd (docs/control-protocol.md)",
               "proxguardctl"};
  cli::init_app(app);
  Args a;
  const std::vector<Command> commands = declare(app, a);
  if (const auto code = cli::parse(app, argc, argv)) return *code;
  for (const auto& c : commands) {
    if (!c.app->parsed()) continue;
    try {
      return c.run(a);
    } catch (const Usage& u) {
      return cli::usage_error(*c.app, u.message);
    } catch (const Unreachable& u) {
      std::fprintf(stderr, "proxguardctl: %s\n", u.message.c_str());
      return kUnreachable;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "proxguardctl: %s\n", e.what());
      return kUnreachable;
    }
  }
  return cli::usage_error(app, "no command");
}
