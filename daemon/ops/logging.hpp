// Logging set-up (spdlog): console by default, journald when started by systemd (JOURNAL_STREAM
// or INVOCATION_ID set), level from the config or --log-level. The logger is asynchronous with
// a bounded queue that overruns the oldest message, so a slow console never blocks anyone.
// Real-time threads do not call spdlog at all: they push RtEvent records into their own SPSC
// ring and the monitor thread formats them (see pipeline.cpp).
#pragma once

#include <spdlog/spdlog.h>

#include <string>

#include "proxguard/config/config.hpp"
#include "proxguard/rt/deadline.hpp"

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

// Message texts (for a person reading the journal: names, not enum numbers). Not real-time
// safe (they return strings); the main thread formats them.

/// "freenect", "replay", "sim".
const char* source_name(SensorSource source) noexcept;

/// One black-box record: "frame 812: classified +310 us, controlled +322 us, sent +401 us after
/// receipt, mode normal"; a stage the frame never reached reads "not classified", "not
/// controlled", and a command that was not written "not sent (held)" (the controller held on
/// purpose) or "not sent (never written to the socket)". `mode` is the ControllerMode name.
std::string format_cycle_record(const CycleRecord& r);

/// The shutdown summary's obstacle part: "closest obstacle 0.123 m from the cylinder surfaces"
/// when one was seen (`closest_m` finite), with " (while held: the arm was not being moved away)"
/// when the controller held in that frame (the link down, starting, an operator hold: an
/// obstacle may then come as close as it likes without cap mode), else "no obstacle within the
/// sensing range (0.45 m)".
std::string format_closest_obstacle(double closest_m, bool while_held, double sensing_range_m);

}  // namespace proxguard::daemon
