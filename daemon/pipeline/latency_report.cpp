#include "pipeline/latency_report.hpp"

#include <fmt/format.h>

namespace proxguard::daemon {

namespace {
const char* hop_label(Hop h) {
  switch (h) {
    case Hop::kClassify:
      return "receipt->classified";
    case Hop::kControl:
      return "classified->controlled";
    case Hop::kSend:
      return "controlled->sent";
  }
  return "?";
}
}  // namespace

std::string describe_hop_latency(const PipelineStats& s) {
  std::string out;
  for (int i = 0; i < kHopCount; ++i) {
    const auto& h = s.hop_latency[static_cast<std::size_t>(i)];
    const std::int64_t max = h.max_us.load();
    if (max == 0 && h.p50_us.load() == 0) continue;
    if (!out.empty()) out += ", ";
    out += fmt::format("{} p50 {} us p99 {} us max {} us", hop_label(static_cast<Hop>(i)), h.p50_us.load(),
                       h.p99_us.load(), max);
  }
  return out.empty() ? std::string("no cycle measured") : out;
}

std::string describe_misses(const PipelineStats& s) {
  const std::uint64_t total = s.deadline_misses.load();
  if (total == 0) return "0";
  std::string causes;
  for (int c = 1; c < kMissCauseCount; ++c) {
    const std::uint64_t n = s.misses_by_cause[static_cast<std::size_t>(c)].load();
    if (n == 0) continue;
    if (!causes.empty()) causes += ", ";
    causes += fmt::format("{} {}", miss_cause_name(static_cast<MissCause>(c)), n);
  }
  return fmt::format("{} ({})", total, causes);
}

}  // namespace proxguard::daemon
