// Fusion of per-sensor proximity summaries (fusion.hpp). Real-time safe.
#include "proxguard/perception/fusion.hpp"

#include <algorithm>
#include <cstddef>

namespace proxguard {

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
    CylinderProximity& f = out.cylinders[k];
    Vec3 application = Vec3::Zero(), centroid = Vec3::Zero();
    for (const ProximitySummary& s : per_sensor) {
      const CylinderProximity& c = s.cylinders[k];
      f.manipulator_points = std::max(f.manipulator_points, c.manipulator_points);
      if (c.obstacle_points <= 0) continue;
      f.obstacle_points += c.obstacle_points;
      f.hidden_points += c.hidden_points;
      f.obstacle_area_m2 += c.obstacle_area_m2;
      f.force += c.force;
      f.force_magnitude_sum += c.force_magnitude_sum;
      application += c.force_magnitude_sum * c.application_point;
      centroid += c.force_magnitude_sum * c.obstacle_centroid;
      if (c.min_distance_m < f.min_distance_m) {
        f.min_distance_m = c.min_distance_m;
        f.min_point = c.min_point;
      }
    }
    if (f.force_magnitude_sum > 0.0) {
      f.application_point = application / f.force_magnitude_sum;
      f.obstacle_centroid = centroid / f.force_magnitude_sum;
    } else {
      // No force (obstacle points beyond the force law's reach): the nearest sensor's points.
      for (const ProximitySummary& s : per_sensor) {
        const CylinderProximity& c = s.cylinders[k];
        if (c.obstacle_points > 0 && c.min_distance_m == f.min_distance_m) {
          f.application_point = c.application_point;
          f.obstacle_centroid = c.obstacle_centroid;
          break;
        }
      }
    }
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
