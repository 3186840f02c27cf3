// The daemon's non-real-time shell around the Pipeline: configuration (load, live changes,
// reload, persist), the control socket's request handlers, sd_notify, and the signal loop.
// Not real-time safe: it runs on the main and control-socket threads only.
#pragma once

#include <string>
#include <vector>

#include "proxguard/config/config.hpp"

namespace proxguard::daemon {

struct AppOptions {
  std::string config_file;
  std::vector<Override> overrides;  ///< --set KEY=VALUE, in command-line order
  std::string log_level;            ///< empty: logging.level
};

/// Run until SIGTERM/SIGINT; returns the exit code (0 after a clean stop). Throws Error for a
/// bad configuration or a failed start-up.
int run_daemon(const AppOptions& options);

}  // namespace proxguard::daemon
