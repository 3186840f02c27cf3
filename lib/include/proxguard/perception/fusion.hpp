// Fusion of the proximity summaries of several depth sensors into the one summary the
// controller reads (docs/perception.md, "Several sensors").
//
// Per cylinder, the fused proximity is that of the sensor whose obstacle is nearest (the
// smallest min_distance_m among the sensors with obstacle points; ties: the larger
// force_magnitude_sum, then the earlier sensor): its counts, distance, force sums, application
// point and centroid, taken whole so that an obstacle two sensors see is not counted twice.
// The distance is thus the smallest of the sensors' distances, never the largest: proxguard's
// sensors do not report lower bounds (space the arm hides and pixels without a reading count as
// free, docs/perception.md), so a sensor that cannot see an obstacle another one sees would
// otherwise hide it. The manipulator points of a cylinder are the most any sensor sees. The
// frame's counts are sums over the sensors.
#pragma once

#include <span>

#include "proxguard/perception/proximity.hpp"

namespace proxguard {

/// Fuses `per_sensor` (each with the same num_cylinders; at least one) into `fused` as above.
/// A single summary is copied unchanged. Real-time safe (no allocation, no locks).
void fuse_proximity(std::span<const ProximitySummary> per_sensor, ProximitySummary& fused) noexcept;

}  // namespace proxguard
