#include "proxguard/core/mode.hpp"

namespace proxguard::ctl {

std::string_view mode_name(Mode mode) noexcept {
  switch (mode) {
    case Mode::kStarting:
      return "starting";
    case Mode::kNormal:
      return "normal";
    case Mode::kCap:
      return "cap";
    case Mode::kHold:
      return "hold";
  }
  return "?";
}

std::optional<Mode> parse_mode(std::string_view name) noexcept {
  for (Mode m : {Mode::kStarting, Mode::kNormal, Mode::kCap, Mode::kHold}) {
    if (mode_name(m) == name) return m;
  }
  return std::nullopt;
}

}  // namespace proxguard::ctl
