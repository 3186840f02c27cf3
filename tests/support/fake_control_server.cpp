// A stand-in daemon for the proxguardctl contract tests (tests/cli/proxguardctl.sh): the real
// control socket server (daemon/ops/control_server.cpp) with scripted handlers. Usage:
//   fake_control_server SOCKET [GROUP]   (serves until SIGTERM/SIGINT; GROUP = control.group)
// Behaviour: status reports a fixed snapshot whose frame counter counts requests; get/set work
// on perception.kshp (>= 1.0) and perception.sensing_range_m (> 0.12, <= 4.0); other keys are
// unknown; reload/hold/resume/record/snapshot succeed (hold/resume change the mode). Files
// are not written: this is the protocol side only.
#include <csignal>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>

#include "ops/control_server.hpp"

namespace ctl = proxguard::ctl;
using nlohmann::json;

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: fake_control_server SOCKET [GROUP]\n");
    return 2;
  }
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // before the server thread starts

  std::map<std::string, double> params{{"perception.kshp", 1.2}, {"perception.sensing_range_m", 0.45}};
  ctl::Mode mode = ctl::Mode::kNormal;
  std::uint64_t frames = 0;
  bool recording = false;

  proxguard::daemon::ControlServerOptions options;
  options.socket_path = argv[1];
  options.group = argc == 3 ? argv[2] : "";  // empty: root only
  proxguard::daemon::ControlServer server(
      options, [&](const ctl::Request& r, const proxguard::daemon::PeerCred&) {
        switch (r.cmd) {
          case ctl::Command::kStatus: {
            frames += 30;
            ctl::StatusSnapshot s;
            s.mode = mode;
            s.uptime_s = static_cast<double>(frames) / 30.0;
            s.frames = {frames, frames - 1, 1};
            s.deadline = {33.0, 2, 0};
            s.latency_us = {4200, 9100, 12500, 14000};
            s.sensor = {"sim", true, 30.0};
            s.link = {true, "127.0.0.1:30330", 1, 0};
            s.params = {params["perception.kshp"], params["perception.sensing_range_m"]};
            s.obstacle_points = 120;
            s.min_distance_m = 0.31;
            s.joints.measured = {0.0, 0.5, -0.25};
            s.joints.commanded = {0.01, 0.5, -0.25};
            s.threads = {{"capture", 0, "fifo", 80}};
            return ctl::ok_reply({{"status", ctl::to_json(s)}});
          }
          case ctl::Command::kGet: {
            const auto it = params.find(r.key);
            if (it == params.end()) return ctl::error_reply("unknown key " + r.key);
            return ctl::ok_reply({{"key", r.key}, {"value", it->second}});
          }
          case ctl::Command::kSet: {
            const auto it = params.find(r.key);
            if (it == params.end()) return ctl::error_reply("unknown key " + r.key);
            if (!r.value.is_number()) return ctl::error_reply(r.key + ": must be a number");
            const double v = r.value.get<double>();
            if (r.key == "perception.kshp" && v < 1.0) {
              return ctl::error_reply("--set perception.kshp=" + r.value.dump() +
                                      ": perception.kshp: must be >= 1.0 (got " + r.value.dump() + ")");
            }
            if (r.key == "perception.sensing_range_m" && (v <= 0.12 || v > 4.0)) {
              return ctl::error_reply("perception.sensing_range_m = " + r.value.dump() +
                                      ": must be in (0.12, 4.0]");
            }
            it->second = v;
            return ctl::ok_reply({{"key", r.key}, {"value", v}, {"persisted", r.persist}});
          }
          case ctl::Command::kReload:
            return ctl::ok_reply({{"changed", json::array()}, {"restart_needed", json::array()}});
          case ctl::Command::kHold:
            mode = ctl::Mode::kHold;
            return ctl::ok_reply({{"mode", "hold"}});
          case ctl::Command::kResume:
            mode = ctl::Mode::kNormal;
            return ctl::ok_reply({{"mode", "normal"}});
          case ctl::Command::kRecordStart:
            if (recording) return ctl::error_reply("already recording");
            recording = true;
            return ctl::ok_reply({{"dir", r.dir}});
          case ctl::Command::kRecordStop:
            if (!recording) return ctl::error_reply("not recording");
            recording = false;
            return ctl::ok_reply({{"frames", 42}, {"dropped", 0}});
          case ctl::Command::kSnapshot:
            return ctl::ok_reply({{"png", r.png}, {"ply", r.ply}});
        }
        return ctl::error_reply("unreachable");
      });
  server.start();
  std::printf("listening on %s\n", argv[1]);
  std::fflush(stdout);
  int sig = 0;
  sigwait(&set, &sig);
  server.stop();
  return 0;
}
