// Fusion of the proximity summaries of several depth sensors into the one summary the
// controller reads (docs/perception.md, "Several sensors").
//
// The fused summary is that of the union of the sensors' obstacle points: per cylinder the
// counts, areas, forces and |f| sums add up, the application point and the obstacle centroid
// are the |f|-weighted means of the sensors' ones (each sensor's is already the |f|-weighted
// mean of its points), and the distance is the smallest of the sensors' distances, with its
// point. A point two sensors see counts twice (the push of an obstacle both see is up to twice
// one sensor's, within controller.max_displacement_m); an obstacle only one sensor sees pushes
// as that sensor says. The distance is never the largest of the sensors' distances: proxguard's
// sensors do not report lower bounds (space the arm hides and pixels without a reading count as
// free), so a sensor that cannot see an obstacle another one sees would hide it. The
// manipulator points of a cylinder are the most any sensor sees; the frame's counts are sums.
#pragma once

#include <span>

#include "proxguard/perception/proximity.hpp"

namespace proxguard {

/// Fuses `per_sensor` (each with the same num_cylinders) into `fused` as above; an empty span
/// gives an empty summary, a single summary is copied unchanged. Real-time safe (no
/// allocation, no locks).
void fuse_proximity(std::span<const ProximitySummary> per_sensor, ProximitySummary& fused) noexcept;

}  // namespace proxguard
