// proxguardd: the real-time daemon. Runs in the foreground (systemd style): SIGTERM/SIGINT
// command hold, close the link and exit 0; SIGHUP reloads the config file.
//
//   proxguardd --config FILE [--set KEY=VALUE ...] [--log-level LEVEL]
#include <signal.h>
#include <sys/mman.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/daemon_app.hpp"
#include "cli.hpp"
#include "ops/logging.hpp"
#include "proxguard/core/error.hpp"

int main(int argc, char** argv) {
  namespace cli = proxguard::cli;
  proxguard::daemon::AppOptions options;
  options.config_file = "/etc/proxguard/proxguard.yaml";
  CLI::App app{
      "proxguardd: the proxguard real-time safety controller (foreground; SIGTERM/SIGINT: hold and "
      "exit 0, SIGHUP: reload)",
      "proxguardd"};
  cli::init_app(app);
  cli::add_config(app, options.config_file, "configuration (default /etc/proxguard/proxguard.yaml)");
  cli::add_set(app, options.overrides);
  app.add_option("--log-level", options.log_level,
                 "trace|debug|info|warn|error|critical|off (default: logging.level)")
      ->type_name("LEVEL");
  if (const auto code = cli::parse(app, argc, argv)) return *code;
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
