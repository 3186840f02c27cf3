// What the running daemon is (version, source commit) and when its process started, for
// proxguard_build_info and process_start_time_seconds (docs/operations.md, "Metrics").
#pragma once

#include <string>

namespace proxguard::daemon {

/// The project version (CMake's PROJECT_VERSION). Real-time safe (a constant).
const char* build_version() noexcept;

/// The git commit the build was configured from (short hash, "-dirty" when the tree had
/// changes; -DPROXGUARD_COMMIT= overrides; "unknown" outside a git checkout). Real-time safe.
const char* build_commit() noexcept;

/// Unix time in seconds at which this process started (from /proc/self/stat and the boot time
/// in /proc/stat; the current time if they cannot be read). Computed on the first call; not
/// real-time safe (reads files).
double process_start_time_s();

}  // namespace proxguard::daemon
