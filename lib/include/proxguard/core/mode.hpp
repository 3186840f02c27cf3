// The daemon's operating mode, as the control socket's status, the metrics and the per-frame
// recording CSV report it. Real-time safe (no allocation).
#pragma once

#include <optional>
#include <string_view>

namespace proxguard::ctl {

/// Daemon mode: starting (before the first frame), normal, cap (collision avoidance and
/// preparation), hold (stopped by the monitor or `hold`).
enum class Mode { kStarting, kNormal, kCap, kHold };
/// "starting", "normal", "cap", "hold".
std::string_view mode_name(Mode mode) noexcept;
/// Inverse of mode_name; nullopt for an unknown name.
std::optional<Mode> parse_mode(std::string_view name) noexcept;

}  // namespace proxguard::ctl
