// proxguardd: the real-time daemon. Runs in the foreground (systemd style): SIGTERM/SIGINT
// command hold, close the link and exit 0; SIGHUP reloads the config file.
//
//   proxguardd --config FILE [--set KEY=VALUE ...] [--log-level LEVEL]
#include <signal.h>
#include <sys/mman.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "app/daemon_app.hpp"
#include "ops/logging.hpp"
#include "proxguard/core/error.hpp"

namespace {

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: proxguardd [--config FILE] [--set KEY=VALUE ...] [--log-level LEVEL]\n"
               "  --config FILE     configuration (default /etc/proxguard/proxguard.yaml)\n"
               "  --set KEY=VALUE   override one key (VALUE is YAML), repeatable\n"
               "  --log-level L     trace|debug|info|warn|error|critical|off (default: logging.level)\n");
}

}  // namespace

int main(int argc, char** argv) {
  proxguard::daemon::AppOptions options;
  options.config_file = "/etc/proxguard/proxguard.yaml";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "proxguardd: %s needs a value\n", flag);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--config") {
      options.config_file = value("--config");
    } else if (a == "--set") {
      options.overrides.push_back(value("--set"));
    } else if (a == "--log-level") {
      options.log_level = value("--log-level");
    } else if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    } else {
      std::fprintf(stderr, "proxguardd: unknown argument '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }
  // Every thread inherits this mask; the main thread takes the signals with sigtimedwait.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  signal(SIGPIPE, SIG_IGN);
  try {
    return proxguard::daemon::run_daemon(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "proxguardd: %s\n", e.what());
    return 1;
  }
}
