// The joint state at a given time from timestamped joint states: the self-filter places the
// robot's body at the depth frame's time (docs/perception.md, "Self-filter").
// Pure functions; real-time safe (no allocation, no exception).
#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "proxguard/core/types.hpp"

namespace proxguard {

/// One measured joint state and when it was measured (any monotonic clock, ns).
struct TimedJointState {
  std::int64_t t_ns = 0;
  std::array<double, kMaxJoints> position_rad{};
  std::array<double, kMaxJoints> velocity_rad_s{};
};

/// The state of `joints` joints at `t_ns` from `samples` (any order; equal times: the first of
/// them). Between the latest sample at or before t_ns and the earliest after it: positions and
/// velocities linearly interpolated. Before the earliest or after the latest sample: first
/// order from that sample, q + qdot dt, with dt clamped to +-max_extrapolation_ns (its velocity
/// unchanged). Returns false (q, qdot untouched) when `samples` is empty or joints is outside
/// 1..kMaxJoints. Real-time safe: q and qdot must already hold `joints` entries.
bool joint_state_at(std::span<const TimedJointState> samples, std::int64_t t_ns,
                    std::int64_t max_extrapolation_ns, int joints, JointVec& q, JointVec& qdot) noexcept;

}  // namespace proxguard
