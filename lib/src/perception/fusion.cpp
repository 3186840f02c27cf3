// Fusion of per-sensor proximity summaries (fusion.hpp). Real-time safe.
#include "proxguard/perception/fusion.hpp"

#include <algorithm>
#include <cstddef>

namespace proxguard {

namespace {

/// True when sensor proximity `a` is nearer than `b` (the fusion's choice).
bool nearer(const CylinderProximity& a, const CylinderProximity& b) {
  if (a.min_distance_m != b.min_distance_m) return a.min_distance_m < b.min_distance_m;
  return a.force_magnitude_sum > b.force_magnitude_sum;
}

}  // namespace

void fuse_proximity(std::span<const ProximitySummary> per_sensor, ProximitySummary& fused) noexcept {
  if (per_sensor.empty()) {
    fused = ProximitySummary{};
    return;
  }
  if (per_sensor.size() == 1) {
    fused = per_sensor.front();
    return;
  }
  ProximitySummary out;
  out.num_cylinders = per_sensor.front().num_cylinders;
  const auto n = static_cast<std::size_t>(std::clamp(out.num_cylinders, 0, kMaxCylinders));
  for (std::size_t k = 0; k < n; ++k) {
    const CylinderProximity* best = nullptr;
    std::int32_t manipulator = 0;
    for (const ProximitySummary& s : per_sensor) {
      const CylinderProximity& c = s.cylinders[k];
      manipulator = std::max(manipulator, c.manipulator_points);
      if (c.obstacle_points > 0 && (best == nullptr || nearer(c, *best))) best = &c;
    }
    if (best != nullptr) out.cylinders[k] = *best;
    out.cylinders[k].manipulator_points = manipulator;
  }
  for (const ProximitySummary& s : per_sensor) {
    out.valid_points += s.valid_points;
    out.ignored_points += s.ignored_points;
    out.manipulator_points += s.manipulator_points;
    out.obstacle_points += s.obstacle_points;
    out.hidden_points += s.hidden_points;
    out.invalid_points += s.invalid_points;
  }
  fused = out;
}

}  // namespace proxguard
