#include "proxguard/model/joint_interpolation.hpp"

#include <algorithm>
#include <cstddef>

namespace proxguard {

bool joint_state_at(std::span<const TimedJointState> samples, std::int64_t t_ns,
                    std::int64_t max_extrapolation_ns, int joints, JointVec& q, JointVec& qdot) noexcept {
  if (samples.empty() || joints < 1 || joints > kMaxJoints) return false;
  const TimedJointState* before = nullptr;  // latest with t <= t_ns
  const TimedJointState* after = nullptr;   // earliest with t > t_ns
  const TimedJointState* earliest = &samples[0];
  const TimedJointState* latest = &samples[0];
  for (const auto& s : samples) {
    if (s.t_ns < earliest->t_ns) earliest = &s;
    if (s.t_ns > latest->t_ns) latest = &s;
    if (s.t_ns <= t_ns && (before == nullptr || s.t_ns > before->t_ns)) before = &s;
    if (s.t_ns > t_ns && (after == nullptr || s.t_ns < after->t_ns)) after = &s;
  }
  if (before != nullptr && after != nullptr) {
    const double w =
        static_cast<double>(t_ns - before->t_ns) / static_cast<double>(after->t_ns - before->t_ns);
    for (int j = 0; j < joints; ++j) {
      const auto k = static_cast<std::size_t>(j);
      q(j) = before->position_rad[k] + w * (after->position_rad[k] - before->position_rad[k]);
      qdot(j) = before->velocity_rad_s[k] + w * (after->velocity_rad_s[k] - before->velocity_rad_s[k]);
    }
    return true;
  }
  const TimedJointState& s = before != nullptr ? *latest : *earliest;
  const std::int64_t limit = std::max<std::int64_t>(max_extrapolation_ns, 0);
  const double dt = static_cast<double>(std::clamp(t_ns - s.t_ns, -limit, limit)) * 1e-9;
  for (int j = 0; j < joints; ++j) {
    const auto k = static_cast<std::size_t>(j);
    q(j) = s.position_rad[k] + s.velocity_rad_s[k] * dt;
    qdot(j) = s.velocity_rad_s[k];
  }
  return true;
}

}  // namespace proxguard
