#include "ops/build_info.hpp"

#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>

#ifndef PROXGUARD_VERSION
#define PROXGUARD_VERSION "unknown"
#endif
#ifndef PROXGUARD_COMMIT
#define PROXGUARD_COMMIT "unknown"
#endif

namespace proxguard::daemon {

const char* build_version() noexcept { return PROXGUARD_VERSION; }

const char* build_commit() noexcept { return PROXGUARD_COMMIT; }

namespace {

double read_process_start_time_s() {
  // Field 22 of /proc/self/stat is the start time in clock ticks after boot; the command name
  // (field 2) is in parentheses and may hold spaces, so count from the last ')'.
  std::ifstream stat("/proc/self/stat");
  std::string line;
  std::getline(stat, line);
  const auto close = line.rfind(')');
  std::ifstream proc_stat("/proc/stat");
  double boot_s = -1.0;
  for (std::string l; std::getline(proc_stat, l);) {
    if (l.rfind("btime ", 0) == 0) boot_s = std::stod(l.substr(6));
  }
  const long ticks = ::sysconf(_SC_CLK_TCK);
  if (close != std::string::npos && boot_s >= 0.0 && ticks > 0) {
    std::istringstream rest(line.substr(close + 2));
    std::string field;
    for (int i = 3; i <= 22 && rest >> field; ++i) {
      if (i == 22) return boot_s + std::stod(field) / static_cast<double>(ticks);
    }
  }
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

double process_start_time_s() {
  static const double t = read_process_start_time_s();
  return t;
}

}  // namespace proxguard::daemon
