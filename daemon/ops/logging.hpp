// Logging set-up (spdlog): console by default, journald when started by systemd (JOURNAL_STREAM
// or INVOCATION_ID set), level from the config or --log-level. The logger is asynchronous with
// a bounded queue that overruns the oldest message, so a slow console never blocks anyone.
// Real-time threads do not call spdlog at all: they push RtEvent records into their own SPSC
// ring and the monitor thread formats them (see pipeline.cpp).
#pragma once

#include <spdlog/spdlog.h>

#include <string>

namespace proxguard::daemon {

/// Install the default logger. `level` is a spdlog level name. Not real-time safe.
/// Throws Error for an unknown level.
void init_logging(const std::string& program, const std::string& level);

/// Change the level at run time (logging.level is a run-time key). Not real-time safe.
void set_log_level(const std::string& level);

/// True when stdout/stderr go to the journal.
bool running_under_systemd();

/// Flush and stop the async logger (at exit).
void shutdown_logging();

}  // namespace proxguard::daemon
